"""The RMS objective of seed 000 eq. 13 on load steps of the measured curves.

Seed 000 compares the deviator at N load steps: ``J = sqrt(1/N sum_k (s_k(x) -
s_k^m)^2)`` (eq. 13).  :class:`LoadSteps` fixes those steps for each measured
curve, N axial strains evenly spaced up to the curve's last strain (eps_k =
k eps_max / N, k = 1..N), interpolates the measured deviator there and turns a
simulated curve into the same vector.  With several curves the residuals are
divided by each measured curve's peak deviator (``scale="peak"``) so every
pressure counts alike; ``scale="none"`` keeps eq. 13 in stress units.
Volumetric strain may be added (``targets=("q", "eps_v")``), scaled by the
largest measured |eps_v|.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .data import Curve

__all__ = ["LoadSteps", "rms"]


def rms(residuals) -> float:
    """Seed 000 eq. 13: the root mean square of the residuals."""
    r = np.asarray(residuals, float)
    return float(np.sqrt(np.mean(r * r)))


def _interp_curve(where: str, eps: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    x, y = np.asarray(x, float), np.asarray(y, float)
    if x.size < 2:
        raise ValueError(f"{where}: a curve with fewer than 2 points")
    if x[-1] < eps[-1] * (1.0 - 1e-6):
        raise ValueError(f"{where}: the curve stops at eps1 = {x[-1]:.4g}, before the last load step "
                         f"{eps[-1]:.4g}; raise test.max_strain")
    order = np.argsort(x, kind="stable")
    return np.interp(eps, x[order], y[order])


@dataclass
class LoadSteps:
    """Load steps of measured ``curves``: ``n`` strains per curve."""

    curves: list[Curve]
    n: int = 10
    targets: tuple = ("q",)
    scale: str = "peak"

    def __post_init__(self):
        if self.n < 1:
            raise ValueError(f"load steps: n must be >= 1, got {self.n}")
        if self.scale not in ("peak", "none"):
            raise ValueError(f"load steps: scale must be 'peak' or 'none', got {self.scale!r}")
        for t in self.targets:
            if t not in ("q", "eps_v"):
                raise ValueError(f"load steps: target {t!r} is not one of q, eps_v")
            if t == "eps_v" and any(c.eps_v is None for c in self.curves):
                raise ValueError("load steps: eps_v is a target but a measured curve has no eps_v column")
        self.strains = [np.arange(1, self.n + 1) * float(np.max(c.eps1)) / self.n for c in self.curves]
        self.measured = self._vector([{"eps1": c.eps1, "q": c.q, "eps_v": c.eps_v} for c in self.curves],
                                     "measured data")
        self.scales = self._scales()

    @property
    def pressures(self) -> list[float]:
        return [c.sigma3 for c in self.curves]

    @property
    def max_strain(self) -> float:
        return max(float(e[-1]) for e in self.strains)

    def _scales(self) -> np.ndarray:
        parts = []
        for c in self.curves:
            for t in self.targets:
                if self.scale == "none":
                    s = 1.0
                elif t == "q":
                    s = c.q_peak
                else:
                    s = max(float(np.max(np.abs(c.eps_v))), 1e-12)
                parts.append(np.full(self.n, s))
        return np.concatenate(parts)

    def _vector(self, curves: list[dict], where: str) -> np.ndarray:
        parts = []
        for eps, c in zip(self.strains, curves):
            for t in self.targets:
                parts.append(_interp_curve(where, eps, c["eps1"], c[t]))
        return np.concatenate(parts)

    def match(self, result: dict) -> list[dict]:
        """The simulated curves of ``result`` in the order of the measured ones."""
        by_pressure = {round(c["sigma3"], 6): c for c in result["curves"]}
        out = []
        for c in self.curves:
            sim = by_pressure.get(round(c.sigma3, 6))
            if sim is None:
                raise ValueError(f"objective: no simulated curve at sigma3 = {c.sigma3:g} Pa")
            out.append(sim)
        return out

    def response(self, result: dict) -> np.ndarray:
        """A simulator result (:mod:`.simulator`) as the load-step vector."""
        return self._vector(self.match(result), "simulated curve")

    def residuals(self, response) -> np.ndarray:
        """Scaled residuals (s_k(x) - s_k^m) / scale."""
        return (np.asarray(response, float) - self.measured) / self.scales

    def objective(self, response) -> float:
        """Seed 000 eq. 13 over every load step of every curve (scaled)."""
        return rms(self.residuals(response))

    def per_curve(self, response) -> list[dict]:
        """RMS of the deviator per curve, in Pa and as a fraction of its peak."""
        r = np.asarray(response, float) - self.measured
        out, k = [], 0
        for c in self.curves:
            for t in self.targets:
                part = r[k:k + self.n]
                k += self.n
                if t == "q":
                    value = rms(part)
                    out.append({"sigma3": c.sigma3, "rms_q": value, "rms_q_over_peak": value / c.q_peak,
                                "q_peak": c.q_peak})
        return out
