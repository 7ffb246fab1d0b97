"""Preparation of a clumped sample (tidem.generate.prep.random_box_clump_sample):
a small, quick check of the path the slow shape test (test_lab_clump_shape.py)
runs at full length.

Expected values and their sources:

* contraction (seed 003 §2.3) brings the box to V = Vs / (1 - n), Vs the clumps'
  solid area, each clump's union of pebbles counted once (its template's area
  times its scale squared): the porosity reached equals the target to round-off;
* contraction moves the clumps' centres of mass; the clumps stay rigid: every
  pebble stays at its body offset, so the distance between the two pebbles of a
  clump is unchanged (to round-off) by contraction and the relaxing steps;
* the grain measures count clumps: CN is 2 C / N over touching clump pairs, so
  it is at most the pebble-contact count over clumps; the inertial number's d is
  the equivalent diameter 2 sqrt(A / pi) of a clump.
"""
import math

import numpy as np
import pytest

from physics_helpers import report

POROSITY = 0.30


@pytest.fixture(scope="module")
def clumped():
    from tidem.generate import Uniform, elongated, prep
    from tidem.lab import measures as M

    template = elongated(1.8, 2, dim=2)
    material = {"name": "sand", "density": 2650.0, "kn": 1.0e7, "friction": 0.5}
    s = prep.random_box_clump_sample(template, Uniform(1.0e-3, 1.5e-3), (0.0, 0.0), (0.012, 0.012),
                                     POROSITY, np.random.default_rng(3), material)
    w = s.world

    def pebble_gaps():
        x = w.positions
        return np.array([np.linalg.norm(np.subtract(*x[w.clump_members(c)])) for c in range(w.n_clumps)])

    gaps0 = pebble_gaps()
    placed_volume = s.specimen.volume()
    reached = prep.densify(s, POROSITY, method="contraction", relax_steps=100)
    cf = w.contact_forces()
    out = {"reached": reached, "placed_volume": placed_volume, "volume": s.specimen.volume(),
           "gaps0": gaps0, "gaps": pebble_gaps(), "n_clumps": w.n_clumps, "n": w.n,
           "solid": float(np.sum(w.clump_masses) / 2650.0), "template_area": template.volume,
           "scales": gaps0 / (2 * template.centres[1, 0]), "state": M.packing_state(w, s.specimen.volume(), cf),
           "pebble_contacts": len(cf["i"]), "d_mean": M.grain_scales(w)[0],
           "steps": w.step_count}
    w.destroy()
    return out


def test_contraction_reaches_the_porosity_of_the_clumps_solid(clumped):
    c = clumped
    solid = c["template_area"] * float(np.sum(c["scales"] ** 2))
    report("clump prep contraction", clumps=c["n_clumps"], reached=c["reached"], steps=c["steps"],
           placed_over_final=c["placed_volume"] / c["volume"])
    assert c["n_clumps"] >= 15 and c["n"] == 2 * c["n_clumps"]
    assert c["solid"] == pytest.approx(solid, rel=1e-12)       # mass / density = template area s^2
    assert c["volume"] == pytest.approx(solid / (1 - POROSITY), rel=1e-9)
    assert c["reached"] == pytest.approx(POROSITY, abs=1e-9)
    assert c["placed_volume"] > 1.5 * c["volume"]              # it really contracted


def test_clumps_stay_rigid_while_contracted(clumped):
    c = clumped
    report("clump prep rigidity", max_gap_change=float(np.max(np.abs(c["gaps"] - c["gaps0"]))))
    assert np.allclose(c["gaps"], c["gaps0"], rtol=1e-12, atol=0)


def test_grain_measures_count_clumps(clumped):
    c, st = clumped, clumped["state"]
    report("clump prep measures", CN=st["CN"], grain_contacts=st["grain_contacts"],
           pebble_contacts=c["pebble_contacts"], porosity=st["porosity"], d_mean=c["d_mean"])
    assert len(st["counts"]) == c["n_clumps"]
    assert st["grain_contacts"] <= c["pebble_contacts"] and st["grain_contacts"] > 0
    assert st["CN"] == pytest.approx(2 * st["grain_contacts"] / c["n_clumps"])
    assert st["porosity"] == pytest.approx(POROSITY, abs=1e-9)
    d_eq = 2 * np.sqrt(c["template_area"] * c["scales"] ** 2 / math.pi)
    assert c["d_mean"] == pytest.approx(float(np.mean(d_eq)), rel=1e-12)
