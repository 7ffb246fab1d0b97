"""Check 11: bonds, the parallel bond (Potyondy & Cundall 2004, PFC5 linearpbond)
and the contact bond.

Closed forms (Potyondy & Cundall 2004; PFC5 strength definitions), bond radius
R = lambda min(R1, R2), section A, I, J (3D pi R^2, pi R^4/4, pi R^4/2; 2D unit
thickness 2R, 2R^3/3), stiffnesses kn, ks per unit area, the second particle moved
at a prescribed velocity from the unloaded bond:

* tension at speed V: Fn = kn A V t, breaks in tension when Fn / A = sigma_c;
* shear at speed V, rotations held: Fs = ks A V t, breaks in shear when
  |Fs| / A = c (no normal stress), or c - sigma tan(phi) under a prior tension
  sigma = Fn / A;
* bending at spin W (the particle held in place, lambda = 0.5): Mb = kn I W t, breaks
  in tension when |Mb| R / I = kn R W t = sigma_c (the shear the spin also makes is
  left unbounded);
* twisting (3D) at spin W about the normal: Mt = ks J W t, breaks in shear when
  |Mt| R / J = ks R W t = c;
* contact bond (force only, kn in N/m): breaks when kn V t = normal_strength;
* a free particle bonded to a fixed one oscillates at w = sqrt(kn A / m) (the
  closed-form spring);
* energy: two free particles flying apart break their bond; kinetic + strain +
  bond_break is conserved (no damping), the strain energy at breakage booked as
  bond_break.

Every break happens after ~2000 steps, so the step resolution is 5e-4 of the
strength; tolerance 1 %.  The experiments run side by side, far apart, in one world
per dimension, first the free ones alone (energy), then the driven ones; the
particles are added out of cell order, so the neighbour-list permutation moves
them, and a checkpoint taken before the driven phase replays it bitwise.
"""
import math

import numpy as np
import pytest

from physics_helpers import RADIUS, mass_of, rel, report, vec

TAU = 1.0e-3               # s, sqrt(m / (kn A)): the bond's normal spring
DT = 0.05 * TAU
GAP0 = 0.01 * RADIUS       # initial surface gap: no contact force at any time
U = 1.0e-3 * RADIUS        # bond extension at the tensile strength
STEPS_TO_BREAK = 2000
V = U / (STEPS_TO_BREAK * DT)
PHI = 30.0                 # degrees
PRE = 1000                 # steps of pre-tension (sigma = sigma_c / 2) before shearing
FREE_STEPS = 1000
DRIVEN_STEPS = 2700
CHUNK = 5                  # steps between samples


def _experiments(dim):
    names = ["oscillate", "fly", "tension", "shear", "shear_tension", "bend", "contact"]
    return names + (["twist"] if dim == 3 else [])


def _build(dim):
    import tidem

    m = mass_of(dim)
    names = _experiments(dim)
    w = tidem.World(dim=dim, domain=(-0.05 * np.ones(dim), vec(dim, 0.06 * len(names) + 0.05,
                                                                0.05, 0.05)),
                    gravity=np.zeros(dim), dt=DT, capacity=64)
    w.add_material("grain", density=2500.0, kn=m / TAU**2, friction=0.5, damping_ratio=0.0)
    pairs = {}
    # right-to-left and the second particle first: out of cell order on purpose
    for k, name in enumerate(names):
        a = vec(dim, 0.06 * (len(names) - 1 - k), 0.0, 0.0)
        b = a + vec(dim, 2 * RADIUS + GAP0, 0.0, 0.0)
        jb = int(w.add_particles(b[None], RADIUS)[0])
        ia = int(w.add_particles(a[None], RADIUS, fixed=name != "fly")[0])
        pairs[name] = (ia, jb)
    area = math.pi * RADIUS**2 if dim == 3 else 2 * RADIUS
    kn = m / (TAU**2 * area)                      # kn A = m / TAU^2
    sigma_c = kn * U
    prm = {"kn": kn, "ks": kn, "area": area, "sigma_c": sigma_c, "m": m,
           "kc": m / TAU**2, "f_c": m / TAU**2 * U}
    big = 1e6 * sigma_c                            # a strength never reached
    strengths = {"oscillate": (big, big), "fly": (sigma_c, big), "tension": (sigma_c, big),
                 "shear": (big, sigma_c), "shear_tension": (sigma_c, sigma_c),
                 "bend": (sigma_c, big), "twist": (big, sigma_c)}
    for name in names:
        ids = list(pairs[name])
        if name == "contact":
            n = w.add_bonds(ids=ids, gap=2 * GAP0, model="contact", kn=prm["kc"], ks=prm["kc"],
                            normal_strength=prm["f_c"])
        else:
            st, co = strengths[name]
            n = w.add_bonds(ids=ids, gap=2 * GAP0, kn=kn, ks=kn, tensile_strength=st, cohesion=co,
                            friction_angle=PHI if name == "shear_tension" else 0.0,
                            radius_multiplier=0.5 if name == "bend" else 1.0)
        assert n == 1
    return w, pairs, prm


