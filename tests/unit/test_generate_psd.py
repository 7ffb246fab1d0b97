"""Particle size distributions of tidem.generate.psd."""

import math

import numpy as np
import pytest

from tidem.generate import (
    Fractal,
    Mono,
    Sieve,
    Uniform,
    expected_count,
    grading_curve,
    psd_from_spec,
    solid_volume,
)

# Seed 003: fractal grading D = 2.6, 8-60 mm, 300 x 600 mm cylinder, porosity 0.3.
SEED003 = dict(dmin=0.008, dmax=0.06, D=2.6)
SEED003_CYLINDER_VOLUME = math.pi * 0.15**2 * 0.6
# A sand-like sieve curve (diameters in m, mass fraction passing).
SAND_SIEVE = dict(sizes=[1e-4, 2e-4, 4e-4, 6e-4, 9e-4], passing=[0.0, 0.3, 0.8, 0.95, 1.0])


def max_mass_curve_deviation(psd, radii, dim, n_sizes=200):
    lo, hi = psd.d_range
    sizes = np.geomspace(lo, hi, n_sizes)
    return np.abs(grading_curve(radii, dim, sizes) - psd.mass_passing(sizes, dim)).max()


# --- definitions ------------------------------------------------------------
def test_fractal_mass_passing_is_seed003_eq7():
    # eq. 7 at x = 30 mm: (0.03**0.4 - 0.008**0.4) / (0.06**0.4 - 0.008**0.4) = 0.56240
    psd = Fractal(**SEED003)
    assert psd.mass_passing(0.03) == pytest.approx(0.5624010, rel=1e-6)
    assert psd.mass_passing([0.008, 0.06]) == pytest.approx([0.0, 1.0])
    assert psd.d_range == (0.008, 0.06)


def test_fractal_D3_is_log_uniform_limit():
    # D -> 3 limit of eq. 7: ln(x/dmin)/ln(dmax/dmin); at the geometric mean = 0.5
    psd = Fractal(0.01, 0.04, 3.0)
    assert psd.mass_passing(0.02) == pytest.approx(0.5)


def test_sieve_is_piecewise_linear_in_log_d():
    psd = Sieve(**SAND_SIEVE)
    assert psd.mass_passing(SAND_SIEVE["sizes"]) == pytest.approx(SAND_SIEVE["passing"])
    # half-way in log d between 0.2 and 0.4 mm -> mean of 0.3 and 0.8
    assert psd.mass_passing(math.sqrt(2e-4 * 4e-4)) == pytest.approx(0.55)
    assert psd.mass_passing([1e-5, 1e-2]) == pytest.approx([0.0, 1.0])


def test_sieve_rejects_percent_and_open_ends():
    with pytest.raises(ValueError, match="fractions"):
        Sieve([1e-4, 1e-3], [0, 100])
    with pytest.raises(ValueError, match="start at 0"):
        Sieve([1e-4, 1e-3], [0.1, 1.0])


def test_uniform_mass_passing_3d_and_2d():
    # radius uniform by number on [1, 3]: M(r<2) = (2^4-1)/(3^4-1) in 3D, (2^3-1)/(3^3-1) in 2D
    psd = Uniform(1.0, 3.0)
    assert psd.mass_passing(4.0, dim=3) == pytest.approx(15 / 80)
    assert psd.mass_passing(4.0, dim=2) == pytest.approx(7 / 26)


def test_mono_samples_one_radius_and_steps():
    psd = Mono(0.002)
    assert np.all(psd.sample(10, 0) == 0.002)
    assert psd.mass_passing([0.0039, 0.004]) == pytest.approx([0.0, 1.0])


def test_grading_curve_by_mass_hand_example():
    # spheres r = 1 and 2 hold volumes in ratio 1 : 8 -> 1/9 passes d = 2
    passing = grading_curve([1.0, 2.0], 3, [1.0, 2.0, 4.0])
    assert passing == pytest.approx([0.0, 1 / 9, 1.0])


# --- sampling reproduces the mass curve --------------------------------------
@pytest.mark.parametrize(
    "psd, dim",
    [
        (Uniform(1e-3, 3e-3), 3),
        (Uniform(1e-3, 3e-3), 2),
        (Sieve(**SAND_SIEVE), 3),
        (Sieve(**SAND_SIEVE), 2),
        (Fractal(**SEED003), 3),
        (Fractal(**SEED003), 2),
    ],
)
def test_sampled_grading_matches_definition(psd, dim):
    # KS-like max deviation of the mass-passing curve, 5000 particles, seed 0
    radii = psd.sample(5000, np.random.default_rng(0), dim)
    assert max_mass_curve_deviation(psd, radii, dim) < 0.03


def test_sample_volume_matches_grading_and_target():
    psd = Fractal(**SEED003)
    target = 5000 * psd.mean_volume(3)
    radii = psd.sample_volume(target, np.random.default_rng(1), 3)
    assert solid_volume(radii, 3) == pytest.approx(target, rel=0.01)
    assert max_mass_curve_deviation(psd, radii, 3) < 0.03


