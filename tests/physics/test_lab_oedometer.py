"""Oedometer (tidem.lab.oedometer): confined compression, stress-controlled stages.

Closed form: a frictionless simple cubic lattice of equal spheres (2D: a square
lattice of disks) filling a rigid ring, loaded along a lattice axis.  The
lattice deforms affinely: every column of N spheres is a chain of springs, N - 1
particle contacts (kn) and two wall contacts (kn_w, the harmonic mean of the
particle's and the wall's kn, tidem.core.contact.linear.pair_table) in series
(linear contact law, Cundall & Strack 1979).  A column carries the force F over
its cross-section (2r)^(dim-1) and shortens by F c, c = (N - 1)/kn + 2/kn_w, out
of the height H = 2 r N, so

    Es = sigma_v / eps_v = N / ((2 r)^(dim-2) c)        (2D: force per unit length)

on loading and unloading alike, and the frictionless side contacts, which the
affine motion neither opens nor closes, carry nothing: sigma_h = 0, K0 = 0.

Random sample (a few hundred frictional spheres in a cylindrical ring, the
seed 002 §3 programme load - unload - reload): the classic oedometer results
(e.g. Lambe & Whitman 1969, ch. 9; seed 002 Fig. 6):
* e decreases monotonically with sigma_v on first loading;
* the unloading branch is stiffer than first loading (Es_unload > Es_load over the
  same stress interval) and leaves a permanent compaction (e lower at 100 kPa
  after unloading than on the way up);
* K0 < 1 on first loading and larger after unloading (overconsolidation,
  Mayne & Kulhawy 1982);
* reloading past the previous maximum rejoins the virgin line: e at 1600 kPa
  after the loop equals, within a tenth of the virgin change 800 -> 1600 kPa, e
  of the same sample loaded straight from 800 to 1600 kPa (restored from its
  state at the end of the 800 kPa stage).

Run with -s to see the measured values.
"""
import json
import math

import numpy as np
import pytest

from physics_helpers import report

# minutes of compute: run with `python -m pytest -m slow` (kept out of CI's time budget)
pytestmark = pytest.mark.slow

R = 1.0e-3                 # m, lattice spheres
KN, KN_WALL = 1.0e6, 3.0e6  # N/m; the wall contact is their harmonic mean, 1.5e6
LATTICE = {3: (3, 3, 6), 2: (4, 6)}
STAGES_3D = [100e3, 200e3, 400e3, 200e3]


def expected_es(dim: int, n: int) -> float:
    kn_w = 2.0 * KN * KN_WALL / (KN + KN_WALL)
    return n / ((2.0 * R) ** (dim - 2) * ((n - 1) / KN + 2.0 / kn_w))


@pytest.fixture(scope="module", params=[3, 2], ids=["3d", "2d"])
def lattice_run(request):
    from tidem.generate import lattice, prep
    from tidem.lab.oedometer import Oedometer

    dim = request.param
    cells = LATTICE[dim]
    hi = tuple(2.0 * R * c for c in cells)
    pk = lattice((0.0,) * dim, hi, 2.0 * R, R)
    material = {"name": "grain", "density": 2650.0, "kn": KN, "ks": KN, "friction": 0.0}
    sample = prep.box_sample(pk.positions, pk.radii, (0.0,) * dim, hi, material,
                             wall_material={"kn": KN_WALL, "ks": KN_WALL})
    # 2D stresses are forces per unit length: the same column forces as in 3D
    stages = [s * (2.0 * R if dim == 2 else 1.0) for s in STAGES_3D]
    test = Oedometer(sample, stages=stages, history_every=100)
    test.run()
    out = {"dim": dim, "n": cells[-1], "summary": test.summary(), "ends": test.stage_ends()}
    sample.world.destroy()
    return out


def test_lattice_constrained_modulus_is_the_spring_chain(lattice_run):
    s, dim = lattice_run["summary"], lattice_run["dim"]
    es = expected_es(dim, lattice_run["n"])
    report(f"oedometer SC lattice {dim}D", Es=s["Es"], Es_unload=s["Es_unload"], expected=es,
           rel_err=s["Es"] / es - 1, K0=s["K0"])
    assert s["all_settled"]
    assert s["Es"] == pytest.approx(es, rel=0.01)
    assert s["Es_unload"] == pytest.approx(es, rel=0.01)
    assert abs(s["K0"]) < 1e-9 and np.all(np.abs(lattice_run["ends"]["sigma_h"]) < 1e-9)


def test_lattice_is_elastic(lattice_run):
    """The secant from the stress-free start, eps_v / sigma_v = 1 / Es, is the same at
    every stage, loading or unloading: no residual strain."""
    ends = lattice_run["ends"]
    compliance = ends["eps_v"] / ends["sigma_v"]
    es = expected_es(lattice_run["dim"], lattice_run["n"])
    assert np.allclose(compliance * es, 1.0, rtol=0.01)


