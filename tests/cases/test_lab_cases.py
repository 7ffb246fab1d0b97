"""The built-in lab cases (a test: section) through the CLI: they validate, their
keys reach the test classes, a smoke run of each writes its outputs, and bad
input gives one-line errors.  In-process, so all runs share one Taichi runtime
(the triaxial and cyclic smoke samples are alike: their kernels are compiled once)."""

import inspect
import json

import numpy as np
import pytest
import yaml
from PIL import Image

from tidem import cli
from tidem.cases import builtin_cases, load_case, resolve_case_path
from tidem.io import read_history
from tidem.io.lab_schema import LAB_CASE_SCHEMA, OWN_SPECIMENS, TEST_SHAPES
from tidem.lab.cases import RENAMES, RUNNER_KEYS, TEST_CLASSES, plan_runs

# the tests that prepare a sample (a crushing test makes its own specimens: test_crushing_case.py)
LAB_CASES = [name for name in builtin_cases()
             if "test" in load_case(name) and load_case(name)["test"]["type"] not in OWN_SPECIMENS]
EXPECTED = {"biaxial_2d": "biaxial", "triaxial_3d": "triaxial", "triaxial_cube_3d": "triaxial_cube",
            "oedometer_3d": "oedometer", "cyclic_triaxial_3d": "cyclic_triaxial"}
PLOTS = {"biaxial": {"q_eps1.png", "stress_ratio.png", "mohr.png"},
         "triaxial": {"q_eps1.png", "stress_ratio.png", "mohr.png"},
         "triaxial_cube": {"q_eps1.png", "stress_ratio.png", "mohr.png"},
         "oedometer": {"e_log_sigma.png"},
         "cyclic_triaxial": {"hysteresis.png", "plastic_strain.png"}}


def run(argv, capsys):
    code = cli.main(argv)
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_every_lab_test_has_a_built_in_case():
    assert set(EXPECTED) <= set(LAB_CASES)
    for name, kind in EXPECTED.items():
        assert load_case(name)["test"]["type"] == kind


@pytest.mark.parametrize("name", LAB_CASES)
def test_built_in_lab_case_validates_in_full_and_smoke(name, capsys):
    full, smoke = load_case(name), load_case(name, smoke=True)
    assert full["name"] == smoke["name"] == name
    assert full["specimen"]["shape"] in TEST_SHAPES[full["test"]["type"]]
    # the smoke version is smaller (specimen volume) and no longer
    assert np.prod(smoke["specimen"]["size"]) <= np.prod(full["specimen"]["size"])
    assert len(plan_runs(smoke)) <= len(plan_runs(full))
    assert load_case(smoke) == smoke            # case.resolved.yaml runs again as it is
    code, stdout, _ = run(["validate", name, "--smoke"], capsys)
    assert code == 0 and stdout.startswith(f"ok: {name} ({full['dim']}D {full['test']['type']} test")


@pytest.mark.parametrize("kind", sorted(TEST_CLASSES))
def test_schema_keys_are_the_test_classes_arguments_with_their_defaults(kind):
    # declared once: every key of test: is an argument of the class (under RENAMES),
    # and a default in the schema is the class's own default
    from importlib import import_module

    module, name = TEST_CLASSES[kind]
    cls = getattr(import_module(f"tidem.lab.{module}"), name)
    params = {}
    for klass in cls.__mro__:        # Triaxial hands **options on to AxialCompression
        if "__init__" in vars(klass):
            for p in inspect.signature(klass.__init__).parameters.values():
                params.setdefault(p.name, p)
    variant = LAB_CASE_SCHEMA.fields["test"].variants[kind]
    for key, node in variant.fields.items():
        if key in RUNNER_KEYS or (kind == "biaxial" and key == "membrane"):
            continue     # the runner's own (the biaxial membrane: tidem.lab.triaxial.use_membrane)
        arg = RENAMES.get(key, key)
        assert arg in params, f"test[type={kind}].{key} is not an argument of {name}"
        default = params[arg].default
        if default is not inspect.Parameter.empty and node.default not in ("auto",):
            expected = list(default) if isinstance(default, tuple) else default
            assert node.default == expected, f"{kind}.{key}: schema {node.default} != {name} {default}"


