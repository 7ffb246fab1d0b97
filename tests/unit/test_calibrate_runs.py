"""Calibration runs: measured-data checks, the point cache (an interrupted run
resumes without recomputing), retries, executors (local pool and a local Dask
cluster give the same batch), the material file and ``tidem calibrate``."""

from dataclasses import dataclass

import numpy as np
import pytest
import yaml

from tidem import cli
from tidem.io.schema import load_yaml
from tidem.calibrate.cache import PointCache
from tidem.calibrate.calibration import Method, Parameter, calibrate_curves
from tidem.calibrate.data import Curve, DataError, read_curves, write_curves
from tidem.calibrate.executors import BatchError, SerialExecutor, make_executor, run_batch
from tidem.calibrate.material import (MaterialFileError, load_material, material_at,
                                      resolve_material_files)
from tidem.calibrate.objective import LoadSteps
from tidem.calibrate.synthetic import ClosedFormBiaxial

TRUTH = {"kn": 5e7, "ks_kn": 0.5, "mu": 0.5}
START = [Parameter("kn", 3.5e7, 1e7, 2e8), Parameter("ks_kn", 0.65, 0.1, 1.0),
         Parameter("mu", 0.35, 0.05, 1.5)]


def curves_of(result):
    return [Curve(c["sigma3"], np.array(c["eps1"]), np.array(c["q"]), np.array(c["eps_v"]))
            for c in result["curves"]]


# -- measured data ----------------------------------------------------------------
GOOD = "# units: stress=kPa strain=percent\nsigma3,eps1,q,eps_v\n100,0,0,0\n100,0.5,80,0.1\n100,1,120,0.1\n"


def test_data_in_kpa_and_percent_become_si():
    (c,) = read_curves("x.csv", text=GOOD)
    assert c.sigma3 == 100e3 and c.q[-1] == 120e3 and c.eps1[-1] == pytest.approx(0.01)


@pytest.mark.parametrize("text, units, message", [
    (GOOD.replace("q,", "dev,"), None, "missing column 'q'"),
    (GOOD.replace("100,1,120", "100,0.2,120"), None, "does not increase after its sample 2"),
    (GOOD.replace("stress=kPa", "stress=Pa").replace("100,", "50,"), None, "implausible; check the stress unit"),
    (GOOD.replace("# units: stress=kPa strain=percent\n", ""), None, "stress unit not stated"),
    (GOOD, {"stress": "Pa"}, "the file says stress=kPa, the case file stress=Pa"),
    (GOOD.replace("strain=percent", "strain=1").replace("100,1,120", "100,100,120"), None, "100 % or more"),
    (GOOD.replace("100,0.5,80", "100,0.5,x"), None, "column 'q', data row 2: 'x' is not a number"),
])
def test_bad_data_is_one_line(text, units, message):
    with pytest.raises(DataError, match=message) as info:
        read_curves("x.csv", units, text=text)
    assert "\n" not in str(info.value) and "x.csv" in str(info.value)


def test_write_then_read_round_trip(tmp_path):
    c = curves_of(ClosedFormBiaxial()(TRUTH))
    write_curves(tmp_path / "c.csv", c)
    back = read_curves(tmp_path / "c.csv")
    assert [b.sigma3 for b in back] == [100e3, 200e3]
    np.testing.assert_allclose(back[1].q, c[1].q, rtol=1e-9)


# -- cache, interruption, retries -------------------------------------------------
class Interrupted(BaseException):
    pass


@dataclass
class StopsAfter(ClosedFormBiaxial):
    """Stops the whole calibration (as Ctrl-C would) at its ``limit``-th call."""

    limit: int = 10 ** 9

    def __call__(self, values):
        if self.calls >= self.limit:
            raise Interrupted
        return super().__call__(values)


