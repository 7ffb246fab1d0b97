"""Gap diagnosis: catalogue, features, noise floor, case checks and the quick CLI case."""

import json

import numpy as np
import pytest

from tidem.calibrate.data import Curve
from tidem.gap import EFFECTS, Effect, EffectModel, noise_floor, register_effect
from tidem.gap.case import load_gap_case
from tidem.gap.effects import DemEffects
from tidem.gap.features import curve_features
from tidem.io import CaseError


def test_catalogue_holds_the_three_effects_and_refuses_a_second_of_a_name():
    assert {"rolling_resistance", "breakage", "upscaling"} <= set(EFFECTS)
    with pytest.raises(ValueError, match="already in the catalogue"):
        register_effect(Effect("breakage", "b", 0.0, 0.1, 0.0, 1.0, (0.1, 0.2), "again"))
    with pytest.raises(ValueError, match="outside"):
        register_effect(Effect("bad_start", "b", 0.0, 2.0, 0.0, 1.0, (0.1, 0.2), "start out of range"))


def test_dem_forms_translate_into_lab_parameters():
    class Lab:   # the part of a LabSimulator DemEffects reads
        case = {"specimen": {"psd": {"rmin": 1e-3, "rmax": 2e-3}}}

        def key(self):
            return "lab"

    sim = DemEffects(Lab())
    got = sim.translate({"kn": 5e7, "mu_r": 0.2, "size_factor": 3.0})
    assert got == {"kn": 5e7, "rolling_friction": 0.2, "specimen.psd.rmin": 3e-3, "specimen.psd.rmax": 6e-3}
    # the breakage dose is the inverse of the Weibull characteristic strength (tidem.gap.effects)
    assert sim.translate({"breakage": 0.2}) == {"breakage.sigma0": pytest.approx(0.05e6 / 0.2)}
    register_effect(Effect("no_dem_form", "ndf", 0.0, 0.1, 0.0, 1.0, (0.1, 0.2), "closed form only"), replace=True)
    with pytest.raises(ValueError, match="no DEM form"):
        sim.translate({"ndf": 0.2})
    EFFECTS.pop("no_dem_form")


def test_screen_finds_a_withheld_rolling_resistance_on_the_closed_form_model():
    # The screen (tidem.gap.screen: shared sensitivities, a dose scan, linear fits, the
    # fitted points simulated) on closed-form data with mu_r = 0.3 planted (tidem.gap.withheld),
    # started 10 % off the base truth: rolling resistance is ranked first and removes most
    # of the held-out gap (measured: 2.1 -> 0.12), the other effects nothing; 13 shared
    # points plus the fits: 43 simulations.  Seconds.
    from tidem.calibrate.calibration import Parameter
    from tidem.gap import Options, catalogue, diagnose
    from tidem.gap.withheld import Withheld, withheld_curves

    start = [Parameter("kn", 4.5e7, 1e7, 2e8), Parameter("ks_kn", 0.55, 0.05, 1.0), Parameter("mu", 0.45, 0.05, 1.5)]
    curves = withheld_curves(Withheld("rolling_resistance", 0.3), pressures=(100e3, 200e3, 400e3))
    d = diagnose(curves, lambda p: EffectModel(tuple(p), max_strain=0.05 * 1.001, points=101), start, catalogue(),
                 [200e3], Options(fitter="screen"))
    best = d["ranking"][0]
    assert best["effect"] == "rolling_resistance" and best["strength"] == pytest.approx(0.3, rel=0.3)
    assert best["held_out_rms"] < 0.2 * d["base"]["held_out"]["rms"]
    assert all(r["reduction"] < 0.1 for r in d["ranking"][1:])
    assert d["simulations"] < 60


def test_neutral_effects_leave_the_model_alone_and_rolling_raises_peak_and_dilation():
    m = EffectModel((100e3,))
    base = m.curves({})[0]
    same = m.curves({"mu_r": 0.0, "breakage": 0.0, "size_factor": 1.0})[0]
    assert base == same
    rolled = m.curves({"mu_r": 0.3})[0]
    assert max(rolled["q"]) > 1.2 * max(base["q"])
    assert rolled["eps_v"][-1] < base["eps_v"][-1] - 1e-3          # more dilation (contraction +)


