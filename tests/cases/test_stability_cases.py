"""The slope and dyke cases through the CLI: they validate, bad input is a
one-line error naming the key, a weak 66 deg slope loaded from a material file
is declared unstable (seed 004 §3.3's steepest face) with every output written,
and the dyke smoke run shakes at all three frequencies with the imposed base
amplitude A / (2 pi f)^2."""

import json
import math

import pytest
from PIL import Image

from tidem import cli
from tidem.cases import load_case
from tidem.io import read_history
from tidem.stability.criteria import HISTORY_COLUMNS


def run(argv, capsys):
    code = cli.main(argv)
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("name, kind", [("slope_2d", "slope"), ("dyke_shaking_2d", "shaking")])
def test_built_in_cases_validate(name, kind, capsys):
    assert kind in load_case(name) and kind in load_case(name, smoke=True)
    code, out, _ = run(["validate", name, "--smoke"], capsys)
    assert code == 0 and out.startswith(f"ok: {name} (2D")


@pytest.mark.parametrize("setting, where", [
    ("fill.widht=1.0", "fill.widht"),
    ("slope.angle=95", "slope.angle"),
    ("criteria.force_ratio=-1", "criteria.force_ratio"),
    ("material_file=missing.yaml", "material"),
])
def test_bad_slope_keys_are_one_line_errors(setting, where, capsys):
    code, out, err = run(["validate", "slope_2d", "--set", setting], capsys)
    assert code == 2 and err.count("\n") == 1 and where in err


def test_bad_material_file_is_a_one_line_error(tmp_path, capsys):
    (tmp_path / "m.yaml").write_text("material:\n  name: fill\n  density: 2650\n  kn: 1.0e6\n"
                                     "  friction: -0.3\n")
    code, _, err = run(["run", "slope_2d", "--smoke", "--out", str(tmp_path / "o"),
                        "--set", "material=null", "--set", f"material_file={tmp_path / 'm.yaml'}"],
                       capsys)
    assert code == 2 and err.count("\n") == 1 and "material.friction" in err


@pytest.mark.slow   # a slope case run end to end: about a minute
def test_weak_steep_slope_from_a_material_file_is_unstable(tmp_path, capsys):
    # a weak material (contact friction 0.3, no rolling resistance: phi well below
    # 66 deg) as tidem calibrate writes it
    material = tmp_path / "material.yaml"
    material.write_text("material:\n  name: fill\n  density: 2650\n  kn: 1.0e6\n  ks: 1.0e6\n"
                        "  friction: 0.3\n  damping_ratio: 0.3\n  contact: linear\n"
                        "conditions: {case: a test material}\n")
    out = tmp_path / "out"
    code, text, err = run(["run", "slope_2d", "--smoke", "--out", str(out), "--set", "material=null",
                           "--set", f"material_file={material}", "--set", "slope.angle=66",
                           "--set", "fill.width=0.6", "--set", "fill.height=0.3",
                           "--set", "slope.height=0.27", "--set", "judge.max_steps=6000"], capsys)
    assert code == 0, err
    s = json.loads((out / "summary.json").read_text())
    print(f"[verify] weak 66 deg slope: {s['verdict']}, displaced ratio {s['displaced_ratio']:.3f}")
    assert s["verdict"] in ("unstable", "failed") and "verdict" in text
    assert s["material"]["file"]["path"] == str(material)
    assert s["material"]["file"]["source"] == "a test material"
    assert s["material"]["used"]["friction"] == 0.3 and s["material"]["contact"] == "linear"
    for key in ("shallow_ratio", "number_ratio", "mass_ratio", "unbalance_ratio",
                "momentum_ratio", "energy_ratio"):
        assert s["criteria"][key] is not None
    h = read_history(out / "history.csv")
    assert list(h) == list(HISTORY_COLUMNS) and len(h["step"]) >= 2
    for png in ("fill_unbalanced.png", "displacement.png", "momentum_ratio.png"):
        assert png in s["pictures"] and Image.open(out / png).size[0] > 100


@pytest.mark.slow   # about a minute on two free cores (the 0.3 Hz cycle is 17,000 steps)
def test_dyke_smoke_shakes_at_three_frequencies(tmp_path, capsys):
    out = tmp_path / "dyke"
    code, text, err = run(["run", "dyke_shaking_2d", "--smoke", "--out", str(out)], capsys)
    assert code == 0, err
    s = json.loads((out / "summary.json").read_text())
    assert [r["frequency"] for r in s["runs"]] == [3.0, 1.0, 0.3]
    for r in s["runs"]:
        # seed 004 §4: the base moves by A / (2 pi f)^2 (0.55 cm, 5 cm, 55 cm at full PGA 0.2 g)
        closed = 0.2 * 9.81 / (2 * math.pi * r["frequency"]) ** 2
        assert r["base_check"]["base_range_half"] == pytest.approx(closed, rel=0.01)
        # back where it started (to the signal's value at the last whole step)
        assert abs(r["base_check"]["base_final"]) < 1e-6 * closed
        assert set(r["peaks"]) == {"crest", "mid_slope", "toe", "base"}
        # the base's chunk-mean velocities change by A h cos(w t) per chunk: its peak
        # acceleration is the PGA, within (w h)^2 / 12 = 3e-4 at 1/100 of a period
        assert r["peaks"]["base"]["a_max"] == pytest.approx(0.2 * 9.81, rel=1e-3)
        assert (out / r["label"] / "monitors.csv").is_file()
        assert r["newmark_permanent"] is not None
    for png in ("max_acceleration.png", "max_displacement.png", "acceleration_profile.png"):
        assert (out / png).is_file()
    assert s["lateral_boundaries"].startswith("free field")
    # monitors are groups (centre-of-mass motion), not single disks
    assert all(m["particles"] >= 20 for m in s["monitors"].values())