def _set(w, field, updates):
    arr = getattr(w, field)
    for i, val in updates.items():
        arr[i] = val
    setattr(w, field, arr)


def _free_phase(w, pairs, prm, dim):
    """Only the free pairs move: the oscillator (amplitude U / 10) and the fly pair
    (each at 1.2 times the speed that just breaks the bond)."""
    i_osc, j_osc = pairs["oscillate"]
    i_fly, j_fly = pairs["fly"]
    e_b = 0.5 * prm["kn"] * prm["area"] * U**2            # strain energy at sigma_c
    v_fly = 1.2 * math.sqrt(e_b / prm["m"])               # relative KE m v^2 = 1.44 e_b
    ex = vec(dim, 1.0, 0.0, 0.0)
    _set(w, "velocities", {j_osc: 0.1 * U / TAU * ex, i_fly: -v_fly * ex, j_fly: v_fly * ex})
    e0 = w.energy()
    energies, osc = [], []
    for _ in range(FREE_STEPS // CHUNK):
        w.run(steps=CHUNK)
        osc.append((w.time, w.velocities[j_osc, 0]))
        if w.step_count % 50 == 0:
            energies.append(w.energy())
    return e0, energies, osc


def _driven_phase(w, pairs, dim):
    """Prescribed velocities and spins of the second particle of each driven pair;
    records the oscillator and the bonds at the middle of the phase."""
    ex, ey = vec(dim, 1.0, 0.0, 0.0), vec(dim, 0.0, 1.0, 0.0)
    spin_z = np.array([1.0]) if dim == 2 else np.array([0.0, 0.0, 1.0])
    driven = [j for name, (i, j) in pairs.items() if name not in ("oscillate", "fly")]
    w.set_flags(driven, velocity_controlled=True, no_rotation=True)
    vel = {pairs["tension"][1]: V * ex, pairs["shear"][1]: V * ey,
           pairs["shear_tension"][1]: V * ex, pairs["contact"][1]: V * ex}
    theta_b = U / (0.5 * RADIUS)                          # kn R theta = sigma_c, R = r / 2
    spin = {pairs["bend"][1]: theta_b / (STEPS_TO_BREAK * DT) * spin_z}
    if dim == 3:
        spin[pairs["twist"][1]] = U / RADIUS / (STEPS_TO_BREAK * DT) * ex
    _set(w, "velocities", vel)
    _set(w, "angular_velocities", spin)
    t0 = w.time
    j_osc = pairs["oscillate"][1]
    osc, mid = [], None
    for k in range(DRIVEN_STEPS // CHUNK):
        if k * CHUNK == PRE:                              # pre-tension done: now shear
            _set(w, "velocities", {pairs["shear_tension"][1]: V * ey})
        if k * CHUNK == STEPS_TO_BREAK // 2:
            mid = (w.time - t0, w.bonds())
        w.run(steps=CHUNK)
        osc.append((w.time, w.velocities[j_osc, 0]))
    return {"t0": t0, "osc": osc, "mid": mid, "broken": w.broken_bonds(), "x": w.positions,
            "counts": w.bond_counts()}


@pytest.fixture(scope="module", params=[2, 3], ids=["2d", "3d"])
def bonded(request):
    dim = request.param
    w, pairs, prm = _build(dim)
    ids = np.arange(w.n)
    e0, energies, osc_free = _free_phase(w, pairs, prm, dim)
    permuted = bool(np.any(w.slots_of(ids) != ids))
    saved = w.state()
    driven = _driven_phase(w, pairs, dim)
    w.load_state(saved)                                   # replay from the checkpoint
    replay = _driven_phase(w, pairs, dim)
    w.destroy()
    return {"dim": dim, "pairs": pairs, "prm": prm, "e0": e0, "energies": energies,
            "osc": osc_free + driven["osc"], "driven": driven, "replay": replay,
            "permuted": permuted}


def _break_of(run, pair):
    br = run["driven"]["broken"]
    k = np.flatnonzero((br["i"] == min(pair)) & (br["j"] == max(pair)))
    assert len(k) == 1, "the bond did not break"
    k = k[0]
    # the bond breaks in the step starting at t_break, from the displacement V (t - t0 + dt)
    return br["mode"][k], br["time"][k] + DT - run["driven"]["t0"], br["tensile_stress"][k], \
        br["shear_stress"][k]


def test_parallel_bond_breaks_in_tension_at_sigma_c(bonded):
    p = bonded["prm"]
    mode, t, sigma, _ = _break_of(bonded, bonded["pairs"]["tension"])
    sigma_disp = p["kn"] * V * t                           # kn times the extension at break
    report(f"bond tension dim={bonded['dim']}", mode=mode, sigma_at_break=sigma,
           sigma_from_extension=sigma_disp, sigma_c=p["sigma_c"],
           rel_err=rel(sigma_disp, p["sigma_c"]))
    assert mode == "tension"
    assert rel(sigma_disp, p["sigma_c"]) < 0.01
    assert (1 - 1e-9) * p["sigma_c"] <= sigma < 1.01 * p["sigma_c"]   # first step at or past it


@pytest.mark.parametrize("name", ["shear", "shear_tension"])
def test_parallel_bond_breaks_in_shear_at_its_strength(bonded, name):
    p = bonded["prm"]
    mode, t, sigma, tau = _break_of(bonded, bonded["pairs"][name])
    if name == "shear":
        tau_c, shear_time = p["sigma_c"], t                # c, no normal stress
    else:
        sigma0 = p["kn"] * V * PRE * DT                    # tension before shearing: sigma_c / 2
        tau_c = p["sigma_c"] - sigma0 * math.tan(math.radians(PHI))
        shear_time = t - PRE * DT
    tau_disp = p["ks"] * V * shear_time
    report(f"bond {name} dim={bonded['dim']}", mode=mode, tau_at_break=tau,
           tau_from_displacement=tau_disp, tau_c=tau_c, rel_err=rel(tau_disp, tau_c),
           sigma_at_break=sigma)
    assert mode == "shear"
    assert rel(tau_disp, tau_c) < 0.01
    assert (1 - 1e-9) * tau_c <= tau < 1.01 * tau_c


def test_parallel_bond_breaks_in_bending(bonded):
    p = bonded["prm"]
    mode, t, sigma, _ = _break_of(bonded, bonded["pairs"]["bend"])
    theta = U / (0.5 * RADIUS) / (STEPS_TO_BREAK * DT) * t
    sigma_rot = p["kn"] * 0.5 * RADIUS * theta             # |Mb| R / I = kn R theta
    report(f"bond bending dim={bonded['dim']}", mode=mode, sigma_from_rotation=sigma_rot,
           sigma_c=p["sigma_c"], rel_err=rel(sigma_rot, p["sigma_c"]))
    assert mode == "tension"
    assert rel(sigma_rot, p["sigma_c"]) < 0.01


def test_parallel_bond_breaks_in_twisting(bonded):
    if bonded["dim"] == 2:
        pytest.skip("no twisting in 2D")
    p = bonded["prm"]
    mode, t, _, tau = _break_of(bonded, bonded["pairs"]["twist"])
    tau_rot = p["ks"] * RADIUS * U / RADIUS / (STEPS_TO_BREAK * DT) * t    # ks R theta
    report("bond twisting dim=3", mode=mode, tau_from_rotation=tau_rot, tau_c=p["sigma_c"],
           rel_err=rel(tau_rot, p["sigma_c"]))
    assert mode == "shear"
    assert rel(tau_rot, p["sigma_c"]) < 0.01


def test_contact_bond_breaks_at_its_normal_strength(bonded):
    p = bonded["prm"]
    mode, t, f, _ = _break_of(bonded, bonded["pairs"]["contact"])
    f_disp = p["kc"] * V * t
    report(f"contact bond dim={bonded['dim']}", mode=mode, force_at_break=f,
           force_from_extension=f_disp, strength=p["f_c"], rel_err=rel(f_disp, p["f_c"]))
    assert mode == "tension"
    assert rel(f_disp, p["f_c"]) < 0.01


def test_bond_forces_follow_the_closed_form_spring(bonded):
    """Halfway to breakage: Fn = kn A V t and |Fs| = ks A V t from bonds()."""
    p = bonded["prm"]
    t, b = bonded["driven"]["mid"]
    out = {}
    for name, key in (("tension", "normal_force"), ("shear", "shear_force")):
        i, j = bonded["pairs"][name]
        k = np.flatnonzero((b["i"] == min(i, j)) & (b["j"] == max(i, j)))[0]
        val = b[key][k] if key == "normal_force" else np.linalg.norm(b[key][k])
        out[name] = rel(val, p["kn"] * p["area"] * V * t)
    report(f"bond spring dim={bonded['dim']}", fn_rel_err=out["tension"], fs_rel_err=out["shear"])
    assert out["tension"] < 1e-3 and out["shear"] < 1e-3


def test_bonded_pair_oscillates_at_the_spring_frequency(bonded):
    t, v = np.array(bonded["osc"]).T
    cross = np.flatnonzero(np.sign(v[1:]) != np.sign(v[:-1]))
    tc = t[cross] - v[cross] * (t[cross + 1] - t[cross]) / (v[cross + 1] - v[cross])
    period = 2.0 * np.diff(tc).mean()
    expected = 2.0 * math.pi * TAU                         # 2 pi sqrt(m / (kn A))
    report(f"bond oscillation dim={bonded['dim']}", period=period, expected=expected,
           rel_err=rel(period, expected), half_periods=len(tc) - 1)
    assert len(tc) > 40
    assert rel(period, expected) < 2e-3


def test_bond_energy_budget_closes(bonded):
    """No damping: kinetic + strain + bond_break stays equal to the initial energy;
    without the bond_break term it would miss the strain energy at breakage."""
    e0 = bonded["e0"]
    start = e0["kinetic"] + e0["strain"]
    errs = [abs(e["kinetic"] + e["strain"] + e["bond_break"] - start) / start
            for e in bonded["energies"]]
    last = bonded["energies"][-1]
    report(f"bond energy dim={bonded['dim']}", bond_break_over_e0=last["bond_break"] / start,
           max_closure_err=max(errs))
    assert last["bond_break"] > 0.5 * start
    assert max(errs) < 5e-3


def test_bonds_survive_permutation_and_checkpoints(bonded):
    d, r = bonded["driven"], bonded["replay"]
    report(f"bond checkpoint dim={bonded['dim']}", permuted=bonded["permuted"], **d["counts"])
    assert bonded["permuted"]                   # the ids really moved between slots
    assert d["counts"]["intact"] == 1           # the oscillator's bond alone stays
    assert np.array_equal(d["x"], r["x"])
    for key in ("index", "time", "position", "mode"):
        assert np.array_equal(d["broken"][key], r["broken"][key])
