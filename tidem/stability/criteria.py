"""Local and global stability criteria of a fill (seed 004 §3.2-3.3).

Local, per particle (d_ref = ``d_ref_fraction`` of the particle's diameter,
10 % in seed 004):

* force (eq. 2): ``|sum F_contact + m g| <= force_ratio |m g|`` (0.015);
  a particle failing it is *unbalanced*;
* momentum (eq. 3): ``m |v| < momentum_ratio m sqrt(2 g d_ref)`` (0.0005);
* energy (§3.2): the change of the particle's potential energy between two
  evaluations, ``|m g . dx|``, below ``energy_ratio`` of the energy of a free
  fall through d_ref, ``m |g| d_ref``.

Global, over the fill (the free particles):

* ``number_ratio`` and ``mass_ratio`` of unbalanced particles;
* ``shallow_ratio``: the mass of unbalanced particles over the mass of the
  shallow layer, the particles within ``shallow_layers`` largest diameters of
  the free surface (seed 004 §3.3: below 3 %);
* ``unbalance_ratio``: the largest particle unbalance over its threshold
  (the "threshold of unbalance" criterion; <= 1 when every particle balances);
* ``momentum_ratio``: ``sum m |v|`` over the reference momentum
  ``sum m sqrt(2 g d_ref)``; its change over a window (50,000 cycles) below
  4e-4 marks convergence (§3.3, Fig. 6), and the ratio itself above
  ``failure_momentum_ratio`` marks a fill still in motion;
* ``energy_ratio``: the fill's potential energy change between evaluations
  over the reference ``sum m |g| d_ref``.

Verdict (:func:`verdict`): *failed* when more than ``failed_mass_ratio`` of the
shallow layer's mass has moved more than ``failure_displacement`` largest
diameters since the reference state (a slope that slid and came to rest again
has failed, though its rates have converged); otherwise *stable* when the
shallow-layer mass criterion holds, the momentum ratio has converged over the
window and is below its failure threshold; otherwise *unstable*.

Every function takes numpy arrays (from :func:`state_of`), so the criteria are
checked without a World.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

import numpy as np

from ..core.state import FIXED, INACTIVE, VELOCITY

__all__ = ["Thresholds", "local_criteria", "global_criteria", "shallow_layer", "surface_profile",
           "momentum_variation", "verdict", "state_of", "contact_force_sums", "evaluate",
           "VERDICTS", "HISTORY_COLUMNS"]

VERDICTS = ("stable", "unstable", "failed")


@dataclass
class Thresholds:
    """Every threshold of the criteria (defaults: seed 004 §3.2-3.3 where it gives them)."""

    force_ratio: float = 0.015            # eq. 2
    momentum_ratio: float = 0.0005        # eq. 3
    energy_ratio: float = 0.0005          # §3.2 (no value given: eq. 3's fraction)
    d_ref_fraction: float = 0.1           # d_ref = 10 % of the particle size (diameter)
    shallow_layers: float = 5.0           # shallow layer: about five large particles thick
    shallow_mass_ratio: float = 0.03      # §3.3: unbalanced mass < 3 % of the shallow layer's
    momentum_variation: float = 4e-4      # §3.3: change of the momentum ratio over the window
    window_steps: int = 50_000            # §3.3: "between 50 000 cycles"
    failure_momentum_ratio: float = 0.01  # a fill whose momentum ratio stays above moves
    failure_displacement: float = 1.0     # in largest diameters: a particle that moved this far
    failed_mass_ratio: float = 0.05       # of the shallow layer's mass moved that far: failed

    @classmethod
    def from_dict(cls, values: dict | None) -> "Thresholds":
        values = dict(values or {})
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(values) - known)
        if unknown:
            raise ValueError(f"criteria: unknown thresholds {unknown}; known: {sorted(known)}")
        out = cls(**{k: v for k, v in values.items() if v is not None})
        for f in fields(cls):
            if not getattr(out, f.name) > 0:
                raise ValueError(f"criteria.{f.name}: must be > 0, got {getattr(out, f.name)}")
        return out

    def as_dict(self) -> dict:
        return asdict(self)


# ---------------------------------------------------------------------- world state
def contact_force_sums(world) -> np.ndarray:
    """Sum of the contact forces (particles, walls, bonds) on each particle, by
    id, from the stored contact state (elastic and frictional parts: the
    dashpots vanish at rest)."""
    n, dim = world.n, world.dim
    f = np.zeros((n, dim))
    cf = world.contact_forces(walls=True)
    # "force" is exerted by i on j
    np.add.at(f, cf["j"], cf["force"])
    np.add.at(f, cf["i"], -cf["force"])
    if len(cf.get("wall_particle", ())):
        np.add.at(f, cf["wall_particle"], -cf["wall_force"])
    if world.n_bonds:
        b = world.bonds()
        np.add.at(f, b["j"], b["force"])
        np.add.at(f, b["i"], -b["force"])
    return f


def state_of(world, contact_forces: bool = True) -> dict:
    """The arrays the criteria read, by particle id: positions, velocities,
    masses, radii, the contact force sums, the gravity vector and ``free``
    (particles of the fill: neither removed, fixed nor velocity-driven)."""
    flags = world.flags
    st = {"x": world.positions, "v": world.velocities, "m": world.masses, "r": world.radii,
          "g": np.asarray(world.gravity, float),
          "free": (flags & (INACTIVE | FIXED | VELOCITY)) == 0}
    if contact_forces:
        st["f"] = contact_force_sums(world)
    return st


# ---------------------------------------------------------------------- local criteria
def local_criteria(f, v, m, r, g, x=None, x_prev=None, th: Thresholds | None = None) -> dict:
    """Per-particle criteria: ``force`` (|F + m g| / |m g|), ``momentum``
    (|v| / sqrt(2 |g| d_ref)), ``energy`` (|g . dx| / (|g| d_ref), when
    ``x_prev`` is given; else zeros), their thresholds' verdicts
    ``unbalanced``, ``moving``, ``energetic`` and ``d_ref``."""
    th = th or Thresholds()
    g = np.asarray(g, float)
    gn = float(np.linalg.norm(g))
    if gn == 0.0:
        raise ValueError("stability criteria need gravity (|g| > 0)")
    m = np.asarray(m, float)
    d_ref = th.d_ref_fraction * 2.0 * np.asarray(r, float)
    force = np.linalg.norm(np.asarray(f, float) + m[:, None] * g, axis=1) / (m * gn)
    momentum = np.linalg.norm(np.asarray(v, float), axis=1) / np.sqrt(2.0 * gn * d_ref)
    energy = np.zeros_like(m)
    if x_prev is not None and x is not None:
        energy = np.abs((np.asarray(x, float) - np.asarray(x_prev, float)) @ g) / (gn * d_ref)
    return {"force": force, "momentum": momentum, "energy": energy, "d_ref": d_ref,
            "unbalanced": force > th.force_ratio, "moving": momentum >= th.momentum_ratio,
            "energetic": energy > th.energy_ratio}


# ---------------------------------------------------------------------- the free surface
def surface_profile(x, r, up: int = 1, bin_width: float | None = None) -> np.ndarray:
    """The fill's top envelope as a polyline (k, 2): in bins of ``bin_width``
    (default the largest diameter) along x, the highest particle top along
    the axis ``up`` (3D: a plane-strain slope in xz).  Seed 004 §3.3's shallow layer is measured from it."""
    x = np.asarray(x, float)
    r = np.asarray(r, float)
    if len(x) == 0:
        return np.zeros((0, 2))
    h = 0   # horizontal axis: x (3D: the slope's plane is xz)
    bw = bin_width or 2.0 * float(r.max())
    lo = float(x[:, h].min())
    k = np.floor((x[:, h] - lo) / bw).astype(int)
    top = np.full(k.max() + 1, -np.inf)
    np.maximum.at(top, k, x[:, up] + r)
    keep = np.isfinite(top)
    centres = lo + (np.arange(len(top)) + 0.5) * bw
    return np.column_stack([centres[keep], top[keep]])


