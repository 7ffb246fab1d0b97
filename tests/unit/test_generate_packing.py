"""Initial placement of tidem.generate.packing."""

import math
import re

import numpy as np
import pytest
from scipy.spatial import cKDTree

from tidem.generate import (
    DEFAULT_INSERTION_FRACTION,
    Fractal,
    InsertionError,
    Mono,
    Uniform,
    hex_lattice_2d,
    lattice,
    porosity,
    porosity_box,
    porosity_cylinder,
    random_box,
    random_cylinder,
    solid_volume,
    void_ratio,
)


def count_overlaps(positions, radii, tol=1e-12):
    pairs = cKDTree(positions).query_pairs(2 * radii.max(), output_type="ndarray")
    if len(pairs) == 0:
        return 0
    dist = np.linalg.norm(positions[pairs[:, 0]] - positions[pairs[:, 1]], axis=1)
    return int(np.sum(dist < radii[pairs[:, 0]] + radii[pairs[:, 1]] - tol))


def assert_inside_box(positions, radii, lo, hi):
    r = radii[:, None]
    assert np.all(positions - r >= np.asarray(lo) - 1e-12)
    assert np.all(positions + r <= np.asarray(hi) + 1e-12)


# --- random_box -------------------------------------------------------------------
def test_random_box_count_3d_no_overlap_inside():
    lo, hi = (0, 0, 0), (0.1, 0.1, 0.1)
    packing = random_box(lo, hi, Uniform(2e-3, 4e-3), np.random.default_rng(0), count=300)
    positions, radii = packing
    assert positions.shape == (300, 3) and radii.shape == (300,)
    assert count_overlaps(positions, radii) == 0
    assert_inside_box(positions, radii, lo, hi)
    assert packing.radius_expansion == 1.0


@pytest.mark.parametrize("dim, target", [(2, 0.7), (3, 0.8)])
def test_random_box_porosity_within_one_percent(dim, target):
    lo, hi = (0.0,) * dim, (0.1,) * dim
    packing = random_box(lo, hi, Uniform(2e-3, 3e-3), 1, porosity=target)
    assert packing.dim == dim
    assert packing.porosity == pytest.approx(target, rel=0.01)
    assert porosity_box(packing.radii, lo, hi) == pytest.approx(packing.porosity)
    assert count_overlaps(*packing) == 0
    assert_inside_box(packing.positions, packing.radii, lo, hi)


def test_dense_target_uses_radius_expansion():
    # porosity 0.4 = solid fraction 0.6 > RSA limit: placed at the 3D default
    # insertion fraction 0.25, so radius_expansion = (0.6 / 0.25)^(1/3) = 1.339
    lo, hi = (0, 0, 0), (0.1, 0.1, 0.1)
    packing = random_box(lo, hi, Uniform(3e-3, 5e-3), 2, porosity=0.4)
    solid_fraction = solid_volume(packing.target_radii, 3) / 1e-3
    assert DEFAULT_INSERTION_FRACTION[3] == 0.25
    assert packing.radius_expansion == pytest.approx((solid_fraction / 0.25) ** (1 / 3))
    assert packing.radius_expansion == pytest.approx(1.339, abs=0.01)
    assert packing.porosity == pytest.approx(0.75)
    assert packing.target_porosity == pytest.approx(0.4, rel=0.01)
    assert count_overlaps(*packing) == 0


def test_too_dense_without_expansion_raises_with_porosity_reached():
    # 89 disks r = 0.05 in a unit square: porosity 1 - 89*pi*0.05^2 = 0.3010, i.e. solid
    # fraction 0.7 > 0.55 RSA jamming; expansion disabled -> error reports the porosity reached
    with pytest.raises(InsertionError, match=r"target porosity 0\.3010") as error:
        random_box((0, 0), (1, 1), Mono(0.05), 0, count=89, max_insertion_fraction=1.0, max_attempts=200)
    reached = float(re.search(r"jammed at porosity (\d\.\d+)", str(error.value)).group(1))
    assert reached > 0.45  # at least as loose as RSA jamming (1 - 0.55)


def test_random_box_reproducible_from_seed():
    args = ((0, 0), (0.05, 0.05), Uniform(1e-3, 2e-3))
    a, b = random_box(*args, 11, count=100), random_box(*args, 11, count=100)
    c = random_box(*args, 12, count=100)
    assert np.array_equal(a.positions, b.positions) and np.array_equal(a.radii, b.radii)
    assert not np.array_equal(a.positions, c.positions)


def test_random_box_rejects_ambiguous_target_and_oversized_particles():
    with pytest.raises(ValueError, match="exactly one"):
        random_box((0, 0), (1, 1), Mono(0.01), 0, count=10, porosity=0.5)
    with pytest.raises(ValueError, match="does not fit"):
        random_box((0, 0), (1, 1), Mono(0.6), 0, count=1)