def test_features_of_a_peaked_curve():
    # q rises linearly to 100 kPa at 1 %, then falls to 80 kPa at 4 %: E50 = 50 kPa / 0.5 % = 10 MPa
    eps = np.linspace(0.0, 0.04, 401)
    q = np.where(eps <= 0.01, 1e7 * eps, 1e5 - (eps - 0.01) / 0.03 * 2e4)
    f = curve_features(eps, q)
    assert f["q_peak"] == pytest.approx(1e5)
    assert f["eps_peak"] == pytest.approx(0.01)
    assert f["E50"] == pytest.approx(1e7, rel=1e-3)
    assert f["softening"] == pytest.approx(0.19, abs=0.01)    # last tenth averages 81 kPa


def test_noise_floor_recovers_a_known_scatter():
    # 1 % scatter of q on a smooth curve, eps_v free of it: the floor (RMS over the two
    # series) is about 1 % / sqrt(2) (the scatter grows along the curve with q: 25 % slack)
    rng = np.random.default_rng(3)
    eps = np.linspace(0, 0.05, 2001)
    q = 1e5 * eps / (eps + 0.005)
    curve = Curve(1e5, eps, q * (1 + 0.01 * rng.standard_normal(eps.size)), 0.5 * eps)
    assert noise_floor([curve]) == pytest.approx(0.01 / np.sqrt(2.0), rel=0.25)


def test_case_errors_name_the_key():
    with pytest.raises(CaseError, match="data"):
        load_gap_case({"name": "x", "data": {}})
    with pytest.raises(CaseError, match=r"effects\[0\]"):
        load_gap_case({"data": {"withheld": {"effect": None}}, "effects": ["shape_only"]})
    with pytest.raises(CaseError, match="unknown key"):
        load_gap_case({"data": {"withheld": {"effect": None}}, "colour": 1})


@pytest.mark.slow   # the gap CLI smoke: about a minute
def test_tidem_gap_smoke_finds_the_withheld_rolling_resistance(tmp_path):
    # gap_biaxial_2d: data with rolling resistance mu_r = 0.3 the diagnosis is not told of
    from tidem.cli import main

    assert main(["gap", "cases/gap_biaxial_2d.yaml", "--out", str(tmp_path), "--smoke"]) == 0
    s = json.loads((tmp_path / "gap.json").read_text())
    assert s["verdict"] == "explained" and s["effect"] == "rolling_resistance"
    assert s["ranking"][0]["strength"] == pytest.approx(0.3, rel=0.1)
    assert s["ranking"][0]["held_out_rms"] <= 0.5 * s["base"]["held_out"]["rms"]
    for name in ("report.md", "overlays.png", "features.png", "location.png", "ranking.png"):
        assert (tmp_path / name).stat().st_size > 0
    assert "Explained by rolling_resistance" in (tmp_path / "report.md").read_text()


def test_held_out_pressure_not_in_the_data_is_a_one_line_error(tmp_path, capsys):
    from tidem.cli import main

    assert main(["gap", "gap_biaxial_2d", "--out", str(tmp_path), "--set", "holdout.pressures=[300.0e3]"]) == 2
    assert "holdout.pressures" in capsys.readouterr().err


def test_dem_rolling_resistance_switches_the_case_to_the_rolling_law():
    # rolling_friction is read by the rolling contact law only (tidem.io.case_schema)
    from tidem.calibrate.calibration import resolve_calibrate_case
    from tidem.calibrate.simulator import LabSimulator, apply_parameters
    from tidem.io.calibrate_schema import load_calibrate_case

    lab = load_calibrate_case(resolve_calibrate_case("calibrate_biaxial_2d"))["lab"]
    sim = DemEffects(LabSimulator(lab), ("rolling_resistance", "upscaling"))
    assert {m["contact"] for m in sim.simulator.case["materials"]} == {"rolling"}
    case = apply_parameters(sim.simulator.case, sim.translate({"mu": 0.4, "mu_r": 0.2, "size_factor": 2.0}))
    assert case["materials"][0]["rolling_friction"] == 0.2
    assert case["specimen"]["psd"]["rmax"] == pytest.approx(2 * lab["specimen"]["psd"]["rmax"])


