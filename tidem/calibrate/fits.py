"""Post-processing fits of lab-test curves: strength, dilatancy, moduli, cyclic laws.

Conventions (geotechnical, as in the seed papers' plots)
--------------------------------------------------------
* Stresses: compression positive, SI units (Pa). ``sigma1 >= sigma3`` in compression.
* Strains: compression positive. ``eps1`` is the axial strain (shortening > 0) and
  ``eps_v`` the volumetric strain with *contraction positive* (dilation < 0). In 3D
  ``eps_v = eps1 + 2 eps3`` (triaxial), in 2D it is the areal strain ``eps1 + eps2``
  (biaxial). Seed 001 eq. 6-8 write strain as ``(L - L0) / ((L0 + L) / 2)``, which is
  negative for shortening: pass ``eps1 = -(H - H0) / ((H0 + H) / 2)``.
* Deviator ``q = sigma1 - sigma3`` (for triaxial compression seed 003 eq. 3 reduces to it).
* Angles are returned in degrees.

Every fit returns a :class:`Fit`: named parameters, the coefficient of determination
``r2`` in the space where the fit is made (log10 space for log-space regressions; NaN
for quantities that are read off a curve rather than regressed), the number of points
used, and ``predict`` to evaluate the fitted law.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

__all__ = [
    "Fit", "Branch", "CycleMeasures",
    "PA_SEED000", "PA_SEED003",
    "mobilised_friction_angle", "friction_angles", "mohr_coulomb_envelope",
    "dilatancy_angle", "secant_modulus_e50", "initial_tangent_modulus", "hyperbolic_fit",
    "plastic_strain_law", "fit_plastic_strain_law",
    "power_law", "fit_power_law", "fit_weibull", "fit_pressure_dependence", "fit_janbu", "fit_resilient_modulus",
    "split_branches", "constrained_modulus", "compression_index", "oedometer_indices",
    "cycle_markers", "cyclic_measures",
]

PA_SEED000 = 100.0e3  # atmospheric pressure used by seed 000 eq. 14-16 [Pa]
PA_SEED003 = 101.4e3  # atmospheric pressure used by seed 003 eq. 12-14 [Pa]


@dataclass(frozen=True)
class Fit:
    """Result of one fit: ``params`` by name, ``r2``, points used, and the fitted law."""

    name: str
    params: dict[str, float]
    r2: float = math.nan
    n_points: int = 0
    model: Callable[..., np.ndarray] | None = field(default=None, repr=False, compare=False)

    def __getitem__(self, key: str) -> float:
        return self.params[key]

    def predict(self, *x) -> np.ndarray:
        """Evaluate the fitted law at ``x`` (same arguments as the data it was fitted to)."""
        if self.model is None:
            raise ValueError(f"{self.name}: this result is read off a curve and has no law to evaluate")
        return self.model(*(np.asarray(v, dtype=np.float64) for v in x))


# --------------------------------------------------------------------------
# input checks and small regressions shared by the fits
# --------------------------------------------------------------------------
def _array(where: str, name: str, values, min_points: int = 1) -> np.ndarray:
    a = np.asarray(values, dtype=np.float64)
    if a.ndim != 1:
        raise ValueError(f"{where}: {name} must be one-dimensional, got shape {a.shape}")
    if a.size < min_points:
        raise ValueError(f"{where}: needs at least {min_points} points in {name}, got {a.size}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{where}: {name} has non-finite values")
    return a


def _arrays(where: str, min_points: int, **named) -> list[np.ndarray]:
    arrays = [_array(where, name, values, min_points) for name, values in named.items()]
    sizes = {a.size for a in arrays}
    if len(sizes) > 1:
        shapes = ", ".join(f"{name} {a.size}" for name, a in zip(named, arrays))
        raise ValueError(f"{where}: arrays differ in length ({shapes})")
    return arrays


def _require_non_decreasing(where: str, name: str, x: np.ndarray) -> None:
    if np.any(np.diff(x) < 0.0):
        k = int(np.argmax(np.diff(x) < 0.0))
        raise ValueError(f"{where}: {name} must not decrease (it does after sample {k}); "
                         f"pass the monotonic part of the curve")
    if x[-1] <= x[0]:
        raise ValueError(f"{where}: {name} spans no range")


def _r2(y: np.ndarray, y_fit: np.ndarray) -> float:
    total = float(np.sum((y - y.mean()) ** 2))
    residual = float(np.sum((y - y_fit) ** 2))
    if total == 0.0:
        return 1.0 if residual == 0.0 else math.nan
    return 1.0 - residual / total


def _linear_fit(where: str, x: np.ndarray, y: np.ndarray) -> tuple[float, float, float]:
    """Least-squares ``y = slope x + intercept``; returns (slope, intercept, r2)."""
    if x.size < 2 or np.ptp(x) == 0.0:
        raise ValueError(f"{where}: needs at least 2 points at distinct abscissae, got {x.size}")
    slope, intercept = np.polyfit(x, y, 1)
    return float(slope), float(intercept), _r2(y, slope * x + intercept)


def _at_first_reach(where: str, along: np.ndarray, values: np.ndarray, level: float) -> float:
    """``values`` where ``along`` first reaches ``level`` going up, interpolated between samples."""
    reached = np.nonzero(along >= level)[0]
    if reached.size == 0:
        raise ValueError(f"{where}: the curve never reaches {level:g}")
    k = int(reached[0])
    if k == 0:
        return float(values[0])
    t = (level - along[k - 1]) / (along[k] - along[k - 1])
    return float(values[k - 1] + t * (values[k] - values[k - 1]))


# --------------------------------------------------------------------------
# strength: friction angles and the Mohr-Coulomb envelope
# --------------------------------------------------------------------------
def mobilised_friction_angle(sigma1, sigma3) -> np.ndarray:
    """phi_mob = asin((s1 - s3) / (s1 + s3)) in degrees, sample by sample (cohesionless)."""
    s1, s3 = _arrays("mobilised_friction_angle", 1, sigma1=sigma1, sigma3=sigma3)
    total = s1 + s3
    if np.any(total <= 0.0):
        raise ValueError("mobilised_friction_angle: sigma1 + sigma3 must be positive (compression positive)")
    return np.degrees(np.arcsin(np.clip((s1 - s3) / total, -1.0, 1.0)))


def friction_angles(sigma1, sigma3, residual_fraction: float = 0.2, eps1=None) -> Fit:
    """Peak and residual mobilised friction angle of one (sigma1, sigma3) history
    (in 2D biaxial tests pass the minor principal stress sigma2 as sigma3).

    Peak: the largest mobilised angle. Residual: the mean over the last
    ``residual_fraction`` of the curve, by sample count, or by the eps1 range when
    ``eps1`` is given (then eps1 must not decrease). Params: ``phi_peak_deg``,
    ``phi_residual_deg``, ``phi_residual_std_deg``, ``peak_index``.
    """
    where = "friction_angles"
    if not 0.0 < residual_fraction <= 1.0:
        raise ValueError(f"{where}: residual_fraction must be in (0, 1], got {residual_fraction}")
    phi = mobilised_friction_angle(sigma1, sigma3)
    if phi.size < 2:
        raise ValueError(f"{where}: needs at least 2 points, got {phi.size}")
    if eps1 is None:
        tail = phi[-max(1, int(round(residual_fraction * phi.size))):]
    else:
        (e1,) = _arrays(where, 2, eps1=eps1)
        if e1.size != phi.size:
            raise ValueError(f"{where}: eps1 has {e1.size} points, the stresses {phi.size}")
        _require_non_decreasing(where, "eps1", e1)
        tail = phi[e1 >= e1[-1] - residual_fraction * (e1[-1] - e1[0])]
    peak = int(np.argmax(phi))
    return Fit("friction_angles", {
        "phi_peak_deg": float(phi[peak]), "phi_residual_deg": float(tail.mean()),
        "phi_residual_std_deg": float(tail.std()), "peak_index": float(peak),
    }, n_points=int(phi.size))


def strain_window_peak(eps1, values, window: float) -> tuple[float, float]:
    """The largest mean of ``values`` over consecutive windows of ``eps1`` of
    width ``window`` (from the first eps1), and the middle eps1 of that window.

    Why: the largest single sample of a noisy curve grows with the number of
    samples taken, so two tests sampled at different rates (a servo checked
    every 5 or every 50 steps) would not compare; a mean over a strain window
    does not depend on the sampling."""
    where = "strain_window_peak"
    e1, y = _arrays(where, 1, eps1=eps1, values=values)
    if e1.size != y.size:
        raise ValueError(f"{where}: eps1 has {e1.size} points, values {y.size}")
    if not window > 0:
        raise ValueError(f"{where}: window must be > 0, got {window}")
    k = np.floor((e1 - e1[0]) / window).astype(np.int64)
    bins, inverse = np.unique(k, return_inverse=True)
    means = np.bincount(inverse, weights=y) / np.bincount(inverse)
    best = int(np.argmax(means))
    return float(means[best]), float(e1[0] + (bins[best] + 0.5) * window)


def mohr_coulomb_envelope(sigma1, sigma3, cohesion: bool = True) -> Fit:
    """Mohr-Coulomb envelope |tau| = c + sigma tan(phi) (seed 001 eq. 3) from failure states.

    Fitted as the straight line t = a + s tan(alpha) through the circle tops,
    t = (s1 - s3)/2 against s = (s1 + s3)/2 (the K_f line), which is tangent-exact for a
    Mohr-Coulomb material: sin(phi) = tan(alpha), c = a / cos(phi). With
    ``cohesion=False`` the line goes through the origin (c = 0). Works for 2D and 3D
    alike since only sigma1 and sigma3 enter. Params: ``c``, ``phi_deg``, ``slope``,
    ``intercept``; ``predict(sigma)`` gives the envelope tau.
    """
    where = "mohr_coulomb_envelope"
    s1, s3 = _arrays(where, 1 if not cohesion else 2, sigma1=sigma1, sigma3=sigma3)
    s, t = 0.5 * (s1 + s3), 0.5 * (s1 - s3)
    if cohesion:
        slope, intercept, r2 = _linear_fit(where, s, t)
    else:
        slope, intercept = float(np.dot(s, t) / np.dot(s, s)), 0.0
        r2 = _r2(t, slope * s) if s.size > 1 else math.nan
    if not 0.0 <= slope < 1.0:
        raise ValueError(f"{where}: fitted sin(phi) = {slope:.4g} is outside [0, 1); check the stress states")
    phi = math.asin(slope)
    c = intercept / math.cos(phi)
    tan_phi = math.tan(phi)
    return Fit("mohr_coulomb_envelope", {"c": c, "phi_deg": math.degrees(phi), "slope": slope,
                                         "intercept": intercept},
               r2=r2, n_points=int(s.size), model=lambda sigma: c + sigma * tan_phi)


# --------------------------------------------------------------------------
# dilatancy
# --------------------------------------------------------------------------
def dilatancy_angle(eps1, eps_v=None, *, eps_lateral=None, dim: int = 3, window: float = 0.1,
                    strain_range: tuple[float, float] | None = None) -> Fit:
    """Maximum dilatancy angle psi of a monotonic biaxial (dim=2) or triaxial (dim=3) curve.

    psi = asin(-r / (2 - r)) with r = d eps_v / d eps1 (compression and contraction
    positive, so dilation gives psi > 0). This is the Mohr-Coulomb plastic-potential
    value for triaxial compression (Vermeer & de Borst 1984, d eps3 = (d eps_v - d eps1)/2)
    and, with the areal strain eps_v = eps1 + eps2, the Mohr-circle value
    -(d eps1 + d eps2)/(d eps1 - d eps2) of plane strain: one expression for both.
    Give ``eps_v``, or ``eps_lateral`` (eps3 in 3D, eps2 in 2D) and ``dim`` to form
    eps_v = eps1 + (dim - 1) eps_lateral.

    r is the slope of a straight-line fit over a sliding eps1 window of width ``window``
    times the eps1 span; the window with the largest psi is reported (params ``psi_deg``,
    ``rate`` = -r, ``eps1_start``, ``eps1_end``; r2 of that window's fit). With
    ``strain_range=(lo, hi)`` one fit over that eps1 range is made instead.
    """
    where = "dilatancy_angle"
    if (eps_v is None) == (eps_lateral is None):
        raise ValueError(f"{where}: give exactly one of eps_v and eps_lateral")
    if dim not in (2, 3):
        raise ValueError(f"{where}: dim must be 2 or 3, got {dim}")
    if eps_v is None:
        e1, lateral = _arrays(where, 3, eps1=eps1, eps_lateral=eps_lateral)
        ev = e1 + (dim - 1) * lateral
    else:
        e1, ev = _arrays(where, 3, eps1=eps1, eps_v=eps_v)
    _require_non_decreasing(where, "eps1", e1)
    if strain_range is not None:
        lo, hi = strain_range
        inside = (e1 >= lo) & (e1 <= hi)
        if np.count_nonzero(inside) < 3:
            raise ValueError(f"{where}: fewer than 3 points with eps1 in [{lo:g}, {hi:g}]")
        rate, _, r2 = _linear_fit(where, e1[inside], ev[inside])
        start, stop = float(e1[inside][0]), float(e1[inside][-1])
        n_used = int(np.count_nonzero(inside))
    else:
        rate, r2, start, stop, n_used = _steepest_dilation(where, e1, ev, window)
    sin_psi = -rate / (2.0 - rate)
    return Fit("dilatancy_angle", {"psi_deg": math.degrees(math.asin(np.clip(sin_psi, -1.0, 1.0))),
                                   "rate": -rate, "eps1_start": start, "eps1_end": stop},
               r2=r2, n_points=n_used)


def _steepest_dilation(where: str, e1: np.ndarray, ev: np.ndarray, window: float):
    """Sliding-window slope d eps_v / d eps1 (cumulative sums); the most negative one wins."""
    if not 0.0 < window <= 1.0:
        raise ValueError(f"{where}: window must be in (0, 1], got {window}")
    width = window * (e1[-1] - e1[0])
    starts = np.arange(e1.size)
    stops = np.searchsorted(e1, e1 + width, side="right")  # exclusive
    # whole windows only (not cut short by the end of the curve); the last sample in a
    # window lies up to one spacing before its end
    keep = (stops - starts >= 3) & (e1[-1] - e1 >= 0.999 * width)
    if not np.any(keep):
        raise ValueError(f"{where}: no eps1 window of width {window:g} x span holds 3 points")
    starts, stops = starts[keep], stops[keep]
    x0 = e1[0]
    x = e1 - x0  # shift for conditioning of the sums
    cx, cy = np.concatenate([[0.0], np.cumsum(x)]), np.concatenate([[0.0], np.cumsum(ev)])
    cxx, cxy = np.concatenate([[0.0], np.cumsum(x * x)]), np.concatenate([[0.0], np.cumsum(x * ev)])
    n = (stops - starts).astype(np.float64)
    sx, sy = cx[stops] - cx[starts], cy[stops] - cy[starts]
    sxx, sxy = cxx[stops] - cxx[starts], cxy[stops] - cxy[starts]
    slopes = (n * sxy - sx * sy) / (n * sxx - sx * sx)
    best = int(np.argmin(slopes))
    i, j = int(starts[best]), int(stops[best])
    rate, _, r2 = _linear_fit(where, e1[i:j], ev[i:j])
    return rate, r2, float(e1[i]), float(e1[j - 1]), j - i


# --------------------------------------------------------------------------
# moduli of a monotonic stress-strain curve
# --------------------------------------------------------------------------
def _rising_branch(where: str, eps1, q) -> tuple[np.ndarray, np.ndarray, int]:
    """Samples from the start to the peak of q (inclusive), eps1 checked monotonic there."""
    e1, dq = _arrays(where, 3, eps1=eps1, q=q)
    peak = int(np.argmax(dq))
    if peak < 2:
        raise ValueError(f"{where}: the peak of q is at sample {peak}; needs a rising branch of 3+ points")
    _require_non_decreasing(where, "eps1 (up to the peak)", e1[:peak + 1])
    return e1[:peak + 1], dq[:peak + 1], peak


def secant_modulus_e50(eps1, q) -> Fit:
    """E50: secant modulus from the start of shearing to half the peak deviator.

    E50 = (q_peak / 2 - q0) / (eps1_50 - eps1_0), eps1_50 interpolated on the rising
    branch; q and eps1 are taken relative to their first sample only through q0 and eps1_0
    (q0 = 0 after isotropic consolidation). Params ``E50``, ``q_peak``, ``eps1_50``, ``peak_index``.
    """
    where = "secant_modulus_e50"
    e1, dq, peak = _rising_branch(where, eps1, q)
    half = 0.5 * dq[-1]
    if dq[0] >= half:
        raise ValueError(f"{where}: q starts at {dq[0]:g}, not below half the peak {half:g}")
    eps50 = _at_first_reach(where, dq, e1, half)
    return Fit("secant_modulus_e50", {"E50": (half - dq[0]) / (eps50 - e1[0]), "q_peak": float(dq[-1]),
                                      "eps1_50": eps50, "peak_index": float(peak)},
               n_points=int(e1.size))


def initial_tangent_modulus(eps1, q, q_fraction: float = 0.3) -> Fit:
    """Initial tangent modulus: straight-line fit of q on eps1 up to ``q_fraction`` x q_peak.

    Params ``E_i`` (slope) and ``intercept``; r2 of the line.
    """
    where = "initial_tangent_modulus"
    if not 0.0 < q_fraction <= 1.0:
        raise ValueError(f"{where}: q_fraction must be in (0, 1], got {q_fraction}")
    e1, dq, _ = _rising_branch(where, eps1, q)
    limit = q_fraction * dq[-1]
    reached = np.nonzero(dq >= limit)[0]
    stop = int(reached[0]) + 1 if reached.size else dq.size
    if stop < 3:
        raise ValueError(f"{where}: only {stop} points below {q_fraction:g} x q_peak; sample more densely")
    slope, intercept, r2 = _linear_fit(where, e1[:stop], dq[:stop])
    return Fit("initial_tangent_modulus", {"E_i": slope, "intercept": intercept}, r2=r2, n_points=stop,
               model=lambda e: slope * e + intercept)


def hyperbolic_fit(eps1, q, q_range: tuple[float, float] = (0.7, 0.95)) -> Fit:
    """Duncan & Chang (1970) hyperbola q = eps / (a + b eps) on the rising branch.

    Linear fit of eps/q on eps over the samples with q between ``q_range`` fractions of
    the peak (Duncan & Chang's 70 % and 95 % points), eps and q taken relative to the
    first sample. Params ``E_i`` = 1/a (the initial modulus of Janbu's law, seed 003
    eq. 12), ``q_ult`` = 1/b and ``R_f`` = q_peak / q_ult.
    """
    where = "hyperbolic_fit"
    e1, dq, _ = _rising_branch(where, eps1, q)
    e, qq = e1 - e1[0], dq - dq[0]
    lo, hi = q_range
    inside = (qq >= lo * qq[-1]) & (qq <= hi * qq[-1]) & (e > 0.0)
    if np.count_nonzero(inside) < 2:
        raise ValueError(f"{where}: fewer than 2 points with q in [{lo:g}, {hi:g}] x q_peak")
    b, a, r2 = _linear_fit(where, e[inside], e[inside] / qq[inside])
    if a <= 0.0 or b <= 0.0:
        raise ValueError(f"{where}: the curve is not hyperbolic (a = {a:.3g}, b = {b:.3g})")
    eps0, q0 = float(e1[0]), float(dq[0])
    return Fit("hyperbolic_fit", {"E_i": 1.0 / a, "q_ult": 1.0 / b, "R_f": float(qq[-1]) * b},
               r2=r2, n_points=int(np.count_nonzero(inside)),
               model=lambda eps: q0 + (eps - eps0) / (a + b * (eps - eps0)))


# --------------------------------------------------------------------------
# seed 003 eq. 8: plastic strain accumulation with the number of cycles
# --------------------------------------------------------------------------
def plastic_strain_law(n, alpha: float, beta: float, gamma: float) -> np.ndarray:
    """Seed 003 eq. 8: eps_p = alpha N^beta / (1 + gamma N^beta); tends to alpha/gamma."""
    x = np.power(np.asarray(n, dtype=np.float64), beta)
    return alpha * x / (1.0 + gamma * x)


def _eq8_start(n: np.ndarray, eps: np.ndarray) -> tuple[float, float, float]:
    """Starting values: for a fixed beta eq. 8 is linear in (alpha, gamma), since
    eps = alpha x - gamma x eps with x = N^beta; scan beta and keep the best model fit."""
    best, best_sse = (float(eps.max() / n.max()), 0.5, 0.0), math.inf
    for beta in np.linspace(0.05, 2.5, 50):
        x = n ** beta
        (alpha, gamma), *_ = np.linalg.lstsq(np.column_stack([x, -x * eps]), eps, rcond=None)
        if gamma < 0.0:
            alpha, gamma = float(np.dot(x, eps) / np.dot(x, x)), 0.0
        if alpha <= 0.0:
            continue
        sse = float(np.sum((plastic_strain_law(n, alpha, beta, gamma) - eps) ** 2))
        if sse < best_sse:
            best, best_sse = (float(alpha), float(beta), float(gamma)), sse
    return best


def fit_plastic_strain_law(n, eps_p, p0: Sequence[float] | None = None) -> Fit:
    """Nonlinear least-squares fit of seed 003 eq. 8 to accumulated plastic strain vs N.

    |alpha| > 0 (alpha < 0 for a negative, dilative curve), beta in (0, 10], gamma >= 0.
    Starting values from a beta scan (see ``_eq8_start``) unless ``p0 = (alpha, beta,
    gamma)`` is given. Params ``alpha``, ``beta``, ``gamma`` and ``asymptote`` =
    alpha/gamma (inf when gamma = 0); r2 in linear space.
    """
    from scipy.optimize import curve_fit

    where = "fit_plastic_strain_law"
    nn, eps = _arrays(where, 4, n=n, eps_p=eps_p)
    if np.any(nn < 0.0):
        raise ValueError(f"{where}: the cycle numbers N must be >= 0")
    if np.unique(nn[nn > 0.0]).size < 3:
        raise ValueError(f"{where}: needs at least 3 distinct N > 0")
    if not np.any(eps != 0.0):
        raise ValueError(f"{where}: eps_p is zero everywhere; nothing to fit")
    # a dilative (negative) volumetric curve is fitted by magnitude, alpha takes the sign
    sign = -1.0 if eps.mean() < 0.0 else 1.0
    eps = sign * eps
    start = (abs(p0[0]), p0[1], p0[2]) if p0 is not None else _eq8_start(nn, eps)
    lower, upper = [1e-300, 1e-6, 0.0], [np.inf, 10.0, np.inf]
    start = np.clip(np.asarray(start, dtype=np.float64), lower, upper)
    try:
        (alpha, beta, gamma), _ = curve_fit(plastic_strain_law, nn, eps, p0=start, bounds=(lower, upper),
                                            maxfev=20000, xtol=1e-12, ftol=1e-12, gtol=1e-12)
    except RuntimeError as error:
        raise ValueError(f"{where}: least squares did not converge ({error})") from None
    alpha, beta, gamma = sign * float(alpha), float(beta), float(gamma)
    eps = sign * eps
    return Fit("plastic_strain_law", {"alpha": alpha, "beta": beta, "gamma": gamma,
                                      "asymptote": alpha / gamma if gamma > 0.0 else math.copysign(math.inf, alpha)},
               r2=_r2(eps, plastic_strain_law(nn, alpha, beta, gamma)), n_points=int(nn.size),
               model=lambda x: plastic_strain_law(x, alpha, beta, gamma))


# --------------------------------------------------------------------------
# power laws: seed 000 eq. 14-16, Janbu (seed 003 eq. 12-13), seed 003 eq. 14
# --------------------------------------------------------------------------
def power_law(x, coefficient: float, exponent: float, x_ref: float = 1.0) -> np.ndarray:
    """y = coefficient (x / x_ref)^exponent."""
    return coefficient * np.power(np.asarray(x, dtype=np.float64) / x_ref, exponent)


def _check_method(where: str, method: str) -> None:
    if method not in ("log", "nonlinear"):
        raise ValueError(f"{where}: method must be 'log' or 'nonlinear', got {method!r}")


def fit_power_law(x, y, x_ref: float = 1.0, method: str = "log") -> Fit:
    """Fit y = coefficient (x / x_ref)^exponent.

    ``method='log'``: linear regression of log10 y on log10(x / x_ref) (r2 in log space);
    ``'nonlinear'``: least squares on y itself, started from the log fit (r2 in linear
    space). Params ``coefficient``, ``exponent``.
    """
    where = "fit_power_law"
    _check_method(where, method)
    xx, yy = _arrays(where, 2, x=x, y=y)
    if np.any(xx <= 0.0) or np.any(yy <= 0.0) or x_ref <= 0.0:
        raise ValueError(f"{where}: x, y and x_ref must be positive for a power law")
    exponent, log_coefficient, r2 = _linear_fit(where, np.log10(xx / x_ref), np.log10(yy))
    coefficient = 10.0 ** log_coefficient
    if method == "nonlinear":
        from scipy.optimize import curve_fit

        (coefficient, exponent), _ = curve_fit(lambda v, a, b: power_law(v, a, b, x_ref), xx, yy,
                                               p0=(coefficient, exponent), maxfev=20000)
        coefficient, exponent = float(coefficient), float(exponent)
        r2 = _r2(yy, power_law(xx, coefficient, exponent, x_ref))
    return Fit("power_law", {"coefficient": coefficient, "exponent": exponent}, r2=r2,
               n_points=int(xx.size), model=lambda v: power_law(v, coefficient, exponent, x_ref))


def fit_weibull(strengths) -> Fit:
    """Weibull modulus and characteristic strength of a sample of strengths:
    survival P_s = exp(-(sigma / sigma0)^m) (seed 003 eq. 6 at one size), fitted by
    maximum likelihood (the modulus solves the usual score equation by bisection;
    sigma0 follows).  ``r2`` is that of the Weibull plot, ln ln(1 / P_s) against
    ln sigma, with median ranks P_s = 1 - (i - 0.3) / (n + 0.4).  Params ``m``,
    ``sigma0``; ``predict(sigma)`` gives P_s."""
    where = "fit_weibull"
    (s,) = _arrays(where, 3, strengths=strengths)
    if np.any(s <= 0.0):
        raise ValueError(f"{where}: strengths must be positive")
    ln = np.log(np.sort(s))

    def score(m):      # d/dm of the log-likelihood, after eliminating sigma0
        w = np.exp(m * (ln - ln.max()))
        return np.sum(w * ln) / np.sum(w) - 1.0 / m - ln.mean()

    lo, hi = 1e-3, 1e3
    if not score(lo) < 0 < score(hi):
        raise ValueError(f"{where}: the strengths do not bracket a Weibull modulus")
    for _ in range(200):
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if score(mid) < 0 else (lo, mid)
    m = math.sqrt(lo * hi)
    sigma0 = float(np.mean(np.exp(m * ln)) ** (1.0 / m))
    n = s.size
    ps = 1.0 - (np.arange(1, n + 1) - 0.3) / (n + 0.4)
    y = np.log(np.log(1.0 / ps))
    r2 = _r2(y, m * (ln - math.log(sigma0)))
    return Fit("weibull", {"m": m, "sigma0": sigma0}, r2=r2, n_points=int(n),
               model=lambda v: np.exp(-(v / sigma0) ** m))


def fit_pressure_dependence(sigma3, parameters: Mapping[str, object], pa: float = PA_SEED000,
                            method: str = "log") -> dict[str, Fit]:
    """Seed 000 eq. 14-16: each micro-parameter k = coefficient (sigma3 / Pa)^exponent.

    ``parameters`` maps a name (``kn``, ``ks``, ``f`` ...) to its values at the
    ``sigma3`` levels; returns one :func:`fit_power_law` result per name.
    """
    return {name: fit_power_law(sigma3, values, x_ref=pa, method=method) for name, values in parameters.items()}


def fit_janbu(pressure, modulus, pa: float = PA_SEED003, method: str = "log") -> Fit:
    """Janbu (1963) law E = K Pa (P / Pa)^n, seed 003 eq. 12 (E_i) and eq. 13 (E_ur, K_ur, n_ur).

    ``pressure`` is the confining pressure P, ``pa`` the atmospheric pressure in the
    same unit as P and E. In log space lg(E / Pa) = lg K + n lg(P / Pa) (seed 003 Fig. 14).
    Params ``K``, ``n``.
    """
    power = fit_power_law(pressure, modulus, x_ref=pa, method=method)
    K, n = power["coefficient"] / pa, power["exponent"]
    return Fit("janbu", {"K": K, "n": n}, r2=power.r2, n_points=power.n_points,
               model=lambda p: K * pa * np.power(p / pa, n))


def _resilient_law(pa: float):
    def law(columns, a1, a2, a3, a4):
        p, s_l, u_a = columns
        return a1 * pa * np.power(p / pa, a2) * np.power(s_l, a3) * np.power(u_a, a4)
    return law


def fit_resilient_modulus(pressure, stress_level, amplitude, modulus, pa: float = PA_SEED003,
                          method: str = "log") -> Fit:
    """Seed 003 eq. 14: E_ur = alpha1 Pa (P/Pa)^alpha2 S_L^alpha3 U_a^alpha4.

    ``method='log'``: multiple linear regression of lg E_ur on lg(P/Pa), lg S_L, lg U_a
    (r2 in log space); ``'nonlinear'``: least squares on E_ur started from it. Params
    ``alpha1`` ... ``alpha4``; ``predict(P, S_L, U_a)``. (Seed 003 reports alpha1 = 968.08,
    alpha2 = 0.22344, alpha3 = -0.38318, alpha4 = -0.40809, R^2 = 0.9644.)
    """
    where = "fit_resilient_modulus"
    _check_method(where, method)
    p, s_l, u_a, e = _arrays(where, 4, pressure=pressure, stress_level=stress_level, amplitude=amplitude,
                             modulus=modulus)
    if min(p.min(), s_l.min(), u_a.min(), e.min()) <= 0.0:
        raise ValueError(f"{where}: pressures, stress levels, amplitudes and moduli must be positive")
    design = np.column_stack([np.ones_like(p), np.log10(p / pa), np.log10(s_l), np.log10(u_a)])
    if np.linalg.matrix_rank(design) < 4:
        raise ValueError(f"{where}: P, S_L and U_a must each vary independently across the tests")
    y = np.log10(e / pa)
    coefficients, *_ = np.linalg.lstsq(design, y, rcond=None)
    alphas = [10.0 ** coefficients[0], *coefficients[1:]]
    r2 = _r2(y, design @ coefficients)
    law = _resilient_law(pa)
    if method == "nonlinear":
        from scipy.optimize import curve_fit

        alphas, _ = curve_fit(law, (p, s_l, u_a), e, p0=alphas, maxfev=20000)
        r2 = _r2(e, law((p, s_l, u_a), *alphas))
    a1, a2, a3, a4 = (float(a) for a in alphas)
    return Fit("resilient_modulus", {"alpha1": a1, "alpha2": a2, "alpha3": a3, "alpha4": a4}, r2=r2,
               n_points=int(p.size), model=lambda pp, sl, ua: law((pp, sl, ua), a1, a2, a3, a4))


# --------------------------------------------------------------------------
# branches of a loading history (oedometer load / unload / reload, cyclic loops)
# --------------------------------------------------------------------------
class Branch(NamedTuple):
    """A monotonic stretch of a history: samples ``start`` .. ``stop - 1``.

    Consecutive branches share the reversal sample (``next.start == prev.stop - 1``),
    so each one plots as a continuous line. ``kind`` is ``loading`` (the first rising
    branch), ``unloading`` (falling) or ``reloading`` (rising after an unloading; the
    name is kept after it passes the previous maximum).
    """

    kind: str
    start: int
    stop: int


def _reversals(values: np.ndarray, tol: float) -> list[int]:
    """Indices of turning points; a reversal counts once the value has come back by > tol
    from its running extreme, and the direction is unknown until it first moves by > tol."""
    turns: list[int] = []
    direction, extreme = 0, 0
    for k in range(1, values.size):
        if direction == 0:
            if abs(values[k] - values[0]) > tol:
                direction, extreme = (1 if values[k] > values[0] else -1), k
        elif direction * (values[k] - values[extreme]) > 0.0:
            extreme = k
        elif direction * (values[extreme] - values[k]) > tol:
            turns.append(extreme)
            direction, extreme = -direction, k
    return turns


def split_branches(values, tol: float | None = None) -> list[Branch]:
    """Split a stress history into monotonic branches at its reversals.

    A reversal is registered when the value comes back by more than ``tol`` from its
    running extreme (default 1 % of the range), so servo noise does not split branches.
    """
    where = "split_branches"
    v = _array(where, "values", values, 2)
    tol = 0.01 * float(np.ptp(v)) if tol is None else float(tol)
    if tol < 0.0:
        raise ValueError(f"{where}: tol must be >= 0, got {tol}")
    bounds = [0, *_reversals(v, tol), v.size - 1]
    branches: list[Branch] = []
    for start, end in zip(bounds[:-1], bounds[1:]):
        if end <= start:
            continue
        rising = v[end] >= v[start]
        kind = "unloading" if not rising else ("reloading" if branches else "loading")
        branches.append(Branch(kind, start, end + 1))
    return branches


def _first_branch(where: str, branches: list[Branch], kind: str) -> Branch:
    for branch in branches:
        if branch.kind == kind:
            return branch
    raise ValueError(f"{where}: the history has no {kind} branch")


# --------------------------------------------------------------------------
# oedometer
# --------------------------------------------------------------------------
def constrained_modulus(sigma_v, eps_v, sigma_a: float, sigma_b: float, method: str = "secant",
                        tol: float | None = None) -> Fit:
    """Oedometer (constrained) modulus Es = d sigma_v / d eps_v between sigma_a < sigma_b.

    Read on the first loading branch (see :func:`split_branches`): ``'secant'`` uses eps_v
    where sigma_v first reaches each stress (seed 002: Es = 120 MN/m2 between 500 and
    1000 kPa); ``'regression'`` fits eps_v on sigma_v over the samples in between (r2 of
    that line). Params ``Es``, ``sigma_a``, ``sigma_b``.
    """
    where = "constrained_modulus"
    if not sigma_b > sigma_a:
        raise ValueError(f"{where}: needs sigma_a < sigma_b, got {sigma_a:g} and {sigma_b:g}")
    if method not in ("secant", "regression"):
        raise ValueError(f"{where}: method must be 'secant' or 'regression', got {method!r}")
    sv, ev = _arrays(where, 2, sigma_v=sigma_v, eps_v=eps_v)
    branch = _first_branch(where, split_branches(sv, tol), "loading")
    s, e = sv[branch.start:branch.stop], ev[branch.start:branch.stop]
    if s[0] > sigma_a or s.max() < sigma_b:
        raise ValueError(f"{where}: the first loading branch spans {s[0]:g}..{s.max():g}, "
                         f"not {sigma_a:g}..{sigma_b:g}")
    if method == "secant":
        eps_a, eps_b = (_at_first_reach(where, s, e, level) for level in (sigma_a, sigma_b))
        if eps_b == eps_a:
            raise ValueError(f"{where}: eps_v does not change between the two stresses")
        return Fit("constrained_modulus", {"Es": (sigma_b - sigma_a) / (eps_b - eps_a), "sigma_a": sigma_a,
                                           "sigma_b": sigma_b}, n_points=int(s.size))
    inside = (s >= sigma_a) & (s <= sigma_b)
    slope, _, r2 = _linear_fit(where, s[inside], e[inside])
    return Fit("constrained_modulus", {"Es": 1.0 / slope, "sigma_a": sigma_a, "sigma_b": sigma_b}, r2=r2,
               n_points=int(np.count_nonzero(inside)))


def compression_index(sigma_v, e, sigma_range: tuple[float, float] | None = None) -> Fit:
    """Slope index -de / d log10(sigma_v) of one branch of e-log sigma_v.

    On a loading branch this is the compression index Cc, on an unloading branch the
    swelling index Cs (both positive). Straight-line fit of e on log10 sigma_v over the
    samples with sigma_v in ``sigma_range`` (all by default). Params ``index``,
    ``e_at_unit_stress`` (the intercept, e at sigma_v = 1 in the input unit).
    """
    where = "compression_index"
    s, ee = _arrays(where, 2, sigma_v=sigma_v, e=e)
    if np.any(s <= 0.0):
        raise ValueError(f"{where}: sigma_v must be positive for a log axis")
    if sigma_range is not None:
        inside = (s >= sigma_range[0]) & (s <= sigma_range[1])
        s, ee = s[inside], ee[inside]
    slope, intercept, r2 = _linear_fit(where, np.log10(s), ee)
    return Fit("compression_index", {"index": -slope, "e_at_unit_stress": intercept}, r2=r2,
               n_points=int(s.size), model=lambda sig: intercept + slope * np.log10(sig))


def oedometer_indices(sigma_v, e, loading_range: tuple[float, float] | None = None,
                      unloading_range: tuple[float, float] | None = None,
                      tol: float | None = None) -> dict[str, Fit]:
    """Compression index Cc (first loading branch) and swelling index Cs (first unloading branch)."""
    where = "oedometer_indices"
    s, ee = _arrays(where, 2, sigma_v=sigma_v, e=e)
    branches = split_branches(s, tol)
    result = {}
    for key, kind, limits in (("Cc", "loading", loading_range), ("Cs", "unloading", unloading_range)):
        branch = _first_branch(where, branches, kind)
        result[key] = compression_index(s[branch.start:branch.stop], ee[branch.start:branch.stop], limits)
    return result


# --------------------------------------------------------------------------
# cyclic loading: per-cycle plastic and resilient strain, loop area, resilient modulus
# --------------------------------------------------------------------------
@dataclass(frozen=True)
class CycleMeasures:
    """Per-cycle measures of a cyclic history (seed 003 Fig. 7a: A start, C peak, D end).

    Arrays indexed by complete cycle: ``n`` cycle number; ``eps_start``/``eps_peak``/
    ``eps_end`` the axial strains at A, C, D; ``q_min``/``q_max``; ``plastic`` = eps_D -
    eps_A; ``plastic_accumulated`` = eps_D - eps_A of the first cycle; ``resilient`` =
    eps_C - eps_D; ``resilient_modulus`` = (q_C - q_D) / (eps_C - eps_D);
    ``loop_area`` the area enclosed in the q-eps1 plane (the loop closed by the chord
    D-A; energy dissipated per unit volume, seed 001's plastic work) and ``work`` the
    net work of q over the cycle, integral q d eps1.
    """

    n: np.ndarray
    eps_start: np.ndarray
    eps_peak: np.ndarray
    eps_end: np.ndarray
    q_min: np.ndarray
    q_max: np.ndarray
    plastic: np.ndarray
    plastic_accumulated: np.ndarray
    resilient: np.ndarray
    resilient_modulus: np.ndarray
    loop_area: np.ndarray
    work: np.ndarray


def cycle_markers(q, tol: float | None = None) -> np.ndarray:
    """Cycle number per sample from the reversals of q: a rising branch and the falling one
    after it form a cycle (numbered from 1); a trailing rise alone starts the next cycle."""
    dq = _array("cycle_markers", "q", q, 2)
    markers = np.zeros(dq.size, dtype=np.int64)
    cycle = 0
    for branch in split_branches(dq, tol):
        if branch.kind != "unloading":
            cycle += 1
        markers[branch.start:branch.stop] = max(cycle, 1)
    return markers


def _cycle_spans(cycle: np.ndarray) -> list[tuple[int, int, int]]:
    """(number, start, stop) per cycle; a span includes the next cycle's first sample so
    consecutive loops share their end point. Markers <= 0 (pre-cycling) are skipped."""
    if np.any(np.diff(cycle) < 0):
        raise ValueError("cyclic_measures: cycle markers must not decrease")
    numbers = [int(c) for c in np.unique(cycle) if c > 0]
    spans = []
    for c in numbers:
        idx = np.nonzero(cycle == c)[0]
        spans.append((c, int(idx[0]), min(int(idx[-1]) + 2, cycle.size)))
    return spans


def _shoelace(x: np.ndarray, y: np.ndarray) -> float:
    return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


def _trapezoid(x: np.ndarray, y: np.ndarray) -> float:
    return 0.5 * float(np.sum((y[1:] + y[:-1]) * np.diff(x)))


def cyclic_measures(eps1, q, cycle=None, tol: float | None = None) -> CycleMeasures:
    """Per-cycle plastic and resilient axial strain, loop area and resilient modulus.

    ``cycle`` gives the cycle number of each sample (non-decreasing; <= 0 before cycling
    starts); without it, cycles are found from the reversals of q (:func:`cycle_markers`).
    A cycle whose peak is its last sample (loading not yet followed by unloading) is
    left out.
    """
    where = "cyclic_measures"
    e1, dq = _arrays(where, 3, eps1=eps1, q=q)
    if cycle is None:
        markers = cycle_markers(dq, tol)
    else:
        markers = np.asarray(cycle)
        if markers.shape != e1.shape:
            raise ValueError(f"{where}: cycle has shape {markers.shape}, eps1 has {e1.shape}")
    rows = []
    for number, start, stop in _cycle_spans(markers):
        x, y = e1[start:stop], dq[start:stop]
        peak = int(np.argmax(y))
        if peak == y.size - 1 or y.size < 3:
            continue
        rows.append((number, x[0], x[peak], x[-1], y.min(), y[peak],
                     (y[peak] - y[-1]) / (x[peak] - x[-1]) if x[peak] != x[-1] else math.nan,
                     _shoelace(x, y), _trapezoid(x, y)))
    if not rows:
        raise ValueError(f"{where}: no complete load-unload cycle found")
    table = np.array(rows, dtype=np.float64)
    eps_a, eps_c, eps_d = table[:, 1], table[:, 2], table[:, 3]
    return CycleMeasures(
        n=table[:, 0].astype(np.int64), eps_start=eps_a, eps_peak=eps_c, eps_end=eps_d,
        q_min=table[:, 4], q_max=table[:, 5], plastic=eps_d - eps_a,
        plastic_accumulated=eps_d - eps_a[0], resilient=eps_c - eps_d,
        resilient_modulus=table[:, 6], loop_area=table[:, 7], work=table[:, 8])
