"""Fragment replacement (seed 003 §2.2): single-particle crushing between platens.

One 3D world holds 200 spheres of d1 = 10 mm and 200 of d2 = 20 mm, far apart, each
between the fixed bottom plane and a top platen (one per size) closing at the
same strain rate, plus a row of unbreakable spheres in contact (pair contacts).

Strength measure: a sphere squeezed by two platens with force F has the Bagi
stress (eq. 4) sigma_zz = 2 F r / V, so its octahedral shear stress (eq. 3) is
q = sqrt(2) / 3 sigma_zz = sqrt(2) / (2 pi) F / r^2: eq. 5's crushing strength
F_f / r^2 up to a constant.  The q at which each sphere broke (one check of
5 steps after it passed its strength, 0.4 % of sigma0 of load) is its measured
crushing strength; its survival curve is eq. 6's Weibull law, so the fitted
modulus is the input m = 2.65 (within 15 %) and the characteristic strengths of
the two sizes stand as (d2 / d1)^(-n_d / m) with n_d / m = 3 / 2.65 (within 20 %).

Bookkeeping: the fragments of each broken sphere hold its mass to 1e-12
(relative), a replacement of moving spheres keeps the momentum to round-off,
attaching the replacement (which makes room for the fragments: the containers
grow) keeps every contact with its force, and the run, which breaks 400 spheres
and grows the containers again in a callback, ends with every sphere that did
not break still pressed by both platens and the unbreakable row's contacts kept.
The fragments of the crushing test are removed as soon as they are made (the
test is of the breaking spheres; removal keeps the run cheap).
"""
import math

import numpy as np
import pytest

from tidem.breakage import FragmentReplacement, WeibullStrength, crushing_force
from tidem.calibrate.fits import fit_weibull
from tidem.lab.particle_crushing import fragment_remover

# four thousand steps with 800 stress checks and two container growths (each one
# compiles the kernels again): minutes with a cold cache, so out of the default run
pytestmark = pytest.mark.slow

R1, R2 = 0.005, 0.010
KN = 3.0e6
LAW = WeibullStrength(m=2.65, sigma0=1.0e6, d0=2 * R1, n_d=3.0)
STEPS = 4000
DT = 2.0e-6
CHECK = 5
PRELOAD = 1.0e-6          # initial platen overlap (m): q about 3 % of sigma0 / 100


def _grid(nx, ny, spacing, x0):
    gx, gy = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    return np.stack([x0 + spacing * gx.ravel(), spacing * (gy.ravel() - (ny - 1) / 2)], axis=1)


def _closing_speed(r, q_final):
    """Top platen speed that brings q to q_final over the run (both contacts
    deflect by F / kn)."""
    return 2.0 * crushing_force(q_final, r) / KN / (STEPS * DT)


@pytest.fixture(scope="module")
def crushing():
    import tidem

    w = tidem.World(dim=3, domain=([-1.3, -0.5, -0.05], [1.3, 0.6, 0.2]), gravity=[0, 0, 0],
                    dt=DT, local_damping=0.7, capacity=1024, seed=0)
    w.add_material("rock", 2220.0, kn=KN, friction=0.3)
    w.add_material("steel", 7800.0, kn=KN, friction=0.3)
    xy1 = _grid(20, 10, 5 * R1, -1.1)          # x in [-1.1, -0.6]
    xy2 = _grid(20, 10, 5 * R2, 0.05)          # x in [0.05, 1.0]
    ids1 = w.add_particles(np.c_[xy1, np.full(len(xy1), R1)], R1, material="rock")
    ids2 = w.add_particles(np.c_[xy2, np.full(len(xy2), R2)], R2, material="rock")
    # a row of unbreakable spheres touching one another, beside the small ones
    row = np.c_[-0.5 + (2 * R1 - 2e-7) * np.arange(6), np.zeros(6), np.full(6, R1)]
    steel = w.add_particles(row, R1, material="steel")
    # moving spheres away from every platen, for the momentum check
    rng = np.random.default_rng(7)
    free = w.add_particles(np.c_[np.linspace(-1.0, 1.0, 5), np.full(5, 0.45), np.full(5, 0.1)],
                           R2, material="rock", velocities=rng.normal(0, 0.01, (5, 3)))
    w.add_plane([0, 0, 0], [0, 0, 1], material="rock")
    q1, q2 = 3.0 * LAW.sigma0, 3.0 * float(LAW.characteristic(2 * R2))   # exp(-3^2.65): all break
    w.add_rect([-1.2, -0.3, 2 * R1 - PRELOAD], [0, 0.6, 0], [0.9, 0, 0], material="rock",
               velocity=[0, 0, -_closing_speed(R1, q1)])
    w.add_rect([0.0, -0.3, 2 * R2 - PRELOAD], [0, 0.6, 0], [1.1, 0, 0], material="rock",
               velocity=[0, 0, -_closing_speed(R2, q2)])
    w.run(steps=200)
    out = {"world": w, "ids1": ids1, "ids2": ids2, "steel": steel, "free": free,
           "forces_before": w.contact_forces(), "capacity_before": w.capacity}
    frm = FragmentReplacement(w, LAW, d_min=0.0, check_every=CHECK, seed=11, reserve=8.0,
                              materials=["rock"])
    frm.attach()
    out["forces_after"] = w.contact_forces()
    out["capacity_attached"] = w.capacity
    # momentum and mass through a replacement of moving, spinning spheres
    w.angular_velocities = np.where(np.isin(np.arange(w.n), free)[:, None],
                                    rng.normal(0, 5.0, (w.n, 3)), w.angular_velocities)
    sel = np.zeros(w.n, bool)
    sel[free] = True
    out["momentum_before"] = (w.masses[sel, None] * w.velocities[sel]).sum(0)
    out["mass_before"] = w.masses[sel].sum()
    ev = frm.break_particles(free)
    frags = np.concatenate([e["fragments"] for e in ev])
    out["momentum_after"] = (w.masses[frags, None] * w.velocities[frags]).sum(0)
    out["mass_after"] = w.masses[frags].sum()
    out["free_fragments"] = frags
    w.remove_particles(frags)
    out["mass_total"] = w.masses.sum()

    w.add_callback(fragment_remover(frm), every=CHECK)
    w.run(steps=STEPS - 200)
    out["frm"] = frm
    yield out
    w.destroy()


