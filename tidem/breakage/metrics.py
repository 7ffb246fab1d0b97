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
* :func:`breakage_counts`: breakage events by generation and by size.

Indices are fractions (0.0106 for 1.06 %).  Masses are the particles' (equal
density: proportional to r^3, or r^2 for disks); pass ``masses`` to weigh them.
"""

from __future__ import annotations

import numpy as np

__all__ = ["psd_by_mass", "sieve_sizes", "retained", "marsal_breakage", "marsal_bg",
           "hardin_breakage", "breakage_counts"]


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


def hardin_breakage(radii0, radii, d_cut: float = 0.074e-3, masses0=None, masses=None,
                    dim: int = 3, points: int = 4000) -> float:
    """Hardin's relative breakage B_r = B_t / B_p over log10(d) from ``d_cut`` to the
    largest initial size: B_p = integral of (1 - passing0), B_t = integral of
    (passing - passing0)."""
    dmax = 2.0 * float(max(np.max(radii0), np.max(radii)))
    if not d_cut < dmax:
        raise ValueError(f"hardin_breakage: d_cut {d_cut} must be below the largest size {dmax}")
    grid = np.geomspace(d_cut, dmax * 1.0001, points)
    f0 = psd_by_mass(radii0, grid, masses0, dim)
    f1 = psd_by_mass(radii, grid, masses, dim)
    x = np.log10(grid)
    potential = np.trapezoid(1.0 - f0, x)
    return float(np.trapezoid(f1 - f0, x) / potential) if potential > 0 else 0.0


def breakage_counts(events: list[dict], bins=None) -> dict:
    """Events in all, by parent generation and, with ``bins`` (diameters), by size."""
    gen = np.array([e["generation"] for e in events], int)
    out = {"breakages": int(len(events)),
           "by_generation": {int(g): int(np.sum(gen == g)) for g in np.unique(gen)}}
    if bins is not None:
        d = np.array([e["diameter"] for e in events], float)
        out["by_size"] = np.histogram(d, bins=bins)[0].tolist()
    return out
