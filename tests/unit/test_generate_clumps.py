"""Clump templates: mass properties of unions of pebbles against closed forms."""
import math

import numpy as np
import pytest
from numpy.polynomial import polynomial as poly

from tidem.generate.clumps import ClumpTemplate, angular, elongated, lens_volume, union_moments


def _rotation(seed=0):
    q, _ = np.linalg.qr(np.random.default_rng(seed).normal(size=(3, 3)))
    return q * np.sign(np.linalg.det(q))


def test_separate_pebbles_are_exact():
    # no overlaps: sums of ball moments with the parallel-axis theorem, exactly
    c = np.array([[0.0, 0.0, 0.0], [3.0, 0.5, 0.0], [-1.0, 2.5, 1.0]])
    r = np.array([1.0, 0.7, 0.4])
    t = ClumpTemplate.from_pebbles(c, r)
    vol = 4.0 / 3.0 * math.pi * r**3
    com = (vol[:, None] * c).sum(0) / vol.sum()
    tensor = np.zeros((3, 3))
    for ci, ri, vi in zip(c, r, vol):
        a = ci - com
        tensor += vi * (0.4 * ri**2 * np.eye(3) + a @ a * np.eye(3) - np.outer(a, a))
    assert t.volume == pytest.approx(vol.sum(), rel=1e-15)
    assert np.allclose(t.origin, com, rtol=0, atol=1e-15)
    assert np.allclose(t.inertia, np.linalg.eigvalsh(tensor), rtol=1e-13, atol=0)
    # the body frame maps back onto the input pebbles
    assert np.allclose(t.origin + t.centres @ t.frame.T, c, atol=1e-14)


def _lens_discs(R, d):
    """Closed form, two equal balls (radius R, centres at z = -+d/2): the lens is the
    stack of discs |z| <= R - d/2 of radius^2 R^2 - (|z| + d/2)^2; its moments are
    integrals of polynomials in z, evaluated exactly."""
    h = R - d / 2.0
    rho2 = poly.polysub([R * R], poly.polypow([d / 2.0, 1.0], 2))
    izz = 2.0 * math.pi / 2.0 * poly.polyval(h, poly.polyint(poly.polypow(rho2, 2)))
    ixx = 2.0 * math.pi * poly.polyval(
        h, poly.polyint(poly.polyadd(poly.polypow(rho2, 2) / 4.0, poly.polymul(rho2, [0, 0, 1]))))
    return izz, ixx


@pytest.mark.parametrize("d", [0.3, 1.0, 1.2, 1.9])
def test_two_overlapping_spheres_match_the_lens_closed_form(d):
    R = 1.0
    rot = _rotation(1)
    centres = np.array([[0, 0, -d / 2], [0, 0, d / 2]]) @ rot.T + [0.3, -0.2, 0.5]
    t = ClumpTemplate.from_pebbles(centres, [R, R])
    v_ball = 4.0 / 3.0 * math.pi * R**3
    vol = 2 * v_ball - lens_volume(R, R, d)
    izz_l, ixx_l = _lens_discs(R, d)
    izz = 2 * 0.4 * v_ball * R**2 - izz_l                      # about the axis
    ixx = 2 * (0.4 * v_ball * R**2 + v_ball * d * d / 4) - ixx_l   # across it
    assert t.volume == pytest.approx(vol, rel=1e-13)
    assert t.inertia == pytest.approx([izz, ixx, ixx], rel=1e-12)
    assert t.inertia[1] == t.inertia[2]                        # exactly axisymmetric
    assert abs(abs(t.frame[:, 0] @ rot[:, 2]) - 1.0) < 1e-12   # long axis = body x
    assert t.bounding_radius == pytest.approx(R + d / 2, rel=1e-13)


def test_lens_of_unequal_spheres():
    c = np.array([[0.0, 0.0, 0.0], [1.1, 0.0, 0.0]])
    vol, _, _ = union_moments(c, np.array([1.0, 0.6]))
    assert vol == pytest.approx(4 / 3 * math.pi * (1 + 0.6**3) - lens_volume(1.0, 0.6, 1.1),
                                rel=1e-13)


@pytest.mark.parametrize("d", [0.5, 1.2])
def test_two_overlapping_disks_match_the_lens_closed_form(d):
    # closed form: the lens is two circular segments (chord at c = d/2 from each
    # centre, half-angle a = acos(c/R)); about a disk centre a segment has area
    # R^2 (a - sin a cos a), first moment 2/3 (R^3 sin a - c^3 tan a) and polar
    # moment R^4 a / 2 - c^4 (tan a + tan^3 a / 3) / 2 (polar integration).
    R = 1.0
    c = d / 2.0
    a = math.acos(c / R)
    area_seg = R * R * (a - math.sin(a) * math.cos(a))
    m1 = 2.0 / 3.0 * (R**3 * math.sin(a) - c**3 * math.tan(a))
    j_seg = R**4 * a / 2.0 - c**4 * (math.tan(a) + math.tan(a) ** 3 / 3.0) / 2.0
    j_lens = 2.0 * (j_seg - d * m1 + area_seg * d * d / 4.0)     # about the midpoint
    area = 2.0 * math.pi * R * R - 2.0 * area_seg
    j = 2.0 * (math.pi * R**4 / 2.0 + math.pi * R * R * d * d / 4.0) - j_lens
    t = ClumpTemplate.from_pebbles([[-c + 0.2, 0.1], [c + 0.2, 0.1]], [R, R])
    assert t.volume == pytest.approx(area, rel=1e-13)
    assert t.inertia[0] == pytest.approx(j, rel=1e-12)
    assert np.allclose(t.centres[:, 1], 0.0, atol=1e-14)       # long axis along body x


