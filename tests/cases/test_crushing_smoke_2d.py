"""Smoke runs of the 2D crushing cases through the CLI (``tidem run NAME --smoke``):
crushing_cluster_2d (Marsal calibration of bonded clusters) and biaxial_clusters_2d
(a biaxial test on crushable clusters).  Each builds one World (about 10 s of
compilation) and runs in well under a minute on one core; the physics of both
routes is checked at full size in tests/physics (test_marsal_calibration.py)
and in docs/breakage/clusters.md."""

import json

import numpy as np
import pytest
import yaml

from tidem.breakage import marsal
from tidem.cases import load_case
from tidem.io import read_history

from cli_helpers import has_ink, run

NAME = "crushing_cluster_2d"
CLUSTERS = "biaxial_clusters_2d"


def test_crushing_smoke_run_writes_every_output(tmp_path, capsys):
    # Checks: the three stone sizes crush (a load drop of 30 %) and break into
    # fragments, the calibration takes one or two rounds and writes the bond law it
    # found (calibrated_material.yaml = the summary's), the summary's fit is that of
    # its loads (P = eta d^lambda, seed 004 eq. 1), and every file and figure is there.
    code, stdout, _ = run(["run", NAME, "--smoke", "--out", str(tmp_path)], capsys)
    # (the first run of a process also prints the backend's banner)
    assert code == 0 and stdout.splitlines()[-1].startswith(f"done: {NAME}: crushing test, 36 particles")
    s = json.loads((tmp_path / "summary.json").read_text())
    assert [r["run"] for r in s["results"]] == ["d_25mm", "d_50mm", "d_100mm"]
    assert all(r["crushed"] == 1 and r["crushing_load"] > 0 for r in s["results"])
    # bonds broke: at least one stone split into fragments (B_g of seed 004 Fig. 2)
    assert max(r["B_g"] for r in s["results"]) > 0
    # two rounds of calibration at most, then the run with the law found
    assert 1 <= len(s["marsal"]["rounds"]) <= 2 and s["rounds"] == len(s["marsal"]["rounds"]) + 1
    material, law = marsal.read_material(tmp_path / "calibrated_material.yaml")
    assert material["name"] == "rock" and law.as_dict() == s["bond"]
    loads = [r["crushing_load"] for r in s["results"]]
    fit = marsal.fit_marsal([r["size"] for r in s["results"]], loads)
    assert fit.exponent == pytest.approx(s["fit"]["exponent"])
    # within the smoke's tolerances of the target lambda = 1.3 (test.marsal.tol_exponent)
    assert abs(s["fit"]["exponent"] - 1.3) <= 0.1
    with open(tmp_path / "crushing" / "results.csv") as fh:
        rows = fh.read().splitlines()
    assert rows[0].startswith("specimen,size,height,station,crushing_load") and len(rows) == 4
    for name in ("force_displacement.png", "marsal.png", "fragments.png"):
        assert has_ink(tmp_path / name, 128, 0.005), name
    resolved = yaml.safe_load((tmp_path / "case.resolved.yaml").read_text())
    assert load_case(resolved) == resolved


def test_clusters_smoke_run_keeps_the_breakage_bookkeeping(tmp_path, capsys):
    # Checks, at 100 and 400 kPa: clusters break (B_g > 0), B_g, broken bonds and
    # fragments only grow through the shear, the summary's B_g is the history's last,
    # the fragments' grading after is finer than before, the snapshots are drawn, and
    # the higher pressure breaks at least as many clusters (seed 004 §2.1's trend).
    code, stdout, _ = run(["run", CLUSTERS, "--smoke", "--out", str(tmp_path)], capsys)
    assert code == 0 and f"done: {CLUSTERS}: biaxial test" in stdout.splitlines()[-1]
    s = json.loads((tmp_path / "summary.json").read_text())
    assert [r["run"] for r in s["results"]] == ["sigma3_100kPa", "sigma3_400kPa"]
    bg = []
    for run_, row in zip(s["runs"], s["results"]):
        h = read_history(tmp_path / run_["folder"] / "history.csv")
        shear = h["phase"] == h["phase"].max()
        assert h["eps1"][shear][-1] == pytest.approx(0.02, rel=0.05)      # the smoke's strain
        # bonds only break: B_g, broken bonds and fragments never fall through the shear
        for key in ("B_g", "broken_bonds", "fragments"):
            assert np.all(np.diff(h[key][shear]) >= 0), key
        b = run_["summary"]["breakage"]
        assert b["B_g"] == row["B_g"] == pytest.approx(h["B_g"][-1])
        assert 0 < b["broken_clusters"] <= b["clusters"] and b["fragments"] > b["clusters"]
        assert 0 < b["broken_bonds"] == h["broken_bonds"][-1]
        # the fragments' grading: all mass passes the largest sieve, and breakage moves
        # mass to finer sizes: the curve after is above the one before on the whole; at a
        # sieve it may fall by about one cluster's mass (a fragment's circumscribed
        # diameter is about its own centroid, which moves when it loses an element)
        psd = b["psd"]
        before, after = np.asarray(psd["before"]), np.asarray(psd["after"])
        assert before[-1] == pytest.approx(1.0) and after[-1] == pytest.approx(1.0)
        assert np.sum(after) >= np.sum(before) and np.all(after >= before - 0.05)
        bg.append(row["B_g"])
        snaps = sorted((tmp_path / run_["folder"] / "snapshots").glob("snap_*_shear.png"))
        assert has_ink(snaps[-1], 200, 0.01)
    assert 0 < bg[0] <= bg[1]
    for name in ("q_eps1.png", "stress_ratio.png"):
        assert has_ink(tmp_path / name, 128, 0.005), name
