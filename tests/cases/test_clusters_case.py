"""The built-in biaxial test on crushable clusters (biaxial_clusters_2d) through the
CLI: it validates and describes its grains, bad grains give one-line errors, and
(slow) its smoke run keeps the breakage bookkeeping in the history and summary and
colours the snapshots by broken state."""

import json

import numpy as np
import pytest
from PIL import Image

from tidem import cli
from tidem.cases import load_case
from tidem.io import read_history

NAME = "biaxial_clusters_2d"


def run(argv, capsys):
    code = cli.main(argv)
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_case_validates_and_names_its_grains(capsys):
    code, stdout, _ = run(["validate", NAME, "--smoke"], capsys)
    assert code == 0 and "bonded polygon clusters of 7 elements" in stdout
    case = load_case(NAME)
    g = case["specimen"]["grains"]
    assert g["type"] == "cluster" and g["bond"]["gap"] is None and case["output"]["snapshot_field"] == "broken"


@pytest.mark.parametrize("argv, fragment", [
    (["validate", NAME, "--set", "specimen.method=expansion"], "specimen.method: clumps cannot grow"),
    (["validate", NAME, "--set", "specimen.grains.bond.modulus=-1"], "specimen.grains.bond.modulus"),
    (["validate", NAME, "--set", "specimen.grains.kind=star"], "specimen.grains.kind"),
])
def test_bad_grains_are_one_line_naming_the_key(argv, fragment, capsys):
    code, stdout, stderr = run(argv, capsys)
    assert code == 2 and stdout == ""
    assert stderr.startswith("tidem: error: ") and stderr.count("\n") == 1
    assert fragment in stderr, stderr


@pytest.mark.slow
def test_smoke_run_keeps_the_breakage_bookkeeping(tmp_path, capsys):
    code, stdout, _ = run(["run", NAME, "--smoke", "--out", str(tmp_path)], capsys)
    assert code == 0 and f"done: {NAME}: biaxial test" in stdout.splitlines()[-1]
    s = json.loads((tmp_path / "summary.json").read_text())
    bg = []
    for run_, row in zip(s["runs"], s["results"]):
        h = read_history(tmp_path / run_["folder"] / "history.csv")
        shear = h["phase"] == h["phase"].max()
        # bonds only break: B_g, broken bonds and fragments never fall through the shear
        for key in ("B_g", "broken_bonds", "fragments"):
            assert np.all(np.diff(h[key][shear]) >= 0), key
        b = run_["summary"]["breakage"]
        assert b["B_g"] == row["B_g"] == pytest.approx(h["B_g"][-1])
        assert 0 <= b["broken_clusters"] <= b["clusters"] and b["fragments"] >= b["clusters"]
        # the fragments' grading: all mass passes the largest sieve, and breakage only
        # moves mass to finer sizes (the curve after lies on or above the one before)
        psd = b["psd"]
        assert psd["before"][-1] == pytest.approx(1.0) and psd["after"][-1] == pytest.approx(1.0)
        assert np.all(np.asarray(psd["after"]) >= np.asarray(psd["before"]) - 1e-12)
        bg.append(row["B_g"])
        snaps = sorted((tmp_path / run_["folder"] / "snapshots").glob("snap_*_shear.png"))
        with Image.open(snaps[-1]) as image:
            assert image.format == "PNG" and (np.asarray(image.convert("L")) < 200).mean() > 0.01
    # the higher pressure breaks at least as many clusters (seed 004 §2.1's trend)
    assert bg[1] >= bg[0]