def test_runner_keys_default_as_the_classes_do():
    # the keys the runner turns into arguments itself: the auto reference rate of the
    # cyclic test is the one Cyclic picks when given none
    from tidem.lab.cyclic import DEFAULT_REFERENCE_I

    variants = LAB_CASE_SCHEMA.fields["test"].variants
    assert variants["cyclic_triaxial"].fields["inertial_number"].default == DEFAULT_REFERENCE_I
    assert {k for k in RUNNER_KEYS if k != "type"} <= {k for v in variants.values() for k in v.fields}


@pytest.mark.parametrize("argv, fragment", [
    (["validate", "biaxial_2d", "--set", "test.sigm3=1e5"], "test.sigm3: unknown key"),
    (["validate", "biaxial_2d", "--set", "dim=3"], "test.type: 'biaxial' is only available in 2D cases"),
    (["validate", "triaxial_3d", "--set", "specimen.shape=box"],
     "specimen.shape: 'box' does not suit a triaxial test"),
    (["validate", "triaxial_3d", "--set", "specimen.size=[0.02,0.02,0.04]"],
     "specimen.size: a cylinder needs [diameter, height]"),
    (["validate", "triaxial_cube_3d", "--set", "specimen.porosity=0.4"],
     "specimen.porosity: conflicts with count"),
    (["validate", "triaxial_3d", "--set", "test.sigma3=[1e5,-2e5]"], "test.sigma3[1]: -200000.0 is out of range"),
    (["validate", "triaxial_3d", "--set", "test.unload_at=0.2"], "test.unload_at: 0.2 must be below max_strain"),
    (["validate", "cyclic_triaxial_3d", "--set", "test.q_min=1e5"], "test.q_min: give both q_min and q_max"),
    (["validate", "oedometer_3d", "--set", "specimen.material=snad"], "did you mean 'sand'?"),
    (["validate", "oedometer_3d", "--set", "materials[0].rolling_friction=0.1"],
     "materials[0].rolling_friction: only used with contact: rolling"),
    (["run", "biaxial_2d", "--out", "unused", "--steps", "10"], "--steps: a lab test runs to the end"),
    (["validate", "biaxial_clumps_2d", "--set", "specimen.method=expansion"],
     "specimen.method: clumps cannot grow"),
    (["validate", "biaxial_clumps_2d", "--set", "specimen.grains.pebbles=1"],
     "specimen.grains.pebbles: 1 pebbles do not touch at aspect ratio 1.8"),
    (["validate", "biaxial_clumps_2d", "--set", "specimen.grains={type: angular, shape: cube}"],
     "specimen.grains.shape: 'cube' is not a 2D shape"),
    (["validate", "biaxial_clumps_2d", "--set", "specimen.grains.type=sphere"],
     "specimen.grains.type: 'sphere' is not one of elongated, angular"),
    (["validate", "triaxial_3d", "--set", "specimen.grains={type: elongated}"],
     "specimen.grains: clumps are placed in box specimens only"),
])
def test_bad_lab_input_is_one_line_naming_the_key(argv, fragment, capsys, tmp_path):
    argv = [str(tmp_path / a) if a == "unused" else a for a in argv]
    code, stdout, stderr = run(argv, capsys)
    assert code == 2 and stdout == ""
    assert stderr.startswith("tidem: error: ") and stderr.count("\n") == 1
    assert fragment in stderr, stderr


def test_a_count_that_cannot_fit_is_refused_before_any_compilation(tmp_path, capsys):
    code, _, stderr = run(["run", "triaxial_cube_3d", "--smoke", "--out", str(tmp_path),
                           "--set", "specimen.count=5000"], capsys)
    assert code == 2 and stderr.count("\n") == 1 and "specimen.count: 5000 particles give a porosity" in stderr


@pytest.fixture(scope="module")
def smoke(tmp_path_factory):
    """Every built-in lab case once with --smoke (the triaxial and cyclic ones
    next to each other: the same sample shape, kernels compiled once)."""
    results = {}
    for name in sorted(LAB_CASES, key=lambda n: (EXPECTED.get(n, n) not in ("triaxial", "cyclic_triaxial"), n)):
        out = tmp_path_factory.mktemp(name)
        code = cli.main(["run", name, "--smoke", "--out", str(out)])
        results[name] = (code, out)
    return results


