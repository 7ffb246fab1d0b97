"""A periodic-cell biaxial test and the walled one of the same sample agree on
the peak friction angle (tidem.lab.periodic.compare_with_walls).

Sample: 400 disks, r uniform in 0.8-1.2 mm (the biaxial_2d case's grading), in a
box twice as high as wide (2.8 cm x 5.7 cm, about 14 x 28 mean diameters);
linear contacts kn = ks = 5e7 N/m per metre (kn / (sigma3 d) = 250), mu = 0.5,
no dashpots, local damping 0.7.  One random cloud (the same seed and box) is
grown frictionless to porosity 0.2 once between four frictionless lines and
once in a periodic cell of the box's size, both are consolidated to
sigma3 = 100 kPa (frictionless, then with mu = 0.5: the dense recipe), and both
are sheared along y at the strain rate of an inertial number of 1e-3 until 2 %
of axial strain past the peak.

Why they should agree: the peak friction angle is a property of the material
state (porosity, coordination, fabric) and of the contact law; the walls add a
boundary layer about one diameter thick, looser than the bulk (the walled sample
has the larger porosity and the smaller coordination number), and frictionless
walls carry no shear.  That layer holds a fraction ~ 2 d / (width) of the
particles, 15 % here, so the difference shrinks with the size; the periodic cell
has none.  Expected (issue 3): |phi_walls - phi_periodic| < 2 degrees.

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


def test_periodic_and_walled_peak_friction_agree():
    from tidem.generate import Uniform, expected_count
    from tidem.lab.periodic import compare_with_walls

    psd = Uniform(0.8e-3, 1.2e-3)
    width = (N_DISKS / expected_count(psd, 1.0, POROSITY, dim=2) / 2.0) ** 0.5
    size = (width, 2.0 * width)                 # height = 2 x width
    out = compare_with_walls(psd, size, POROSITY, seed=1, material=MATERIAL, sigma3=SIGMA3,
                             inertial_number=1e-3, max_strain=0.1, post_peak_strain=0.02)
    wl, pc = out["walls"], out["periodic"]
    for tag, r in (("walls", wl), ("periodic", pc)):
        report(f"periodic vs walls: {tag}", n=r["n"], porosity=r["porosity"], CN=r["CN"],
               phi_peak=r["phi_peak_deg"], eps1_at_peak=r["eps1_at_peak"], steps=r["steps"])
    report("periodic vs walls", difference_deg=out["difference_deg"],
           servo_dev_mean=wl["sigma3_deviation_mean"], servo_dev_max=wl["sigma3_deviation_max"])
    assert pc["converged"]
    assert wl["n"] == pc["n"] == pytest.approx(N_DISKS, rel=0.1)
    # both reached a peak and went past it (not cut off by max_strain)
    assert 0.0 < wl["eps1_at_peak"] < 0.08 and 0.0 < pc["eps1_at_peak"] < 0.08
    assert 15.0 < pc["phi_peak_deg"] < 35.0
    assert abs(out["difference_deg"]) < 2.0
