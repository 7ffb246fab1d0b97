"""The built-in crushing cases through the CLI: crushing_cluster_2d (Marsal
calibration), crushing_frm_3d (Weibull statistics of single spheres) and
biaxial_clusters_2d (a biaxial test on crushable clusters).  They are listed and
validate, their bad input gives one-line errors and the Weibull test's platens give
the load step asked for.  Their smoke runs (and triaxial_frm_3d's) are in
test_crushing_smoke_2d.py and test_crushing_smoke_3d.py."""

import math

import numpy as np
import pytest

from tidem.breakage import WeibullStrength, crushing_force
from tidem.cases import load_case
from tidem.lab.particle_crushing import closing_speed, size_exponent

from cli_helpers import run

NAME = "crushing_cluster_2d"
WEIBULL = "crushing_frm_3d"
CLUSTERS = "biaxial_clusters_2d"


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


def test_clusters_case_validates_and_names_its_grains(capsys):
    code, stdout, _ = run(["validate", CLUSTERS, "--smoke"], capsys)
    assert code == 0 and "bonded polygon clusters of 7 elements" in stdout
    case = load_case(CLUSTERS)
    g = case["specimen"]["grains"]
    assert g["type"] == "cluster" and g["bond"]["gap"] is None and case["output"]["snapshot_field"] == "broken"