def test_fractal_number_density_is_mass_density_over_d3():
    # number pdf ~ (dM/dd)/d^3 ~ d^(-1-D) in 3D, d^(-D) in 2D (seed 003 eq. 7 derivative)
    psd = Fractal(**SEED003)
    dmin, dmax, D = 0.008, 0.06, 2.6
    x = np.geomspace(dmin, dmax, 50)
    for dim, p in ((3, D), (2, D - 1)):
        expected = (dmin**-p - x**-p) / (dmin**-p - dmax**-p)
        for stratified, tolerance in ((True, 1e-3), (False, 0.03)):  # 1e-3 > 1/n + grid error
            d = np.sort(2 * psd.sample(4000, np.random.default_rng(2), dim, stratified=stratified))
            number_passing = np.searchsorted(d, x, side="right") / d.size
            assert np.abs(number_passing - expected).max() < tolerance


def test_uniform_is_uniform_by_number():
    # mean radius of U(1, 3) is 2; mean sphere volume 4/3*pi*(3^4-1)/(4*2) = 4/3*pi*10
    psd = Uniform(1.0, 3.0)
    radii = psd.sample(4000, 0)
    assert radii.mean() == pytest.approx(2.0, abs=0.01)
    assert psd.mean_volume(3) == pytest.approx(4 / 3 * math.pi * 10)


def test_sampling_reproducible_from_seed():
    psd = Fractal(**SEED003)
    assert np.array_equal(psd.sample(100, 7), psd.sample(100, 7))
    assert np.array_equal(psd.sample_volume(1e-3, 7), psd.sample_volume(1e-3, 7))
    assert not np.array_equal(psd.sample(100, 7), psd.sample(100, 8))


# --- seed 003 particle count ---------------------------------------------------
def test_seed003_cylinder_needs_about_13000_particles():
    # (1 - 0.3) * pi*0.15^2*0.6 / mean particle volume = 13,680; seed 003 reports
    # 12,596 after trimming, DESIGN target 12,600-13,700
    psd = Fractal(**SEED003)
    n = expected_count(psd, SEED003_CYLINDER_VOLUME, 0.3)
    assert 12_600 <= n <= 13_700
    drawn = psd.sample_volume(0.7 * SEED003_CYLINDER_VOLUME, 0)
    assert len(drawn) == pytest.approx(n, rel=0.02)


# --- up-scaling (seed 002) -------------------------------------------------------
def test_upscale_multiplies_diameters():
    base, scaled = Fractal(1e-4, 9e-4, 2.5), Fractal(1e-4, 9e-4, 2.5, upscale=20)
    assert scaled.d_range == pytest.approx((2e-3, 1.8e-2))
    assert scaled.sample(50, 3) == pytest.approx(20 * base.sample(50, 3))
    assert scaled.mass_passing(20 * 3e-4) == pytest.approx(base.mass_passing(3e-4))
    assert Mono(1e-3, upscale=25).sample(1, 0)[0] == pytest.approx(0.025)


def test_upscale_particle_count_scales_as_usc_cubed():
    # seed 002 Table 2: 19,516 particles at usc = 20 vs 5,782 at usc = 30 (ratio 3.375 = 1.5^3)
    sand = Sieve(**SAND_SIEVE)
    n20 = expected_count(Sieve(**SAND_SIEVE, upscale=20), 0.25**3, 0.4)
    n30 = expected_count(Sieve(**SAND_SIEVE, upscale=30), 0.25**3, 0.4)
    assert n20 / n30 == pytest.approx(19516 / 5782, rel=1e-3)
    assert sand.mean_volume() * 20**3 == pytest.approx(Sieve(**SAND_SIEVE, upscale=20).mean_volume())


# --- spec dicts --------------------------------------------------------------------
@pytest.mark.parametrize(
    "spec, expected",
    [
        ({"type": "fractal", "dmin": 0.008, "dmax": 0.06, "D": 2.6, "upscale": 1}, Fractal(0.008, 0.06, 2.6)),
        ({"type": "uniform", "rmin": 1e-3, "rmax": 2e-3}, Uniform(1e-3, 2e-3)),
        ({"type": "mono", "radius": 1e-3, "upscale": 25}, Mono(1e-3, upscale=25)),
        ({"type": "Sieve", **SAND_SIEVE}, Sieve(**SAND_SIEVE)),
    ],
)
def test_psd_from_spec_builds_and_round_trips(spec, expected):
    psd = psd_from_spec(spec)
    assert psd == expected
    assert psd_from_spec(psd.to_spec()) == psd


def test_psd_from_spec_rejects_unknown_type_and_keys():
    with pytest.raises(ValueError, match="unknown PSD type"):
        psd_from_spec({"type": "gaussian"})
    with pytest.raises(ValueError, match="unknown keys"):
        psd_from_spec({"type": "mono", "radius": 1e-3, "usc": 20})
