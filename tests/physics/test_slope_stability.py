"""A cohesionless slope stands below its friction angle and fails above it;
strength reduction brackets a real transition.

The material: disks of radius ratio 1.5, contact friction 0.5, compacted to a
porosity of about 0.2 — the material of the biaxial_2d case, whose biaxial tests
measure phi_peak = 29-32 deg and a Mohr-Coulomb envelope of 25.5-28 deg
(docs/lab/biaxial.md).  An infinite cohesionless slope stands for beta < phi and
slides for beta > phi (FoS = tan(phi) / tan(beta)): at 15 deg (FoS about 2) the
slope stands, at 60 deg (FoS about 0.3) it fails.  One fill is built and saved;
every slope is carved from it (one compilation).

The strength-reduction test is slow (a larger fill, several trials).

Run with ``-s`` for the measured values ([verify] lines).
"""

import numpy as np
import pytest

from tidem.generate import psd_from_spec
from tidem.stability import criteria as C
from tidem.stability.slope import FillSpec, build_fill, judge, slope_profile
from tidem.stability.strength import infinite_slope_fos, strength_reduction

TH = C.Thresholds(window_steps=2000)      # a short momentum window for a small fill


@pytest.fixture(scope="module")
def fill(arch):
    spec = FillSpec(width=0.6, height=0.3, psd=psd_from_spec({"type": "uniform", "rmin": 0.012,
                                                              "rmax": 0.018}),
                    material={"name": "rock", "density": 2650.0, "kn": 1e6, "friction": 0.5,
                              "damping_ratio": 0.3},
                    porosity=0.18, settle_steps=2000, relax_steps=100, arch=arch, runout=0.3)
    f = build_fill(spec)
    f.saved = f.save()
    yield f
    f.world.destroy()


def _slope(fill, beta):
    fill.restore(fill.saved)
    fill.carve(slope_profile(0.27, beta, crest_x=0.6 - 0.27 / np.tan(np.radians(beta))),
               settle_steps=1000)
    release = fill.release()
    return judge(fill, TH, max_steps=8000, check_every=500, release=release)


@pytest.mark.slow   # builds and settles a 300-disk fill, then two carved slopes: minutes cold
def test_slope_stands_well_below_phi_and_fails_well_above(fill):
    gentle, steep = _slope(fill, 15.0), _slope(fill, 60.0)
    print(f"[verify] slope 15 deg: {gentle.verdict} (FoS tan28/tan15 = "
          f"{infinite_slope_fos(28, 15):.2f}); 60 deg: {steep.verdict} (displaced ratio "
          f"{steep.displaced_ratio:.3f}, FoS {infinite_slope_fos(28, 60):.2f})")
    assert gentle.verdict == "stable"
    assert gentle.last["shallow_ratio"] < 0.03 and gentle.displaced_ratio == 0.0
    assert steep.verdict == "failed"
    assert steep.displaced_ratio > TH.failed_mass_ratio


@pytest.mark.slow
def test_strength_reduction_brackets_a_transition(arch):
    # a 0.35 m, 20 deg slope carved from a 0.8 m x 0.4 m fill of the same material;
    # coarse steps, no bisection: the bracket's ends are a stable and a not-stable
    # trial of the same slope.  Measured with step 0.2 and two bisections: FoS in
    # [2.65, 2.7] (docs/slope.md), the contact-friction FoS; tan(28)/tan(20) = 1.46
    # is the bulk one (the two differ: docs/slope.md)
    spec = FillSpec(width=0.8, height=0.4, psd=psd_from_spec({"type": "uniform", "rmin": 0.010,
                                                              "rmax": 0.015}),
                    material={"name": "rock", "density": 2650.0, "kn": 1e6, "friction": 0.5,
                              "damping_ratio": 0.3}, porosity=0.18, settle_steps=3000, arch=arch)
    f = build_fill(spec)
    try:
        th = C.Thresholds(window_steps=3000)
        f.carve(slope_profile(0.35, 20.0, crest_x=0.25), settle_steps=1000)
        res = judge(f, th, max_steps=12000, check_every=500, release=f.release())
        assert res.verdict == "stable"
        fos = strength_reduction(f, th, step=0.5, max_factor=4.0, refine=0, trial_steps=8000)
        lo, hi = fos["bracket"]
        print(f"[verify] strength reduction at 20 deg: FoS {fos['fos']} in [{lo}, {hi}], "
              f"trials {fos['trials']}; tan(28)/tan(20) = {infinite_slope_fos(28, 20):.2f}")
        assert hi is not None and hi - lo == pytest.approx(0.5)
        assert 2.0 <= lo and hi <= 3.5
        assert dict(fos["trials"])[hi] != "stable"
        # the friction is restored afterwards
        assert f.world.materials[f.world.material_id("rock")]["friction"] == 0.5
    finally:
        f.world.destroy()