def test_dem_gap_case_loads_and_its_data_name_no_effect():
    # the DEM withheld-effect suite is blind: the CSVs the diagnosis reads say nothing of
    # the planted effect, which only the sidecar truth.json holds (one entry per file)
    from pathlib import Path

    from tidem.gap.case import resolve_gap_case
    from tidem.gap.withheld import dem_suite, dem_suite_files

    case = load_gap_case(resolve_gap_case("gap_biaxial_2d_dem"))
    assert case["simulator"] == "dem" and Path(case["data"]["file"]).is_file()
    files, truth = dem_suite_files()
    assert sorted(truth) == [p.name for p in files] and len(files) == len(dem_suite())
    for p in files:
        text = p.read_text().lower()
        assert not any(word in text for word in ("rolling", "breakage", "upscaling", "uncatalogued", "seed"))
    with pytest.raises(CaseError, match="diagnosis"):
        load_gap_case({"data": {"withheld": {"effect": None}}, "diagnosis": {"fitter": "nope"}})


def test_case_scan_doses_replace_the_catalogue_scan_of_the_effects_named():
    # diagnosis.scan sets the screen's doses per effect (a box that holds larger grains
    # takes larger size factors); effects it does not name keep the catalogue's scan, and
    # a name outside the catalogue is an error at its key path
    from tidem.gap.diagnosis import Options
    from tidem.gap.effects import catalogue

    effects = catalogue(["rolling_resistance", "upscaling"])
    scanned = Options(fitter="screen", scan={"upscaling": [3.5, 1.5, 2.5]}).scanned(effects)
    assert scanned[1].scan == (1.5, 2.5, 3.5) and scanned[0].scan == effects[0].scan
    assert effects[1].scan == (1.15, 1.3, 1.5)          # the catalogue itself is unchanged
    with pytest.raises(CaseError, match=r"diagnosis\.scan\.shape"):
        load_gap_case({"data": {"withheld": {"effect": None}}, "diagnosis": {"scan": {"shape": [1.0]}}})
    with pytest.raises(CaseError, match="diagnosis"):
        load_gap_case({"data": {"withheld": {"effect": None}}, "diagnosis": {"scan": [1.0]}})


def test_seed_noise_is_the_rms_over_every_pair_of_samples():
    # Three samples of a curve (own, and repeats shifted by +-0.1 q_peak): the pairs differ
    # by 0.1, 0.1 and 0.2 of the scale, so the noise floor is sqrt((0.01 + 0.01 + 0.04) / 3)
    # = 0.1414 (with the own sample's two pairs alone it would be 0.1).  Only the parts the
    # repeat samples hold count (the diagnosis gives them the held-out part).
    from tidem.calibrate.objective import LoadSteps
    from tidem.gap.diagnosis import seed_noise

    eps = np.linspace(0.0, 0.02, 41)
    q = 1e5 * np.sin(np.pi * eps / 0.03)
    c = Curve(1e5, eps, q, np.zeros_like(eps))
    steps = {"calibration": LoadSteps([c], 10, ("q",)), "held_out": LoadSteps([c], 10, ("q",))}
    peak = float(np.max(q))

    def sample(shift):
        return lambda values: {"curves": [{"sigma3": 1e5, "eps1": eps, "q": q + shift * peak, "eps_v": 0 * eps}]}

    own = {"calibration": sample(0.5), "held_out": sample(0.0)}
    reps = [{"held_out": sample(0.1)}, {"held_out": sample(-0.1)}]
    assert seed_noise(steps, own, reps, {}) == pytest.approx(np.sqrt(0.02), rel=1e-9)