def test_overlaps_are_counted_once():
    # a pebble inside another adds nothing
    t = ClumpTemplate.from_pebbles([[0, 0, 0], [0.2, 0.1, 0.0]], [1.0, 0.5])
    assert t.volume == pytest.approx(4 / 3 * math.pi, rel=1e-13)
    assert t.inertia == pytest.approx([0.4 * 4 / 3 * math.pi] * 3, rel=1e-12)


def test_crowded_pebbles_converge_and_do_not_depend_on_the_frame():
    # five pebbles, many meeting in threes: 3D integrates the triple regions on a
    # finite set of directions (converging), 2D cuts the circle at every kink (exact)
    rng = np.random.default_rng(4)
    c = rng.uniform(-0.6, 0.6, (5, 3))
    r = rng.uniform(0.4, 0.7, 5)
    a = ClumpTemplate.from_pebbles(c, r)
    b = ClumpTemplate.from_pebbles(c @ _rotation(2).T + 1.0, r)
    fine = ClumpTemplate.from_pebbles(c, r, directions=128)
    for t in (a, b):
        assert t.volume == pytest.approx(fine.volume, rel=1e-5)
        assert t.inertia == pytest.approx(fine.inertia, rel=1e-5)
    turn = np.array([[0.6, -0.8], [0.8, 0.6]])
    a2 = ClumpTemplate.from_pebbles(c[:, :2], r)
    b2 = ClumpTemplate.from_pebbles(c[:, :2] @ turn.T - 0.3, r)
    fine2 = ClumpTemplate.from_pebbles(c[:, :2], r, directions=256)
    assert b2.volume == pytest.approx(a2.volume, rel=1e-12)
    assert a2.volume == pytest.approx(fine2.volume, rel=1e-11)
    assert b2.inertia == pytest.approx(fine2.inertia, rel=1e-11)


@pytest.mark.parametrize("dim", [2, 3])
def test_elongated(dim):
    t = elongated(2.5, 4, dim=dim)
    ext = t.centres + t.radii[:, None]
    length = (t.centres[:, 0] + t.radii).max() - (t.centres[:, 0] - t.radii).min()
    width = 2.0 * t.radii.max()
    assert length / width == pytest.approx(2.5, rel=1e-12)
    assert t.bounding_radius == pytest.approx(1.0, rel=1e-12)
    assert np.allclose(t.centres[:, 1:], 0.0, atol=1e-14) and ext.shape == (4, dim)
    if dim == 3:
        assert t.inertia[0] < t.inertia[1] == t.inertia[2]
    with pytest.raises(ValueError, match="do not touch"):
        elongated(4.0, 3, dim=dim)


def test_angular():
    t = angular("tetrahedron")
    assert t.n_pebbles == 5 and t.bounding_radius == pytest.approx(1.0, rel=1e-12)
    assert np.ptp(t.inertia) == 0.0 and np.array_equal(t.frame, np.eye(3))   # isotropic
    irregular = angular(6, irregularity=0.3, seed=1)
    assert len(set(np.round(irregular.inertia, 9))) == 3
    assert np.array_equal(angular(6, irregularity=0.3, seed=1).centres, irregular.centres)
    tri = angular(3, dim=2)
    assert tri.n_pebbles == 4 and tri.dim == 2
    with pytest.raises(ValueError, match="do not overlap"):
        angular(core_radius=0.2, vertex_radius=0.2)


def test_bad_pebbles():
    with pytest.raises(ValueError, match="pebble 1"):
        ClumpTemplate.from_pebbles([[0, 0, 0], [1, 0, 0]], [1.0, 0.0])


def test_template_from_a_case_spec():
    from tidem.generate.clumps import template_from_spec

    t = template_from_spec({"type": "elongated", "aspect_ratio": 1.8, "pebbles": 3}, 2)
    assert t.dim == 2 and t.n_pebbles == 3 and t.radii[0] == pytest.approx(1 / 1.8)
    a = template_from_spec({"type": "angular", "shape": None, "seed": None}, 3)
    assert a.dim == 3 and a.n_pebbles == 5           # a core and the tetrahedron's vertices
    assert template_from_spec({"type": "angular"}, 2).n_pebbles == 4     # triangle
    with pytest.raises(ValueError, match="not one of elongated, angular"):
        template_from_spec({"type": "blob"}, 2)
