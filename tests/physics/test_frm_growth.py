"""Fragment growth (seed 003 §2.2): the Apollonian set grown to its mass, or into
the free space only.

A sphere of radius R held between two fixed platens (each overlapping it by
1e-3 R) is replaced by its 14 fragments.  Expected, by the geometry of the set
(tidem.breakage.apollonian, seed 003's radii):

* ``growth="full"``: every fragment grows by s = 1.233 (sum (s r_i)^3 = R^3), so
  the two largest tangent ones (0.4641 R each) overlap by 2 x 0.4641 (s - 1) R =
  0.216 R at the last stage: the set bursts apart and leaves the platens' gap;
* ``growth="free"``: the tangent fragments have no room, so none grows, no
  overlap is made (the fragments stay tangent, inside the parent's sphere, so
  no deeper in the platens than the parent was) and nothing moves;
* ``growth="capped"`` (growth_overlap 0.02): each of the four stages may add up to
  0.02 of a fragment's radius beyond half its gap to the nearest neighbour, so every
  fragment grows (the first stage at least), never beyond s, and no overlap exceeds
  0.02 (r_i + r_j) (each stage adds at most that and takes half the nearest's off);
  the set, pushed apart, stays within s R of the parent's centre;
* every way the fragments hold the parent's mass (1e-12, relative) and a
  fragment's strength is scaled by (r_mass / r)^2 (its Bagi stress, eq. 4, over
  its own volume: 1 when grown to its mass).
"""
import numpy as np
import pytest

# a World of its own (compiled for the test) and growth from Python: a minute or more
pytestmark = pytest.mark.slow

from tidem.breakage import FragmentReplacement, WeibullStrength
from tidem.breakage import apollonian

R = 0.01
GAP = 1e-3 * R


def _crush(growth):
    import tidem

    w = tidem.World(dim=3, domain=([-0.05] * 3, [0.05] * 3), gravity=[0, 0, 0], dt=2e-6,
                    local_damping=0.7, capacity=64, seed=0)
    w.add_material("rock", 2220.0, kn=1e6, friction=0.3)
    w.add_particles(np.zeros((1, 3)), R, material="rock")
    w.add_plane([0, 0, -R + GAP], [0, 0, 1], material="rock")
    w.add_plane([0, 0, R - GAP], [0, 0, -1], material="rock")
    # strength far above the load: only the explicit break below happens
    frm = FragmentReplacement(w, WeibullStrength(m=2.65, sigma0=1e12, d0=2 * R), check_every=10,
                              expand_interval=20, relax_steps=100, seed=3, growth=growth)
    frm.attach()
    m0 = float(w.masses.sum())
    (event,) = frm.break_particles([0])
    ids = np.asarray(event["fragments"])
    strength0 = frm.strength[ids].copy()
    overlaps = []
    while frm.growing:    # the largest pair overlap after every growth stage
        w.run(steps=20)
        f = w.contact_forces()
        overlaps.append(float(np.max(f["overlap"], initial=0.0)))
    out = {"world": w, "frm": frm, "ids": ids, "m0": m0, "overlaps": np.array(overlaps),
           "strength0": strength0, "x": w.positions[ids], "r": w.radii[ids],
           "speed": float(np.linalg.norm(w.velocities[ids], axis=1).max())}
    return out


@pytest.fixture(scope="module")
def runs():
    out = {g: _crush(g) for g in ("full", "free", "capped")}
    yield out
    for c in out.values():
        c["world"].destroy()


def test_full_growth_bursts_the_set(runs):
    c = runs["full"]
    _, unit_r = apollonian.fragment_set(3)
    s = apollonian.expansion_factor(unit_r, 3)
    assert s == pytest.approx(1.233, abs=1e-3)
    assert np.allclose(np.sort(c["r"]), np.sort(s * R * unit_r), rtol=1e-9)
    # each stage adds 2 x 0.4641 (s - 1) / 4 R = 0.054 R to the largest pair's overlap
    # (part of it relaxes before the next): deep overlaps, and the set, whose volume is
    # the parent's, no longer fits in the parent's sphere
    assert c["overlaps"].max() > 0.5 * 2 * 0.4641 * (s - 1) / 4 * R
    assert np.max(np.linalg.norm(c["x"], axis=1) + c["r"]) > 1.05 * R
    assert c["frm"].strength[c["ids"]] == pytest.approx(c["strength0"], rel=1e-12)
    assert c["world"].masses[c["ids"]].sum() == pytest.approx(c["m0"], rel=1e-12)


def test_free_growth_makes_no_overlap(runs):
    c = runs["free"]
    _, unit_r = apollonian.fragment_set(3)
    s = apollonian.expansion_factor(unit_r, 3)
    assert np.allclose(np.sort(c["r"]), np.sort(R * unit_r), rtol=1e-9)   # no room: none grew
    assert c["overlaps"].max() < 1e-9 * R                                 # tangent, as made
    assert np.all(np.linalg.norm(c["x"], axis=1) + c["r"] <= R * (1 + 1e-9))   # inside the parent
    assert c["speed"] < 1e-6
    assert c["world"].masses[c["ids"]].sum() == pytest.approx(c["m0"], rel=1e-12)
    # breaking force of the rock piece of the fragment's mass: strength x (r_mass / r)^2 = s^2
    assert c["frm"].strength[c["ids"]] == pytest.approx(s ** 2 * c["strength0"], rel=1e-12)


def test_capped_growth_grows_a_little_and_overlaps_little(runs):
    c = runs["capped"]
    _, unit_r = apollonian.fragment_set(3)
    s = apollonian.expansion_factor(unit_r, 3)
    r0 = np.sort(R * unit_r)
    r = np.sort(c["r"])
    # every fragment grew (the first stage has 0.02 r of room at least), none beyond its mass
    assert np.all(r > r0 * 1.01) and np.all(r <= r0 * s * (1 + 1e-9))
    # a stage brings two neighbours at most 0.02 (r_i + r_j) closer than the nearest's
    # overlap halves: every overlap stays under 0.02 x 2 x the largest radius grown
    assert 0 < c["overlaps"].max() < 0.02 * 2 * 0.4641 * s * R * 1.1
    # the relaxation pushes the grown set apart, but not beyond the sphere of the
    # fragments grown to their mass (s R; measured 1.195 R with seed 3)
    assert np.max(np.linalg.norm(c["x"], axis=1) + c["r"]) < s * R
    assert c["world"].masses[c["ids"]].sum() == pytest.approx(c["m0"], rel=1e-12)
    # the rock piece's breaking force: strength x (r_mass / r)^2, between 1 and s^2
    ratio = c["frm"].strength[c["ids"]] / c["strength0"]
    assert np.all(ratio > 1.0) and np.all(ratio < s ** 2)