def test_mean_effect_separates_a_shift_of_the_mean_from_the_samples_scatter():
    # Four samples, each load step scattered by -1.5, -0.5, 0.5, 1.5 (x 0.1; variance
    # 5/3 x 0.01 with n - 1), the effect a shift of 0.3 on every sample: the means differ
    # by 0.3, the scatter alone gives sqrt(2 x (5/3) x 0.01 / 4) = 0.0913, and the rest is
    # sqrt(0.09 - 0.00833) = 0.2858.  A second set of samples with no shift but its own
    # scatter leaves no systematic part where its mean difference is within the noise.
    from tidem.gap.withheld import mean_effect

    spread = 0.1 * np.array([-1.5, -0.5, 0.5, 1.5])[:, None] * np.ones((1, 10))
    m = mean_effect(spread + 0.3, spread)
    assert m["samples"] == 4 and m["effect"] == pytest.approx(0.3, rel=1e-12)
    assert m["noise"] == pytest.approx(np.sqrt(2 * (5 / 3) * 0.01 / 4), rel=1e-12)
    assert m["systematic"] == pytest.approx(np.sqrt(0.09 - 2 * (5 / 3) * 0.01 / 4), rel=1e-12)
    other = spread[[1, 0, 3, 2]] + 0.02          # the same scatter, means 0.02 apart
    m = mean_effect(other, spread)
    assert m["effect"] == pytest.approx(0.02, rel=1e-9) and m["effect"] < m["noise"] and m["systematic"] == 0.0


def test_screen_search_simulates_scan_doses_and_keeps_the_best_calibration_fit():
    # diagnosis.search on the closed-form model with mu_r = 0.3 planted, 400 kPa held out:
    # the candidates are the interpolated optimum and the fits at the scan doses (0.05,
    # 0.1, 0.2, 0.4), the best three by the linear model simulated, and the one of least
    # simulated calibration RMS kept.  Measured: search 1 keeps the interpolated mu_r =
    # 0.33 (calibration RMS 0.131, held-out 0.015); search 3 simulates 0.33, 0.4 and 0.2
    # and keeps 0.2 (calibration 0.104: the base refit about the start fits better on a
    # scan dose's own response; held-out 0.084, still 89 % below the base's 0.77).
    from tidem.calibrate.calibration import Parameter
    from tidem.gap import Options, catalogue, diagnose
    from tidem.gap.withheld import Withheld, withheld_curves

    start = [Parameter("kn", 4.5e7, 1e7, 2e8), Parameter("ks_kn", 0.55, 0.05, 1.0), Parameter("mu", 0.45, 0.05, 1.5)]
    curves = withheld_curves(Withheld("rolling_resistance", 0.3), pressures=(100e3, 200e3, 400e3))
    make = lambda p: EffectModel(tuple(p), max_strain=0.05 * 1.001, points=101)
    effects = catalogue(["rolling_resistance"])
    one = diagnose(curves, make, start, effects, [400e3], Options(fitter="screen", refine=False))
    three = diagnose(curves, make, start, effects, [400e3], Options(fitter="screen", refine=False, search=3))
    a, b = one["ranking"][0], three["ranking"][0]
    assert a["strength"] == pytest.approx(0.3, rel=0.2)
    assert b["strength"] in (0.05, 0.1, 0.2, 0.4) and b["calibration_rms"] < a["calibration_rms"]
    assert b["held_out_rms"] < 0.2 * three["base"]["held_out"]["rms"]
    assert three["simulations"] > one["simulations"]       # the searched doses cost simulations


def _counted_model(ran: list, **kwargs):
    """``make(pressures)`` for the closed-form model that appends the pressures of every
    simulation it runs to ``ran``."""
    def make(pressures):
        model = EffectModel(tuple(pressures), **kwargs)

        class Counted:
            key = model.key

            def __call__(self, values):
                ran.append(tuple(pressures))
                return model(values)
        return Counted()
    return make


