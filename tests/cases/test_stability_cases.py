"""The slope and dyke cases through the CLI: they validate, bad input is a
one-line error naming the key, a weak 66 deg slope loaded from a material file
is declared unstable (seed 004 §3.3's steepest face) with every output written,
the dyke smoke run shakes at all three frequencies with the imposed base
amplitude A / (2 pi f)^2, and an interrupted shaking resumes from its checkpoint
to the uninterrupted run's result."""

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


# default CI: about 35 s of one core (compile included; the 0.3 Hz cycle is 8,600 steps)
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
        # back where it started, to the signal's value at the last whole step: the cycle
        # ends within dt / 2 of it, where u = (A / w^2)(1 - cos w t) is at most A dt^2 / 8
        assert abs(r["base_check"]["base_final"]) <= 0.2 * 9.81 * s["dt"] ** 2 / 8 + 1e-9 * closed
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


class _Interrupt(Exception):
    """Stands for a run killed after its first shaking checkpoint."""


@pytest.mark.slow   # three runs, each World compiling its kernels: about 80 s of one core
def test_dyke_shake_resumes_from_its_checkpoint_to_the_same_result(tmp_path):
    # A run interrupted after the first checkpoint of its shaking and resumed
    # (--resume) gives bitwise the monitors and peaks of the uninterrupted run:
    # both continue from the same engine state (the checkpoint reloaded alike).
    # Expected difference: exactly zero (the CPU step is deterministic, as
    # tests/physics/test_determinism.py checks).  A small dyke, one cycle at 3 Hz.
    from tidem.cases import run_case

    sets = ["shaking.frequencies=[3.0]", "shaking.checkpoint_every=150", "output.plots=false",
            "fill.width=1.2", "fill.height=0.3", "dyke.length=1.2", "dyke.height=0.28",
            "fill.psd.rmin=0.018", "fill.psd.rmax=0.027", "material.kn=2.0e5",
            "fill.settle_steps=300", "criteria.window_steps=250", "judge.max_steps=500",
            "judge.check_every=250"]
    kw = {"smoke": True, "overrides": sets, "arch": "cpu"}
    whole = run_case("dyke_shaking_2d", tmp_path / "whole", **kw)

    def stop_at_checkpoint(message):
        if "checkpoint at" in message:
            raise _Interrupt(message)

    with pytest.raises(_Interrupt):
        run_case("dyke_shaking_2d", tmp_path / "cut", log=stop_at_checkpoint, **kw)
    assert not (tmp_path / "cut" / "3Hz" / "monitors.csv").exists()
    resumed = run_case("dyke_shaking_2d", tmp_path / "cut", resume=True, **kw)
    assert resumed["resumed_from"]["chunk"] > 0 and whole["resumed_from"] is None
    a, b = whole["runs"][0], resumed["runs"][0]
    print(f"[verify] resumed at chunk {resumed['resumed_from']['chunk']} of the 3 Hz cycle: "
          f"crest a_max {a['peaks']['crest']['a_max']:.4f} and {b['peaks']['crest']['a_max']:.4f}")
    assert a["steps"] == b["steps"] and a["peaks"] == b["peaks"] and a["profile"] == b["profile"]
    assert (tmp_path / "whole" / "3Hz" / "monitors.csv").read_bytes() == \
        (tmp_path / "cut" / "3Hz" / "monitors.csv").read_bytes()
    # nothing to resume from is a one-line input error
    from tidem.io import CaseError
    with pytest.raises(CaseError, match="--resume"):
        run_case("dyke_shaking_2d", tmp_path / "empty", resume=True, **kw)