def _distance_to_polyline(points, line) -> np.ndarray:
    """Distance of each point (n, 2) to the polyline (k, 2)."""
    if len(line) == 1:
        return np.linalg.norm(points - line[0], axis=1)
    a, b = line[:-1], line[1:]
    ab = b - a
    rel = points[:, None, :] - a[None, :, :]
    s = np.clip(np.einsum("nkd,kd->nk", rel, ab) / np.maximum(np.einsum("kd,kd->k", ab, ab),
                                                               1e-300), 0.0, 1.0)
    nearest = a[None] + s[..., None] * ab[None]
    return np.linalg.norm(points[:, None, :] - nearest, axis=2).min(axis=1)


def shallow_layer(x, r, layers: float = 5.0, up: int = 1) -> np.ndarray:
    """Particles within ``layers`` largest diameters of the free surface (the
    top envelope, slope face included)."""
    x = np.asarray(x, float)
    r = np.asarray(r, float)
    if len(x) == 0:
        return np.zeros(0, bool)
    pts = x[:, [0, up]]
    line = surface_profile(x, r, up)
    return _distance_to_polyline(pts, line) < layers * 2.0 * float(r.max())


# ---------------------------------------------------------------------- global criteria
def global_criteria(loc: dict, m, shallow, v, d_ref, g, x=None, x_prev=None,
                    th: Thresholds | None = None) -> dict:
    """The global ratios of seed 004 §3.2-3.3 over the particles given."""
    th = th or Thresholds()
    m = np.asarray(m, float)
    gn = float(np.linalg.norm(g))
    unb = loc["unbalanced"]
    total = float(m.sum())
    shallow_mass = float(m[shallow].sum())
    v_ref = np.sqrt(2.0 * gn * d_ref)
    p = float(np.sum(m * np.linalg.norm(v, axis=1)))
    p_ref = float(np.sum(m * v_ref))
    e = 0.0
    if x is not None and x_prev is not None:
        e = abs(float(np.sum(m * ((np.asarray(x) - np.asarray(x_prev)) @ np.asarray(g)))))
    e_ref = float(np.sum(m * gn * d_ref))
    n = max(len(m), 1)
    return {"n_particles": int(len(m)), "n_unbalanced": int(unb.sum()),
            "number_ratio": float(unb.sum()) / n,
            "mass_ratio": float(m[unb].sum()) / total if total else 0.0,
            "shallow_mass": shallow_mass,
            "shallow_ratio": float(m[unb].sum()) / shallow_mass if shallow_mass else 0.0,
            "unbalance_ratio": float(loc["force"].max() / th.force_ratio) if len(m) else 0.0,
            "moving_ratio": float(loc["moving"].sum()) / n,
            "momentum_ratio": p / p_ref if p_ref else 0.0,
            "energy_ratio": e / e_ref if e_ref else 0.0,
            "energetic_ratio": float(loc["energetic"].sum()) / n}


