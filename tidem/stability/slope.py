"""Fills and slopes (2D): deposit, compact, carve, release the walls, cycle and judge.

1. :func:`build_fill`: particles placed at random in a box of rigid lines
   (tidem.generate.packing.random_box), on a base that is a row of fixed
   particles (seed 004 §4.1's "hard rock") or a rough line; densified by
   radius expansion (tidem.cases.GrowthPlan, the method of
   tidem.generate.prep) to a target porosity with friction off and gravity
   off (dense recipe), then the top line is removed, friction restored and
   the fill settles under gravity.
2. :meth:`Fill.carve`: the particles outside a surface profile (a polyline
   y(x): a slope of height H and angle beta with :func:`slope_profile`, a
   dyke with :func:`dyke_profile`, or any polyline) are removed, with those
   the profile cuts; retaining lines are put along the profile's inclined
   segments and the fill settles against them.
3. :meth:`Fill.release`: the retaining lines are removed at once or moved
   away at a set speed (seed 004 §3.1: "the removal of the walls changes a
   lot the forces equilibrium").
4. :func:`judge` cycles and evaluates the criteria (criteria.py) until the
   fill is stable, failed or out of steps.

Removed particles keep their ids (flag INACTIVE: out of the neighbour list,
the integration and the energies); :func:`active_ids` lists the others.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..core.state import INACTIVE
from . import criteria as C

__all__ = ["FillSpec", "Fill", "build_fill", "slope_profile", "dyke_profile", "profile_height",
           "judge", "JudgeResult", "deactivate", "active_ids", "set_wall_active", "save_fill",
           "load_fill"]


# ---------------------------------------------------------------------- profiles
def slope_profile(height: float, angle_deg: float, crest_x: float, top: float | None = None,
                  x_end: float | None = None) -> np.ndarray:
    """Polyline of a slope descending towards +x: flat crest at ``height`` up
    to ``crest_x``, a face at ``angle_deg`` down to the toe at y = 0, flat base
    beyond (to ``x_end``)."""
    if not 0 < angle_deg <= 90:
        raise ValueError(f"slope angle must be in (0, 90] degrees, got {angle_deg}")
    if not height > 0:
        raise ValueError(f"slope height must be > 0, got {height}")
    toe = crest_x + height / math.tan(math.radians(angle_deg))
    x_end = max(toe, x_end if x_end is not None else toe) + 1e-9
    return np.array([[-1e9, height], [crest_x, height], [toe, 0.0], [x_end + 1e9, 0.0]])


def dyke_profile(length: float, height: float, angle_deg: float, x0: float = 0.0) -> np.ndarray:
    """Trapezoidal embankment of base ``length`` from ``x0``, ``height`` high,
    both faces at ``angle_deg``."""
    run = height / math.tan(math.radians(angle_deg))
    if 2 * run >= length:
        raise ValueError(f"dyke: faces at {angle_deg} deg over {height} m need a base longer "
                         f"than {2 * run:.3g} m, got {length}")
    return np.array([[x0 - 1e9, 0.0], [x0, 0.0], [x0 + run, height],
                     [x0 + length - run, height], [x0 + length, 0.0], [x0 + length + 1e9, 0.0]])


def profile_height(profile, x) -> np.ndarray:
    """The profile's surface height at ``x`` (linear between vertices)."""
    p = np.asarray(profile, float)
    if p.ndim != 2 or p.shape[1] != 2 or len(p) < 2:
        raise ValueError("a profile is a polyline of at least 2 (x, y) points")
    if np.any(np.diff(p[:, 0]) < 0):
        raise ValueError("a profile's x must not decrease (a surface y(x))")
    return np.interp(x, p[:, 0], p[:, 1])


def _distance_to_segments(points, line) -> np.ndarray:
    return C._distance_to_polyline(points, line)


# ---------------------------------------------------------------------- world helpers
def deactivate(world, ids):
    """Remove particles from the simulation (flag INACTIVE, at rest); their
    ids stay.  The neighbour list is rebuilt before the next step."""
    ids = np.atleast_1d(np.asarray(ids, np.int64))
    if ids.size == 0:
        return
    P = world.P
    slots = world.slots_of(ids)
    fl = P.flags.to_numpy()
    fl[slots] |= INACTIVE
    P.flags.from_numpy(fl)
    v = P.v.to_numpy()
    v[slots] = 0.0
    P.v.from_numpy(v)
    world._dirty_list = True