# --- random_cylinder ---------------------------------------------------------------
def test_random_cylinder_fractal_inside_no_overlap_porosity():
    # a small seed-003-like sample: fractal D = 2.6, 8-20 mm, R = 50 mm, H = 100 mm, n = 0.3
    center, radius, height = np.array([0.1, -0.2, 0.05]), 0.05, 0.1
    packing = random_cylinder(center, radius, height, Fractal(0.008, 0.02, 2.6), 3, porosity=0.3)
    rel = packing.positions - center
    rho = np.hypot(rel[:, 0], rel[:, 1])
    r = packing.radii
    assert np.all(rho + r <= radius + 1e-12)
    assert np.all((rel[:, 2] - r >= -1e-12) & (rel[:, 2] + r <= height + 1e-12))
    assert count_overlaps(*packing) == 0
    assert packing.target_porosity == pytest.approx(0.3, rel=0.01)
    assert porosity_cylinder(packing.target_radii, radius, height) == pytest.approx(packing.target_porosity)
    assert packing.radius_expansion > 1


def test_random_cylinder_count():
    packing = random_cylinder((0, 0, 0), 0.02, 0.04, Mono(2e-3), 5, count=150)
    assert len(packing) == 150
    assert packing.container_volume == pytest.approx(math.pi * 0.02**2 * 0.04)


# --- lattices ------------------------------------------------------------------------
def test_lattice_count_and_spacing():
    # floor(0.1/0.01) x floor(0.05/0.01) x floor(0.035/0.01) = 10 x 5 x 3 sites
    packing = lattice((0, 0, 0), (0.1, 0.05, 0.035), 0.01, 0.004)
    assert len(packing) == 150
    nearest, _ = cKDTree(packing.positions).query(packing.positions, k=2)
    assert nearest[:, 1] == pytest.approx(0.01)
    assert packing.positions.min(axis=0) == pytest.approx([0.005] * 3)


def test_lattice_jitter_bounded_and_rng_reproducible():
    base = lattice((0, 0), (0.1, 0.1), 0.01, 0.004)
    a = lattice((0, 0), (0.1, 0.1), 0.01, 0.004, jitter=0.001, rng=4)
    b = lattice((0, 0), (0.1, 0.1), 0.01, 0.004, jitter=0.001, rng=4)
    shift = np.abs(a.positions - base.positions)
    assert np.all(shift <= 0.001) and shift.max() > 0.0005
    assert np.array_equal(a.positions, b.positions)
    assert count_overlaps(*a) == 0


def test_lattice_rejects_overlapping_spacing_and_takes_psd():
    with pytest.raises(ValueError, match="overlap"):
        lattice((0, 0), (1, 1), 0.01, 0.004, jitter=0.002)
    packing = lattice((0, 0), (0.1, 0.1), 0.01, Uniform(2e-3, 4e-3), rng=0)
    assert np.all((packing.radii >= 2e-3) & (packing.radii <= 4e-3))


def test_hex_lattice_interior_disks_touch_six_neighbours():
    r = 0.5e-3
    packing = hex_lattice_2d(10, 8, r)
    assert len(packing) == 80
    tree = cKDTree(packing.positions)
    neighbours = tree.query_ball_point(packing.positions, 2 * r * (1 + 1e-9))
    counts = np.array([len(n) - 1 for n in neighbours])  # minus self
    x, y = packing.positions.T
    interior = (x > 2.5 * r) & (x < x.max() - 2.5 * r) & (y > 2 * r) & (y < y.max() - 2 * r)
    assert interior.sum() > 0 and np.all(counts[interior] == 6)
    assert count_overlaps(*packing, tol=1e-12) == 0
    dist, _ = tree.query(packing.positions, k=2)
    assert dist[:, 1] == pytest.approx(2 * r)


# --- porosity helpers ------------------------------------------------------------------
def test_porosity_box_single_sphere():
    # sphere of diameter 1 in a unit cube: n = 1 - pi/6 = 0.47640
    assert porosity_box([0.5], (0, 0, 0), (1, 1, 1)) == pytest.approx(0.4764012)


def test_void_ratio_conversions():
    # e = n / (1 - n): n = 1/3 <-> e = 0.5
    assert void_ratio(1 / 3) == pytest.approx(0.5)
    assert porosity(0.5) == pytest.approx(1 / 3)
    assert porosity(void_ratio(0.42)) == pytest.approx(0.42)


def test_random_box_clumps_fit_by_their_bounding_spheres():
    from tidem.generate import elongated, random_box_clumps

    t = elongated(1.8, 2, dim=2)
    lo, hi = (0.0, 0.0), (0.05, 0.05)
    pk = random_box_clumps(lo, hi, t, Uniform(1e-3, 1.5e-3), 7, porosity=0.8)
    assert pk.radius_expansion == 1.0 and len(pk) > 50 and pk.dim == 2
    # the psd gives the equivalent radii (disk of the clump's area); porosity counts
    # each clump's union of pebbles once
    assert np.all((pk.equivalent_radii >= 1e-3 - 1e-15) & (pk.equivalent_radii <= 1.5e-3 + 1e-15))
    area = np.sum(pk.scales**2) * t.volume
    assert pk.porosity == pytest.approx(1 - area / 0.05**2, rel=1e-12)
    assert pk.porosity == pytest.approx(0.8, abs=0.01)
    # no two bounding spheres overlap and all lie inside: no overlap at any orientation
    assert count_overlaps(pk.positions, pk.bounding_radii) == 0
    assert_inside_box(pk.positions, pk.bounding_radii, lo, hi)
    assert pk.pebble_radius_max == pytest.approx(pk.scales.max() * t.radii.max())
    with pytest.raises(ValueError, match="template is 2D, the box 3D"):
        random_box_clumps((0, 0, 0), (1, 1, 1), t, Uniform(0.1, 0.2), 1, count=3)
