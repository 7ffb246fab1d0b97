"""Synthetic recovery on the DEM: the built-in case's curves were made by tidem at
kn = 5e7 N/m, ks/kn = 0.5, mu = 0.5 on one specimen (preparation: fixed, the
specimen made at the start's materials; tidem/data/calibrate/SOURCE.md);
calibrating from a start 30 % off must find them again.

Expected (issue 5, "Done when"): every parameter within 5 % of the value the curves
were made with, RMS of q below 3 % of the peak at each pressure, for seed 000's
method and the improved one.  Measured (docs/calibration.md, "One specimen"), to
1 % strain in one process: seed 000's method in 57 simulations, kn 0.0 %, ks/kn
+1.3 %, mu +0.4 %, RMS of q 0.46 % and 0.45 %; the improved one (4 surface passes,
8 refinement steps) in 96, kn +0.7 %, ks/kn +3.4 %, mu +2.6 %, RMS 0.96 % and 0.72 %.
Each run takes 3-8 minutes on one core, so these are slow-marked
(``python -m pytest -m slow tests/physics/test_calibration_recovery.py``).
"""

import numpy as np
import pytest

from tidem import cli
from tidem.calibrate.material import load_material

TRUTH = {"kn": 5e7, "ks": 2.5e7, "friction": 0.5}
# the runs of the docs: to 1 % strain (half the cost of the case's 2 %), in this process
RECOVERY = ["--set", "data.max_strain=0.01", "--set", "executor.type=serial"]


def _builtin(overrides=()):
    from tidem.calibrate.calibration import prepare_lab_case, resolve_calibrate_case, select_curves
    from tidem.calibrate.data import read_curves
    from tidem.calibrate.objective import LoadSteps
    from tidem.calibrate.simulator import LabSimulator
    from tidem.io.calibrate_schema import load_calibrate_case

    case = load_calibrate_case(resolve_calibrate_case("calibrate_biaxial_2d"), list(overrides))
    d = case["data"]
    curves = select_curves(read_curves(d["file"], d["units"]), d["pressures"], d["max_strain"], d["file"])
    steps = LoadSteps(curves, d["load_steps"], tuple(d["targets"]))
    sim = LabSimulator(prepare_lab_case(case["lab"], curves), replicates=case["replicates"],
                       preparation=case["preparation"])
    return steps, sim


@pytest.mark.slow
def test_builtin_curves_come_out_at_the_truth():
    # The recovery below is only a test of the method if the simulator, as the code
    # stands, reproduces the shipped curves at the parameters they were made with:
    # the same packing and the same steps give the same curves (J = 0 to round-off,
    # 1e-10 when they were made).  A change of the lab code that moves the curves
    # makes this fail: remake them (SOURCE.md).
    steps, sim = _builtin()
    result = sim({"kn": 5e7, "ks_kn": 0.5, "mu": 0.5})
    assert steps.objective(steps.response(result)) < 1e-6


@pytest.mark.slow
def test_one_specimen_answers_a_small_change_of_kn_smoothly():
    # On one specimen a change of 1e-3 of kn moves q by 0.3 % of its peak (RMS over the
    # load steps to 1 % strain; measured, docs/calibration.md "One specimen"), where
    # consolidating anew (each_point) moved it by up to 4.8 % at 1 % strain.  The bar:
    # well below the 3 % of peak, else no calibration can resolve kn.
    steps, sim = _builtin(["data.max_strain=0.01"])
    base = steps.response(sim({"kn": 5e7, "ks_kn": 0.5, "mu": 0.5}))
    moved = steps.response(sim({"kn": 5e7 * 1.001, "ks_kn": 0.5, "mu": 0.5}))
    n = steps.n
    for k, curve in enumerate(steps.curves):
        q = slice(2 * k * n, 2 * k * n + n)            # targets q, eps_v per curve
        rms = float(np.sqrt(np.mean((moved[q] - base[q]) ** 2))) / curve.q_peak
        assert rms < 0.01, (curve.sigma3, rms)


def _recovery(tmp_path, method):
    code = cli.main(["calibrate", "calibrate_biaxial_2d", "--out", str(tmp_path), "--no-progress",
                     "--set", f"method.type={method}", *RECOVERY])
    assert code == 0
    doc = load_material(tmp_path / "material.yaml")
    for key, value in TRUTH.items():
        assert doc["material"][key] == pytest.approx(value, rel=0.05), key
    assert all(r["rms_q_over_peak"] < 0.03 for r in doc["calibrations"][0]["rms"])


@pytest.mark.slow
def test_dem_recovery_seed000_from_30_percent_off(tmp_path):
    _recovery(tmp_path, "seed000")


@pytest.mark.slow
def test_dem_recovery_improved_from_30_percent_off(tmp_path):
    _recovery(tmp_path, "improved")


@pytest.mark.slow
def test_dem_smoke_calibration_writes_its_files(tmp_path):
    # the --smoke chain on the DEM: one seed 000 pass, 7 design points and the final point
    code = cli.main(["calibrate", "calibrate_biaxial_2d", "--smoke", "--out", str(tmp_path), "--no-progress"])
    assert code == 0
    doc = load_material(tmp_path / "material.yaml")
    assert doc["calibrations"][0]["simulations"] == 8
    assert (tmp_path / "report.md").read_text().startswith("# Calibration: calibrate_biaxial_2d")
