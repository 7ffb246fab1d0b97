"""Base-excitation signals: acceleration, velocity and displacement, consistent and drift-free.

Two kinds of signal:

* :class:`HarmonicSignal`, the built-in one (seed 004 §4.1: "five cycles of
  sinusoid with a peak ground acceleration of 0.2 g"): defined through its
  displacement ``u(t) = (A / w^2) W(t) (1 - cos w t)``, w = 2 pi f, so that
  velocity and acceleration are its exact derivatives.  Without a taper
  (W = 1) the acceleration is ``A cos w t`` — the phase of a harmonic
  acceleration whose velocity ``(A / w) sin w t`` starts at rest and has zero
  mean, so the base oscillates by ``A / w^2`` about a fixed offset instead of
  drifting (a sine started at rest drifts at A / w); after an integer number
  of cycles it is back at rest where it started.  ``taper_cycles`` ramps W
  smoothly (sin^2) from 0 to 1 at the start and back to 0 at the end, so the
  acceleration also starts and ends at zero.
* :class:`RecordSignal`, a user time series (CSV: time and acceleration, in g
  or m/s^2): an optional taper, then the baseline correction that makes the
  base end at rest where it started (a constant plus linear acceleration
  offset, Boore 2001 style), integrated by the trapezoidal rule, which
  integrates the linear baseline exactly, so the corrected acceleration,
  velocity and displacement stay consistent with each other.

Every signal answers ``acceleration(t)``, ``velocity(t)``, ``displacement(t)``
(numpy, vectorised; zero before the start and frozen after the end) and
``duration``.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

G = 9.81   # m/s^2, the g of "PGA 0.2 g" (the World's default gravity)

__all__ = ["G", "HarmonicSignal", "RecordSignal", "read_record", "signal_from_spec",
           "cumulative_trapezoid"]


def _taper(t, duration: float, ramp: float):
    """sin^2 ramps of length ``ramp`` at both ends of [0, duration]: the window
    W and its first two derivatives (W, W', W'' vanish at both ends)."""
    t = np.asarray(t, float)
    w = np.ones_like(t)
    dw = np.zeros_like(t)
    ddw = np.zeros_like(t)
    if ramp <= 0.0:
        return w, dw, ddw
    k = math.pi / (2.0 * ramp)
    for s, sign in ((t, 1.0), (duration - t, -1.0)):   # start ramp, end ramp (mirrored)
        on = s < ramp
        w[on] = np.sin(k * s[on]) ** 2
        dw[on] = sign * k * np.sin(2.0 * k * s[on])
        ddw[on] = 2.0 * k * k * np.cos(2.0 * k * s[on])
    return w, dw, ddw


class HarmonicSignal:
    """``cycles`` cycles of a harmonic base acceleration of amplitude ``pga``
    [m/s^2] (``pga_g`` in g) at ``frequency`` [Hz], optionally tapered over
    ``taper_cycles`` at each end; ``direction`` the unit vector it acts along."""

    kind = "harmonic"

    def __init__(self, frequency: float, cycles: float, pga: float | None = None,
                 pga_g: float | None = None, taper_cycles: float = 0.0):
        if (pga is None) == (pga_g is None):
            raise ValueError("harmonic signal: give pga [m/s^2] or pga_g [g], not both")
        self.pga = float(pga if pga is not None else pga_g * G)
        if not self.pga > 0:
            raise ValueError(f"harmonic signal: pga must be > 0, got {self.pga}")
        if not frequency > 0:
            raise ValueError(f"harmonic signal: frequency must be > 0, got {frequency}")
        if not cycles > 0:
            raise ValueError(f"harmonic signal: cycles must be > 0, got {cycles}")
        if not 0.0 <= taper_cycles <= 0.5 * cycles:
            raise ValueError(f"harmonic signal: taper_cycles must be in [0, cycles/2], "
                             f"got {taper_cycles}")
        self.frequency = float(frequency)
        self.cycles = float(cycles)
        self.taper_cycles = float(taper_cycles)
        self.omega = 2.0 * math.pi * self.frequency
        self.duration = self.cycles / self.frequency

    @property
    def displacement_amplitude(self) -> float:
        """A / w^2: the half range of the untapered base displacement."""
        return self.pga / self.omega**2

    def _parts(self, t):
        t = np.clip(np.asarray(t, float), 0.0, self.duration)
        w, dw, ddw = _taper(t, self.duration, self.taper_cycles / self.frequency)
        c, s = np.cos(self.omega * t), np.sin(self.omega * t)
        # f = 1 - cos(wt) and its derivatives
        return w, dw, ddw, 1.0 - c, self.omega * s, self.omega**2 * c

    def displacement(self, t):
        w, _, _, f, _, _ = self._parts(t)
        return self.displacement_amplitude * w * f

    def velocity(self, t):
        w, dw, _, f, df, _ = self._parts(t)
        v = self.displacement_amplitude * (dw * f + w * df)
        return np.where(np.asarray(t, float) > self.duration, 0.0, v)

    def acceleration(self, t):
        w, dw, ddw, f, df, ddf = self._parts(t)
        a = self.displacement_amplitude * (ddw * f + 2.0 * dw * df + w * ddf)
        t = np.asarray(t, float)
        return np.where((t > self.duration) | (t < 0.0), 0.0, a)

    def describe(self) -> dict:
        return {"kind": self.kind, "pga": self.pga, "pga_g": self.pga / G,
                "frequency": self.frequency, "cycles": self.cycles,
                "taper_cycles": self.taper_cycles, "duration": self.duration,
                "displacement_amplitude": self.displacement_amplitude}


def cumulative_trapezoid(y, t) -> np.ndarray:
    """Running trapezoidal integral of ``y`` over ``t``, starting at 0."""
    y, t = np.asarray(y, float), np.asarray(t, float)
    out = np.zeros_like(y)
    out[1:] = np.cumsum(0.5 * (y[1:] + y[:-1]) * np.diff(t))
    return out


def _baseline(t, a):
    """Coefficients (c0, c1) of the acceleration offset c0 + c1 t whose removal
    brings the trapezoidal velocity and displacement back to 0 at the end."""
    cols = []
    for basis in (np.ones_like(t), t):
        v = cumulative_trapezoid(basis, t)
        cols.append((v[-1], cumulative_trapezoid(v, t)[-1]))
    v = cumulative_trapezoid(a, t)
    rhs = np.array([v[-1], cumulative_trapezoid(v, t)[-1]])
    return np.linalg.solve(np.array(cols).T, rhs)


class RecordSignal:
    """A recorded acceleration history ``acceleration`` [m/s^2] at ``times`` [s]
    (increasing, from any start: shifted to 0), tapered over ``taper`` seconds
    at each end, baseline-corrected (``correct``) and integrated."""

    kind = "record"

    def __init__(self, times, acceleration, taper: float = 0.0, correct: bool = True,
                 source: str | None = None):
        t = np.asarray(times, float)
        a = np.asarray(acceleration, float)
        if t.ndim != 1 or t.shape != a.shape or len(t) < 3:
            raise ValueError("record signal: times and accelerations must be two equal 1-D "
                             f"series of at least 3 values, got {t.shape} and {a.shape}")
        if not np.all(np.isfinite(t)) or not np.all(np.isfinite(a)):
            raise ValueError("record signal: times and accelerations must be finite")
        if np.any(np.diff(t) <= 0):
            k = int(np.flatnonzero(np.diff(t) <= 0)[0]) + 1
            raise ValueError(f"record signal: times must increase (row {k + 1}: {t[k]:g} after "
                             f"{t[k - 1]:g})")
        t = t - t[0]
        self.duration = float(t[-1])
        if not 0.0 <= taper <= 0.5 * self.duration:
            raise ValueError(f"record signal: taper must be in [0, duration/2], got {taper}")
        a = a * _taper(t, self.duration, taper)[0]
        self.baseline = (0.0, 0.0)
        if correct:
            self.baseline = tuple(float(c) for c in _baseline(t, a))
            a = a - self.baseline[0] - self.baseline[1] * t
        self.t, self.a = t, a
        self.v = cumulative_trapezoid(a, t)
        self.u = cumulative_trapezoid(self.v, t)
        self.taper, self.correct, self.source = float(taper), bool(correct), source
        self.pga = float(np.max(np.abs(a)))

    def acceleration(self, t):
        return np.interp(t, self.t, self.a, left=0.0, right=0.0)

    def velocity(self, t):
        """Exact integral of the piecewise-linear acceleration (so ``velocity`` is
        the derivative of ``displacement`` everywhere)."""
        t = np.clip(np.asarray(t, float), 0.0, self.duration)
        k = np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, len(self.t) - 2)
        h = t - self.t[k]
        slope = (self.a[k + 1] - self.a[k]) / (self.t[k + 1] - self.t[k])
        return self.v[k] + self.a[k] * h + 0.5 * slope * h * h

    def displacement(self, t):
        """Integral of :meth:`velocity`; at the samples it differs from the
        trapezoidal ``u`` by the trapezoid's own error (second order)."""
        t = np.clip(np.asarray(t, float), 0.0, self.duration)
        k = np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, len(self.t) - 2)
        h = t - self.t[k]
        slope = (self.a[k + 1] - self.a[k]) / (self.t[k + 1] - self.t[k])
        return self._u_exact[k] + self.v[k] * h + 0.5 * self.a[k] * h * h + slope * h**3 / 6.0

    @property
    def _u_exact(self) -> np.ndarray:
        if not hasattr(self, "_u_cache"):
            dt = np.diff(self.t)
            slope = np.diff(self.a) / dt
            du = self.v[:-1] * dt + 0.5 * self.a[:-1] * dt**2 + slope * dt**3 / 6.0
            self._u_cache = np.concatenate([[0.0], np.cumsum(du)])
        return self._u_cache

    def describe(self) -> dict:
        return {"kind": self.kind, "source": self.source, "samples": len(self.t),
                "duration": self.duration, "pga": self.pga, "pga_g": self.pga / G,
                "taper": self.taper, "baseline_correction": list(self.baseline),
                "final_velocity": float(self.velocity(self.duration)),
                "final_displacement": float(self.displacement(self.duration))}


