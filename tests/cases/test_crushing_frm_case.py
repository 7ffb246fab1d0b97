"""The built-in Weibull crushing case (crushing_frm_3d) through the CLI: it is listed
and validates, bad input gives one-line errors, the platens' speed gives the load
step asked for, and (slow) its smoke run writes every output with Weibull fits."""

import json
import math

import numpy as np
import pytest
from PIL import Image

from tidem import cli
from tidem.breakage import WeibullStrength, crushing_force
from tidem.cases import load_case
from tidem.lab.particle_crushing import closing_speed, size_exponent

NAME = "crushing_frm_3d"


def run(argv, capsys):
    code = cli.main(argv)
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_case_is_listed_and_validates(capsys):
    code, stdout, _ = run(["cases"], capsys)
    assert code == 0 and f"{NAME}: {NAME} (3D particle_crushing test, 200 spheres per size" in stdout
    code, stdout, _ = run(["validate", NAME, "--smoke"], capsys)
    assert code == 0 and "30 spheres per size at d = 10, 20 mm, Weibull m = 2.65" in stdout
    smoke = load_case(NAME, smoke=True)
    assert load_case(smoke) == smoke                     # case.resolved.yaml runs again as it is


@pytest.mark.parametrize("argv, fragment", [
    (["validate", NAME, "--set", "breakage.model=none"], "breakage.model: a particle_crushing test"),
    (["validate", NAME, "--set", "dim=2"], "test.type: 'particle_crushing' is only available in 3D"),
    (["validate", NAME, "--set", "test.load_step=0"], "test.load_step: 0 is out of range"),
])
def test_bad_input_is_one_line_naming_the_key(argv, fragment, capsys):
    code, stdout, stderr = run(argv, capsys)
    assert code == 2 and stdout == ""
    assert stderr.startswith("tidem: error: ") and stderr.count("\n") == 1
    assert fragment in stderr, stderr


def test_closing_speed_gives_the_load_step():
    # two contacts of stiffness kn in series: F = kn u / 2; between platens
    # q = sqrt(2) / (2 pi) F / r^2 (Bagi stress, seed 003 eq. 3-4), so one check's
    # closure u = speed dt checks raises q by 2 crushing_force(dq) / kn ... inverted
    kn, r, dt, every = 3.0e6, 0.005, 2.0e-6, 5
    v = closing_speed(0.004, 1.0e6, r, kn, dt, every)
    u = v * dt * every
    dq = math.sqrt(2.0) / (2.0 * math.pi) * (kn * u / 2.0) / r ** 2
    assert dq == pytest.approx(0.004 * 1.0e6, rel=1e-12)
    assert crushing_force(dq, r) == pytest.approx(kn * u / 2.0, rel=1e-12)


def test_size_exponent_of_the_input_law():
    # characteristic strengths of eq. 5-6 at three sizes: the slope is n_d / m exactly
    law = WeibullStrength(m=2.65, sigma0=1.0e6, d0=0.01, n_d=3.0)
    d = np.array([0.01, 0.02, 0.04])
    assert size_exponent(d, law.characteristic(d)) == pytest.approx(3.0 / 2.65, rel=1e-12)


@pytest.mark.slow
def test_smoke_run_writes_every_output(tmp_path, capsys):
    code, stdout, _ = run(["run", NAME, "--smoke", "--out", str(tmp_path)], capsys)
    assert code == 0 and f"done: {NAME}: particle_crushing test" in stdout.splitlines()[-1]
    s = json.loads((tmp_path / "summary.json").read_text())
    assert [r["run"] for r in s["results"]] == ["d_10mm", "d_20mm"]
    for row in s["results"]:
        # every sphere broke once; the fit is a Weibull modulus near the input (30 per
        # size and a 2 % load step: within 35 %; the full case checks 15 %)
        assert row["broken"] == row["specimens"] == 30
        assert row["m"] == pytest.approx(2.65, rel=0.35)
        # the platens' crushing load, as a q, is the stress check's q within a load step
        # (loads sampled every 20 steps, four checks: up to four load steps below)
        assert row["q_platen_over_q"] == pytest.approx(1.0, abs=4 * 0.02)
    assert s["size_exponent"] == pytest.approx(3.0 / 2.65, rel=0.5)
    assert s["breakage"]["events"] == 60
    rows = (tmp_path / "results.csv").read_text().splitlines()
    assert rows[0] == "specimen,diameter,q,strength,step,crushing_load,crushed" and len(rows) == 61
    for name in ("survival.png", "force_displacement.png"):
        with Image.open(tmp_path / name) as image:
            assert image.format == "PNG" and (np.asarray(image.convert("L")) < 128).mean() > 0.005
