"""Synthetic recovery on the DEM: the built-in case's curves were made by tidem at
kn = 5e7 N/m, ks/kn = 0.5, mu = 0.5 (tidem/data/calibrate/SOURCE.md); calibrating
from a start 30 % off must find them again.

Expected (issue 5, "Done when"): every parameter within 5 % of the value the curves
were made with, RMS of q below 3 % of the peak at each pressure, for seed 000's
method and the improved one.  Each design point is two biaxial tests of about
200 disks: an hour or more on two cores, so these are slow-marked
(``python -m pytest -m slow tests/physics/test_calibration_recovery.py``).
"""

import pytest

from tidem import cli
from tidem.calibrate.material import load_material

TRUTH = {"kn": 5e7, "ks": 2.5e7, "friction": 0.5}


@pytest.mark.slow
def test_builtin_curves_come_out_at_the_truth():
    # The recovery below is only a test of the method if the simulator, as the code
    # stands, reproduces the shipped curves at the parameters they were made with:
    # the same packing and the same steps give the same curves (J = 0 to round-off,
    # 2e-10 when they were made).  A change of the lab code that moves the curves
    # makes this fail: remake them (SOURCE.md).
    from tidem.calibrate.calibration import prepare_lab_case, resolve_calibrate_case, select_curves
    from tidem.calibrate.data import read_curves
    from tidem.calibrate.objective import LoadSteps
    from tidem.calibrate.simulator import LabSimulator
    from tidem.io.calibrate_schema import load_calibrate_case

    case = load_calibrate_case(resolve_calibrate_case("calibrate_biaxial_2d"))
    d = case["data"]
    curves = select_curves(read_curves(d["file"], d["units"]), d["pressures"], d["max_strain"], d["file"])
    steps = LoadSteps(curves, d["load_steps"], tuple(d["targets"]))
    sim = LabSimulator(prepare_lab_case(case["lab"], curves), replicates=case["replicates"],
                       preparation=case["preparation"])
    result = sim({"kn": 5e7, "ks_kn": 0.5, "mu": 0.5})
    assert steps.objective(steps.response(result)) < 1e-6


@pytest.mark.slow
@pytest.mark.parametrize("method", ["seed000", "improved"])
def test_dem_recovery_from_30_percent_off(tmp_path, method):
    code = cli.main(["calibrate", "calibrate_biaxial_2d", "--out", str(tmp_path), "--no-progress",
                     "--set", f"method.type={method}"])
    assert code == 0
    doc = load_material(tmp_path / "material.yaml")
    for key, value in TRUTH.items():
        assert doc["material"][key] == pytest.approx(value, rel=0.05), key
    assert all(r["rms_q_over_peak"] < 0.03 for r in doc["calibrations"][0]["rms"])


@pytest.mark.slow
def test_dem_smoke_calibration_writes_its_files(tmp_path):
    # the --smoke chain on the DEM: one seed 000 pass, 7 design points and the final point
    code = cli.main(["calibrate", "calibrate_biaxial_2d", "--smoke", "--out", str(tmp_path), "--no-progress"])
    assert code == 0
    doc = load_material(tmp_path / "material.yaml")
    assert doc["calibrations"][0]["simulations"] == 8
    assert (tmp_path / "report.md").read_text().startswith("# Calibration: calibrate_biaxial_2d")
