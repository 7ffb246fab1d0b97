"""Breakage measures: the size distribution by mass and the indices built on it.

* :func:`psd_by_mass`: fraction of the mass passing each sieve (particles of
  diameter below the sieve size), at any time;
* :func:`marsal_breakage`: Marsal's index as seed 003 eq. 11 writes it,
  ``B_m = sum_k |W_k,initial - W_k,final|`` over the fractions retained on each
  sieve (the pan included); :func:`marsal_bg` is Marsal's (1967) own B_g, the
  sum of the positive differences only (half of eq. 11 when the masses agree);
* :func:`hardin_breakage`: Hardin's (1985) relative breakage B_r = B_t / B_p, the
  area between the initial and current gradation curves over the area between the
  initial curve and the cut-off size (0.074 mm for soils), on a log-size axis;
* :func:`einav_breakage`: Einav's (2007) B_r*, the same area between the initial
  and current curves over the area between the initial curve and the ultimate
  fractal one, F_u = (d / d_M)^(3 - D) (D = 2.6 for rockfill, as seed 003's PSD);
* :func:`breakage_counts`: breakage events by generation and by size.

Indices are fractions (0.0106 for 1.06 %).  Masses are the particles' (equal
density: proportional to r^3, or r^2 for disks); pass ``masses`` to weigh them.
"""

from __future__ import annotations

import numpy as np

__all__ = ["psd_by_mass", "sieve_sizes", "retained", "marsal_breakage", "marsal_bg",
           "hardin_breakage", "einav_breakage", "breakage_counts"]


def _masses(radii, masses, dim: int) -> np.ndarray:
    r = np.asarray(radii, float)
    return r ** dim if masses is None else np.asarray(masses, float)


def sieve_sizes(radii, count: int = 20, d_min: float | None = None) -> np.ndarray:
    """Sieve openings (diameters) spaced evenly in log size from ``d_min`` (default:
    half the smallest diameter) to just above the largest diameter."""
    d = 2.0 * np.asarray(radii, float)
    lo = 0.5 * d.min() if d_min is None else d_min
    return np.geomspace(lo, d.max() * 1.0001, count)


def psd_by_mass(radii, sieves, masses=None, dim: int = 3) -> np.ndarray:
    """Fraction of the mass passing each sieve (diameter < sieve opening)."""
    d = 2.0 * np.asarray(radii, float)
    m = _masses(radii, masses, dim)
    order = np.argsort(d)
    cum = np.concatenate([[0.0], np.cumsum(m[order])])
    k = np.searchsorted(d[order], np.asarray(sieves, float), side="left")
    return cum[k] / cum[-1]


def retained(radii, sieves, masses=None, dim: int = 3) -> np.ndarray:
    """Fraction of the mass retained on each sieve, coarsest last, and in the
    pan (first entry): the differences of the passing curve."""
    passing = psd_by_mass(radii, sieves, masses, dim)
    return np.diff(np.concatenate([[0.0], passing, [1.0]]))


def marsal_breakage(radii0, radii, sieves=None, masses0=None, masses=None, dim: int = 3) -> float:
    """Seed 003 eq. 11: B_m = sum over sieves of |retained before - retained now|."""
    s = sieve_sizes(radii0) if sieves is None else sieves
    return float(np.sum(np.abs(retained(radii0, s, masses0, dim) - retained(radii, s, masses, dim))))


def marsal_bg(radii0, radii, sieves=None, masses0=None, masses=None, dim: int = 3) -> float:
    """Marsal's B_g: the sum of the decreases of the fractions retained on each sieve."""
    s = sieve_sizes(radii0) if sieves is None else sieves
    dw = retained(radii0, s, masses0, dim) - retained(radii, s, masses, dim)
    return float(np.sum(dw[dw > 0]))


def _log_area(d_lo: float, d_hi: float, curve_hi, curve_lo, points: int) -> float:
    """Integral over log10(d) from d_lo to d_hi of curve_hi(d) - curve_lo(d)."""
    grid = np.geomspace(d_lo, d_hi, points)
    return float(np.trapezoid(curve_hi(grid) - curve_lo(grid), np.log10(grid)))


def hardin_breakage(radii0, radii, d_cut: float = 0.074e-3, masses0=None, masses=None,
                    dim: int = 3, points: int = 4000) -> float:
    """Hardin's relative breakage B_r = B_t / B_p over log10(d) from ``d_cut`` to the
    largest initial size: B_p = integral of (1 - passing0), B_t = integral of
    (passing - passing0)."""
    dmax = 2.0 * float(max(np.max(radii0), np.max(radii)))
    if not d_cut < dmax:
        raise ValueError(f"hardin_breakage: d_cut {d_cut} must be below the largest size {dmax}")
    before = lambda g: psd_by_mass(radii0, g, masses0, dim)   # noqa: E731
    now = lambda g: psd_by_mass(radii, g, masses, dim)        # noqa: E731
    potential = _log_area(d_cut, dmax * 1.0001, np.ones_like, before, points)
    return _log_area(d_cut, dmax * 1.0001, now, before, points) / potential \
        if potential > 0 else 0.0


def einav_breakage(radii0, radii, d_min: float | None = None, fractal_dimension: float = 2.6,
                   masses0=None, masses=None, dim: int = 3, points: int = 4000) -> float:
    """Einav's B_r* = integral (passing - passing0) / integral (F_u - passing0) over
    log10(d) from ``d_min`` (default: the smallest size now) to the largest initial
    size d_M, with the ultimate distribution F_u = (d / d_M)^(3 - D)."""
    dmax = 2.0 * float(np.max(radii0)) * 1.0001
    lo = 2.0 * float(min(np.min(radii0), np.min(radii))) if d_min is None else float(d_min)
    if not 0 < lo < dmax:
        raise ValueError(f"einav_breakage: d_min {lo} must be in (0, {dmax})")
    if not 0 < fractal_dimension < 3:
        raise ValueError(f"einav_breakage: fractal_dimension must be in (0, 3), got "
                         f"{fractal_dimension}")
    before = lambda g: psd_by_mass(radii0, g, masses0, dim)   # noqa: E731
    now = lambda g: psd_by_mass(radii, g, masses, dim)        # noqa: E731
    ultimate = lambda g: (g / dmax) ** (3.0 - fractal_dimension)   # noqa: E731
    potential = _log_area(lo, dmax, ultimate, before, points)
    return _log_area(lo, dmax, now, before, points) / potential if potential > 0 else 0.0


def breakage_counts(events: list[dict], bins=None) -> dict:
    """Events in all, by parent generation and, with ``bins`` (diameters), by size."""
    gen = np.array([e["generation"] for e in events], int)
    out = {"breakages": int(len(events)),
           "by_generation": {int(g): int(np.sum(gen == g)) for g in np.unique(gen)}}
    if bins is not None:
        d = np.array([e["diameter"] for e in events], float)
        out["by_size"] = np.histogram(d, bins=bins)[0].tolist()
    return out