def test_replacement_keeps_mass_and_momentum(crushing):
    c = crushing
    w, frm = c["world"], c["frm"]
    assert len(c["free_fragments"]) == 5 * 14
    assert c["mass_after"] == pytest.approx(c["mass_before"], rel=1e-12)
    # round-off of the fragments' rigid-body velocities v + w x arm (|w| arm ~ 0.1 m/s)
    assert np.abs(c["momentum_after"] - c["momentum_before"]).max() < 1e-14 * c["mass_before"]
    # every event: its 14 fragments hold the parent's mass to 1e-12 (relative)
    m = w.masses
    for e in frm.events:
        assert len(e["fragments"]) == 14
        assert abs(m[e["fragments"]].sum() - e["mass"]) < 1e-12 * e["mass"]
    # nothing gained or lost in the whole run (removed particles keep their mass)
    assert m.sum() == pytest.approx(c["mass_total"], rel=1e-12)


def _by_contact(f):
    """Pair and wall contacts as sorted keys with their forces (the list order
    follows the slots, which a rebuild permutes); a pair's force seen from its
    smaller id."""
    lo, hi = np.minimum(f["i"], f["j"]), np.maximum(f["i"], f["j"])
    sign = np.where(f["i"] < f["j"], 1.0, -1.0)[:, None]
    pair = np.lexsort((hi, lo))
    wall = np.lexsort((f["wall"], f["wall_particle"]))
    return [(np.c_[lo, hi][pair], (sign * f["force"])[pair]),
            (np.c_[f["wall_particle"], f["wall"]][wall], f["wall_force"][wall])]


def test_growth_keeps_contacts_and_counts(crushing):
    c = crushing
    w, frm = c["world"], c["frm"]
    a, b = c["forces_before"], c["forces_after"]
    # attaching grew the containers; every pair and wall contact kept, force and all
    assert c["capacity_attached"] > c["capacity_before"]
    assert len(a["i"]) >= 5 and len(a["wall_particle"]) >= 800
    for (ka, fa), (kb, fb) in zip(_by_contact(a), _by_contact(b)):
        assert np.array_equal(ka, kb)
        assert np.abs(fa - fb).max() < 1e-12 * np.abs(fa).max()
    # the run broke (nearly) all 400 and grew the containers again on the way
    broken = [e for e in frm.events if e["parent"] not in c["free"]]
    assert len(broken) >= 390
    assert w.capacity > c["capacity_attached"]
    assert w.n == 5 + 6 + 400 + 13 * len(frm.events)
    assert int(w.active.sum()) == 6 + 400 - len(broken)
    # survivors still between both platens, the unbreakable row still in contact
    f = w.contact_forces()
    survivors = np.setdiff1d(np.concatenate([c["ids1"], c["ids2"]]), [e["parent"] for e in broken])
    for p in np.concatenate([survivors, c["steel"]]):
        assert np.sum(f["wall_particle"] == p) == 2, p
    in_row = np.isin(f["i"], c["steel"]) & np.isin(f["j"], c["steel"])
    assert in_row.sum() == 5


def test_weibull_statistics(crushing):
    frm = crushing["frm"]
    ev = [e for e in frm.events if e["parent"] not in crushing["free"]]
    q1 = np.array([e["q"] for e in ev if e["radius"] == R1])
    q2 = np.array([e["q"] for e in ev if e["radius"] == R2])
    assert len(q1) >= 195 and len(q2) >= 195
    # each measured crushing strength within one check's load step of the drawn one
    s = np.array([e["strength"] for e in ev])
    q = np.array([e["q"] for e in ev])
    assert np.all(q >= s) and np.median(q / s - 1.0) < 0.02
    f1, f2 = fit_weibull(q1), fit_weibull(q2)
    report = (f"m = {f1['m']:.3f} (d1), {f2['m']:.3f} (d2); sigma0 = {f1['sigma0']:.4g}, "
              f"{f2['sigma0']:.4g}")
    print(report)
    for f in (f1, f2):
        assert f["m"] == pytest.approx(LAW.m, rel=0.15), report
    exponent = -math.log(f2["sigma0"] / f1["sigma0"]) / math.log(R2 / R1)
    print(f"size exponent n_d / m = {exponent:.3f} (input {LAW.n_d / LAW.m:.3f})")
    assert exponent == pytest.approx(LAW.n_d / LAW.m, rel=0.20)
