"""Minimisation of the objective: BFGS on a surface, least squares on the simulator.

* :func:`minimise` — seed 000's BFGS (scipy) on a smooth function of the
  normalised parameters; with bounds L-BFGS-B (the bounded variant of the same
  quasi-Newton update).
* :func:`uncertainty` — standard errors from the Jacobian of the residuals at the
  optimum: cov = s^2 (J^T J)^-1, s^2 = SSR / (m - p) (the usual linearised
  least-squares estimate).
* :func:`lm_step` — one Levenberg-Marquardt step from a finite-difference
  Jacobian, for the surrogate-free refinement on the simulator.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Minimum", "minimise", "uncertainty", "lm_step", "finite_difference_points"]


@dataclass
class Minimum:
    x: np.ndarray
    value: float
    iterations: int
    success: bool
    message: str


def minimise(fun, x0, jac=None, bounds=None) -> Minimum:
    """BFGS from ``x0`` (seed 000 eq. 13 solved by BFGS); L-BFGS-B when ``bounds``
    (a list of (lo, hi) per coordinate, None for open) is given."""
    from scipy.optimize import minimize

    x0 = np.asarray(x0, float)
    if bounds is None:
        res = minimize(fun, x0, jac=jac, method="BFGS", options={"gtol": 1e-10, "maxiter": 500})
    else:
        x0 = np.clip(x0, [lo if lo is not None else -np.inf for lo, _ in bounds],
                     [hi if hi is not None else np.inf for _, hi in bounds])
        res = minimize(fun, x0, jac=jac, method="L-BFGS-B", bounds=bounds,
                       options={"ftol": 1e-15, "gtol": 1e-10, "maxiter": 500})
    return Minimum(np.asarray(res.x, float), float(res.fun), int(res.nit), bool(res.success), str(res.message))


def uncertainty(jacobian, residuals) -> np.ndarray:
    """Standard errors of the parameters from the residual Jacobian (m, n) at the
    optimum; infinite where the data do not determine a parameter."""
    J = np.asarray(jacobian, float)
    r = np.asarray(residuals, float)
    m, n = J.shape
    dof = max(m - n, 1)
    s2 = float(r @ r) / dof
    JtJ = J.T @ J
    try:
        cov = s2 * np.linalg.inv(JtJ)
    except np.linalg.LinAlgError:
        return np.full(n, np.inf)
    return np.sqrt(np.clip(np.diag(cov), 0.0, None))


def finite_difference_points(x, h: float) -> np.ndarray:
    """``x`` and ``x + h e_i`` (forward differences), rows."""
    x = np.asarray(x, float)
    return np.vstack([x, x + h * np.eye(x.size)])


def lm_step(jacobian, residuals, damping: float, lower=None, upper=None, x=None) -> np.ndarray:
    """Levenberg-Marquardt step: (J^T J + lambda diag(J^T J)) delta = -J^T r,
    clipped so that x + delta stays within [lower, upper]."""
    J = np.asarray(jacobian, float)
    r = np.asarray(residuals, float)
    JtJ = J.T @ J
    A = JtJ + damping * np.diag(np.maximum(np.diag(JtJ), 1e-12 * max(np.trace(JtJ), 1e-300)))
    delta = np.linalg.lstsq(A, -J.T @ r, rcond=None)[0]
    if x is not None and (lower is not None or upper is not None):
        new = np.clip(np.asarray(x) + delta, lower, upper)
        delta = new - np.asarray(x)
    return delta
