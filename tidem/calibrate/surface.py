"""Quadratic response surfaces, one per load step (seed 000 eq. 3).

``s_k(x) = a + sum_i b_i x_i + sum_i c_i x_i^2`` in normalised parameters; with
``cross=True`` the terms ``d_ij x_i x_j`` (i < j) are added.  A surface is fitted
to every response component at once (a column per load step and curve): by
solving the square system when the design has as many points as terms (seed
000's 7 points for 3 parameters), by least squares otherwise.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

__all__ = ["QuadraticSurface", "n_terms"]


def n_terms(n: int, cross: bool) -> int:
    return 1 + 2 * n + (n * (n - 1) // 2 if cross else 0)


def _pairs(n: int) -> list[tuple[int, int]]:
    return list(itertools.combinations(range(n), 2))


def _features(x: np.ndarray, cross: bool) -> np.ndarray:
    x = np.atleast_2d(np.asarray(x, float))
    parts = [np.ones((x.shape[0], 1)), x, x * x]
    if cross:
        pairs = _pairs(x.shape[1])
        if pairs:
            parts.append(np.column_stack([x[:, i] * x[:, j] for i, j in pairs]))
    return np.hstack(parts)


@dataclass
class QuadraticSurface:
    """Coefficients ``a`` (m,), ``b`` and ``c`` (m, n), ``d`` (m, pairs) for m
    response components in n normalised parameters."""

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    d: np.ndarray | None = None

    @property
    def n(self) -> int:
        return self.b.shape[1]

    @property
    def cross(self) -> bool:
        return self.d is not None and self.d.size > 0

    @classmethod
    def fit(cls, x, y, cross: bool = False) -> "QuadraticSurface":
        """Fit to design points ``x`` (p, n) and responses ``y`` (p, m)."""
        x = np.atleast_2d(np.asarray(x, float))
        y = np.asarray(y, float)
        if y.ndim == 1:
            y = y[:, None]
        p, n = x.shape
        if y.shape[0] != p:
            raise ValueError(f"response surface: {p} design points but {y.shape[0]} responses")
        need = n_terms(n, cross)
        if p < need:
            raise ValueError(f"response surface: {need} coefficients need at least {need} design points, got {p}")
        F = _features(x, cross)
        if p == need:
            coef = np.linalg.solve(F, y)   # seed 000: 7 equations, 7 unknowns
        else:
            coef, *_ = np.linalg.lstsq(F, y, rcond=None)
        if np.linalg.matrix_rank(F) < need:
            raise ValueError("response surface: the design does not determine every coefficient")
        a, b, c = coef[0], coef[1:1 + n].T, coef[1 + n:1 + 2 * n].T
        d = coef[1 + 2 * n:].T if cross else None
        return cls(a, b, c, d)

    @classmethod
    def from_table(cls, table) -> "QuadraticSurface":
        """From rows ``a, b_1..b_n, c_1..c_n`` (seed 000 Tables 2-4 layout), one per load step."""
        t = np.asarray(table, float)
        n = (t.shape[1] - 1) // 2
        if t.shape[1] != 1 + 2 * n:
            raise ValueError(f"response surface table: rows need 1 + 2 n columns, got {t.shape[1]}")
        return cls(t[:, 0], t[:, 1:1 + n], t[:, 1 + n:])

    def table(self) -> np.ndarray:
        """Rows ``a, b..., c..., (d...)`` per component."""
        parts = [self.a[:, None], self.b, self.c] + ([self.d] if self.cross else [])
        return np.hstack(parts)

    def __call__(self, x) -> np.ndarray:
        """Responses (m,) at one point, or (p, m) at several."""
        x = np.asarray(x, float)
        single = x.ndim == 1
        X = np.atleast_2d(x)
        out = self.a + X @ self.b.T + (X * X) @ self.c.T
        if self.cross:
            pairs = _pairs(self.n)
            out = out + np.column_stack([X[:, i] * X[:, j] for i, j in pairs]) @ self.d.T
        return out[0] if single else out

    def jacobian(self, x) -> np.ndarray:
        """d s / d x (m, n) at one point."""
        x = np.asarray(x, float)
        jac = self.b + 2.0 * self.c * x
        if self.cross:
            for k, (i, j) in enumerate(_pairs(self.n)):
                jac[:, i] += self.d[:, k] * x[j]
                jac[:, j] += self.d[:, k] * x[i]
        return jac
