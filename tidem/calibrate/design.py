"""Experimental designs in normalised parameters (seed 000 eq. 4-5: x_bar = x / x_tilde).

Every design is an array of shape (points, n) of normalised coordinates around
the centre 1 (the current guess).  :func:`one_factor` is seed 000's: the
centre, then each parameter in turn at 1 + delta and 1 - delta (eq. 6-12,
delta = 0.1): 2 n + 1 points, exactly the coefficients of a quadratic without
cross terms (eq. 3).  :func:`central_composite` and :func:`box_behnken` also
determine the cross terms x_i x_j of a full quadratic.
"""

from __future__ import annotations

import itertools

import numpy as np

__all__ = ["SEED000_DELTA", "one_factor", "central_composite", "box_behnken", "make_design", "DESIGNS"]

SEED000_DELTA = 0.1   # seed 000, after eq. 12: delta k_n = delta k_s = delta f = 0.1


def _check(n: int, delta: float, where: str) -> None:
    if n < 1:
        raise ValueError(f"{where}: needs at least one parameter, got {n}")
    if not 0.0 < delta < 1.0:
        raise ValueError(f"{where}: delta must be in (0, 1), got {delta}")


def one_factor(n: int, delta: float = SEED000_DELTA) -> np.ndarray:
    """Seed 000 eq. 6-12: centre, then +delta, -delta on each parameter in turn."""
    _check(n, delta, "one_factor design")
    points = [np.ones(n)]
    for i in range(n):
        for sign in (1.0, -1.0):
            x = np.ones(n)
            x[i] += sign * delta
            points.append(x)
    return np.array(points)


def central_composite(n: int, delta: float = SEED000_DELTA, alpha: float | str = "face") -> np.ndarray:
    """Central composite design: the 2^n corners at +-delta, 2 n axial points at
    +-alpha delta and the centre.  ``alpha="face"`` (1, points inside the box of
    the corners: bounds are respected) or ``"rotatable"`` ((2^n)^(1/4)), or a number."""
    _check(n, delta, "central_composite design")
    a = {"face": 1.0, "rotatable": (2.0 ** n) ** 0.25}.get(alpha, alpha)
    if not isinstance(a, (int, float)) or not a > 0:
        raise ValueError(f"central_composite design: alpha must be 'face', 'rotatable' or > 0, got {alpha!r}")
    corners = np.array(list(itertools.product((-1.0, 1.0), repeat=n)))
    axial = np.vstack([s * a * np.eye(n)[i] for i in range(n) for s in (1.0, -1.0)])
    return 1.0 + delta * np.vstack([np.zeros((1, n)), corners, axial])


def box_behnken(n: int, delta: float = SEED000_DELTA) -> np.ndarray:
    """Box-Behnken design (n >= 3): the mid-edges of the cube (pairs of parameters
    at +-delta, the others at the centre) and the centre; no corner points."""
    _check(n, delta, "box_behnken design")
    if n < 3:
        raise ValueError(f"box_behnken design: needs at least 3 parameters, got {n}; use central_composite")
    points = [np.zeros(n)]
    for i, j in itertools.combinations(range(n), 2):
        for si, sj in itertools.product((-1.0, 1.0), repeat=2):
            x = np.zeros(n)
            x[i], x[j] = si, sj
            points.append(x)
    return 1.0 + delta * np.array(points)


DESIGNS = {"one_factor": one_factor, "central_composite": central_composite, "box_behnken": box_behnken}


def make_design(kind: str, n: int, delta: float = SEED000_DELTA) -> np.ndarray:
    """A design by name (one_factor, central_composite, box_behnken)."""
    if kind not in DESIGNS:
        raise ValueError(f"unknown design {kind!r}; allowed: {', '.join(DESIGNS)}")
    return DESIGNS[kind](n, delta)
