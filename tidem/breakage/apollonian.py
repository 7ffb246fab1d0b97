"""Apollonian fragment sets: balls (3D) or disks (2D) inside a unit parent, every
one tangent to its neighbours and to the parent, derived here by tangency.

3D, the 14-ball set of Ciantia et al. (2015) used by seed 003 §2.2:

* 3 balls r1 = 2 sqrt(3) - 3 = 0.4641 in the equatorial plane, tangent to each
  other and to the parent: their centres form an equilateral triangle of
  circumradius 1 - r1 = 2 r1 / sqrt(3);
* 2 balls r2 = (1 - r1) / (1 + r1) = 0.3660 on the axis, tangent to the parent
  and to the three equatorial balls: (1 - r1)^2 + (1 - r2)^2 = (r1 + r2)^2;
* 6 balls r3 = 0.2573, one above and one below each equatorial gap (azimuth
  between two r1 balls), tangent to the parent, to both r1 balls and to the r2
  ball on its side (one equation in r3 once the centre is eliminated, solved by
  bisection);
* 3 balls r4 = (1 - r1) / (1 + 3 r1) = 0.2240 in the equatorial gaps, tangent to
  the parent and to both r1 balls (law of cosines in the equatorial plane).

Seed 003 prints 0.4641, 0.3659, 0.2573, 0.2240; the set fills 0.5339 of the
parent's volume.  2D: the same equatorial section, 3 disks r1 and 3 gap disks
r4 (Descartes' theorem gives r4 too), and optionally the central gap disk of
radius 7 - 4 sqrt(3) = 0.0718 (``central=True``); the 6 disks fill 0.7967 of the
parent's area.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["apollonian_3d", "apollonian_2d", "fragment_set", "random_rotation", "place",
           "fill_fraction", "expansion_factor"]

SQRT3 = math.sqrt(3.0)
R1 = 2.0 * SQRT3 - 3.0                  # three equal balls tangent to each other and the parent
R2 = (1.0 - R1) / (1.0 + R1)            # axis balls
R4 = (1.0 - R1) / (1.0 + 3.0 * R1)      # equatorial gap balls
R_CENTRAL_2D = 7.0 - 4.0 * SQRT3        # inner Soddy circle of the three r1 disks


def _azimuth(angle: float) -> np.ndarray:
    return np.array([math.cos(angle), math.sin(angle), 0.0])


def _gap_ball() -> tuple[float, float, float]:
    """Radius r3 and centre (rho, z) of the ball in an upper gap: at the azimuth
    between two r1 balls, tangent to the parent (|c| = 1 - r), to the r1 balls
    (|c - c1| = r1 + r) and to the upper r2 ball (|c - c2| = r2 + r).

    With c = (rho cos 60, rho sin 60, z), c1 = (a, 0, 0), c2 = (0, 0, b):
    the r1 tangency gives rho, the r2 tangency z, and the parent's one is left as
    g(r) = rho^2 + z^2 - (1 - r)^2 = 0, solved by bisection."""
    a, b = 1.0 - R1, 1.0 - R2

    def centre(r):
        rho = ((1.0 - r) ** 2 + a * a - (R1 + r) ** 2) / a
        z = ((1.0 - r) ** 2 + b * b - (R2 + r) ** 2) / (2.0 * b)
        return rho, z

    def g(r):
        rho, z = centre(r)
        return rho * rho + z * z - (1.0 - r) ** 2

    lo, hi = 0.1, 0.4            # g changes sign once in between (checked by the tests)
    if not g(lo) * g(hi) < 0:
        raise ArithmeticError("the Apollonian gap ball is not bracketed")
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if g(lo) * g(mid) <= 0:
            hi = mid
        else:
            lo = mid
    r = 0.5 * (lo + hi)
    rho, z = centre(r)
    return r, rho, z


def apollonian_3d() -> tuple[np.ndarray, np.ndarray]:
    """The 14-ball set in a unit sphere: centres (14, 3) and radii (14,), the three
    largest first (a replacement keeps the parent's id on fragment 0)."""
    r3, rho, z = _gap_ball()
    eq = [math.radians(a) for a in (0.0, 120.0, 240.0)]
    gaps = [math.radians(a) for a in (60.0, 180.0, 300.0)]
    centres, radii = [], []
    for a in eq:
        centres.append((1.0 - R1) * _azimuth(a))
        radii.append(R1)
    for s in (1.0, -1.0):
        centres.append(np.array([0.0, 0.0, s * (1.0 - R2)]))
        radii.append(R2)
    for s in (1.0, -1.0):
        for a in gaps:
            centres.append(rho * _azimuth(a) + np.array([0.0, 0.0, s * z]))
            radii.append(r3)
    for a in gaps:
        centres.append((1.0 - R4) * _azimuth(a))
        radii.append(R4)
    return np.array(centres), np.array(radii)


def apollonian_2d(central: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """The disk set in a unit disk: 3 disks r1, 3 gap disks r4 (and, with
    ``central``, the central gap disk); centres (k, 2), radii (k,)."""
    c3, r3 = apollonian_3d()
    keep = np.flatnonzero(np.abs(c3[:, 2]) < 1e-12)     # the equatorial section
    centres, radii = c3[keep, :2], r3[keep]
    if central:
        centres = np.vstack([centres, [[0.0, 0.0]]])
        radii = np.append(radii, R_CENTRAL_2D)
    return centres, radii


def fragment_set(dim: int, central: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """The fragment set of a unit parent in ``dim`` dimensions."""
    if dim == 3:
        return apollonian_3d()
    if dim == 2:
        return apollonian_2d(central)
    raise ValueError(f"dim must be 2 or 3, got {dim}")


def fill_fraction(radii: np.ndarray, dim: int) -> float:
    """Volume (3D) or area (2D) of a set of a unit parent, as a fraction of it."""
    return float(np.sum(np.asarray(radii) ** dim))


def expansion_factor(radii: np.ndarray, dim: int) -> float:
    """Radius factor that makes the set's volume the parent's: sum (s r_i)^dim = 1."""
    return fill_fraction(radii, dim) ** (-1.0 / dim)


def random_rotation(rng: np.random.Generator, dim: int) -> np.ndarray:
    """A uniformly distributed rotation matrix (3D: from a uniform unit quaternion,
    Shoemake 1992; 2D: a uniform angle)."""
    if dim == 2:
        a = rng.uniform(0.0, 2.0 * math.pi)
        c, s = math.cos(a), math.sin(a)
        return np.array([[c, -s], [s, c]])
    u1, u2, u3 = rng.random(3)
    w = math.sqrt(1.0 - u1) * math.sin(2.0 * math.pi * u2)
    x = math.sqrt(1.0 - u1) * math.cos(2.0 * math.pi * u2)
    y = math.sqrt(u1) * math.sin(2.0 * math.pi * u3)
    z = math.sqrt(u1) * math.cos(2.0 * math.pi * u3)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def place(centre, radius: float, rotation: np.ndarray, unit_centres: np.ndarray,
          unit_radii: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Fragment centres and radii of a parent at ``centre`` of ``radius``, the unit
    set turned by ``rotation``."""
    return (np.asarray(centre, float) + radius * unit_centres @ rotation.T,
            radius * np.asarray(unit_radii, float))
