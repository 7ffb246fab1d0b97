"""Smoke runs of the 3D crushing cases through the CLI (``tidem run NAME --smoke``):
crushing_frm_3d (Weibull statistics of single spheres broken by fragment
replacement) and triaxial_frm_3d (a crushable triaxial, seed 003 Table 1's Weibull
modulus).  Each builds one World whose containers hold the fragments from the start
(one compilation) and runs in well under a minute on one core; the full-size checks
are tests/physics/test_frm.py (Weibull statistics, mass and momentum) and
test_frm_triaxial.py (breakage against pressure and its effect on friction)."""

import json

import numpy as np
import pytest

from tidem.breakage import apollonian
from tidem.io import read_history

from cli_helpers import has_ink, run

WEIBULL = "crushing_frm_3d"
TRIAXIAL = "triaxial_frm_3d"


def test_weibull_smoke_run_writes_every_output(tmp_path, capsys):
    # Checks: all 60 spheres break once, the survival fits give moduli near the input
    # m = 2.65 (seed 003 Table 1) and a size exponent near n_d / m = 3 / 2.65 (eq. 5-6),
    # the platens' crushing load agrees with the stress check's q, and every file is there.
    code, stdout, _ = run(["run", WEIBULL, "--smoke", "--out", str(tmp_path)], capsys)
    assert code == 0 and f"done: {WEIBULL}: particle_crushing test" in stdout.splitlines()[-1]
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
    # each breakage put the 14 fragments of the Apollonian set in its parent's place
    k = len(apollonian.fragment_set(3)[1])
    assert s["n_particles"] == 60 + 60 * (k - 1)
    rows = (tmp_path / "results.csv").read_text().splitlines()
    assert rows[0] == "specimen,diameter,q,strength,step,crushing_load,crushed" and len(rows) == 61
    for name in ("survival.png", "force_displacement.png"):
        assert has_ink(tmp_path / name, 128, 0.005), name


def test_crushable_triaxial_smoke_run_keeps_the_breakage_bookkeeping(tmp_path, capsys):
    # Checks, at 300 kPa to 1 %: spheres break (each breakage one event, adding the
    # Apollonian set's 13 more particles, the mass kept to 1e-12), Marsal's B_m
    # (seed 003 eq. 11, both signs summed: up to 2) and Hardin's B_r (up to 1) are
    # positive and in range, the size distribution
    # by mass after is finer than before at every sieve, the servo keeps sigma3 within
    # 5 % through the breakages (seed 003 §2.3), and the figures and snapshots are drawn.
    code, stdout, _ = run(["run", TRIAXIAL, "--smoke", "--out", str(tmp_path)], capsys)
    assert code == 0 and f"done: {TRIAXIAL}: triaxial test" in stdout.splitlines()[-1]
    s = json.loads((tmp_path / "summary.json").read_text())
    (row,), (run_,) = s["results"], s["runs"]
    assert row["run"] == "sigma3_300kPa"
    b = run_["summary"]["breakage"]
    assert b["breakages"] == b["events"] == row["breakages"] >= 1
    assert sum(b["by_generation"].values()) == b["breakages"]
    assert b["n_particles"] == s["n_particles"]
    # every breakage replaced one sphere by the k of the Apollonian set: no particle
    # lost, none made from nothing, and the mass kept (to round-off, seed 003 §2.2)
    k = len(apollonian.fragment_set(3)[1])
    assert b["n_particles"] == b["particles_before"] + b["breakages"] * (k - 1)
    assert b["mass_after"] == pytest.approx(b["mass_before"], rel=1e-12)
    assert 0 < row["B_m"] == b["B_m"] <= 2 and 0 < row["B_r"] == b["B_r"] <= 1
    psd = b["psd"]
    before, after = np.asarray(psd["before"]), np.asarray(psd["after"])
    assert before[-1] == pytest.approx(1.0) and after[-1] == pytest.approx(1.0)
    assert np.all(after >= before - 1e-12) and np.sum(after) > np.sum(before)
    assert row["sigma3_deviation_max"] < 0.05
    h = read_history(tmp_path / run_["folder"] / "history.csv")
    shear = h["phase"] == h["phase"].max()
    assert h["eps1"][shear][-1] == pytest.approx(0.01, rel=0.05)     # the smoke's strain
    for name in ("q_eps1.png", "stress_ratio.png"):
        assert has_ink(tmp_path / name, 128, 0.005), name
    snaps = sorted((tmp_path / run_["folder"] / "snapshots").glob("snap_*_shear.png"))
    assert has_ink(snaps[-1], 200, 0.01)
