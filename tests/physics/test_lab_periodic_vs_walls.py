"""A periodic-cell biaxial test and the walled one of the same sample
(tidem.lab.periodic.compare_with_walls): peak friction angles, servos, stresses.

Samples: 400 disks, r uniform in 0.8-1.2 mm (the biaxial_2d case's grading), in a
box twice as high as wide (2.8 cm x 5.7 cm, about 14 x 28 mean diameters);
linear contacts kn = ks = 5e7 N/m per metre (kn / (sigma3 d) = 250), mu = 0.5,
no dashpots, local damping 0.7.  Each random cloud (one seed, one box) is
grown frictionless to porosity 0.2 once between four frictionless lines and
once in a periodic cell of the box's size; both are consolidated to
sigma3 = 100 kPa (frictionless, then with mu = 0.5: the dense recipe) until in
equilibrium (unbalanced force ratio below 1 %), and both are sheared along y at
the strain rate of an inertial number of 2.5e-4 until 2 % of axial strain past
the peak.  The walled test damps the velocity relative to its walls' affine
field, as the cell damps relative to its own (tidem.lab.biaxial); the cell's
shear stress is servoed to zero, as the frictionless walls hold the walled
sample's (free_shear).

Expected (issue 3):
* the servos hold sigma3 within 0.5 % while shearing (seed 003 §2.3): the
  walls' at every check (50 steps), the cell's at every servo update (5
  steps);
* the walls' stresses and the Love-Weber stress of the walled sample agree
  within 2 % up to the peak (static equilibrium: the average stress of the
  particles, wall contacts included, over the walls' box is the stress their
  boundary applies), at the history rows with I < 1e-3;
* the walled and the periodic peak friction angles agree within 2 degrees, on
  the mean over the seeds.  Not seed by seed: at 400 disks each test's peak
  scatters from seed to seed by a standard deviation of 1.3-1.5 deg, and the
  two tests of one cloud are not correlated, so the difference of one seed has
  a standard deviation of about 2 deg (measured over seeds 1-6 by
  scripts/periodic_vs_walls.py, docs/lab/periodic.md "Scatter"): one seed
  cannot decide 2 degrees, the mean of four decides it to a standard error of
  about 1 deg.

Measured (seeds 1-4): sigma3 within 0.31 % (walls) and 0.23 % (cell) at
every check; walls against Love-Weber up to the peak 0.28 / 1.04 / 0.26 /
1.60 %; peak friction angle walls - cell -3.16, -0.80, -0.79, +1.65 deg, mean
-0.78 deg (standard error 0.98; over seeds 1-6 -1.52, standard error 0.79).

Run with -s to see the measured values; scripts/periodic_vs_walls.py runs it at a
larger size.
"""
import numpy as np
import pytest

from physics_helpers import report

# minutes of compute: run with `python -m pytest -m slow` (kept out of CI's time budget)
pytestmark = pytest.mark.slow

N_DISKS = 400
SIGMA3 = 100e3
MATERIAL = {"name": "sand", "density": 2650.0, "kn": 5e7, "ks": 5e7, "friction": 0.5}
POROSITY = 0.2
# four realisations: the difference of one has a standard deviation of ~2 deg
SEEDS = (1, 2, 3, 4)
# well inside the quasi-static regime (I < 1e-3): at I = 1e-3 the walled sample's
# inertia alone put its walls 4.5 % off the Love-Weber stress at single history
# rows (seed 1, rows every 250 steps), 1.2 % at 2.5e-4 (docs/lab/periodic.md)
INERTIAL_NUMBER = 2.5e-4


@pytest.fixture(scope="module")
def runs():
    from tidem.generate import Uniform, expected_count
    from tidem.lab.periodic import compare_with_walls

    psd = Uniform(0.8e-3, 1.2e-3)
    width = (N_DISKS / expected_count(psd, 1.0, POROSITY, dim=2) / 2.0) ** 0.5
    size = (width, 2.0 * width)                 # height = 2 x width
    out = {}
    for seed in SEEDS:
        r = compare_with_walls(psd, size, POROSITY, seed=seed, material=MATERIAL, sigma3=SIGMA3,
                               inertial_number=INERTIAL_NUMBER, max_strain=0.1,
                               post_peak_strain=0.02)
        for tag in ("walls", "periodic"):
            m = r[tag]
            extra = {"cell_shear_max": m["cell_shear_max"]} if tag == "periodic" else {}
            report(f"periodic vs walls seed {seed}: {tag}", n=m["n"], porosity=m["porosity"],
                   CN=m["CN"], phi_peak=m["phi_peak_deg"], eps1_at_peak=m["eps1_at_peak"],
                   phi_peak_window=m["phi_peak_window_deg"], steps=m["steps"],
                   sigma3_dev_mean=m["sigma3_deviation_mean"],
                   sigma3_dev_max=m["sigma3_deviation_max"], **extra)
        report(f"periodic vs walls seed {seed}", difference_deg=r["difference_deg"],
               difference_window_deg=r["difference_window_deg"],
               love_weber_error_to_peak=r["walls"]["love_weber_error_max_to_peak"])
        out[seed] = r
    return out


def test_both_reach_a_peak(runs):
    for r in runs.values():
        wl, pc = r["walls"], r["periodic"]
        assert pc["converged"]
        assert wl["n"] == pc["n"] == pytest.approx(N_DISKS, rel=0.1)
        # both reached a peak and went past it (not cut off by max_strain)
        assert 0.0 < wl["eps1_at_peak"] < 0.08 and 0.0 < pc["eps1_at_peak"] < 0.08
        assert 15.0 < wl["phi_peak_deg"] < 35.0 and 15.0 < pc["phi_peak_deg"] < 35.0


def test_servos_hold_sigma3(runs):
    for r in runs.values():
        wl, pc = r["walls"], r["periodic"]
        assert wl["sigma3_deviation_mean"] < 0.005 and wl["sigma3_deviation_max"] < 0.005
        assert pc["sigma3_deviation_mean"] < 0.005 and pc["sigma3_deviation_max"] < 0.005


def test_walled_wall_stresses_match_love_weber_within_2_percent(runs):
    for r in runs.values():
        assert r["walls"]["love_weber_error_max_to_peak"] < 0.02


def test_periodic_and_walled_peak_friction_agree(runs):
    differences = np.array([r["difference_deg"] for r in runs.values()])
    mean = float(differences.mean())
    se = float(differences.std(ddof=1) / np.sqrt(len(differences)))
    report("periodic vs walls", mean_difference_deg=mean, sd_deg=float(differences.std(ddof=1)),
           standard_error_deg=se)
    # issue 3: within 2 degrees, on the mean over the realisations (module doc).  The
    # seeds fix the draw (one thread: the same numbers each run); a change that moves
    # round-off redraws the four samples, and with a standard error of ~1 deg a mean
    # just past 2 deg needs more seeds (scripts/periodic_vs_walls.py) before it is a bug
    assert abs(mean) < 2.0
