"""Sample preparation and servo consolidation (tidem.generate.prep, tidem.lab.servo).

Expected values and their sources:

* every wall holds the confining stress within 0.5 % at the end of an isotropic
  consolidation (seed 003 §2.3: "maintaining it at the preset value (tolerance
  of 0.5 %)"); the servo is seed 001 eq. 9-14, for the cylinder with the lateral
  area 2 pi R H;
* in equilibrium the Love-Weber average stress of the particles (pair contacts
  with their branch vectors plus wall contacts from centre to contact point)
  equals the stress the walls apply, sigma = (1/V) sum x (x) f over the boundary
  (Christoffersen, Mehrabadi & Nemat-Nasser 1981): axial component against the
  platens (seed 001 eq. 4-5), the mean lateral component against the cylinder;
* contraction of the cloud (seed 003 §2.3) reaches the target porosity (it sets
  the specimen's volume to V_s / (1 - n));
* a frictionless compaction packs denser than a frictional one (the dense and
  loose recipes): porosity(dense) < porosity(loose) at the same stress, from the
  same cloud.

Run with -s to see the measured values.
"""
import numpy as np
import pytest

from physics_helpers import report

# minutes of compute: run with `python -m pytest -m slow` (kept out of CI's time budget)
pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def cylinder():
    """Seed 003 §2.3 in small: spheres placed in the cuboid of the cylinder's
    height and volume, mapped into it, contracted to n = 0.42, consolidated."""
    from tidem.generate import Uniform, prep

    material = {"name": "rock", "density": 2650.0, "kn": 1e6, "friction": 0.4}
    s = prep.random_cylinder_sample(Uniform(3e-3, 4e-3), (0, 0, 0), 0.02, 0.04, 0.42,
                                    np.random.default_rng(2), material, method="contraction")
    rep = prep.prepare(s, 2.0e4, porosity=0.42, method="contraction", recipe="dense")
    st = s.measure()
    out = {"report": rep, "state": st, "stress": s.servo.stresses(), "walls": dict(s.specimen.walls),
           "friction": s.world.materials[s.world.material_id("rock")]["friction"],
           "porosity": s.porosity(), "n": s.world.n}
    s.world.destroy()
    return out


def test_contraction_reaches_the_target_porosity(cylinder):
    rep = cylinder["report"]
    report("prep cylinder contraction", n=cylinder["n"], densified=rep["densified_porosity"],
           consolidated=rep["porosity"], CN=rep["CN"], CN_eff=rep["CN_eff"])
    assert rep["densified_porosity"] == pytest.approx(0.42, abs=1e-9)
    assert rep["porosity"] == pytest.approx(cylinder["porosity"])


def test_cylinder_consolidation_holds_the_stress(cylinder):
    rep = cylinder["report"]
    for name, s in rep["wall_stress"].items():
        assert abs(s / 2.0e4 - 1) < 0.005, name
    assert cylinder["friction"] == 0.4          # restored after the frictionless recipe


def test_love_weber_equals_cylinder_and_platen_stresses(cylinder):
    lw = cylinder["state"]["love_weber"]
    s, walls = cylinder["stress"], cylinder["walls"]
    axial = 0.5 * (s[walls["bottom"]] + s[walls["top"]])
    lateral = s[walls["lateral"]]
    report("prep cylinder Love-Weber", lw_zz=lw[2, 2], platens=axial,
           lw_lateral=0.5 * (lw[0, 0] + lw[1, 1]), cylinder=lateral)
    assert lw[2, 2] == pytest.approx(axial, rel=0.01)
    assert 0.5 * (lw[0, 0] + lw[1, 1]) == pytest.approx(lateral, rel=0.01)


@pytest.fixture(scope="module")
def recipes():
    """One 2D cloud (n = 0.30 after expansion, loose), consolidated to 100 kPa
    with friction off (dense) and on (loose); one World, restored in between."""
    from tidem.generate import Uniform, prep

    material = {"name": "sand", "density": 2650.0, "kn": 1e7, "friction": 0.5}
    s = prep.random_box_sample(Uniform(1.6e-3, 2.4e-3), (0, 0), (0.04, 0.06), 0.30,
                               np.random.default_rng(1), material)
    saved = s.save()
    out = {}
    for recipe in ("dense", "loose"):
        s.restore(saved)                 # the cloud before expansion, growth still due
        out[recipe] = prep.prepare(s, 1.0e5, recipe=recipe)
        out[recipe]["friction_after"] = s.world.materials[0]["friction"]
    s.world.destroy()
    return out


def test_dense_recipe_packs_denser_than_loose(recipes):
    d, lo = recipes["dense"], recipes["loose"]
    report("prep recipes 2D", dense=d["porosity"], loose=lo["porosity"], CN_dense=d["CN"],
           CN_loose=lo["CN"], densified=d["densified_porosity"])
    assert d["densified_porosity"] == pytest.approx(0.30, abs=0.01)
    assert d["porosity"] < lo["porosity"]
    for rep in (d, lo):
        assert rep["deviation"] < 0.005
        assert rep["friction_after"] == 0.5