def _png(path):
    with Image.open(path) as image:
        assert image.format == "PNG" and min(image.size) > 100
        return np.asarray(image.convert("L"))


@pytest.mark.slow
@pytest.mark.parametrize("name", LAB_CASES)
def test_lab_smoke_run_writes_every_output(smoke, name):
    code, out = smoke[name]
    assert code == 0
    case = load_case(name, smoke=True)
    kind = case["test"]["type"]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["case"] == name and summary["test"] == kind and summary["n_particles"] > 50
    runs = plan_runs(case)
    assert [r["run"] for r in summary["results"]] == [r.label for r in runs]
    for run_ in runs:
        folder = out / run_.label
        h = read_history(folder / "history.csv")
        assert len(h["step"]) >= 5 and np.all(np.diff(h["step"]) >= 0)
        assert np.all(np.isfinite(h["porosity"])) and np.all((h["porosity"] > 0.1) & (h["porosity"] < 0.7))
        snaps = sorted((folder / "snapshots").glob("snap_*.png"))
        assert snaps, run_.label
        assert (_png(snaps[-1]) < 200).mean() > 0.01        # particles drawn
        assert json.loads((folder / "summary.json").read_text())["phases"]
    assert set(summary["plots"]) == PLOTS[kind]
    for plot in summary["plots"]:
        assert (_png(out / plot) < 128).mean() > 0.005      # curves drawn
    resolved = yaml.safe_load((out / "case.resolved.yaml").read_text())
    assert resolved == case and load_case(resolved) == resolved
    assert summary["timings"]["total_s"] > 0 and summary["steps"] > 0


@pytest.mark.slow
def test_compression_summary_gives_strength_moduli_and_servo_accuracy(smoke):
    for name in ("biaxial_2d", "triaxial_3d", "triaxial_cube_3d"):
        summary = json.loads((smoke[name][1] / "summary.json").read_text())
        for row in summary["results"]:
            # q is what the platens carry above sigma3: positive, and a friction angle
            # from it; a modulus; the servo held sigma3 (within 10 % even in a smoke run)
            assert row["q_peak"] > 0 and 5 < row["phi_peak_deg"] < 60, name
            assert row["E50"] > 0 and row["sigma3_deviation_mean"] < 0.1, name
            # the largest stress ratio is at least the one at the peak of q
            assert row["peak_stress_ratio"] >= 0.95 * row["sigma1_at_q_peak"] / row["sigma3_at_q_peak"]
    biaxial = json.loads((smoke["biaxial_2d"][1] / "summary.json").read_text())
    assert len(biaxial["results"]) == 2 and biaxial["envelope"]["points"] == 2
    assert 0 < biaxial["envelope"]["phi_deg"] < 60


@pytest.mark.slow
def test_oedometer_and_cyclic_summaries(smoke):
    oedo = json.loads((smoke["oedometer_3d"][1] / "summary.json").read_text())["results"][0]
    assert oedo["Es"] > 0 and 0 < oedo["K0"] < 1.5
    cyc = json.loads((smoke["cyclic_triaxial_3d"][1] / "summary.json").read_text())["results"][0]
    case = load_case("cyclic_triaxial_3d", smoke=True)
    assert cyc["cycles_completed"] == case["test"]["cycles"] and not cyc["failed"]
    # seed 003's programme: q_max = S_L q_peak, q_min = (1 - U_a) q_max
    assert cyc["q_max"] == pytest.approx(case["test"]["S_L"] * cyc["q_peak"])
    assert cyc["q_min"] == pytest.approx((1 - case["test"]["U_a"]) * cyc["q_max"])
    assert set(cyc["eq8"]) >= {"alpha", "beta", "gamma", "r2"}


def test_lab_cases_are_listed_and_described(capsys):
    code, stdout, _ = run(["cases"], capsys)
    assert code == 0
    for name, kind in EXPECTED.items():
        assert f"{name}: {name} (" in stdout and f" {kind} test, " in stdout
    assert resolve_case_path("biaxial_2d").name == "biaxial_2d.yaml"
