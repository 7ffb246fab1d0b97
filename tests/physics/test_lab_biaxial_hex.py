"""Anchor: biaxial compression of a regular hexagonal array of equal disks.

Expected peak (Rowe 1962, stress-dilatancy of a regular assembly):
    sigma1 / sigma3 = tan(60 deg + phi_mu) * tan(60 deg),   tan(phi_mu) = mu
    mu = 0.2: 5.1200      mu = 0.5: 28.856

Orientation the formula assumes (derived here): the close-packed rows are
PARALLEL TO THE PLATENS (perpendicular to sigma1), so every disk has two in-row
contacts normal to sigma1 and four at +-60 deg from the platens (30 deg from the
sigma1 axis).  tidem.generate.packing.hex_lattice_2d lays its rows along x and the
platens are the y walls, so this is the test's set-up.  Derivation: per disk the
cell is 2r x sqrt(3) r; at failure the in-row contacts open (the rows spread) and
the upper disk slides down between the two below it, with T = mu N at the 60 deg
contact.  The force on the upper disk is N (cos 60 - mu sin 60, sin 60 + mu cos 60),
so f_y / f_x = tan(60 + phi_mu).  The Love-Weber sums over the cell (branch 2r at
60 and 120 deg) give sigma1 = 2 f_y sqrt(3) r / A and sigma3 = 2 f_x r / A, hence
sigma1 / sigma3 = sqrt(3) f_y / f_x = tan 60 tan(60 + phi_mu).  With the rows
parallel to the lateral walls the contacts along sigma1 never open and this
mechanism does not exist.

The mechanism is free of rotation (mirror symmetry of every disk), and so is
Rowe's analysis; the disks' rotation is held here.  Free disks can fail at a lower
ratio once the in-row contacts open: the four-contact network left then has
loops of four disks, which can roll as gears (measured with free rotation:
5.07 for mu = 0.2, 14.6 instead of 28.9 for mu = 0.5).

Also checked, during shearing (seed 001 eq. 9-14 servo on the lateral walls,
with the feed-forward of tidem.lab.servo): sigma3 held within 0.5 % at every
check (every 50 steps) of the shear, through the onset of failure and past the
peak, as seed 003 §2.3 holds its confining pressure; mean and max printed.  The
plain proportional law lags by u / G while the wall moves at u (eq. 9), which at
the onset of failure, where the lateral walls speed up, is 1.2 % here (measured:
mean 0.47 % / max 1.25 % for mu = 0.2, 0.26 % / 1.2 % for mu = 0.5); the
feed-forward moves the wall at its recent speed, so only the change of speed lags.
The wall stresses (seed 001 eq. 4-5) and the Love-Weber stress of the particles
agree within 2 % whenever the inertial number (seed 003) is below 1e-3.

Run with -s to see the measured values.
"""
import math

import numpy as np
import pytest

from physics_helpers import report

NX, NY, R = 10, 12, 1.0e-3        # 120 disks of 1 mm
KN = 1.0e8                        # N/m, kn = ks; sigma1 / kn << 1e-3 keeps the angles
SIGMA3 = 1.0e3                    # Pa
RATE = 0.005                      # 1/s: I ~ 1e-5, and the servo lags little
MUS = (0.2, 0.5)


def rowe(mu: float) -> float:
    return math.tan(math.radians(60.0) + math.atan(mu)) * math.tan(math.radians(60.0))


@pytest.fixture(scope="module")
def hex_runs(tmp_path_factory):
    from tidem.generate import hex_lattice_2d, prep
    from tidem.lab import Biaxial

    pk = hex_lattice_2d(NX, NY, R)
    width = 2 * R * NX + R
    height = 2 * R + math.sqrt(3) * R * (NY - 1)
    material = {"name": "grain", "density": 2650.0, "kn": KN, "ks": KN, "friction": MUS[0]}
    sample = prep.box_sample(pk.positions, pk.radii, (0.0, 0.0), (width, height), material)
    w = sample.world
    w.set_flags(np.arange(w.n), no_rotation=True)
    consolidation = prep.consolidate(sample, SIGMA3)
    saved = sample.save()

    # the servo's force sum is order-free (int64 fixed point): the same run twice
    # from the same state gives the same bits although the servo moves the walls
    finals = []
    for _ in range(2):
        sample.restore(saved)
        w.run(steps=400)
        finals.append((w.positions, w.wall_positions()))
    runs = {"consolidation": consolidation, "repeat": finals}
    for mu in MUS:
        sample.restore(saved)
        w.set_material("grain", friction=mu)
        test = Biaxial(sample, sigma3=SIGMA3, strain_rate=RATE, max_strain=2e-3,
                       post_peak_strain=2e-5, consolidate=False, ramp_steps=2000,
                       history_every=500, check_every=50)
        out = tmp_path_factory.mktemp(f"biaxial_mu{mu}")
        history = test.run(out)
        runs[mu] = {"test": test, "history": history, "summary": test.summary(), "out": out}
    w.destroy()
    return runs