def test_point_cache_holds_one_entry_per_pressure(tmp_path):
    # A point simulated at 200 and 400 kPa serves a part at 200 kPa alone from the cache,
    # and a part at 100 and 400 kPa simulates 100 kPa only (each pressure's curve is its
    # own shear, tidem.gap.diagnosis._Evaluator); the curves come back in the part's order.
    from tidem.calibrate.cache import PointCache
    from tidem.gap.diagnosis import _Evaluator

    ran = []
    make = _counted_model(ran, max_strain=0.02, points=21)
    cache = PointCache(tmp_path)
    values = {"kn": 5e7, "ks_kn": 0.5, "mu": 0.5}
    both = _Evaluator(make, (200e3, 400e3), cache)(values)
    alone = _Evaluator(make, (200e3,), cache)(values)
    mixed = _Evaluator(make, (400e3, 100e3), cache)(values)
    assert ran == [(200e3, 400e3), (100e3,)]
    assert len(cache) == 3
    assert [c["sigma3"] for c in mixed["curves"]] == [400e3, 100e3]
    np.testing.assert_array_equal(alone["curves"][0]["q"], both["curves"][0]["q"])
    np.testing.assert_array_equal(mixed["curves"][0]["q"], both["curves"][1]["q"])


def test_cross_validation_holds_each_pressure_out_and_pools_the_folds(tmp_path):
    # holdout.pressures: each on closed-form data with mu_r = 0.3 planted: one fold per
    # pressure, each calibrated on the other two; the pooled held-out RMS is the RMS over
    # the folds' (each holds one curve of the same load steps); rolling resistance is
    # ranked first in the pool and in every fold.  With one point cache per pressure the
    # folds share the screen's points: measured 63 pressure-curves simulated for the
    # three folds against 42 for the single split holding 400 kPa out.
    from tidem.calibrate.cache import PointCache
    from tidem.calibrate.calibration import Parameter
    from tidem.gap import Options, catalogue, diagnose
    from tidem.gap.withheld import Withheld, withheld_curves

    start = [Parameter("kn", 4.5e7, 1e7, 2e8), Parameter("ks_kn", 0.55, 0.05, 1.0), Parameter("mu", 0.45, 0.05, 1.5)]
    curves = withheld_curves(Withheld("rolling_resistance", 0.3), pressures=(100e3, 200e3, 400e3))
    ran = []
    make = _counted_model(ran, max_strain=0.05 * 1.001, points=101)
    options = Options(fitter="screen", refine=False)
    one = diagnose(curves, make, start, catalogue(), [400e3], options, PointCache(tmp_path / "one"))
    single, ran[:] = sum(map(len, ran)), []
    cv = diagnose(curves, make, start, catalogue(), "each", options, PointCache(tmp_path / "cv"))
    folds = cv["folds"]
    assert [f["held_out_pressures"] for f in folds] == [[100e3], [200e3], [400e3]]
    assert cv["base"]["held_out"]["rms"] == pytest.approx(
        np.sqrt(np.mean([f["base"]["held_out_rms"] ** 2 for f in folds])), rel=1e-9)
    assert folds[2]["base"]["held_out_rms"] == pytest.approx(one["base"]["held_out"]["rms"], rel=1e-9)
    best = cv["ranking"][0]
    assert best["effect"] == "rolling_resistance" and best["helps"]
    assert all(f["ranking"][0]["effect"] == "rolling_resistance" for f in folds)
    assert best["held_out_rms"] < 0.2 * cv["base"]["held_out"]["rms"]
    assert sum(map(len, ran)) < 3 * single
    # the report: every curve out of fold, each fold's base, each effect's strength by fold
    from tidem.gap.report import write_outputs

    s = write_outputs(tmp_path / "report", {"name": "cv", "effects": list(EFFECTS), "simulator": "closed_form"},
                      "withheld", curves, cv)
    text = (tmp_path / "report" / "report.md").read_text()
    assert "held out in turn" in text and "| 200 kPa | " in text and "(by fold)" in text
    assert len(json.loads((tmp_path / "report" / "gap.json").read_text())["folds"]) == 3
    assert all((tmp_path / "report" / name).is_file() for name in s["pictures"])
    with pytest.raises(CaseError, match=r"holdout\.pressures"):
        load_gap_case({"data": {"withheld": {"effect": None}}, "holdout": {"pressures": "all"}})
