"""Checks 10-13: periodic boundaries and the deformable periodic cell.

Check 10 (contacts across the boundary): a chain of particles spanning a periodic
axis, uniformly compressed (spacing a < 2r), drifting along the chain at speed U
so that particles cross the cell face and are wrapped back, while neighbours
oscillate transversally in antiphase (velocity +-V).  By symmetry every contact,
interior or across the face, carries the same force: the normal force kn (2r - a)
(seed 000 eq. 1) and a shear force 2 ks |s| with s the transverse spring stretch of
one particle.  Each particle is held by two shear springs 2 ks s and pushed off
by its two tilted normal forces 2 fn s / a (the compressed chain's geometric
softening), so s follows m s'' = -4 (ks - fn / a) s: continuously
s = (V / w) sin(w t), w = sqrt(4 (ks - fn / a) / m).  The centred-difference
scheme gives the recurrence s_k = s_{k-1} + dt v_k,
v_{k+1} = v_k - 4 (ks s_k - fn u_k / a) dt / m, v_0 = V (the spring sees the
velocity before the position moves, so the position offset is u_k = s_k - dt V):
that is the reference, to 1e-4 of the amplitude (the tilt changes the forces
otherwise at second order, (2 s / a)^2 ~ 1e-6).  A history lost at a crossing
would drop that contact's shear force to zero.  2D: an x chain in a cell
periodic in x only; 3D: a fully periodic cell with an x chain and a diagonal chain
crossing x and y faces (and corners).

Check 11 (momentum and energy): a gas of elastic, frictionless particles in a fully
periodic cell without walls or gravity.  Pair forces are equal and opposite, so the
linear momentum is constant to round-off (relative 1e-12); the contact is
conservative (zeta = 0, mu = 0), so kinetic + strain energy stays within 1e-2 of
its initial value with no trend (as check 4; dt = 0.1 of the critical step).

Check 12 (homogeneous deformation): a simple cubic / square lattice in a fully
periodic cell compressed at a constant strain rate r on every axis, then sheared
(velocity gradient L_xy, 2D; L_xz, 3D) with sticking contacts.  The cell
velocity is constant between settings (cell.py), so L(t) = L0 (1 + r t) (to
round-off; exp(r t) differs at second order).  Every particle is equivalent by
translation, so the net force on each vanishes and the lattice keeps its reduced
coordinates; every contact has the overlap delta = 2r - a with a = L / n, and the
Love-Weber stress is
sigma_dd = (1/V) sum f l = kn delta / a^(dim-1) (one contact per particle and axis,
volume a^dim per particle).  Under shear the contacts across the sheared face must
carry the same forces as interior ones.

Check 13 (servo): PeriodicCellTest compresses a random loose packing to the
confining stress; once it reports equilibrium, the cell is held still and the
Love-Weber stress must stay within 1 % of the target on every axis while the
unbalanced force decays (quasi-static).  Then a short triaxial / biaxial shear:
the axial strain grows at the prescribed rate, sigma3 stays within 1 % of the
confining stress, and the deviator rises.
"""
import math

import numpy as np
import pytest

from physics_helpers import RHO, mass_of, report

# minutes of compute: run with `python -m pytest -m slow` (kept out of CI's time budget)
pytestmark = pytest.mark.slow

TAU = 1.0e-3     # s, sqrt(m / kn) of the reference particle (r = 1 cm)


def _material(w, dim, r=0.01, friction=0.5, damping_ratio=0.0):
    kn = mass_of(dim, r) / TAU ** 2
    w.add_material("grain", density=RHO, kn=kn, ks=kn, friction=friction,
                   damping_ratio=damping_ratio)
    return kn


# ------------------------------------------------------------------ check 10
CHAIN_EPS = 2e-3          # a = 2r (1 - eps)
CHAIN_PERIODS = 4


def _spacing(r):
    return 2.0 * r * (1.0 - CHAIN_EPS)


def _chain(n, r, direction, tangent, start, speed_u, speed_v):
    """n particles along ``direction`` drifting at speed_u, neighbours moving at
    +-speed_v along ``tangent``."""
    e = np.asarray(direction, float) / np.linalg.norm(direction)
    x = start + np.outer(np.arange(n) + 0.5, e * _spacing(r))
    v = np.outer(np.ones(n), e * speed_u) + np.outer((-1.0) ** np.arange(n), tangent) * speed_v
    return x, v