def test_interrupted_calibration_resumes_without_recomputing(tmp_path):
    steps = LoadSteps(curves_of(ClosedFormBiaxial()(TRUTH)), 10, ("q", "eps_v"))
    method = Method(type="seed000")
    full = StopsAfter()
    reference = calibrate_curves(steps, full, START, method, cache=PointCache(tmp_path / "a"), progress=False)
    total = full.calls
    assert total == reference.simulations > 14

    first = StopsAfter(limit=total // 2)
    with pytest.raises(Interrupted):
        calibrate_curves(steps, first, START, method, cache=PointCache(tmp_path / "b"), progress=False)
    assert first.calls == total // 2 and len(PointCache(tmp_path / "b")) == total // 2

    second = StopsAfter()
    cache = PointCache(tmp_path / "b")
    resumed = calibrate_curves(steps, second, START, method, cache=cache, progress=False)
    assert second.calls == total - total // 2        # only the points not yet cached
    assert cache.hits == total // 2
    np.testing.assert_array_equal(resumed.values, reference.values)


@dataclass
class Flaky(ClosedFormBiaxial):
    """Fails the first time it meets a point with mu < ``fail_below``, or always."""

    fail_below: float = 0.0
    always: bool = False
    failed: set = None

    def __call__(self, values):
        self.failed = set() if self.failed is None else self.failed
        if values["mu"] < self.fail_below:
            if self.always or values["mu"] not in self.failed:
                self.failed.add(values["mu"])
                raise RuntimeError(f"packing collapsed at mu = {values['mu']}")
        return super().__call__(values)


def test_a_failed_point_is_retried_once_then_reported(tmp_path):
    points = [{"kn": 5e7, "ks_kn": 0.5, "mu": m} for m in (0.2, 0.4, 0.6)]
    messages = []
    once = Flaky(fail_below=0.3)
    results = run_batch(SerialExecutor(), once, points, progress=False, log=messages.append)
    assert once.calls == 3 and all(r is not None for r in results)
    assert "retrying once" in messages[0]

    cache = PointCache(tmp_path)
    with pytest.raises(BatchError, match=r"1 design point\(s\) failed twice; first: point 0 .*packing collapsed"):
        run_batch(SerialExecutor(), Flaky(fail_below=0.3, always=True), points, cache, "s", progress=False)
    assert len(cache) == 2                           # the others were kept


# -- executors --------------------------------------------------------------------
BATCH = [{"kn": kn, "ks_kn": a, "mu": mu} for kn, a, mu in
         [(4e7, 0.5, 0.4), (5e7, 0.6, 0.5), (6e7, 0.4, 0.45), (5.5e7, 0.55, 0.6)]]


def _batch(kind):
    with make_executor(kind, workers=2) as ex:
        return run_batch(ex, ClosedFormBiaxial(noise=0.01), BATCH, progress=False)


def test_local_pool_and_dask_cluster_give_the_same_batch():
    pytest.importorskip("distributed")
    serial, local, dask = _batch("serial"), _batch("local"), _batch("dask")
    assert local == serial and dask == serial
    assert serial[0]["curves"][0]["q"] != serial[1]["curves"][0]["q"]


def test_an_unknown_executor_is_refused():
    with pytest.raises(ValueError, match="unknown executor 'mpi'"):
        make_executor("mpi")


# -- tidem calibrate and the material file ----------------------------------------
@pytest.fixture(scope="module")
def calibrated(tmp_path_factory):
    """tidem calibrate on a case whose curves the closed-form simulator made."""
    from tidem.calibrate.calibration import resolve_calibrate_case

    folder = tmp_path_factory.mktemp("calibrate")
    write_curves(folder / "curves.csv", curves_of(ClosedFormBiaxial()(TRUTH)))
    case = load_yaml(resolve_calibrate_case("calibrate_biaxial_2d").read_text())
    case.update(simulator="closed_form", executor={"type": "serial"})
    case["data"]["file"] = "curves.csv"
    (folder / "case.yaml").write_text(yaml.safe_dump(case))
    code = cli.main(["calibrate", str(folder / "case.yaml"), "--out", str(folder / "out"), "--no-progress"])
    return code, folder


def test_cli_writes_material_and_report(calibrated):
    code, folder = calibrated
    assert code == 0
    out = folder / "out"
    report = (out / "report.md").read_text()
    assert "| kn |" in report and "RMS / peak" in report and (out / "fit.png").is_file()
    doc = load_material(out / "material.yaml")
    assert doc["material"]["kn"] == pytest.approx(5e7, rel=0.01)
    assert doc["material"]["ks"] == pytest.approx(2.5e7, rel=0.01)
    assert doc["material"]["friction"] == pytest.approx(0.5, rel=0.01)
    assert doc["parameters"]["mu"]["std"] > 0 and doc["tidem_version"]
    assert doc["data"]["pressures"] == [100e3, 200e3] and len(doc["data"]["sha256"]) == 64
    assert all(r["rms_q_over_peak"] < 0.03 for r in doc["calibrations"][0]["rms"])


def test_a_case_loads_the_material_file(calibrated, tmp_path):
    _, folder = calibrated
    data = {"materials": [{"material_file": str(folder / "out" / "material.yaml"), "name": "fill"}]}
    resolved, used = resolve_material_files(data)
    m = resolved["materials"][0]
    assert m["name"] == "fill" and m["kn"] == pytest.approx(5e7, rel=0.01) and used == [
        str((folder / "out" / "material.yaml").resolve())]
    assert material_at(load_material(used[0]), 300e3) == load_material(used[0])["material"]


def test_pressure_laws_of_a_material_file(tmp_path):
    # seed 000 eq. 14: kn = 51.7 (sigma3 / Pa)^0.433 MN/m (DESIGN.md's regression of Table 5)
    path = tmp_path / "m.yaml"
    path.write_text(yaml.safe_dump({"material": {"name": "rockfill", "density": 2800.0, "kn": 1e8},
                                    "pressure_laws": {"kn": {"coefficient": 51.7e6, "exponent": 0.433,
                                                             "pa": 100e3}}}))
    m = material_at(load_material(path), 400e3)
    assert m["kn"] == pytest.approx(51.7e6 * 4 ** 0.433, rel=1e-12)


def test_a_bad_material_file_is_one_line(tmp_path):
    path = tmp_path / "m.yaml"
    path.write_text("material: {name: x, density: -1}\n")
    with pytest.raises(MaterialFileError, match=r"m.yaml: .* at material.density"):
        load_material(path)
    with pytest.raises(MaterialFileError, match="materials\\[0\\].material_file: material file .*cannot read"):
        resolve_material_files({"materials": [{"material_file": str(tmp_path / "none.yaml")}]})


def test_cli_bad_data_and_missing_case_are_one_line(calibrated, capsys):
    _, folder = calibrated
    (folder / "bad.csv").write_text("# units: stress=kPa strain=percent\nsigma3,eps1\n100,0\n")
    case = yaml.safe_load((folder / "case.yaml").read_text())
    case["data"]["file"] = "bad.csv"
    (folder / "bad.yaml").write_text(yaml.safe_dump(case))
    assert cli.main(["calibrate", str(folder / "bad.yaml"), "--out", str(folder / "o2")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("tidem: error: data file") and "missing column 'q'" in err and "\n" not in err
    assert cli.main(["calibrate", "no_such_case", "--out", str(folder / "o3")]) == 2
    assert "no calibrate case file 'no_such_case'" in capsys.readouterr().err
    assert cli.main(["calibrate", str(folder / "case.yaml"), "--out", str(folder / "o4"),
                     "--set", "parameters.mu.initial=3"]) == 2
    assert "parameters.mu.initial: 3 is outside [lower, upper]" in capsys.readouterr().err


def test_per_pressure_calibration_fits_power_laws(tmp_path):
    # per_pressure (seed 000's way): one calibration per confining pressure, then
    # k = coefficient (sigma3 / Pa)^exponent (eq. 14-16); the closed-form model's
    # parameters do not depend on sigma3, so every exponent is ~0 and the laws give them back
    from tidem.calibrate.calibration import resolve_calibrate_case, run_calibration
    from tidem.io.calibrate_schema import load_calibrate_case

    write_curves(tmp_path / "curves.csv", curves_of(ClosedFormBiaxial()(TRUTH)))
    data = load_yaml(resolve_calibrate_case("calibrate_biaxial_2d").read_text())
    data.update(simulator="closed_form", executor={"type": "serial"})
    data["data"]["file"] = str(tmp_path / "curves.csv")
    data["method"] = {"type": "seed000", "pressure_dependence": "per_pressure"}
    summary = run_calibration(load_calibrate_case(data), tmp_path / "out", progress=False)
    assert len(summary["calibrations"]) == 2
    laws = summary["pressure_laws"]
    assert abs(laws["mu"]["exponent"]) < 1e-3 and laws["mu"]["coefficient"] == pytest.approx(0.5, rel=1e-3)
    doc = load_material(tmp_path / "out" / "material.yaml")
    assert material_at(doc, 150e3)["kn"] == pytest.approx(5e7, rel=2e-3)


def test_a_local_ray_instance_gives_the_same_batch():
    pytest.importorskip("ray")
    assert _batch("ray") == _batch("serial")


def test_parameters_are_written_into_the_lab_case():
    from tidem.calibrate.calibration import resolve_calibrate_case
    from tidem.calibrate.simulator import apply_parameters
    from tidem.io import CaseError
    from tidem.io.calibrate_schema import load_calibrate_case

    lab = load_calibrate_case(resolve_calibrate_case("calibrate_biaxial_2d"))["lab"]
    m = apply_parameters(lab, {"kn": 4e7, "ks_kn": 0.25, "mu": 0.3})["materials"][0]
    assert (m["kn"], m["ks"], m["friction"]) == (4e7, 1e7, 0.3)
    m = apply_parameters(lab, {"kn": 8e7})["materials"][0]           # ks keeps the case's ratio (0.65)
    assert m["ks"] == pytest.approx(0.65 * 8e7)
    assert apply_parameters(lab, {"specimen.porosity": 0.22})["specimen"]["porosity"] == 0.22
    with pytest.raises(CaseError, match="materials\\[0\\].friction"):
        apply_parameters(lab, {"mu": -0.1})


def test_a_missing_cluster_library_is_one_line(monkeypatch):
    import sys

    from tidem.calibrate.executors import ExecutorUnavailable

    monkeypatch.setitem(sys.modules, "ray", None)       # import ray fails
    with pytest.raises(ExecutorUnavailable, match=r"the ray executor needs ray: pip install 'tidem\[ray\]'"):
        make_executor("ray")


# -- replicates: the mean over several packings -------------------------------------
@dataclass
class Packings(ClosedFormBiaxial):
    """The closed-form test with a packing: its scatter is drawn from the parameters
    and the seed, as a DEM sample's changes with its packing (tidem.calibrate.synthetic)."""

    replicates: int = 4

    def replicate_points(self, values):
        from tidem.calibrate.simulator import LabSimulator

        return LabSimulator.replicate_points(self, values)

    def combine(self, results):
        from tidem.calibrate.simulator import mean_result

        return mean_result(results)

    def simulate(self, values):
        return ClosedFormBiaxial.__call__(self, values)

    @property
    def case(self):              # what replicate_points reads: the case's packing seed
        return {"seed": 1}


def test_replicates_run_as_separate_cached_jobs_and_average(tmp_path):
    from tidem.calibrate.calibration import simulate_points

    sim = Packings(noise=0.02, replicates=4)
    points = [TRUTH, dict(TRUTH, mu=0.55)]
    cache = PointCache(tmp_path)
    results = simulate_points(sim, points, SerialExecutor(), cache, progress=False)
    # 2 points x 4 packings (seeds 1, 2, 3, 4; seed 1 is the case's, left out of the key)
    assert sim.calls == 8 and len(cache) == 8
    assert [p.get("seed") for p in sim.replicate_points(TRUTH)] == [None, 2, 3, 4]
    single = [Packings(noise=0.02)(p) for p in sim.replicate_points(TRUTH)]
    np.testing.assert_allclose(results[0]["curves"][1]["q"],
                               np.mean([r["curves"][1]["q"] for r in single], axis=0), rtol=1e-12)
    again = Packings(noise=0.02, replicates=4)
    simulate_points(again, points, SerialExecutor(), PointCache(tmp_path), progress=False)
    assert again.calls == 0                       # every replicate came from the cache


def test_the_mean_of_k_packings_scatters_about_one_over_sqrt_k():
    # Independent scatter of relative size s on each replicate: the mean of K has
    # s / sqrt(K) (the variance of a mean).  With s = 2 % the deviation of q from the
    # curve without scatter falls by about 4 from K = 1 to K = 16; the bounds (2.5x to 6x)
    # allow the sampling error of 11 parameter sets x 40 strains.
    def deviation(k):
        sim, d = Packings(noise=0.02, replicates=k), []
        for mu in np.linspace(0.45, 0.55, 11):
            values = dict(TRUTH, mu=mu)
            mean = sim.combine([ClosedFormBiaxial(noise=0.02)(p) for p in sim.replicate_points(values)])
            clean = ClosedFormBiaxial()(values)["curves"][0]["q"]
            d.append(np.std(np.array(mean["curves"][0]["q"][1:]) / np.array(clean[1:]) - 1.0))
        return float(np.mean(d))

    assert 2.5 < deviation(1) / deviation(16) < 6.0


def test_the_seed_of_a_replicate_makes_its_own_packing():
    from tidem.calibrate.calibration import resolve_calibrate_case
    from tidem.calibrate.simulator import LabSimulator, _preparation_case, apply_parameters
    from tidem.io.calibrate_schema import load_calibrate_case

    lab = load_calibrate_case(resolve_calibrate_case("calibrate_biaxial_2d"))["lab"]
    point = dict(TRUTH, seed=3.0)
    assert apply_parameters(lab, point)["seed"] == 3                  # an int, as the schema wants
    assert _preparation_case(lab, point)["seed"] == 3                 # the sample is made from it
    assert _preparation_case(lab, TRUTH)["seed"] == lab["seed"]
    assert len(LabSimulator(lab, replicates=3).replicate_points(TRUTH)) == 3
    with pytest.raises(ValueError, match="replicates must be >= 1"):
        LabSimulator(lab, replicates=0)


def test_one_specimen_preparation_is_its_own_simulation():
    # preparation: fixed (docs/calibration.md, "One specimen") is another simulation
    # (its own cache key; each_point keeps the key caches were made with), is
    # validated, and steps the stiffness by at most RAMP_RATIO: from kn 3.5e7 to 5e7
    # (x 1.43) in ceil(ln 1.43 / ln 1.1) = 4 steps, geometric in between
    from tidem.calibrate import simulator as S
    from tidem.calibrate.calibration import resolve_calibrate_case
    from tidem.io import CaseError
    from tidem.io.calibrate_schema import load_calibrate_case

    path = resolve_calibrate_case("calibrate_biaxial_2d")
    case = load_calibrate_case(path)
    assert case["preparation"] == "fixed"
    lab = case["lab"]
    assert S.LabSimulator(lab, preparation="fixed").key() != S.LabSimulator(lab).key()
    with pytest.raises(ValueError, match="preparation must be one of"):
        S.LabSimulator(lab, preparation="once")
    with pytest.raises(CaseError, match="preparation"):
        load_calibrate_case(path, ["preparation=once"])
    a = {"sand": {"kn": 3.5e7, "ks": 2.275e7, "friction": 0.35, "contact": "linear"}}
    b = {"sand": {"kn": 5e7, "ks": 2.5e7, "friction": 0.5, "contact": "linear"}}
    assert S._ramp_stages(a, b) == 4 and S._ramp_stages(b, b) == 1
    half = S._blend(a, b, 0.5)["sand"]
    assert half["kn"] == pytest.approx((3.5e7 * 5e7) ** 0.5)
    assert half["friction"] == pytest.approx(0.35 * (0.5 / 0.35) ** 0.5) and half["contact"] == "linear"
    end = S._blend(a, b, 1.0)["sand"]                # the point's own, to round-off
    keys = ("kn", "ks", "friction")
    assert [end[k] for k in keys] == pytest.approx([b["sand"][k] for k in keys], rel=1e-12)


def test_replicates_are_validated_in_the_calibrate_case():
    from tidem.calibrate.calibration import resolve_calibrate_case
    from tidem.io import CaseError
    from tidem.io.calibrate_schema import load_calibrate_case

    path = resolve_calibrate_case("calibrate_biaxial_2d")
    assert load_calibrate_case(path, ["replicates=3"])["replicates"] == 3
    with pytest.raises(CaseError, match="replicates"):
        load_calibrate_case(path, ["replicates=0"])
    with pytest.raises(CaseError, match="need simulator: lab"):
        load_calibrate_case(path, ["replicates=2", "simulator=closed_form"])