def active_ids(world) -> np.ndarray:
    return np.flatnonzero((world.flags & INACTIVE) == 0)


def set_wall_active(world, wall: int, on: bool):
    """Switch a wall on or off (an inactive wall touches nothing; no recompile)."""
    world.W.active[wall] = int(bool(on))
    world.wall_specs[wall]["inactive"] = not on
    world._dirty_list = True


# ---------------------------------------------------------------------- the fill
@dataclass
class FillSpec:
    """A fill of ``width`` x ``height`` [m] between a back line (x = 0) and a
    front line (x = width), on a base (``base``: "particles", a row of fixed
    disks of radius ``base_radius``, default the PSD's mean; or "wall", a
    line of the base material).  ``material``: World.add_material keywords
    plus ``name``; ``wall_material``: the lines' (default frictionless, the
    particles' stiffness); ``base_friction``: friction of the base line or
    base particles (default the material's).  ``runout``: length of base
    beyond the front line (room for debris).  ``porosity``: target of the
    radius expansion (None: the packing's own placement porosity of 0.3)."""

    width: float
    height: float
    psd: object
    material: dict
    porosity: float | None = 0.2
    wall_material: dict | None = None
    base: str = "particles"
    base_radius: float | None = None
    base_friction: float | None = None
    runout: float | None = None
    back_runout: float = 0.0
    side_margin: float = 0.0      # domain beyond both ends of the base row (a shaken base moves)
    contact: str = "linear"
    local_damping: float = 0.7
    dt_safety: float = 0.2
    seed: int = 0
    arch: str | None = None
    settle_steps: int = 4000
    relax_steps: int = 200
    gravity: float = 9.81

    def check(self):
        if not (self.width > 0 and self.height > 0):
            raise ValueError(f"fill: width and height must be > 0, got {self.width}, {self.height}")
        if self.base not in ("particles", "wall"):
            raise ValueError(f"fill: base {self.base!r} is not one of particles, wall")
        if self.porosity is not None and not 0.05 < self.porosity < 0.6:
            raise ValueError(f"fill: porosity must be in (0.05, 0.6), got {self.porosity}")
        dmax = self.psd.d_range[1]
        if min(self.width, self.height) < 3 * dmax:
            raise ValueError(f"fill: {self.width} x {self.height} m holds fewer than 3 of the "
                             f"largest particles ({dmax:g} m) across")