def _shear_recurrence(steps, dt, ks, softening, m, v0):
    """Spring stretch s of the engine's centred-difference oscillator after each step
    (shear springs 4 ks s, tilted normal forces 4 softening u, u = s - dt v0)."""
    s, v, out = 0.0, v0, []
    for _ in range(steps):
        s += dt * v
        v -= (4.0 * ks * s - 4.0 * softening * (s - dt * v0)) * dt / m
        out.append(s)
    return np.array(out)


@pytest.fixture(scope="module", params=[2, 3], ids=["2d", "3d"])
def chains(request):
    import tidem

    dim = request.param
    r2 = 0.01
    n = 8
    if dim == 2:
        size = np.array([n * _spacing(r2), 0.1])
        periodic = (True, False)
        specs = [dict(n=n, r=r2, dir=(1, 0), tan=(0, 1), start=np.array([0.0, 0.05]))]
    else:
        side = n * _spacing(r2) / math.sqrt(2.0)     # the diagonal chain closes on itself
        size = np.full(3, side)
        periodic = True
        n1 = 6
        r1 = side / n1 / (2.0 * (1.0 - CHAIN_EPS))
        specs = [dict(n=n1, r=r1, dir=(1, 0, 0), tan=(0, 1, 0),
                      start=np.array([0, 0.5, 0.25]) * side),
                 dict(n=n, r=r2, dir=(1, 1, 0), tan=(0, 0, 1),
                      start=np.array([0, 0, 0.75]) * side)]
    dt = 0.05 * TAU
    w = tidem.World(dim=dim, domain=(np.zeros(dim), size), gravity=np.zeros(dim),
                    periodic=periodic, dt=dt, capacity=64)
    kn = _material(w, dim, r2, friction=10.0)         # sticking: mu >> shear / normal force
    chains = []
    for sp in specs:
        m = mass_of(dim, sp["r"])
        a = _spacing(sp["r"])
        softening = kn * (2.0 * sp["r"] - a) / a                  # fn / a
        omega = math.sqrt(4.0 * (kn - softening) / m)             # ks = kn
        period = 2.0 * math.pi / omega
        u = a / period                                # one particle crosses per period
        vt = 1e-3 * sp["r"] * omega                   # stretch amplitude 1e-3 r
        x, v = _chain(sp["n"], sp["r"], sp["dir"], sp["tan"], sp["start"], u, vt)
        ids = w.add_particles(x, sp["r"], velocities=v)
        chains.append(dict(ids=set(ids.tolist()), m=m, r=sp["r"], a=a, vt=vt, omega=omega,
                           period=period, softening=softening))
    longest = max(c["period"] for c in chains)
    chunk = 4
    steps = int(CHAIN_PERIODS * longest / dt) // chunk * chunk
    rec = {c_id: {"fn": [], "ft": [], "n": []} for c_id in range(len(chains))}
    wraps, crossing_pairs = 0, set()
    xprev = w.positions
    for _ in range(steps // chunk):
        w.run(steps=chunk)
        c = w.contact_forces()
        fn = np.einsum("ca,ca->c", c["force"], c["normal"])
        ft = np.linalg.norm(c["force"] - fn[:, None] * c["normal"], axis=1)
        for k, ch in enumerate(chains):
            sel = np.array([int(i) in ch["ids"] for i in c["i"]], bool)
            rec[k]["fn"].append(fn[sel])
            rec[k]["ft"].append(ft[sel])
            rec[k]["n"].append(int(sel.sum()))
        for i, j, img in zip(c["i"], c["j"], c["image"]):
            if np.any(img != 0):
                crossing_pairs.add((min(i, j), max(i, j)))
        x = w.positions
        wraps += int(np.sum(np.any(x - xprev < -0.5 * size, axis=1)))
        xprev = x
    out = dict(dim=dim, chains=chains, rec=rec, kn=kn, dt=dt, chunk=chunk, wraps=wraps,
               crossing_pairs=crossing_pairs, builds=w.N.builds)
    w.destroy()
    return out


def test_contact_across_boundary_keeps_force_and_history(chains):
    kn, dt, chunk = chains["kn"], chains["dt"], chains["chunk"]
    for k, ch in enumerate(chains["chains"]):
        rec = chains["rec"][k]
        nsamp = len(rec["fn"])
        s = _shear_recurrence(nsamp * chunk, dt, kn, ch["softening"], ch["m"], ch["vt"])
        # after run(chunk) the stored shear force is the last step's: s of that step
        ft_ref = 2.0 * kn * np.abs(s[chunk - 1::chunk])
        amp = 2.0 * kn * ch["vt"] / ch["omega"]
        t = dt * chunk * (np.arange(nsamp) + 1)
        ft_cont = amp * np.abs(np.sin(ch["omega"] * t))
        fn_ref = kn * (2.0 * ch["r"] - ch["a"])
        n_expected = len(ch["ids"])          # a closed ring: as many contacts as particles
        fn = np.array(rec["fn"])
        ft = np.array(rec["ft"])
        fn_err = np.abs(fn / fn_ref - 1.0).max()
        ft_err = np.abs(ft - ft_ref[:, None]).max() / amp
        spread = (ft.max(axis=1) - ft.min(axis=1)).max() / amp
        cont_err = np.abs(ft.mean(axis=1) - ft_cont).max() / amp
        report(f"periodic chain dim={chains['dim']} chain={k}", contacts=n_expected,
               wraps=chains["wraps"], crossing_pairs=len(chains["crossing_pairs"]),
               builds=chains["builds"], normal_err=fn_err, shear_err=ft_err,
               shear_spread=spread, continuous_err=cont_err)
        assert all(c == n_expected for c in rec["n"])
        assert fn_err < 1e-3
        assert ft_err < 1e-4
        assert cont_err < 0.05                         # O(w dt) of the continuous solution
    # particles did cross, and contacts changed from interior to across the face
    assert chains["wraps"] >= CHAIN_PERIODS - 1
    assert len(chains["crossing_pairs"]) >= 2


# ------------------------------------------------------------------ check 10b
DRIFT_RATE = 0.25         # 1/s: the cell stretches 5 % along the chain during the run
DRIFT_STEPS = 4000


def test_particle_crossing_a_deforming_face_stays_on_the_affine_field():
    """A chain of separated particles on the affine field of a cell stretching at
    the rate r along it, drifting at U relative to that field: with no contact
    every particle keeps its velocity, so each spacing, interior or across the
    face, is a0 (1 + r t) (the cell grows as H0 (1 + r t), cell.py), to
    round-off.  A particle wrapped from the top face to the bottom one is the
    image x - H of itself and must move at v - dH/dt: with v kept it would close
    on its new neighbour at r H (0.04 m/s here) and hit it."""
    import tidem

    r, n = 0.01, 8
    a0 = 2.0 * r * 1.01
    size = np.array([n * a0, 0.1])
    dt = 0.05 * TAU
    w = tidem.World(dim=2, domain=(np.zeros(2), size), gravity=np.zeros(2),
                    periodic=(True, False), dt=dt, capacity=32)
    _material(w, 2, r, friction=0.0)
    drift = 1.5 * size[0] / (DRIFT_STEPS * dt)   # the chain moves 1.5 cells: each particle wraps
    x = np.stack([(np.arange(n) + 0.5) * a0, np.full(n, 0.05)], axis=1)
    w.add_particles(x, r, velocities=np.tile([drift, 0.0], (n, 1)))
    w.set_cell_strain_rate([DRIFT_RATE, 0.0])
    t0 = w.time
    worst, wraps, contacts = 0.0, 0, 0
    xprev = w.positions[:, 0]
    for _ in range(DRIFT_STEPS // 50):
        w.run(steps=50)
        xs = w.positions[:, 0]
        wraps += int(np.sum(xs - xprev < -0.5 * size[0]))
        xprev = xs
        h = w.cell_size()[0]
        xs = np.sort(xs)
        gaps = np.append(np.diff(xs), xs[0] + h - xs[-1])     # the last: the pair across the face
        worst = max(worst, np.abs(gaps / (a0 * (1.0 + DRIFT_RATE * (w.time - t0))) - 1.0).max())
        contacts += len(w.contact_forces(walls=False)["i"])
    w.destroy()
    report("periodic drift across a deforming face", wraps=wraps, spacing_err=worst,
           contacts=contacts)
    assert wraps >= n                  # every particle was wrapped at least once
    assert contacts == 0
    assert worst < 1e-9


# ------------------------------------------------------------------ check 11
GAS_STEPS = 40_000
GAS_SAMPLE = 1000
GAS_N = {2: 100, 3: 125}


@pytest.fixture(scope="module", params=[2, 3], ids=["2d", "3d"])
def periodic_gas(request):
    import tidem

    dim = request.param
    r = 0.01
    side = round(GAS_N[dim] ** (1.0 / dim))
    box = {2: 0.3, 3: 0.15}[dim]
    w = tidem.World(dim=dim, domain=(np.zeros(dim), np.full(dim, box)), gravity=np.zeros(dim),
                    periodic=True, capacity=256, dt_safety=0.1)
    _material(w, dim, r, friction=0.0, damping_ratio=0.0)
    rng = np.random.default_rng(5)
    ticks = (np.arange(side) + 0.5) / side * box
    x = np.stack(np.meshgrid(*[ticks] * dim, indexing="ij"), -1).reshape(-1, dim)
    x += rng.uniform(-0.2, 0.2, x.shape) * r
    v = rng.normal(0.0, 0.3, x.shape) + 0.1        # a net drift: momentum is not zero
    w.add_particles(x, r, velocities=v)
    m = w.masses[:, None]
    p0 = (m * w.velocities).sum(axis=0)
    scale = (m * np.abs(w.velocities)).sum()
    e = w.energy()
    e0 = e["kinetic"] + e["strain"]
    dp, de, crossing = [], [], 0
    for _ in range(GAS_STEPS // GAS_SAMPLE):
        w.run(steps=GAS_SAMPLE)
        dp.append(np.abs((m * w.velocities).sum(axis=0) - p0).max() / scale)
        e = w.energy()
        de.append(e["kinetic"] + e["strain"] - e0)
        crossing += int(np.any(w.contact_forces()["image"] != 0, axis=1).sum())
    out = dict(dim=dim, dp=np.array(dp), de=np.array(de), e0=e0, crossing=crossing,
               friction=e["friction"], dashpot=e["dashpot"])
    w.destroy()
    return out


def test_periodic_gas_conserves_momentum_and_energy(periodic_gas):
    g = periodic_gas
    de = g["de"] / g["e0"]
    k = len(de) // 5
    trend = de[-k:].mean() - de[:k].mean()
    report(f"periodic gas dim={g['dim']}", steps=GAS_STEPS, momentum_err=g["dp"].max(),
           max_energy_err=np.abs(de).max(), trend=trend, crossing_contacts_seen=g["crossing"])
    assert g["crossing"] > 0                 # collisions through the cell faces happened
    assert g["dp"].max() < 1e-12
    assert np.abs(de).max() < 1e-2
    assert abs(trend) < 5e-3


# ------------------------------------------------------------------ check 12
LATTICE_SIDE = 6
LATTICE_A0 = 1.005        # initial spacing / 2r: not touching
LATTICE_RATE = -0.05      # 1/s, on every axis: 1.4 % in 2000 steps, overlaps ~0.9 % of 2r
LATTICE_SHEAR = 0.1       # 1/s: shear strain ~0.014, the tilted contacts stay closed


@pytest.fixture(scope="module", params=[2, 3], ids=["2d", "3d"])
def lattice(request):
    import tidem

    dim = request.param
    r = 0.01
    a0 = 2.0 * r * LATTICE_A0
    size0 = LATTICE_SIDE * a0
    ticks = (np.arange(LATTICE_SIDE) + 0.5) * a0
    x = np.stack(np.meshgrid(*[ticks] * dim, indexing="ij"), -1).reshape(-1, dim)
    w = tidem.World(dim=dim, domain=(np.zeros(dim), np.full(dim, size0)), gravity=np.zeros(dim),
                    periodic=True, capacity=len(x) + 16)
    # sticking contacts: a square lattice whose contacts slide has no shear stiffness
    # and buckles (from round-off) under shear, as it physically should
    kn = _material(w, dim, r, friction=10.0)
    w.add_particles(x, r)
    w.set_cell_strain_rate(np.full(dim, LATTICE_RATE))
    comp = []
    for _ in range(8):
        w.run(steps=250)
        size = w.cell_size()
        sig = w.stress()
        s = w.positions / size
        comp.append(dict(t=w.time, size=size, sigma=sig, reduced=s))
    # simple shear in the x-(last axis) plane from the compressed state
    lg = np.zeros((dim, dim))
    lg[0, dim - 1] = LATTICE_SHEAR
    h0 = w.cell_matrix()
    t0 = w.time
    x0 = w.positions
    s0 = x0 @ np.linalg.inv(h0).T
    w.set_cell_velocity_gradient(lg)
    shear = []
    for _ in range(4):
        w.run(steps=250)
        h = w.cell_matrix()
        c = w.contact_forces()
        shear.append(dict(t=w.time - t0, h=h, reduced=w.positions @ np.linalg.inv(h).T,
                          contacts=c, sigma=w.stress()))
    out = dict(dim=dim, r=r, kn=kn, size0=size0, x0=x / size0, comp=comp, shear=shear, h0=h0,
               s0=s0)
    w.destroy()
    return out


def test_cell_size_follows_strain_rate_and_lattice_stays_affine(lattice):
    size_err, exp_gap, affine_err = 0.0, 0.0, 0.0
    for c in lattice["comp"]:
        expected = lattice["size0"] * (1.0 + LATTICE_RATE * c["t"])
        size_err = max(size_err, np.abs(c["size"] / expected - 1.0).max())
        exp_gap = max(exp_gap, abs(expected / (lattice["size0"] * math.exp(LATTICE_RATE * c["t"]))
                                   - 1.0))
        affine_err = max(affine_err, np.abs(c["reduced"] - lattice["x0"]).max())
    report(f"periodic cell compression dim={lattice['dim']}", size_err=size_err,
           gap_to_exp=exp_gap, affine_err=affine_err)
    assert size_err < 1e-12
    assert affine_err < 1e-12


def test_love_weber_stress_of_compressed_lattice(lattice):
    dim, r, kn = lattice["dim"], lattice["r"], lattice["kn"]
    worst, loaded = 0.0, 0
    for c in lattice["comp"]:
        a = c["size"][0] / LATTICE_SIDE
        delta = max(0.0, 2.0 * r - a)
        expected = kn * delta / a ** (dim - 1)
        sig = c["sigma"]
        if expected > 0:
            loaded += 1
            worst = max(worst, np.abs(np.diag(sig) / expected - 1.0).max(),
                        np.abs(sig - np.diag(np.diag(sig))).max() / expected)
        else:
            assert np.abs(sig).max() == 0.0
    report(f"periodic lattice stress dim={dim}", samples_loaded=loaded, stress_err=worst)
    assert loaded >= 4
    assert worst < 1e-9


def test_simple_shear_across_sheared_faces(lattice):
    dim = lattice["dim"]
    h0 = lattice["h0"]
    worst_h, worst_affine, worst_spread, crossing = 0.0, 0.0, 0.0, 0
    for s in lattice["shear"]:
        expected = h0.copy()
        expected[0, dim - 1] += LATTICE_SHEAR * s["t"] * h0[dim - 1, dim - 1]   # H0 + t L H0
        worst_h = max(worst_h, np.abs(s["h"] - expected).max() / h0[0, 0])
        worst_affine = max(worst_affine, np.abs(s["reduced"] - lattice["s0"]).max())
        c = s["contacts"]
        along = np.abs(c["normal"][:, dim - 1]) > 0.5    # the tilted contacts of the shear plane
        f = c["force"][along] * np.sign(c["normal"][along, dim - 1])[:, None]   # lower on upper
        crossing += int(np.any(c["image"][along] != 0, axis=1).sum())
        worst_spread = max(worst_spread, np.abs(f - f.mean(axis=0)).max() / np.abs(f).max())
    gamma = LATTICE_SHEAR * lattice["shear"][-1]["t"]
    report(f"periodic simple shear dim={dim}", shear_strain=gamma, cell_err=worst_h,
           affine_err=worst_affine, force_spread=worst_spread, crossing_contacts=crossing,
           sigma_xz_over_zz=lattice["shear"][-1]["sigma"][0, dim - 1]
           / lattice["shear"][-1]["sigma"][dim - 1, dim - 1])
    assert crossing > 0
    assert worst_h < 1e-12
    assert worst_affine < 1e-9
    assert worst_spread < 1e-9


# ------------------------------------------------------------------ check 13
SERVO_N = 200
SERVO_FRACTION = {2: 0.55, 3: 0.35}     # random sequential insertion, below its jamming
SERVO_OVERLAP = 2e-3                    # target stress ~ kn * overlap / d^(dim-1), overlap / d


def periodic_rsa(dim, radii, fraction, rng):
    """Random sequential insertion in a periodic cube (largest first); returns
    positions and the cell side."""
    radii = np.sort(radii)[::-1]
    vs = np.pi * radii ** 2 if dim == 2 else 4.0 / 3.0 * np.pi * radii ** 3
    side = (vs.sum() / fraction) ** (1.0 / dim)
    x = np.zeros((0, dim))
    for k, rk in enumerate(radii):
        for _ in range(100_000):
            c = rng.uniform(0.0, side, dim)
            d = x - c
            d -= side * np.round(d / side)
            if not len(x) or np.all(np.linalg.norm(d, axis=1) >= radii[:k] + rk):
                break
        else:
            raise RuntimeError("random insertion jammed")
        x = np.vstack([x, c])
    return x, radii, side


@pytest.fixture(scope="module", params=[2, 3], ids=["2d", "3d"])
def servo(request):
    import tidem
    from tidem.lab.periodic import PeriodicCellTest

    dim = request.param
    r = 0.01
    rng = np.random.default_rng(3)
    x, radii, side = periodic_rsa(dim, r * rng.uniform(0.8, 1.2, SERVO_N), SERVO_FRACTION[dim], rng)
    w = tidem.World(dim=dim, domain=(np.zeros(dim), np.full(dim, side)), gravity=np.zeros(dim),
                    periodic=True, local_damping=0.2, capacity=SERVO_N + 16, neighbor_slots=20)
    kn = _material(w, dim, r, friction=0.5, damping_ratio=0.3)
    w.add_particles(x, radii)
    sigma0 = kn * SERVO_OVERLAP / (2.0 * r) ** (dim - 1)
    test = PeriodicCellTest(w, confining=sigma0, axial_strain_rate=0.05)
    converged = test.compress(max_steps=40_000)
    compressed = test.history[-1]
    hold = []
    for _ in range(4):
        w.run(steps=500)
        m = test.measure()
        hold.append((np.diag(w.stress()), m["unbalanced"]))
    t_shear = w.time
    before = w.state()
    sheared = test.shear(axial_strain=0.01, max_steps=40_000)
    out = dict(dim=dim, sigma0=sigma0, converged=converged, compressed=compressed, hold=hold,
               sheared=sheared, shear=test.history_arrays("shear"), t_shear=t_shear,
               rate=test.axial_rate, steps=w.step_count)
    # the same shear from the same state with the shear stresses servoed to zero
    w.load_state(before)
    free = PeriodicCellTest(w, confining=sigma0, axial_strain_rate=0.05, free_shear=True)
    out.update(free_sheared=free.shear(axial_strain=0.01, max_steps=40_000),
               free=free.history_arrays("shear"))
    w.destroy()
    return out


def test_servo_reaches_confining_stress_quasi_statically(servo):
    s0 = servo["sigma0"]
    hold_err = max(np.abs(s / s0 - 1.0).max() for s, _ in servo["hold"])
    unbalanced = [u for _, u in servo["hold"]]
    c = servo["compressed"]
    report(f"periodic servo dim={servo['dim']}", steps=c["step"],
           volumetric_strain=c["volumetric_strain"], coordination=c["coordination"],
           stress_err_at_switch=np.abs(c["sigma"] / s0 - 1.0).max(), stress_err_held=hold_err,
           unbalanced_first=unbalanced[0], unbalanced_last=unbalanced[-1])
    assert servo["converged"]
    assert c["coordination"] > servo["dim"]          # a load-bearing packing
    assert hold_err < 1e-2
    assert unbalanced[-1] < unbalanced[0]


def test_triaxial_shear_holds_lateral_stress(servo):
    h = servo["shear"]
    s0 = servo["sigma0"]
    # axial strain against time: the prescribed (true) strain rate
    rate = np.polyfit(h["time"] - servo["t_shear"], h["axial_strain"], 1)[0]
    s3_err = np.abs(h["sigma3"] / s0 - 1.0).max()
    report(f"periodic triaxial dim={servo['dim']}", axial_strain=h["axial_strain"][-1],
           rate_err=rate / servo["rate"] - 1.0, sigma3_err=s3_err, q_end_over_p0=h["q"][-1] / s0,
           volumetric_strain=h["volumetric_strain"][-1], coordination=h["coordination"][-1])
    assert servo["sheared"]
    assert abs(rate / servo["rate"] - 1.0) < 1e-2
    assert s3_err < 1e-2
    assert h["q"][-1] > 0.05 * s0
    assert np.all(np.diff(h["axial_strain"]) > 0)
    for key in ("axial_strain", "volumetric_strain", "sigma1", "sigma3", "q", "stress_ratio",
                "coordination"):
        assert np.all(np.isfinite(h[key]))


def test_free_shear_holds_zero_shear_stress(servo):
    # free_shear servos each shear stress sigma_ab (a < b) to zero through the
    # cell's simple shear L_ab, as frictionless walls hold it.  The compressed
    # packing starts the shear with the shear stress its compression left (2D:
    # 4.2 % of the confining stress), which the rectangular cell keeps (L_ab = 0:
    # the contrast) and the free cell removes: expected |sigma_ab| within the 1 %
    # of the confining stress the axes' servo holds over the second half of the
    # shear, once the servo's response time (500 steps) has passed.  Measured:
    # 2D fixed 4.3 %, free 0.47 % (the cell sheared by 1.2 %); 3D 2.0 % and 0.21 %
    # (0.46 %).
    s0 = servo["sigma0"]
    fixed, free = servo["shear"], servo["free"]
    half = len(free["shear_stress"]) // 2
    report(f"periodic free shear dim={servo['dim']}",
           shear_stress_fixed=fixed["shear_stress"].max() / s0,
           shear_stress_free_first=free["shear_stress"][0] / s0,
           shear_stress_free_second_half=free["shear_stress"][half:].max() / s0,
           cell_shear=free["cell_shear"].max(), sigma3_err=np.abs(free["sigma3"] / s0 - 1.0).max())
    assert servo["free_sheared"]
    assert np.all(fixed["cell_shear"] == 0.0)
    assert free["shear_stress"][half:].max() < 1e-2 * s0
    assert free["shear_stress"][half:].max() < 0.5 * fixed["shear_stress"][half:].max()
    assert np.abs(free["sigma3"] / s0 - 1.0).max() < 1e-2
    assert free["q"][-1] > 0.05 * s0


# ------------------------------------------------------------------ input checks
def test_too_small_periodic_cell_is_refused():
    import tidem

    w = tidem.World(dim=2, domain=((0, 0), (0.05, 0.05)), gravity=(0, 0), periodic=True)
    _material(w, 2)
    w.add_particles([[0.01, 0.01], [0.03, 0.03]], 0.01)
    with pytest.raises(tidem.SimulationError, match="periodic axis x"):
        w.run(steps=1)
    w.destroy()
    with pytest.raises(ValueError, match="periodic must be"):
        tidem.World(dim=3, periodic=(True, False))


def test_periodic_pairs_match_brute_force():
    from tidem.core.cell import image_code, image_vectors_np, periodic_pairs_np

    rng = np.random.default_rng(0)
    h = np.array([[1.0, 0.3], [0.0, 0.8]])          # a sheared cell
    x = rng.uniform(-0.2, 1.2, (60, 2))
    reach = 0.15
    a, b, d, k = periodic_pairs_np(x, np.zeros(2), h, (True, True), reach)
    found = {(i, j): dd for i, j, dd in zip(a, b, d)}
    xw = x - np.floor(x @ np.linalg.inv(h).T) @ h.T
    brute = {}
    for i in range(len(x)):
        for j in range(i + 1, len(x)):
            for kx in (-2, -1, 0, 1, 2):
                for ky in (-2, -1, 0, 1, 2):
                    dd = xw[j] + h @ np.array([kx, ky]) - xw[i]
                    if np.linalg.norm(dd) < reach:
                        brute[(i, j)] = dd
    assert found.keys() == brute.keys()
    for key, dd in brute.items():
        assert np.allclose(found[key], dd, atol=1e-12)
    assert all(image_vectors_np(image_code(v), 3).tolist() == list(v)
               for v in [(-1, 0, 1), (1, 1, 1), (0, 0, 0), (-1, -1, -1)])
