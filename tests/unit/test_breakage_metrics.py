"""Breakage indices on gradations whose values follow by hand, and the Weibull
strength law with its fit (seed 003 eq. 5-6)."""
import math

import numpy as np
import pytest

from tidem.breakage import (WeibullStrength, einav_breakage, hardin_breakage, marsal_bg,
                            marsal_breakage, octahedral_shear_stress, psd_by_mass)
from tidem.calibrate.fits import fit_weibull


def test_psd_and_marsal():
    # two sizes, equal mass each: half the mass passes a sieve between them
    r0 = np.array([1.0, 2.0 ** (-1.0)])          # 3D masses r^3: 1 and 1/8
    m0 = np.array([1.0, 1.0])
    assert psd_by_mass(r0, [1.5], masses=m0) == pytest.approx([0.5])
    # one coarse particle (mass 1) becomes 8 of half its radius: all its mass
    # moves from the coarse retained fraction to the fine one
    before = np.array([1.0, 0.5])                # masses 1, 1/8
    after = np.concatenate([[0.5] * 8, [0.5]])   # masses 8 x 1/8 + 1/8
    sieves = [0.8, 1.5]
    # retained before: pan 0, [0.8, 1.5): 1/9 (the d = 1), >= 1.5: 8/9 (the d = 2)
    # after: all 9/9 in [0.8, 1.5) -> eq. 11 sums |8/9| + |8/9| = 16/9
    assert marsal_breakage(before, after, sieves) == pytest.approx(16.0 / 9.0, rel=1e-12)
    assert marsal_bg(before, after, sieves) == pytest.approx(8.0 / 9.0, rel=1e-12)
    assert marsal_breakage(before, before, sieves) == 0.0


def test_hardin_and_einav():
    r0 = np.full(10, 0.5)                        # one size, d = 1
    assert hardin_breakage(r0, r0, d_cut=0.01) == pytest.approx(0.0, abs=1e-12)
    # everything crushed below the cut-off: B_r = 1
    assert hardin_breakage(r0, np.full(10, 0.001), d_cut=0.01) == pytest.approx(1.0, abs=1e-3)
    # half the mass to d = 0.1: passing = 0.5 from 0.1 to 1, against 1 from 0.01 to 1
    half = np.concatenate([np.full(5, 0.5), np.full(5000, 0.05)])
    assert hardin_breakage(r0, half, d_cut=0.01) == pytest.approx(0.25, abs=2e-3)
    # Einav: the ultimate curve F_u = (d / 1)^0.4 over [0.01, 1]; its area in log10 d
    # is (1 - 0.01^0.4) / (0.4 ln 10); B_r* = 0.5 * 1 decade / that
    area_u = (1 - 0.01 ** 0.4) / (0.4 * math.log(10))
    assert einav_breakage(r0, half, d_min=0.01) == pytest.approx(0.5 / area_u, rel=3e-3)
    with pytest.raises(ValueError, match="d_min"):
        einav_breakage(r0, half, d_min=5.0)


def test_weibull_law_and_fit():
    law = WeibullStrength(m=2.65, sigma0=12e6, d0=0.028, n_d=3.0)
    # 37 % survive sigma0 at d0 (seed 003 eq. 6 with P_s = e^-1)
    assert law.survival(12e6, 0.028) == pytest.approx(math.exp(-1.0))
    assert law.from_survival(0.056, math.exp(-1.0)) == pytest.approx(
        12e6 * 2.0 ** (-3.0 / 2.65), rel=1e-12)
    s = law.draw(np.full(4000, 0.028), np.random.default_rng(3))
    fit = fit_weibull(s)
    # the sampling error of the modulus is ~0.78 m / sqrt(n) = 1.2 %
    assert fit["m"] == pytest.approx(2.65, rel=0.05)
    assert fit["sigma0"] == pytest.approx(12e6, rel=0.03)
    assert fit.r2 > 0.98
    with pytest.raises(ValueError, match="weibull: m"):
        WeibullStrength(m=0.0)


def test_octahedral_shear_stress():
    # triaxial state: q_oct = sqrt(2) / 3 (sigma1 - sigma3) (eq. 3)
    sig = np.diag([3.0, 1.0, 1.0])
    assert octahedral_shear_stress(sig) == pytest.approx(math.sqrt(2) / 3 * 2.0)
    assert octahedral_shear_stress(np.eye(3) * 5.0) == pytest.approx(0.0, abs=1e-15)