def test_consolidation_holds_sigma3(hex_runs):
    rep = hex_runs["consolidation"]
    report("biaxial hex consolidation", steps=rep["steps"], porosity=rep["porosity"],
           CN=rep["CN"], deviation=rep["deviation"])
    assert rep["deviation"] < 0.005
    assert all(abs(s / SIGMA3 - 1) < 0.005 for s in rep["wall_stress"].values())


def test_servo_run_is_deterministic(hex_runs):
    (x1, p1), (x2, p2) = hex_runs["repeat"]
    assert np.array_equal(x1, x2) and np.array_equal(p1, p2)


@pytest.mark.parametrize("mu", MUS)
def test_peak_stress_ratio_is_rowes(hex_runs, mu):
    s = hex_runs[mu]["summary"]
    expected = rowe(mu)
    report(f"biaxial hex mu={mu}", peak=s["peak_stress_ratio"], rowe=expected,
           rel_err=s["peak_stress_ratio"] / expected - 1, eps1_at_peak=s["eps1_at_peak"])
    assert abs(s["peak_stress_ratio"] / expected - 1) < 0.03


@pytest.mark.parametrize("mu", MUS)
def test_servo_holds_sigma3_while_shearing(hex_runs, mu):
    # seed 003 §2.3: confining pressure held within 0.5 %; here at every check of the
    # shear, the failure onset and the 2e-5 of strain past the peak included
    run = hex_runs[mu]
    s = run["summary"]
    checks = np.array(run["test"].state["checks"])          # step, eps1, ratio, sigma3
    dev = np.abs(checks[:, 3] / SIGMA3 - 1)
    report(f"biaxial hex servo mu={mu}", mean=s["sigma3_deviation_mean"], max=s["sigma3_deviation_max"],
           mean_to_peak=s["sigma3_deviation_mean_to_peak"], max_to_peak=s["sigma3_deviation_max_to_peak"],
           checks=len(dev), checks_past_peak=int(len(dev) - 1 - np.argmax(checks[:, 2])))
    assert s["sigma3_deviation_max"] == pytest.approx(dev.max())
    assert dev.mean() < 0.005
    assert dev.max() < 0.005
    assert len(dev) - 1 > np.argmax(checks[:, 2])          # the run went past the peak


@pytest.mark.parametrize("mu", MUS)
def test_love_weber_matches_wall_stresses(hex_runs, mu):
    h = hex_runs[mu]["history"]
    quasi_static = h["I"] < 1e-3
    assert quasi_static.sum() >= 10
    err1 = np.abs(h["lw_sigma1"] / h["sigma1"] - 1)[quasi_static]
    err3 = np.abs(h["lw_sigma3"] / h["sigma3"] - 1)[quasi_static]
    report(f"biaxial hex Love-Weber mu={mu}", max_err_sigma1=err1.max(), max_err_sigma3=err3.max(),
           rows=int(quasi_static.sum()), I_max=float(h["I"].max()))
    assert err1.max() < 0.02 and err3.max() < 0.02


def test_outputs(hex_runs):
    import json

    from tidem.io import read_history

    out = hex_runs[MUS[0]]["out"]
    h = read_history(out / "history.csv")
    for col in ("eps1", "eps_v", "sigma1", "sigma3", "q", "stress_ratio", "CN", "porosity", "I"):
        assert col in h
    assert len(list((out / "snapshots").glob("*.png"))) >= 1
    info = json.loads((out / "summary.json").read_text())
    assert info["phases"][0]["name"] == "shear"
    assert info["peak_stress_ratio"] == pytest.approx(hex_runs[MUS[0]]["summary"]["peak_stress_ratio"])
