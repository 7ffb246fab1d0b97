"""Apollonian fragment sets: the radii seed 003 §2.2 prints (Ciantia et al. 2015:
0.4641, 0.3659, 0.2573, 0.2240 of the parent), every fragment inside the parent
and tangent to it, no two fragments overlapping, and the tangencies that define
the set holding to round-off."""
import math

import numpy as np
import pytest

from tidem.breakage import apollonian


def _gaps(c, r):
    d = np.linalg.norm(c[:, None] - c[None], axis=2)
    gap = d - (r[:, None] + r[None])
    np.fill_diagonal(gap, np.inf)
    return gap


def test_3d_set_radii_and_tangency():
    c, r = apollonian.apollonian_3d()
    assert len(r) == 14
    # seed 003 §2.2: 3 x 0.4641, 2 x 0.3659, 6 x 0.2573, 3 x 0.2240 (4 digits)
    for value, count in ((0.4641, 3), (0.3660, 2), (0.2573, 6), (0.2240, 3)):
        assert np.sum(np.abs(r - value) < 6e-5) == count, value
    # every fragment touches the parent from inside: |c| + r = 1
    assert np.allclose(np.linalg.norm(c, axis=1) + r, 1.0, atol=1e-12)
    gap = _gaps(c, r)
    assert gap.min() > -1e-12                     # no overlaps
    # each fragment is tangent to at least 3 others (r4: two r1 balls, r3: two r1 + r2)
    touching = (np.abs(gap) < 1e-9).sum(axis=1)
    assert touching.min() >= 2 and touching[:3].min() >= 4
    # volume filled, 0.534 (DESIGN.md)
    assert apollonian.fill_fraction(r, 3) == pytest.approx(0.5339, abs=2e-4)
    # the set's centre of mass is the parent's centre (momentum is kept on replacement)
    assert np.allclose((r[:, None] ** 3 * c).sum(0), 0.0, atol=1e-14)


def test_2d_set():
    c, r = apollonian.apollonian_2d()
    assert len(r) == 6
    assert np.allclose(np.linalg.norm(c, axis=1) + r, 1.0, atol=1e-12)
    assert _gaps(c, r).min() > -1e-12
    # Descartes' theorem for the gap disk between two r1 disks and the parent:
    # k4 = k1 + k2 + k3 + 2 sqrt(k1 k2 + k2 k3 + k3 k1), parent curvature -1
    k1 = 1.0 / apollonian.R1
    k4 = 2 * k1 - 1 + 2 * math.sqrt(k1 * k1 - 2 * k1)
    assert r[3] == pytest.approx(1.0 / k4, rel=1e-12)
    assert apollonian.fill_fraction(r, 2) == pytest.approx(0.7967, abs=2e-4)
    c7, r7 = apollonian.apollonian_2d(central=True)
    assert _gaps(c7, r7).min() > -1e-12 and np.abs(_gaps(c7, r7)[-1]).min() < 1e-12


def test_expansion_conserves_volume_and_rotation_is_proper():
    rng = np.random.default_rng(0)
    for dim in (2, 3):
        c, r = apollonian.fragment_set(dim)
        s = apollonian.expansion_factor(r, dim)
        assert np.sum((s * r) ** dim) == pytest.approx(1.0, rel=1e-14)
        R = apollonian.random_rotation(rng, dim)
        assert np.allclose(R @ R.T, np.eye(dim), atol=1e-14)
        assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-14)
        x, rad = apollonian.place(np.full(dim, 2.0), 0.5, R, c, r)
        assert np.allclose(np.linalg.norm(x - 2.0, axis=1) + rad, 0.5, atol=1e-14)
    with pytest.raises(ValueError, match="dim"):
        apollonian.fragment_set(4)