def momentum_variation(steps, ratios, window: int) -> float:
    """Change of the momentum ratio over the last ``window`` steps: |R(now) -
    R(now - window)| (R interpolated in the history); inf while the history
    is shorter than the window."""
    steps = np.asarray(steps, float)
    ratios = np.asarray(ratios, float)
    if len(steps) < 2 or steps[-1] - steps[0] < window:
        return math.inf
    then = float(np.interp(steps[-1] - window, steps, ratios))
    return abs(float(ratios[-1]) - then)


def displaced_ratio(x, x_ref, m, shallow, r_max: float, th: Thresholds) -> float:
    """Mass moved more than ``failure_displacement`` largest diameters since
    the reference state, over the shallow layer's mass."""
    moved = np.linalg.norm(np.asarray(x) - np.asarray(x_ref), axis=1) > \
        th.failure_displacement * 2.0 * r_max
    sm = float(np.asarray(m)[shallow].sum())
    return float(np.asarray(m)[moved].sum()) / sm if sm else 0.0


def verdict(g: dict, variation: float, displaced: float, th: Thresholds | None = None) -> dict:
    """stable / unstable / failed from the global criteria ``g``, the momentum
    ratio's change over the window and the displaced-mass ratio, with the
    test each criterion passed."""
    th = th or Thresholds()
    checks = {"shallow_mass": g["shallow_ratio"] < th.shallow_mass_ratio,
              "momentum_converged": variation < th.momentum_variation,
              "momentum_below_failure": g["momentum_ratio"] < th.failure_momentum_ratio,
              "displacement": displaced <= th.failed_mass_ratio}
    if not checks["displacement"]:
        word = "failed"
    elif checks["shallow_mass"] and checks["momentum_converged"] and checks["momentum_below_failure"]:
        word = "stable"
    else:
        word = "unstable"
    return {"verdict": word, "checks": checks}


HISTORY_COLUMNS = ("step", "time", "n_particles", "n_unbalanced", "number_ratio", "mass_ratio",
                   "shallow_ratio", "unbalance_ratio", "moving_ratio", "momentum_ratio",
                   "momentum_variation", "energy_ratio", "energetic_ratio", "displaced_ratio",
                   "kinetic_energy")


def evaluate(st: dict, x_prev, x_ref, th: Thresholds, mask=None) -> dict:
    """Local and global criteria of a state (:func:`state_of`) over the free
    particles (and ``mask``): ``local`` (per free particle), ``global``,
    ``displaced_ratio``, ``ids`` (of the particles judged), ``shallow``."""
    sel = st["free"] if mask is None else st["free"] & mask
    ids = np.flatnonzero(sel)
    x, v, m, r = st["x"][ids], st["v"][ids], st["m"][ids], st["r"][ids]
    xp = None if x_prev is None else x_prev[ids]
    loc = local_criteria(st["f"][ids], v, m, r, st["g"], x, xp, th)
    up = int(np.argmax(np.abs(st["g"])))
    shallow = shallow_layer(x, r, th.shallow_layers, up=up) if len(ids) else np.zeros(0, bool)
    glob = global_criteria(loc, m, shallow, v, loc["d_ref"], st["g"], x, xp, th)
    disp = displaced_ratio(x, x_ref[ids], m, shallow, float(r.max()) if len(r) else 0.0, th)
    glob["kinetic_energy"] = float(0.5 * np.sum(m * np.sum(v * v, axis=1)))
    return {"local": loc, "global": glob, "displaced_ratio": disp, "ids": ids, "shallow": shallow}
