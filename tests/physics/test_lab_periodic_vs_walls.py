"""A periodic-cell biaxial test and the walled one of the same sample agree on
the peak friction angle (tidem.lab.periodic.compare_with_walls).

Samples: 400 disks, r uniform in 0.8-1.2 mm (the biaxial_2d case's grading), in a
box twice as high as wide (2.8 cm x 5.7 cm, about 14 x 28 mean diameters);
linear contacts kn = ks = 5e7 N/m per metre (kn / (sigma3 d) = 250), mu = 0.5,
no dashpots, local damping 0.7.  Each random cloud (one seed, one box) is
grown frictionless to porosity 0.2 once between four frictionless lines and
once in a periodic cell of the box's size, both are consolidated to
sigma3 = 100 kPa (frictionless, then with mu = 0.5: the dense recipe), and both
are sheared along y at the strain rate of an inertial number of 1e-3 until 2 %
of axial strain past the peak.

Why they should agree: the peak friction angle is a property of the material
state (porosity, coordination, fabric) and of the contact law; the walls add a
boundary layer about one diameter thick, looser than the bulk (the walled sample
has the larger porosity and the smaller coordination number: measured 0.187 /
3.51 against 0.158 / 4.05 in the cell for seed 1), and frictionless walls carry
no shear.  That layer holds a fraction ~ 3 d / width of the disks, some 20 %
here; the periodic cell has none.  Not shown yet: that the agreement holds at
larger sizes.  At 1600 disks (scripts/periodic_vs_walls.py, seed 1) the walled
peak is 29.9 deg against the cell's 26.7 (+3.1): the walled peak grows with the
size while the cell's stays at 26.7-27.9 deg (rigid side lines, which cannot
bulge, are a suspect).  A
sample this small also scatters (the walled peaks of seeds 1 and 2: 26.4 and
28.0 degrees), so the test compares the mean over two clouds.  Measured
differences: -1.50 and +0.18 degrees, mean -0.66.  Expected (issue 3):
|mean of phi_walls - phi_periodic| < 2 degrees; each sample within 3.  Both
servos hold sigma3 (reported): the cell's with the quicker settings of
compare_with_walls, since at I = 1e-3 the default one lags by tens of percent.

Run with -s to see the measured values; scripts/periodic_vs_walls.py runs it at a
larger size.
"""
import pytest

from physics_helpers import report

# minutes of compute: run with `python -m pytest -m slow` (kept out of CI's time budget)
pytestmark = pytest.mark.slow

N_DISKS = 400
SIGMA3 = 100e3
MATERIAL = {"name": "sand", "density": 2650.0, "kn": 5e7, "ks": 5e7, "friction": 0.5}
POROSITY = 0.2
SEEDS = (1, 2)


def test_periodic_and_walled_peak_friction_agree():
    from tidem.generate import Uniform, expected_count
    from tidem.lab.periodic import compare_with_walls

    psd = Uniform(0.8e-3, 1.2e-3)
    width = (N_DISKS / expected_count(psd, 1.0, POROSITY, dim=2) / 2.0) ** 0.5
    size = (width, 2.0 * width)                 # height = 2 x width
    differences = []
    for seed in SEEDS:
        out = compare_with_walls(psd, size, POROSITY, seed=seed, material=MATERIAL, sigma3=SIGMA3,
                                 inertial_number=1e-3, max_strain=0.1, post_peak_strain=0.02)
        wl, pc = out["walls"], out["periodic"]
        for tag, r in (("walls", wl), ("periodic", pc)):
            report(f"periodic vs walls seed {seed}: {tag}", n=r["n"], porosity=r["porosity"],
                   CN=r["CN"], phi_peak=r["phi_peak_deg"], eps1_at_peak=r["eps1_at_peak"],
                   steps=r["steps"], sigma3_dev_mean=r["sigma3_deviation_mean"],
                   sigma3_dev_max=r["sigma3_deviation_max"])
        report(f"periodic vs walls seed {seed}", difference_deg=out["difference_deg"])
        assert pc["converged"]
        assert wl["n"] == pc["n"] == pytest.approx(N_DISKS, rel=0.1)
        # both reached a peak and went past it (not cut off by max_strain)
        assert 0.0 < wl["eps1_at_peak"] < 0.08 and 0.0 < pc["eps1_at_peak"] < 0.08
        assert 15.0 < pc["phi_peak_deg"] < 35.0
        assert abs(out["difference_deg"]) < 3.0          # one sample: its scatter included
        differences.append(out["difference_deg"])
    mean = sum(differences) / len(differences)
    report("periodic vs walls", mean_difference_deg=mean)
    assert abs(mean) < 2.0