@pytest.fixture(scope="module")
def random_run(tmp_path_factory):
    """217 spheres, dense (frictionless) preparation at 50 kPa, friction 0.5 in the test."""
    from tidem.generate import Uniform, prep
    from tidem.lab.oedometer import Oedometer

    material = {"name": "sand", "density": 2650.0, "kn": 5e6, "ks": 5e6, "friction": 0.5}
    sample = prep.random_cylinder_sample(Uniform(1.6e-3, 2.4e-3), (0.0, 0.0, 0.0), 0.012, 0.028,
                                         0.40, np.random.default_rng(3), material,
                                         method="contraction")
    prep.prepare(sample, 50e3, porosity=0.40, method="contraction", recipe="dense")
    out_dir = tmp_path_factory.mktemp("oedometer")
    test = Oedometer(sample, save_states=True)   # 100 200 400 800 | 400 100 | 400 1600 kPa
    history = test.run(out_dir)
    virgin_at = test.stages.index(800e3)
    sample.restore(test.stage_states[virgin_at])
    virgin = Oedometer(sample, stages=[1600e3], plot=False)
    virgin.run()
    out = {"test": test, "history": history, "summary": test.summary(), "ends": test.stage_ends(),
           "virgin": virgin.stage_ends(), "virgin_at": virgin_at, "out": out_dir,
           "n": sample.world.n}
    sample.world.destroy()
    return out


def test_void_ratio_falls_on_first_loading(random_run):
    s, ends = random_run["summary"], random_run["ends"]
    kind, start, stop = s["branches"][0]
    e = ends["void_ratio"][start:stop]
    report("oedometer random loading", n=random_run["n"], e=np.round(e, 5).tolist(),
           sigma_v=np.round(ends["sigma_v"][start:stop] / 1e3, 2).tolist(), Cc=s["Cc"], Cs=s["Cs"])
    assert kind == "loading" and stop - start == 4
    assert s["all_settled"]
    assert np.all(np.diff(e) < 0)


def test_unloading_is_stiffer_than_first_loading(random_run):
    s, ends = random_run["summary"], random_run["ends"]
    e, target = ends["void_ratio"], ends["sigma_target"]
    first, unloaded = e[0], e[int(np.nonzero(target == 100e3)[0][1])]
    report("oedometer random unloading", Es_load=s["Es"], Es_unload=s["Es_unload"],
           ratio=s["Es_unload"] / s["Es"], es_range=str(s["es_range"]), e_100_first=first,
           e_100_unloaded=unloaded)
    assert s["es_range"] == [400e3, 800e3]
    assert s["Es_unload"] > 1.1 * s["Es"]
    assert unloaded < first


def test_K0_on_first_loading_and_after_unloading(random_run):
    s = random_run["summary"]
    report("oedometer random K0", K0_loading=str(np.round(s["K0_loading"], 3).tolist()),
           K0_normally_consolidated=s["K0"], K0_unloaded=s["K0_unloaded"])
    assert 0.0 < s["K0"] < 1.0 and all(0.0 < k < 1.0 for k in s["K0_loading"])
    assert s["K0_unloaded"] > s["K0"]


def test_reloading_rejoins_the_virgin_line(random_run):
    ends, virgin = random_run["ends"], random_run["virgin"]
    e_reload, e_virgin = ends["void_ratio"][-1], virgin["void_ratio"][0]
    e_800 = ends["void_ratio"][random_run["virgin_at"]]
    report("oedometer random reload", e_800=e_800, e_1600_reload=e_reload, e_1600_virgin=e_virgin,
           gap_over_virgin_change=(e_reload - e_virgin) / (e_800 - e_virgin))
    assert ends["sigma_target"][-1] == 1600e3 and virgin["settled"][0]
    assert e_virgin < e_800
    assert abs(e_reload - e_virgin) < 0.1 * (e_800 - e_virgin)


def test_outputs(random_run):
    from tidem.io import read_history

    out = random_run["out"]
    h = read_history(out / "history.csv")
    for col in ("stage", "sigma_v", "sigma_h", "K0", "eps_v", "void_ratio", "porosity", "CN"):
        assert col in h
    assert np.all(np.diff(h["stage"]) >= 0)
    assert (out / "oedometer.png").stat().st_size > 0
    info = json.loads((out / "summary.json").read_text())
    assert [p["name"] for p in info["phases"]] == [f"stage{k + 1}" for k in range(8)]
    assert math.isclose(info["Es"], random_run["summary"]["Es"])
