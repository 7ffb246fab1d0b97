"""The built-in crushing cases through the CLI: crushing_cluster_2d (Marsal
calibration), crushing_frm_3d (Weibull statistics of single spheres) and
biaxial_clusters_2d (a biaxial test on crushable clusters).  They are listed and
validate, their bad input gives one-line errors, the Weibull test's platens give the
load step asked for, and (slow) each smoke run writes every output."""

import json
import math

import numpy as np
import pytest
import yaml
from PIL import Image

from tidem import cli
from tidem.breakage import WeibullStrength, crushing_force, marsal
from tidem.cases import load_case
from tidem.io import read_history
from tidem.lab.particle_crushing import closing_speed, size_exponent

NAME = "crushing_cluster_2d"
WEIBULL = "crushing_frm_3d"
CLUSTERS = "biaxial_clusters_2d"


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
    (["validate", WEIBULL, "--set", "breakage.model=none"], "breakage.model: a particle_crushing test"),
    (["validate", WEIBULL, "--set", "dim=2"], "test.type: 'particle_crushing' is only available in 3D"),
    (["validate", WEIBULL, "--set", "test.load_step=0"], "test.load_step: 0 is out of range"),
    (["validate", CLUSTERS, "--set", "specimen.method=expansion"], "specimen.method: clumps cannot grow"),
    (["validate", CLUSTERS, "--set", "specimen.grains.bond.modulus=-1"], "specimen.grains.bond.modulus"),
    (["validate", CLUSTERS, "--set", "specimen.grains.kind=star"], "specimen.grains.kind"),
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


def test_weibull_case_is_listed_and_validates(capsys):
    code, stdout, _ = run(["cases"], capsys)
    assert code == 0 and f"{WEIBULL}: {WEIBULL} (3D particle_crushing test, 200 spheres per size" in stdout
    code, stdout, _ = run(["validate", WEIBULL, "--smoke"], capsys)
    assert code == 0 and "30 spheres per size at d = 10, 20 mm, Weibull m = 2.65" in stdout
    smoke = load_case(WEIBULL, smoke=True)
    assert load_case(smoke) == smoke                     # case.resolved.yaml runs again as it is


def test_closing_speed_gives_the_load_step():
    # two contacts of stiffness kn in series: F = kn u / 2; between platens
    # q = sqrt(2) / (2 pi) F / r^2 (the Bagi stress, seed 003 eq. 3-4): one check's
    # closure u = speed dt check_every must raise q by load_step x strength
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
def test_weibull_smoke_run_writes_every_output(tmp_path, capsys):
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
    rows = (tmp_path / "results.csv").read_text().splitlines()
    assert rows[0] == "specimen,diameter,q,strength,step,crushing_load,crushed" and len(rows) == 61
    for name in ("survival.png", "force_displacement.png"):
        with Image.open(tmp_path / name) as image:
            assert image.format == "PNG" and (np.asarray(image.convert("L")) < 128).mean() > 0.005


def test_clusters_case_validates_and_names_its_grains(capsys):
    code, stdout, _ = run(["validate", CLUSTERS, "--smoke"], capsys)
    assert code == 0 and "bonded polygon clusters of 7 elements" in stdout
    case = load_case(CLUSTERS)
    g = case["specimen"]["grains"]
    assert g["type"] == "cluster" and g["bond"]["gap"] is None and case["output"]["snapshot_field"] == "broken"


@pytest.mark.slow
def test_clusters_smoke_run_keeps_the_breakage_bookkeeping(tmp_path, capsys):
    code, stdout, _ = run(["run", CLUSTERS, "--smoke", "--out", str(tmp_path)], capsys)
    assert code == 0 and f"done: {CLUSTERS}: biaxial test" in stdout.splitlines()[-1]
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
        with Image.open(snaps[-1]) as image:
            assert image.format == "PNG" and (np.asarray(image.convert("L")) < 200).mean() > 0.01
    # the higher pressure breaks at least as many clusters (seed 004 §2.1's trend)
    assert bg[1] >= bg[0]