def read_record(path, units: str = "g", time_step: float | None = None,
                taper: float = 0.0, correct: bool = True) -> RecordSignal:
    """A :class:`RecordSignal` from a CSV file: two columns (time [s],
    acceleration), or one column (acceleration) with ``time_step``; a header
    row is skipped; ``units`` "g" or "m/s2"."""
    if units not in ("g", "m/s2"):
        raise ValueError(f"record {path}: units {units!r} is not one of g, m/s2")
    rows = []
    with open(path, newline="", encoding="utf-8") as handle:
        for k, row in enumerate(csv.reader(handle)):
            cells = [c.strip() for c in row if c.strip()]
            if not cells or cells[0].startswith("#"):
                continue
            try:
                rows.append([float(c) for c in cells])
            except ValueError:
                if rows:
                    raise ValueError(f"record {path}: row {k + 1} is not numeric: {row}") from None
    if not rows:
        raise ValueError(f"record {path}: no numeric rows")
    width = {len(r) for r in rows}
    if len(width) != 1 or width.pop() not in (1, 2):
        raise ValueError(f"record {path}: every row must hold (time, acceleration) or one "
                         "acceleration")
    data = np.array(rows)
    if data.shape[1] == 1:
        if not time_step or time_step <= 0:
            raise ValueError(f"record {path}: a one-column record needs time_step > 0")
        t, a = np.arange(len(data)) * time_step, data[:, 0]
    else:
        if time_step is not None:
            raise ValueError(f"record {path}: has a time column; leave time_step unset")
        t, a = data[:, 0], data[:, 1]
    scale = G if units == "g" else 1.0
    return RecordSignal(t, a * scale, taper=taper, correct=correct, source=Path(path).name)


def signal_from_spec(spec: dict, frequency: float | None = None):
    """A signal from a case's ``signal:`` mapping (``frequency`` overrides the
    harmonic signal's, for a sweep over frequencies)."""
    kind = spec.get("type", "harmonic")
    if kind == "harmonic":
        return HarmonicSignal(frequency=frequency or spec["frequency"], cycles=spec["cycles"],
                              pga_g=spec["pga_g"], taper_cycles=spec.get("taper_cycles", 0.0))
    if kind == "record":
        return read_record(spec["path"], units=spec.get("units", "g"),
                           time_step=spec.get("time_step"), taper=spec.get("taper", 0.0),
                           correct=spec.get("baseline_correction", True))
    raise ValueError(f"signal type {kind!r} is not one of harmonic, record")
