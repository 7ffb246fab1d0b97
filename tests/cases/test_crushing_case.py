"""The built-in crushing case through the CLI: it is listed and validates, its bad
input gives one-line errors, and (slow) its smoke run writes every output."""

import json

import numpy as np
import pytest
import yaml
from PIL import Image

from tidem import cli
from tidem.breakage import marsal
from tidem.cases import load_case

NAME = "crushing_cluster_2d"


def run(argv, capsys):
    code = cli.main(argv)
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_crushing_case_is_listed_and_validates(capsys):
    code, stdout, _ = run(["cases"], capsys)
    assert code == 0 and f"{NAME}: {NAME} (2D crushing test, " in stdout
    for extra in ([], ["--smoke"]):
        code, stdout, _ = run(["validate", NAME, *extra], capsys)
        assert code == 0 and "calibrated on P = 500000 d^1.3" in stdout
    smoke = load_case(NAME, smoke=True)
    assert load_case(smoke) == smoke                     # case.resolved.yaml runs again as it is


@pytest.mark.parametrize("argv, fragment", [
    (["validate", NAME, "--set", "test.marsal.eta=null"], "test.marsal.eta: give both eta and exponent"),
    (["validate", NAME, "--set", "test.cluster.elements=1"], "test.cluster.elements: 1 is out of range"),
    (["validate", NAME, "--set", "test.thickness=slab"], "test.thickness"),
])
def test_bad_crushing_input_is_one_line_naming_the_key(argv, fragment, capsys):
    code, stdout, stderr = run(argv, capsys)
    assert code == 2 and stdout == ""
    assert stderr.startswith("tidem: error: ") and stderr.count("\n") == 1
    assert fragment in stderr, stderr


@pytest.mark.slow
def test_crushing_smoke_run_writes_every_output(tmp_path, capsys):
    code, stdout, _ = run(["run", NAME, "--smoke", "--out", str(tmp_path)], capsys)
    # (the first run of a process also prints the backend's banner)
    assert code == 0 and stdout.splitlines()[-1].startswith(f"done: {NAME}: crushing test, 36 particles")
    s = json.loads((tmp_path / "summary.json").read_text())
    assert [r["run"] for r in s["results"]] == ["d_25mm", "d_50mm", "d_100mm"]
    assert all(r["crushed"] == 1 and r["crushing_load"] > 0 for r in s["results"])
    # two rounds of calibration at most, then the run with the law found
    assert 1 <= len(s["marsal"]["rounds"]) <= 2 and s["rounds"] == len(s["marsal"]["rounds"]) + 1
    material, law = marsal.read_material(tmp_path / "calibrated_material.yaml")
    assert material["name"] == "rock" and law.as_dict() == s["bond"]
    loads = [r["crushing_load"] for r in s["results"]]
    fit = marsal.fit_marsal([r["size"] for r in s["results"]], loads)
    assert fit.exponent == pytest.approx(s["fit"]["exponent"])
    with open(tmp_path / "crushing" / "results.csv") as fh:
        rows = fh.read().splitlines()
    assert rows[0].startswith("specimen,size,height,station,crushing_load") and len(rows) == 4
    for name in ("force_displacement.png", "marsal.png", "fragments.png"):
        with Image.open(tmp_path / name) as image:
            assert image.format == "PNG" and (np.asarray(image.convert("L")) < 128).mean() > 0.005
    resolved = yaml.safe_load((tmp_path / "case.resolved.yaml").read_text())
    assert load_case(resolved) == resolved
