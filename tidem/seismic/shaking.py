"""Shaking a fill from its base (seed 004 §4): the row of fixed base particles
("hard rock") is driven by the base velocity of a signal, monitors record the
response.

* :func:`shake` switches the base particles from fixed to velocity-driven and
  runs the signal in chunks of ``chunk_steps``; over each chunk the base moves
  at the chunk's mean velocity ``(u(t + h) - u(t)) / h``, so the base
  displacement equals the signal's ``u(t)`` exactly at every chunk end (no
  drift from integrating a sampled velocity).  Gravity stays on; local damping
  is lowered to ``damping`` for the dynamic phase (0.7 would damp the waves).
* Monitors: named points (crest, mid-slope, toe, base by default for a
  slope or a dyke), each a group of fill particles, those within ``radius``
  of its point, at least ``at_least`` of them (base: of the base
  particles).  A group's motion is that of its centre of mass (mass-weighted
  means): the contact forces between its own particles cancel in it, so the
  rattling of single disks does not reach its acceleration, which is the
  external force on the group over its mass.  Accelerations are the second
  differences of the recorded positions, the change of the chunk-mean
  velocity between chunks, the same estimator the base's chunked motion
  follows (so the base's peak is the PGA).  The maximum-acceleration profile:
  the fill in horizontal layers (by height at the start), each layer's
  centre-of-mass horizontal acceleration, its peak, and the amplification
  over the PGA.
* :func:`pseudo_static_yield`: the slope's yield acceleration measured by
  tilting gravity by k g horizontally, k stepped up until the criteria declare
  the slope failed (the pseudo-static coefficient at failure), for the
  Newmark estimate.

Lateral boundaries: a dyke stands free on its base row, which extends beyond
its toes (free field; the material beyond the toes is air).
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, field

import numpy as np

from ..stability import criteria as C
from ..stability.slope import Fill, judge

__all__ = ["Monitor", "default_monitors", "shake", "ShakeResult", "pseudo_static_yield",
           "chunk_acceleration"]


@dataclass
class Monitor:
    """A named group of particles whose mean motion is recorded."""

    name: str
    point: np.ndarray
    ids: np.ndarray
    mass: np.ndarray | None = None     # weights of the mean (the particles' masses)

    def weights(self) -> np.ndarray:
        m = np.ones(len(self.ids)) if self.mass is None else np.asarray(self.mass, float)
        return m / m.sum()


def _nearest_group(x, ids, point, radius, at_least: int = 3) -> np.ndarray:
    d = np.linalg.norm(x[ids] - point, axis=1)
    near = ids[d <= radius]
    if len(near) < at_least:
        near = ids[np.argsort(d)[:at_least]]
    return near


def default_monitors(fill: Fill, radius: float | None = None, points: dict | None = None,
                     at_least: int = 20) -> list:
    """Crest, mid-slope, toe (of the face descending towards +x) and base, or
    the ``points`` given ({name: [x, y]}; a name starting with "base" groups
    base particles).  ``radius`` of a group: default three largest diameters;
    a group holds at least ``at_least`` particles (the nearest)."""
    w = fill.world
    x = w.positions
    ids = fill.active_fill()
    r = w.radii[ids]
    radius = radius or 6.0 * float(r.max())
    if points is None:
        top = float(np.max(x[ids, 1] + r))
        prof = fill.profile
        if prof is None:
            raise ValueError("monitors: give points, or carve the fill first (its profile)")
        # the face descending towards +x: the last inclined segment of the profile
        seg = [(a, b) for a, b in zip(prof[:-1], prof[1:]) if b[1] < a[1] - 1e-9]
        if not seg:
            raise ValueError("monitors: the profile has no face descending towards +x")
        a, b = seg[-1]
        crest, toe = np.array(a, float), np.array(b, float)
        inward = 1.5 * float(r.max())
        points = {"crest": [crest[0] - 2 * radius, min(crest[1], top) - inward],
                  "mid_slope": [0.5 * (crest[0] + toe[0]) - inward, 0.5 * (crest[1] + toe[1]) - inward],
                  "toe": [toe[0] - 2 * radius, toe[1] + inward],
                  "base": [0.5 * (crest[0] + toe[0]), toe[1]]}
    out = []
    for name, p in points.items():
        p = np.asarray(p, float)
        pool = fill.base_ids if name.startswith("base") and len(fill.base_ids) else ids
        group = _nearest_group(x, pool, p, radius, at_least=min(at_least, len(pool)))
        out.append(Monitor(name, p, group, w.masses[group]))
    return out


@dataclass
class ShakeResult:
    """Histories and peaks of a shaking run."""

    signal: dict
    t: np.ndarray
    base_displacement: np.ndarray
    monitors: dict                 # name -> {"t", "u", "v", "a", "u_rel"} (horizontal)
    peaks: dict                    # name -> {"a_max", "u_rel_max", "u_permanent"}
    profile: dict                  # "height", "a_max", "amplification"
    displacement: np.ndarray       # per active fill particle, end - start
    ids: np.ndarray
    x_start: np.ndarray
    steps: int
    wall_seconds: float
    base_check: dict = field(default_factory=dict)

    def summary(self) -> dict:
        return {"signal": self.signal, "steps": self.steps, "wall_seconds": self.wall_seconds,
                "peaks": self.peaks, "base_check": self.base_check,
                "profile": {k: np.asarray(v).tolist() for k, v in self.profile.items()},
                "max_permanent_displacement": float(np.max(np.linalg.norm(self.displacement,
                                                                          axis=1)))
                if len(self.displacement) else 0.0}


def _layer_means(u, m, y, edges):
    """Mass-weighted mean of ``u`` over each layer (by height ``y``)."""
    k = np.clip(np.searchsorted(edges, y, side="right") - 1, 0, len(edges) - 2)
    sums = np.bincount(k, weights=m * u, minlength=len(edges) - 1)
    mass = np.bincount(k, weights=m, minlength=len(edges) - 1)
    return np.where(mass > 0, sums / np.where(mass > 0, mass, 1.0), np.nan)


def chunk_acceleration(t, u) -> np.ndarray:
    """Acceleration at the record times from positions ``u`` (rows: times):
    the change of the mean velocity of one interval, (u_k - u_{k-1}) /
    (t_k - t_{k-1}), to the next, over the distance between the intervals'
    middles; zero at the two ends."""
    t = np.asarray(t, float)
    u = np.asarray(u, float)
    a = np.zeros_like(u)
    if len(t) < 3:
        return a
    shape = (-1,) + (1,) * (u.ndim - 1)
    vm = np.diff(u, axis=0) / np.diff(t).reshape(shape)
    tm = 0.5 * (t[1:] + t[:-1])
    a[1:-1] = np.diff(vm, axis=0) / np.diff(tm).reshape(shape)
    return a


def shake(fill: Fill, signal, direction=(1.0, 0.0), chunk_steps: int | None = None,
          damping: float = 0.05, monitors: list | None = None, layers: int = 8,
          after_steps: int = 0, log=None, checkpoint_every: int = 0, on_checkpoint=None,
          resume: dict | None = None) -> ShakeResult:
    """Drive the base with ``signal`` along ``direction`` and record (module
    docstring).  ``chunk_steps`` default: 1/100 of the signal's shortest
    period (its frequency) or 1/2000 of a record, at least 1.  ``after_steps``:
    steps run after the signal with the base at rest (the fill settling).

    Checkpoints: at the first chunk end past every ``checkpoint_every`` steps,
    ``on_checkpoint(progress, state)`` gets the recording so far (a dict of
    arrays and numbers) and the World's :meth:`state`, which the world then
    reloads, as a resumed run does, so that a run and its resumption go on
    from identical engine state (neighbour lists rebuilt alike).  ``resume``:
    a ``progress`` of an earlier run of the same signal, the World already at
    its ``state``; the shaking continues from its chunk."""
    say = log or (lambda _m: None)
    w = fill.world
    if not len(fill.base_ids):
        raise ValueError("shaking needs a base of particles (fill base: particles)")
    e = np.asarray(direction, float)
    e = e / np.linalg.norm(e)
    # the step the run takes (a World restored from a saved state has yet to resolve it)
    dt = w.dt or (w.dt_user or w.dt_safety * w.critical_timestep())
    f = getattr(signal, "frequency", None)
    if chunk_steps is None:
        span = (1.0 / f / 100.0) if f else signal.duration / 2000.0
        chunk_steps = max(1, int(span / dt))
    # chunks end on whole steps and are equal to a step (a short last chunk would
    # record its mean velocity off-centre: a spurious acceleration); chunk k runs
    # steps [bounds[k], bounds[k + 1]) of the ``total`` steps the signal lasts
    total = max(1, int(round(signal.duration / dt)))
    n_chunks = int(math.ceil(total / chunk_steps))
    bounds = np.round(np.linspace(0, total, n_chunks + 1)).astype(int)
    monitors = monitors if monitors is not None else default_monitors(fill)
    base_slots_ids = fill.base_ids
    if resume is None:
        ids = fill.active_fill()
        x0 = w.positions
        x_start = x0[ids].copy()
        base_x0 = x0[base_slots_ids].copy()
        step0, k0, wall_before = w.step_count, 0, 0.0
        times, ub, layer_u = [], [], []
        vel, pos = {m.name: [] for m in monitors}, {m.name: [] for m in monitors}
    else:
        ids, x_start, base_x0 = (np.asarray(resume[k]) for k in ("ids", "x_start", "base_x0"))
        step0, k0, wall_before = int(resume["step0"]), int(resume["chunk"]), float(resume["wall"])
        if int(resume["n_chunks"]) != n_chunks:
            raise ValueError(f"resume: the checkpoint has {resume['n_chunks']} chunks, "
                             f"this signal {n_chunks}")
        times, ub = list(resume["times"]), list(resume["ub"])
        layer_u = list(np.asarray(resume["layer_u"]))
        vel = {m.name: list(resume[f"vel_{m.name}"]) for m in monitors}
        pos = {m.name: list(resume[f"pos_{m.name}"]) for m in monitors}
    y = x_start[:, 1]
    m_ids = w.masses[ids]
    edges = np.linspace(float(y.min()), float(y.max()) + 1e-9, layers + 1)
    weights = {m.name: m.weights() for m in monitors}
    w.set_flags(base_slots_ids, fixed=False, velocity_controlled=True)
    old_damping = w.local_damping
    w.local_damping = damping

    def record(t_rel):
        xx, vv = w.positions, w.velocities
        times.append(t_rel)
        ub.append(float(signal.displacement(t_rel)))
        for m in monitors:
            wm = weights[m.name]
            vel[m.name].append(float(wm @ (vv[m.ids] @ e)))
            pos[m.name].append(float(wm @ (xx[m.ids] @ e)))
        # layers by the particles' heights at the start (a layer follows its material)
        layer_u.append(_layer_means(xx[ids] @ e, m_ids, x_start[:, 1], edges))

    def progress(chunk: int) -> dict:
        """The recording after ``chunk`` chunks: what a resumed run needs."""
        return {"chunk": chunk, "n_chunks": n_chunks, "step0": step0,
                "wall": wall_before + _time.perf_counter() - wall0,
                "ids": ids, "x_start": x_start, "base_x0": base_x0,
                "times": np.asarray(times), "ub": np.asarray(ub),
                "layer_u": np.asarray(layer_u),
                **{f"vel_{n}": np.asarray(v) for n, v in vel.items()},
                **{f"pos_{n}": np.asarray(p) for n, p in pos.items()}}

    wall0 = _time.perf_counter()
    if resume is None:
        record(0.0)
    next_checkpoint = ((w.step_count - step0) // checkpoint_every + 1) * checkpoint_every \
        if checkpoint_every else None
    try:
        for k in range(k0, n_chunks):
            first, last = int(bounds[k]), int(bounds[k + 1])
            steps, ta, tb = last - first, first * dt, last * dt
            vb = (float(signal.displacement(tb)) - float(signal.displacement(ta))) / (steps * dt)
            v = w.velocities
            v[base_slots_ids] = vb * e
            w.velocities = v
            w.run(steps=steps)
            record(tb)
            if n_chunks >= 10 and k % max(1, n_chunks // 10) == 0:
                say(f"shaking: {tb:.3g} / {signal.duration:.3g} s")
            if next_checkpoint is not None and w.step_count - step0 >= next_checkpoint \
                    and k + 1 < n_chunks:
                state = w.state()
                on_checkpoint(progress(k + 1), state)
                w.load_state(state)
                next_checkpoint += checkpoint_every
        v = w.velocities
        v[base_slots_ids] = 0.0
        w.velocities = v
        if after_steps:
            w.run(steps=after_steps)
    finally:
        w.local_damping = old_damping
        w.set_flags(base_slots_ids, velocity_controlled=False, fixed=True)
    wall = wall_before + _time.perf_counter() - wall0
    t = np.asarray(times)
    ub = np.asarray(ub)
    base_moved = (w.positions[base_slots_ids] - base_x0) @ e
    hist, peaks = {}, {}
    for m in monitors:
        vv, uu = np.asarray(vel[m.name]), np.asarray(pos[m.name]) - pos[m.name][0]
        a = chunk_acceleration(t, uu)
        rel = uu - ub
        hist[m.name] = {"t": t, "u": uu, "v": vv, "a": a, "u_rel": rel}
        peaks[m.name] = {"a_max": float(np.max(np.abs(a))), "u_max": float(np.max(np.abs(uu))),
                         "u_rel_max": float(np.max(np.abs(rel))), "u_permanent": float(rel[-1])}
    la = chunk_acceleration(t, np.asarray(layer_u))
    a_layers = np.nanmax(np.abs(la), axis=0)
    a_base = float(signal.pga)   # the imposed PGA (the base record is a staircase of chunk velocities)
    prof = {"height": 0.5 * (edges[:-1] + edges[1:]), "a_max": a_layers,
            "amplification": a_layers / a_base}
    disp = w.positions[ids] - x_start
    check = {"imposed_amplitude": float(getattr(signal, "displacement_amplitude", math.nan)),
             "base_range_half": float(0.5 * (ub.max() - ub.min())),
             "base_final": float(np.mean(base_moved))}
    return ShakeResult(signal=signal.describe(), t=t, base_displacement=ub, monitors=hist,
                       peaks=peaks, profile=prof, displacement=disp, ids=ids, x_start=x_start,
                       steps=w.step_count - step0, wall_seconds=wall, base_check=check)


def pseudo_static_yield(fill: Fill, th: C.Thresholds | None = None, step: float = 0.05,
                        max_k: float = 0.6, trial_steps: int = 10_000, check_every: int = 500,
                        downslope=(1.0, 0.0), log=None) -> dict:
    """Yield acceleration k_y g: gravity tilted by k g towards ``downslope``, k
    raised by ``step`` until the slope fails (module docstring).  The fill is
    restored afterwards.  ``k_y``: the bracket's middle; None when it stands at
    ``max_k``.  A trial runs at least the momentum window plus one evaluation
    (the judge's history starts at its first evaluation: a shorter trial has no
    momentum variation and could never be stable)."""
    th = th or C.Thresholds()
    trial_steps = max(trial_steps, th.window_steps + check_every)
    say = log or (lambda _m: None)
    w = fill.world
    saved = fill.save()
    g0 = np.array(w.gravity, float)
    gn = float(np.linalg.norm(g0))
    e = np.asarray(downslope, float)
    e = e / np.linalg.norm(e)
    lo, hi, trials = 0.0, None, []
    try:
        for j in range(1, int(math.floor(max_k / step + 1e-9)) + 1):
            k = j * step
            w.gravity = g0 + k * gn * e
            fill.x_ref = w.positions.copy()
            res = judge(fill, th, max_steps=trial_steps, check_every=check_every,
                        min_steps=min(th.window_steps, trial_steps))
            trials.append((k, res.verdict))
            say(f"pseudo-static: k = {k:.3f}: {res.verdict}")
            if res.verdict == "stable":
                lo = k
            else:
                hi = k
                break
    finally:
        fill.restore(saved)
        w.gravity = g0
    k_y = 0.5 * (lo + hi) if hi is not None else None
    return {"k_y": k_y, "a_yield": None if k_y is None else k_y * gn, "bracket": [lo, hi],
            "trials": trials}
