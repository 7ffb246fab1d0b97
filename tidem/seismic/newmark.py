"""Newmark's rigid sliding block (Newmark 1965): permanent displacement of a
slope under a base acceleration, from the slope's yield acceleration.

The block slides relative to the base while the driving acceleration exceeds
the yield acceleration a_y, or while it is still sliding: the relative
velocity obeys ``dv/dt = a_drive(t) - a_y`` while ``v > 0`` or
``a_drive > a_y``, and never becomes negative (one-way, downslope sliding);
``two_way`` lets it slide back as well (the symmetric block of a horizontal
base).  ``a_drive`` is the inertial acceleration pushing the block downslope:
``-a_base . e_downslope``.

Closed form used by the tests: a rectangular pulse of amplitude A > a_y for a
time T gives ``d = A (A - a_y) T^2 / (2 a_y)`` (sliding lasts ``A T / a_y``).
"""

from __future__ import annotations

import math

import numpy as np

from .signals import G

__all__ = ["sliding_block", "pulse_displacement", "yield_acceleration_infinite_slope",
           "yield_acceleration_from_fos", "newmark_estimate"]


def sliding_block(t, a_drive, a_yield: float, two_way: bool = False) -> dict:
    """Integrate the block over the samples ``t`` of ``a_drive``; returns
    ``displacement`` and ``velocity`` histories (relative to the base) and the
    final ``permanent`` displacement.  The driving acceleration is taken as
    piecewise linear between samples; each step integrates exactly while the
    block keeps sliding, and stops it where the velocity would cross zero."""
    t = np.asarray(t, float)
    a = np.asarray(a_drive, float)
    if t.shape != a.shape or t.ndim != 1 or len(t) < 2:
        raise ValueError("sliding_block: t and a_drive must be equal 1-D series of >= 2 values")
    if not a_yield > 0:
        raise ValueError(f"sliding_block: a_yield must be > 0, got {a_yield}")
    v = np.zeros_like(t)
    d = np.zeros_like(t)
    vk = dk = 0.0
    for k in range(len(t) - 1):
        h = t[k + 1] - t[k]
        vk, dk = _step(vk, dk, a[k], a[k + 1], h, a_yield, two_way)
        v[k + 1], d[k + 1] = vk, dk
    return {"t": t, "displacement": d, "velocity": v, "permanent": float(d[-1])}


def _step(v, d, a0, a1, h, ay, two_way):
    """One sample interval, split at the sign changes of the excess
    acceleration and at the stop, in a few sub-steps (exact for linear a)."""
    n = 8   # sub-steps: the pulse edges and stops are resolved to h/8
    for j in range(n):
        s0, s1 = a0 + (a1 - a0) * j / n, a0 + (a1 - a0) * (j + 1) / n
        dt = h / n
        v, d = _sub(v, d, s0, s1, dt, ay, two_way)
    return v, d


def _sub(v, d, s0, s1, dt, ay, two_way):
    # resisting acceleration opposes the sliding direction (or the drive, at rest)
    sign = 1.0 if v > 0 else (-1.0 if v < 0 else 0.0)
    if sign == 0.0:
        if 0.5 * (s0 + s1) > ay:
            sign = 1.0
        elif two_way and 0.5 * (s0 + s1) < -ay:
            sign = -1.0
        else:
            return 0.0, d
    e0, e1 = s0 - sign * ay, s1 - sign * ay
    v1 = v + 0.5 * (e0 + e1) * dt
    if v1 * sign < 0.0:   # stops inside the sub-step: at the root of v(t)
        tau = _stop_time(v, e0, (e1 - e0) / dt, dt)
        d += v * tau + 0.5 * e0 * tau**2 + (e1 - e0) / dt * tau**3 / 6.0
        return 0.0, d
    d += v * dt + (2.0 * e0 + e1) * dt**2 / 6.0
    return v1, d


def _stop_time(v, e0, slope, dt):
    """First tau in (0, dt] where v + e0 tau + slope tau^2 / 2 = 0."""
    if abs(slope) < 1e-300:
        return min(dt, -v / e0) if e0 != 0 else dt
    disc = e0 * e0 - 2.0 * slope * v
    roots = [(-e0 + sgn * math.sqrt(max(disc, 0.0))) / slope for sgn in (1.0, -1.0)]
    good = [r for r in roots if 0.0 < r <= dt * (1 + 1e-12)]
    return min(good) if good else dt


def pulse_displacement(amplitude: float, duration: float, a_yield: float) -> float:
    """Closed form for a rectangular pulse: A (A - a_y) T^2 / (2 a_y), zero if A <= a_y."""
    if amplitude <= a_yield:
        return 0.0
    return amplitude * (amplitude - a_yield) * duration**2 / (2.0 * a_yield)


def yield_acceleration_infinite_slope(phi_deg: float, beta_deg: float, g: float = G) -> float:
    """Horizontal yield acceleration of a dry cohesionless infinite slope
    (block on a plane of friction angle phi inclined at beta, pushed
    downslope by a horizontal inertial force): a_y = g tan(phi - beta)."""
    return g * math.tan(math.radians(phi_deg - beta_deg)) if phi_deg > beta_deg else 0.0


def yield_acceleration_from_fos(fos: float, beta_deg: float, g: float = G) -> float:
    """Along-slope yield acceleration from a static factor of safety
    (Newmark 1965): a_y = (FoS - 1) g sin(beta)."""
    return max(0.0, (fos - 1.0) * g * math.sin(math.radians(beta_deg)))


def newmark_estimate(signal, a_yield: float, downslope=(1.0, 0.0), direction=(1.0, 0.0),
                     samples_per_cycle: int = 400, two_way: bool = False) -> dict:
    """Permanent displacement of a block under a signal applied along
    ``direction`` (unit vector of the base motion) for a slope whose downslope
    horizontal direction is ``downslope``; ``a_yield`` [m/s^2]."""
    duration = signal.duration
    f = getattr(signal, "frequency", None)
    n = int(samples_per_cycle * (duration * f if f else 1.0)) + 1
    if getattr(signal, "t", None) is not None:
        n = max(n, 4 * len(signal.t))
    t = np.linspace(0.0, duration, max(n, 2))
    proj = float(np.dot(np.asarray(direction, float), np.asarray(downslope, float)))
    a_drive = -signal.acceleration(t) * proj
    if not a_yield > 0:
        return {"a_yield": float(a_yield), "permanent": math.inf, "t": t, "displacement": None}
    out = sliding_block(t, a_drive, a_yield, two_way=two_way)
    out["a_yield"] = float(a_yield)
    return out