@dataclass
class Fill:
    """A built fill: its World, ids of the fill and base particles, the walls
    by name, and what was done to it (``report``)."""

    world: object
    spec: FillSpec
    fill_ids: np.ndarray
    base_ids: np.ndarray
    walls: dict
    material: str
    friction: float
    report: dict = field(default_factory=dict)
    retaining: list = field(default_factory=list)
    profile: np.ndarray | None = None
    x_ref: np.ndarray | None = None
    pool: list = field(default_factory=list)    # segment walls made for retaining, reused

    # -- geometry and state
    def active_fill(self) -> np.ndarray:
        fl = self.world.flags
        return self.fill_ids[(fl[self.fill_ids] & INACTIVE) == 0]

    def porosity(self, profile=None) -> float:
        """Porosity of the fill inside the profile (or its bounding box below the
        highest particle), from the disks' areas: a fill's porosity away from its
        boundaries needs a region, so the points 1 largest diameter inside the
        side lines, the base and the profile (the air outside a carved face is
        not the fill's void) are sampled."""
        w = self.world
        ids = self.active_fill()
        x, r = w.positions[ids], w.radii[ids]
        dmax = 2 * float(r.max())
        top = float((x[:, 1] + r).max()) if profile is None else None
        lo = np.array([dmax, dmax])
        hi = np.array([self.spec.width - dmax, (top if top is not None else
                                                 float(np.max(np.asarray(profile)[:, 1]))) - dmax])
        inside = None
        if profile is not None:
            prof = np.asarray(profile, float)

            def inside(pts):
                return ((pts[:, 1] < profile_height(prof, pts[:, 0]))
                        & (_distance_to_segments(pts, prof) > dmax))
        return _area_porosity(x, r, lo, hi, inside)

    def save(self) -> dict:
        """World state plus the walls' positions, velocities and switches."""
        w = self.world
        return {"world": w.state(),
                "walls": [(np.array(s["point"]), np.array(s["velocity"]),
                           int(w.W.active[k])) for k, s in enumerate(w.wall_specs)],
                "retaining": list(self.retaining),
                "profile": None if self.profile is None else self.profile.copy(),
                "friction": {m["name"]: m["friction"] for m in w.materials},
                "gravity": np.array(w.gravity)}

    def restore(self, saved: dict):
        """Back to a :meth:`save`; walls added since (retaining lines of a later
        carving) are switched off."""
        w = self.world
        state = dict(saved["world"])
        n_saved, n_now = len(state["wall_p"]), len(w.wall_specs)
        if n_now > n_saved:   # walls the saved state did not know keep their place
            state["wall_p"] = np.concatenate([state["wall_p"], w.W.p.to_numpy()[n_saved:n_now]])
            state["wall_radius"] = np.concatenate([state["wall_radius"],
                                                   w.W.radius.to_numpy()[n_saved:n_now]])
        w.load_state(state)
        for k in range(n_saved, n_now):
            set_wall_active(w, k, False)
        for k, (p, v, on) in enumerate(saved["walls"]):
            w.move_wall(k, point=p)
            w.set_wall_velocity(k, v)
            set_wall_active(w, k, bool(on))
        for name, mu in saved["friction"].items():
            if w.materials[w.material_id(name)]["friction"] != mu:
                w.set_material(name, friction=mu)
        w.gravity = np.array(saved["gravity"])
        self.retaining = list(saved["retaining"])
        self.profile = saved["profile"]

    def skin(self) -> float | None:
        """The neighbour list's skin (a World rebuilt from a saved fill must use
        the same one: the same grid, so the same lists)."""
        w = self.world
        return None if w.N is None else float(w.N.skin)

    # -- carving and release
    def carve(self, profile, settle_steps: int | None = None, retain: bool = True) -> dict:
        """Remove the fill particles above ``profile`` or cut by it; put
        retaining lines along its inclined segments (``retain``) and settle."""
        w = self.world
        prof = np.asarray(profile, float)
        ids = self.active_fill()
        x, r = w.positions[ids], w.radii[ids]
        above = x[:, 1] > profile_height(prof, x[:, 0])
        cut = _distance_to_segments(x, prof) < r
        gone = ids[above | cut]
        deactivate(w, gone)
        # front (and, for a dyke, back) lines hold nothing now: off
        for name in ("front", "back"):
            k = self.walls.get(name)
            if k is not None and self._wall_is_free(k):
                set_wall_active(w, k, False)
        self.retaining = []
        if retain:
            for a, b in zip(prof[:-1], prof[1:]):
                if abs(b[1] - a[1]) > 1e-9 * max(1.0, abs(b[0] - a[0])):
                    self.retaining.append(self._retaining_segment(a, b))
        self.profile = prof
        steps = self.spec.settle_steps if settle_steps is None else settle_steps
        if steps:
            w.run(steps=steps)
        self.report["carved"] = int(len(gone))
        self.report["particles_after_carving"] = int(len(self.active_fill()))
        self.report["porosity_carved"] = self.porosity(prof)
        return {"removed": int(len(gone)), "kept": int(len(self.active_fill()))}

    @property
    def walls_material(self) -> str:
        return "wall"

    def _retaining_segment(self, a, b) -> int:
        """A segment wall from a to b: one of the pool not in use (re-placed, so a
        new carving of a restored fill adds no walls), or a new one."""
        w = self.world
        free = [k for k in self.pool if k not in self.retaining]
        if not free:
            k = w.add_segment(a, b, material=self.walls_material, name=f"retaining{len(self.pool)}")
            self.pool.append(k)
            return k
        k = free[0]
        spec = w.wall_specs[k]
        spec["point"], spec["e1"] = np.asarray(a, float), np.asarray(b, float) - np.asarray(a, float)
        spec["velocity"] = np.zeros(2)
        w._upload_wall(k)           # the wall's fields from its spec (no recompile)
        set_wall_active(w, k, True)
        return k

    def _wall_is_free(self, k: int) -> bool:
        """No active fill particle within a diameter of the wall."""
        w = self.world
        spec = w.wall_specs[k]
        ids = self.active_fill()
        x, r = w.positions[ids], w.radii[ids]
        dist = (x - spec["point"]) @ spec["normal"]
        return bool(np.all(dist > 2.0 * r))

    def release(self, mode: str = "instant", speed: float | None = None) -> "WallRelease":
        """Remove the retaining lines: ``instant`` (at once), or ``gradual``
        (moved away along their outward normals at ``speed`` [m/s], switched
        off once clear of the fill).  Returns the release (its ``update`` is
        called by :func:`judge`)."""
        rel = WallRelease(self, list(self.retaining), mode, speed)
        rel.start()
        self.x_ref = self.world.positions.copy()
        return rel


