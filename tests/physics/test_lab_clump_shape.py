"""Grain shape in the lab chain: elongated clumps are stronger than disks.

Two dense 2D samples, the same in everything but the grain shape: disks, and
rigid clumps of two overlapping disks of length / width 1.8
(tidem.generate.clumps.elongated) whose equivalent radii (of the disk of a
clump's area) follow the disks' PSD.  Same contact law and material (linear,
mu = 0.5), same placement seed, both densified frictionless by contraction to
n = 0.20 (clumps cannot grow), consolidated to and sheared at the same sigma3 in
biaxial compression (tidem.lab.biaxial.Biaxial) at the same strain rate.

Expected: the clump sample's peak friction angle, sin(phi) = (s1 - s3) / (s1 + s3),
exceeds the disks' by more than MARGIN_DEG.  Source: 2D packings of elongated
grains gain shear strength with elongation, by interlocking and by the
frustrated rotation of non-round grains (Azema & Radjai 2010, Phys. Rev. E 81,
051304, rounded-cap rectangles; Nouguier-Lehon, Cambou & Vincens 2003, Int. J.
Numer. Anal. Meth. Geomech. 27, elongated polygons in biaxial compression).
Measured here (386 grains): 22.8 deg for disks, 37.2 deg for the clumps
(rng seed 1, the test's); 27.8 and 41.9 deg with seed 2: a gain of 14 deg both
times, while the absolute peaks of one shape move by 5 deg from seed to seed
(2D samples of a few hundred grains; tests/physics/test_lab_contrasts.py saw up
to 8 deg over four seeds of disks), so the margin is 5 deg.

Also checked on the clump sample: the servo holds sigma3 (mean deviation to the
peak under 1 %), and the Love-Weber stress of rigid grains (branch vectors
between clump centres, tidem.lab.measures.grain_contacts) agrees with the wall
stresses within 3 % in the quasi-static rows.

Run with -s to see the measured values.
"""
import numpy as np
import pytest

from physics_helpers import report

# minutes of compute: run with `python -m pytest -m slow` (kept out of CI's time budget)
pytestmark = pytest.mark.slow

RADII = (1.0e-3, 1.5e-3)       # m: uniform (equivalent) radii
BOX = (0.04, 0.06)             # m: 386 grains at n = 0.20
POROSITY = 0.20                # densified to this frictionless
SIGMA3 = 1.0e5                 # Pa
RATE = 1.0                     # 1/s: inertial number I <= 1e-3 (seed 003 §2.3)
ASPECT_RATIO = 1.8
PEBBLES = 2
MARGIN_DEG = 5.0
MATERIAL = {"name": "sand", "density": 2650.0, "kn": 1.0e7, "friction": 0.5}


def _shear(shape: str) -> dict:
    from tidem.calibrate.fits import friction_angles
    from tidem.generate import Uniform, elongated, prep
    from tidem.lab import Biaxial

    rng = np.random.default_rng(1)
    if shape == "disks":
        s = prep.random_box_sample(Uniform(*RADII), (0.0, 0.0), BOX, POROSITY, rng, MATERIAL,
                                   method="contraction")
    else:
        s = prep.random_box_clump_sample(elongated(ASPECT_RATIO, PEBBLES, dim=2), Uniform(*RADII),
                                         (0.0, 0.0), BOX, POROSITY, rng, MATERIAL)
    rep = prep.prepare(s, SIGMA3, porosity=POROSITY, method="contraction", recipe="dense")
    test = Biaxial(s, sigma3=SIGMA3, strain_rate=RATE, max_strain=0.08, post_peak_strain=0.01,
                   consolidate=False, ramp_steps=500)
    h = test.run()
    fit = friction_angles(h["sigma1"], h["sigma3"])
    peak = int(fit.params["peak_index"])
    summary = test.summary()
    out = {"phi": fit.params["phi_peak_deg"], "eps1_peak": float(h["eps1"][peak]),
           "I_max": float(h["I"].max()),
           "n_particles": s.world.n, "n_clumps": s.world.n_clumps,
           "densified": rep["densified_porosity"], "porosity": rep["porosity"], "CN": rep["CN"],
           "servo": summary["sigma3_deviation_mean_to_peak"],
           "lw_error": summary["love_weber_error_max_to_peak"],
           "quasi_static_rows": summary["quasi_static_rows"]}
    s.world.destroy()
    return out


@pytest.fixture(scope="module")
def runs():
    return {shape: _shear(shape) for shape in ("disks", "clumps")}


def test_elongated_clumps_reach_a_higher_peak_friction_angle(runs):
    for shape, r in runs.items():
        report(f"lab shape {shape}", n_particles=r["n_particles"], n_clumps=r["n_clumps"],
               phi_peak=r["phi"], eps1_at_peak=r["eps1_peak"], porosity=r["porosity"], CN=r["CN"],
               I_max=r["I_max"], sigma3_dev=r["servo"], lw_error=r["lw_error"])
        assert r["densified"] == pytest.approx(POROSITY, abs=1e-9)
    assert runs["clumps"]["n_clumps"] == runs["clumps"]["n_particles"] // PEBBLES > 300
    gain = runs["clumps"]["phi"] - runs["disks"]["phi"]
    report("lab shape gain", phi_disks=runs["disks"]["phi"], phi_clumps=runs["clumps"]["phi"],
           gain=gain, margin=MARGIN_DEG)
    assert gain > MARGIN_DEG


def test_clump_sample_servo_and_love_weber(runs):
    r = runs["clumps"]
    assert r["servo"] < 0.01
    assert r["quasi_static_rows"] > 10
    assert r["lw_error"] < 0.03