class WallRelease:
    """Retaining lines being removed (instantly, or moving away at a speed)."""

    def __init__(self, fill: Fill, walls: list, mode: str, speed: float | None):
        if mode not in ("instant", "gradual"):
            raise ValueError(f"wall release mode {mode!r} is not one of instant, gradual")
        if mode == "gradual" and not (speed and speed > 0):
            raise ValueError("gradual wall release needs speed > 0 [m/s]")
        self.fill, self.walls, self.mode, self.speed = fill, walls, mode, speed
        self.start_point = {}
        self.clearance = 2.0 * fill.spec.psd.d_range[1]
        self.done = False

    def _outward(self, k: int) -> np.ndarray:
        """Unit normal of segment k pointing away from the fill's particles."""
        w = self.fill.world
        s = w.wall_specs[k]
        e = np.asarray(s["e1"], float)
        n = np.array([-e[1], e[0]]) / np.linalg.norm(e)
        ids = self.fill.active_fill()
        mid = np.asarray(s["point"]) + 0.5 * e
        side = np.mean((w.positions[ids] - mid) @ n) if len(ids) else 1.0
        return -n if side > 0 else n

    def start(self):
        w = self.fill.world
        for k in self.walls:
            if self.mode == "instant":
                set_wall_active(w, k, False)
            else:
                self.start_point[k] = np.array(w.W.p[k].to_numpy())
                w.set_wall_velocity(k, self.speed * self._outward(k))
        self.done = self.mode == "instant" or not self.walls

    def update(self):
        if self.done:
            return
        w = self.fill.world
        for k in list(self.start_point):
            moved = np.linalg.norm(w.W.p[k].to_numpy() - self.start_point[k])
            if moved > self.clearance:
                w.set_wall_velocity(k, np.zeros(2))
                set_wall_active(w, k, False)
                del self.start_point[k]
        self.done = not self.start_point


def save_fill(path, saved: dict, meta: dict):
    """Write a :meth:`Fill.save` to ``path`` (a checkpoint, tidem.io.checkpoint):
    the World's arrays as members, the walls, profile, frictions and gravity in
    the meta beside ``meta``."""
    from ..io import save_checkpoint

    walls = [{"point": p, "velocity": v, "active": on} for p, v, on in saved["walls"]]
    save_checkpoint(path, {f"world_{k}": v for k, v in saved["world"].items()},
                    {**meta, "fill": {"walls": walls, "retaining": saved["retaining"],
                                      "profile": saved["profile"], "friction": saved["friction"],
                                      "gravity": saved["gravity"]}})


def load_fill(path) -> tuple[dict, dict]:
    """``(saved, meta)`` from :func:`save_fill`: ``saved`` for :meth:`Fill.restore`."""
    from ..io import load_checkpoint

    state, meta = load_checkpoint(path)
    f = meta.pop("fill")
    saved = {"world": {k[6:]: np.asarray(v) for k, v in state.items() if k.startswith("world_")},
             "walls": [(np.asarray(wl["point"], float), np.asarray(wl["velocity"], float),
                        int(wl["active"])) for wl in f["walls"]],
             "retaining": list(f["retaining"]),
             "profile": None if f["profile"] is None else np.asarray(f["profile"], float),
             "friction": dict(f["friction"]), "gravity": np.asarray(f["gravity"], float)}
    return saved, meta


def _area_porosity(x, r, lo, hi, inside=None) -> float:
    """1 - (disk area inside the box) / box area, the disks cut by the box
    edges counted by a fine grid of sample points (2D); ``inside(points)``:
    a mask narrowing the region within the box."""
    if np.any(hi <= lo):
        return math.nan
    n = 200
    gx, gy = np.meshgrid(np.linspace(lo[0], hi[0], n), np.linspace(lo[1], hi[1], n))
    pts = np.column_stack([gx.ravel(), gy.ravel()])
    if inside is not None:
        pts = pts[inside(pts)]
        if not len(pts):
            return math.nan
    from scipy.spatial import cKDTree

    tree = cKDTree(x)
    d, k = tree.query(pts, k=min(6, len(x)))
    d = np.atleast_2d(d.T).T if d.ndim == 1 else d
    k = np.atleast_2d(k.T).T if k.ndim == 1 else k
    solid = np.any(d < r[k], axis=1)
    return float(1.0 - solid.mean())


# ---------------------------------------------------------------------- building
def _materials(w, spec: FillSpec) -> tuple[str, float]:
    mat = dict(spec.material)
    name = mat.pop("name", "fill")
    w.add_material(name, **mat)
    wmat = {"density": mat["density"], "kn": mat.get("kn", 1e6), "friction": 0.0}
    for key in ("damping_ratio", "restitution"):
        if key in mat:
            wmat[key] = mat[key]
    wmat.update(dict(spec.wall_material or {}))
    wmat.pop("name", None)
    w.add_material("wall", **wmat)
    base = dict(mat)
    if spec.base_friction is not None:
        base["friction"] = spec.base_friction
    w.add_material("base", **base)
    return name, mat.get("friction", 0.5)


def build_fill(spec: FillSpec, log=None, prepare: bool = True) -> Fill:
    """Deposit and compact a fill (module docstring, step 1).  ``prepare``
    False: the World, its particles and walls only, nothing run (the state of
    a saved fill is loaded into it: :meth:`Fill.restore`)."""
    from ..core.world import World
    from ..cases import GrowthPlan
    from ..generate.packing import random_box

    spec.check()
    say = log or (lambda _m: None)
    rng = np.random.default_rng(spec.seed)
    dmax = spec.psd.d_range[1]
    rb = spec.base_radius or 0.25 * sum(spec.psd.d_range)
    runout = spec.runout if spec.runout is not None else spec.height
    x_lo, x_hi = -spec.back_runout, spec.width + runout
    lo = np.array([x_lo - 2 * dmax - spec.side_margin, -4 * rb - dmax])
    hi = np.array([x_hi + 2 * dmax + spec.side_margin, 1.6 * spec.height + 4 * dmax])
    pk = random_box(np.array([0.0, 0.0]), np.array([spec.width, spec.height]), spec.psd, rng,
                    porosity=spec.porosity if spec.porosity is not None else 0.3)
    n_base = int(math.ceil((x_hi - x_lo) / (2 * rb))) + 1 if spec.base == "particles" else 0
    w = World(dim=2, domain=(lo, hi), gravity=np.zeros(2), local_damping=spec.local_damping,
              dt_safety=spec.dt_safety, arch=spec.arch, seed=spec.seed, contact=spec.contact,
              capacity=len(pk.radii) + n_base + 16,
              max_radius=float(pk.radii.max()) * pk.radius_expansion * 1.01)
    name, mu = _materials(w, spec)
    fill_ids = w.add_particles(pk.positions, pk.radii, material=name)
    walls = {"back": w.add_plane([0.0, 0.0], [1.0, 0.0], material="wall", name="back"),
             "front": w.add_plane([spec.width, 0.0], [-1.0, 0.0], material="wall", name="front"),
             "top": w.add_plane([0.0, spec.height], [0.0, -1.0], material="wall", name="top")}
    if spec.base == "particles":
        xb = x_lo + 2 * rb * np.arange(n_base)
        base_ids = w.add_particles(np.column_stack([xb, np.full(n_base, -rb)]), rb,
                                   material="base", fixed=True, group=1)
    else:
        base_ids = np.zeros(0, np.int64)
        walls["base"] = w.add_plane([0.0, 0.0], [0.0, 1.0], material="base", name="base")
    # a catch line below the base: a particle through a gap of the row stays in the domain
    walls["floor"] = w.add_plane([0.0, lo[1] + dmax], [0.0, 1.0], material="wall", name="floor")
    fill = Fill(world=w, spec=spec, fill_ids=fill_ids, base_ids=base_ids, walls=walls,
                material=name, friction=mu)
    if not prepare:
        return fill
    # radius expansion, friction and gravity off (dense recipe, tidem.generate.prep)
    w.set_material(name, friction=0.0)
    plan = GrowthPlan.for_factor(pk.radius_expansion) if pk.radius_expansion > 1 else None
    if plan is not None and plan.increments:
        for _ in range(plan.increments):
            w.set_radii(w.radii[fill_ids] * plan.per_increment, ids=fill_ids)
            w.run(steps=spec.relax_steps)
    w.run(steps=spec.relax_steps)
    fill.report["porosity_compacted"] = _area_porosity(
        w.positions[fill_ids], w.radii[fill_ids], np.full(2, dmax),
        np.array([spec.width - dmax, spec.height - dmax]))
    w.set_material(name, friction=mu)
    set_wall_active(w, walls["top"], False)
    w.gravity = np.array([0.0, -spec.gravity])
    w.run(steps=spec.settle_steps)
    fill.report.update(n_fill=int(len(fill_ids)), n_base=int(len(base_ids)),
                       porosity_settled=fill.porosity(),
                       height_settled=float(np.max(w.positions[fill_ids, 1] + w.radii[fill_ids])),
                       dt=float(w.dt))
    say(f"fill: {len(fill_ids)} particles, porosity {fill.report['porosity_settled']:.3f}, "
        f"height {fill.report['height_settled']:.2f} m, dt {w.dt:.3g} s")
    return fill


# ---------------------------------------------------------------------- judging
@dataclass
class JudgeResult:
    verdict: str
    checks: dict
    steps: int
    time: float
    last: dict
    history: dict
    variation: float
    displaced_ratio: float
    evaluation: dict = field(repr=False, default_factory=dict)

    def summary(self) -> dict:
        return {"verdict": self.verdict, "checks": self.checks, "steps": self.steps,
                "time": self.time, "momentum_variation": _finite(self.variation),
                "displaced_ratio": self.displaced_ratio,
                "criteria": {k: _finite(v) for k, v in self.last.items()}}


def _finite(v):
    return None if isinstance(v, float) and not math.isfinite(v) else v


def judge(fill: Fill, th: C.Thresholds | None = None, max_steps: int = 100_000,
          check_every: int = 500, min_steps: int | None = None, release: WallRelease | None = None,
          history=None, stop_early: bool = True, mask=None) -> JudgeResult:
    """Cycle the fill and evaluate the criteria every ``check_every`` steps
    until it is *failed*, or *stable* after at least ``min_steps`` (default
    the momentum window), or ``max_steps`` have run (then the verdict of the
    last evaluation).  ``history`` (a HistoryWriter with
    :data:`criteria.HISTORY_COLUMNS`) gets a row per evaluation."""
    th = th or C.Thresholds()
    w = fill.world
    x_ref = fill.x_ref if fill.x_ref is not None else w.positions.copy()
    min_steps = th.window_steps if min_steps is None else min_steps
    rows = {k: [] for k in C.HISTORY_COLUMNS}
    start = w.step_count
    x_prev = w.positions.copy()
    ev = None
    word, checks, var = "unstable", {}, math.inf
    while w.step_count - start < max_steps:
        w.run(steps=min(check_every, max_steps - (w.step_count - start)))
        if release is not None:
            release.update()
        st = C.state_of(w)
        ev = C.evaluate(st, x_prev, x_ref, th, mask=mask)
        x_prev = st["x"]
        g = ev["global"]
        rows["step"].append(w.step_count)
        rows["momentum_ratio"].append(g["momentum_ratio"])
        var = C.momentum_variation(rows["step"], rows["momentum_ratio"], th.window_steps)
        row = {"step": w.step_count, "time": w.time, "momentum_variation": var,
               "displaced_ratio": ev["displaced_ratio"],
               **{k: g[k] for k in C.HISTORY_COLUMNS if k in g}}
        for k in C.HISTORY_COLUMNS:
            if k not in ("step", "momentum_ratio"):
                rows[k].append(row[k])
        if history is not None:
            history.append({k: (row[k] if math.isfinite(float(row[k])) else -1.0)
                            for k in C.HISTORY_COLUMNS})
        v = C.verdict(g, var, ev["displaced_ratio"], th)
        word, checks = v["verdict"], v["checks"]
        done = release is None or release.done
        if stop_early and done and word == "failed":
            break
        if stop_early and done and word == "stable" and w.step_count - start >= min_steps:
            break
    last = dict(ev["global"]) if ev else {}
    return JudgeResult(verdict=word, checks=checks, steps=w.step_count - start,
                       time=float(w.time), last=last,
                       history={k: np.asarray(v) for k, v in rows.items()}, variation=var,
                       displaced_ratio=ev["displaced_ratio"] if ev else 0.0, evaluation=ev or {})
