"""The case runner: build a World from a case file, run it, write the outputs.

``run_case`` handles the generic job of a case file (fill a container with a
packing and let it settle under gravity) and writes, in the output folder:

* ``case.resolved.yaml``: the case with defaults, ``--smoke`` and ``--set`` applied;
* ``history.csv``: energies, coordination, out-of-domain count and wall forces
  every ``run.history_every`` steps;
* ``snapshots/``: PNG pictures (2D disks; 3D a projection on xz and a slice);
* ``energy.png``: the energy budget over time (needs matplotlib);
* ``checkpoints/``: restart files every ``run.checkpoint_every`` steps and at the end;
* ``vtk/``: a ParaView time series when ``run.vtk`` is true;
* ``summary.json``: the final numbers.

A run continued with ``resume=True`` restarts from the newest checkpoint and, on
the CPU backend, ends in exactly the state of an uninterrupted run.

The generic job is itself a deposit: the packing always runs under the case's
gravity (``particles.deposit`` concerns jobs that test a deposited sample).

A lab case (a ``test:`` section: biaxial, triaxial, oedometer, cyclic) is handed to
:func:`tidem.lab.cases.run_lab_case`, which writes its own outputs.
"""

from __future__ import annotations

import json
import math
import sys
import time as _time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from . import __version__
from . import io as tio
from .io.packaged import builtin_names, resolve_builtin
from .io import CaseError

__all__ = ["load_case", "run_case", "resolve_case_path", "builtin_cases", "SimulationError"]

# Radius expansion: grow by at most this factor per increment, then relax this many steps.
GROWTH_MAX_FACTOR = 1.05
GROWTH_RELAX_STEPS = 300
PROGRESS_MIN_STEPS = 5000        # shorter runs finish before a bar is worth drawing
CHECKPOINTS_KEPT = 3


def __getattr__(name):
    if name == "SimulationError":   # without importing Taichi for case checking
        from .core import SimulationError

        return SimulationError
    raise AttributeError(f"module 'tidem.cases' has no attribute {name!r}")


# ------------------------------------------------------------------ finding cases
def builtin_cases() -> list[str]:
    """Names of the cases shipped with tidem (``tidem run NAME`` finds them)."""
    return builtin_names("cases")


def resolve_case_path(name_or_path) -> Path:
    """A case file path as given, or a built-in case by bare name (``settle_2d``)."""
    return resolve_builtin(name_or_path, "cases")


def load_case(path, overrides=(), smoke: bool = False) -> dict:
    """Read, override (``--smoke`` section, then ``key.path=value``) and validate a case."""
    if isinstance(path, dict):
        return tio.load_case(path, overrides, smoke)
    return tio.load_case(resolve_case_path(path), overrides, smoke)


# ------------------------------------------------------------------ world building
def _axis_name(vector, dim) -> str | None:
    """'x', 'y' or 'z' when the vector lies along a coordinate axis."""
    v = np.abs(np.asarray(vector, float))
    k = int(np.argmax(v))
    return "xyz"[k] if v[k] > (1.0 - 1e-9) * np.linalg.norm(v) and dim > k else None


@dataclass
class _Wall:
    """One engine wall, with what outputs need to know about it."""

    id: int
    name: str
    kind: str          # plane | segment | rect | cylinder
    normal: np.ndarray | None   # planar walls (segment: left normal of a->b)
    axis: np.ndarray | None     # cylinders
    spec: dict
    box: int | None = None      # index in case["walls"] of the box this face belongs to

    @property
    def column(self) -> str:
        direction = self.normal if self.normal is not None else self.axis
        axis = _axis_name(direction, len(direction))
        suffix = f"f{axis}" if axis else ("fn" if self.normal is not None else "faxial")
        return f"wall_{self.name}_{suffix}"

    def force_component(self, force: np.ndarray) -> float:
        direction = self.normal if self.normal is not None else self.axis
        axis = _axis_name(direction, len(direction))
        return float(force["xyz".index(axis)] if axis else force @ direction)


def _unique(name: str, taken: set) -> str:
    out, k = name, 2
    while out in taken:
        out, k = f"{name}_{k}", k + 1
    taken.add(out)
    return out


def _add_walls(w, case) -> list[_Wall]:
    walls, taken = [], set()
    first_box = next((i for i, s in enumerate(case["walls"]) if s["type"] == "box"), None)
    for i, s in enumerate(case["walls"]):
        kind, mat = s["type"], s["material"]
        try:
            if kind == "box":
                ids = w.add_box(s["lo"], s["hi"], material=mat, open_sides=tuple(s["open"]))
                prefix = "" if i == first_box else f"box{i}_"
                for k in ids:
                    face = w.wall_specs[k]["name"]
                    name = _unique(prefix + face, taken)
                    w.wall_specs[k]["name"] = name
                    walls.append(_Wall(k, name, "plane", np.asarray(w.wall_specs[k]["normal"], float),
                                       None, s, box=i))
            elif kind == "plane":
                name = _unique(f"plane{i}", taken)
                k = w.add_plane(s["point"], s["normal"], material=mat, velocity=s["velocity"], name=name)
                walls.append(_Wall(k, name, kind, np.asarray(s["normal"], float), None, s))
            elif kind == "segment":
                name = _unique(f"segment{i}", taken)
                k = w.add_segment(s["a"], s["b"], material=mat, velocity=s["velocity"], name=name)
                t = np.subtract(s["b"], s["a"])
                walls.append(_Wall(k, name, kind, np.array([-t[1], t[0]]) / np.linalg.norm(t), None, s))
            elif kind == "rect":
                a, b, c = (np.asarray(s[key], float) for key in "abc")
                name = _unique(f"rect{i}", taken)
                k = w.add_rect(a, b - a, c - b, material=mat, velocity=s["velocity"], name=name)
                n = np.cross(b - a, c - b)
                walls.append(_Wall(k, name, kind, n / np.linalg.norm(n), None, s))
            elif kind == "cylinder":
                axis = np.asarray(s["axis"], float)
                # the engine centres a finite cylinder on its mid-height; the case gives the base
                centre = np.asarray(s["center"], float) + (0.5 * s["height"] * axis if s["height"] else 0.0)
                name = _unique(f"cylinder{i}", taken)
                k = w.add_cylinder(centre, s["radius"], axis=axis, height=s["height"], material=mat,
                                   radial_velocity=s["radial_velocity"], name=name)
                walls.append(_Wall(k, name, kind, None, axis, s))
            else:   # the schema admits no other kind
                raise CaseError(f"walls[{i}].type", f"unsupported wall type {kind!r}")
        except ValueError as exc:
            if isinstance(exc, CaseError):
                raise
            raise CaseError(f"walls[{i}]", str(exc)) from None
    return walls


def build_world(case: dict, arch: str | None = None, capacity: int = 1024,
                max_radius: float | None = None):
    """A World with the case's engine settings, materials and walls (no particles)."""
    from .backend import BackendError
    from .core import World

    eng = case["engine"]
    try:
        w = World(dim=case["dim"], domain=(case["domain"]["lo"], case["domain"]["hi"]),
                  gravity=eng["gravity"], dt=None if eng["dt"] == "auto" else eng["dt"],
                  dt_safety=eng["dt_safety"], skin=None if eng["skin"] == "auto" else eng["skin"],
                  local_damping=eng["local_damping"], viscous_damping=eng["viscous_damping"],
                  precision=case["precision"], contact=case["materials"][0]["contact"],
                  track_energy=eng["track_energy"], capacity=capacity,
                  arch=arch or case["arch"], seed=case["seed"], max_radius=max_radius)
    except BackendError as exc:
        raise CaseError("arch", str(exc)) from None
    except ValueError as exc:
        raise CaseError("engine", str(exc)) from None
    for i, m in enumerate(case["materials"]):
        props = {key: m[key] for key in ("kn", "ks", "modulus", "rolling_friction", "rolling_stiffness")
                 if m.get(key) is not None}
        try:
            w.add_material(m["name"], density=m["density"], friction=m["friction"],
                           damping_ratio=m["damping_ratio"], stiffness=m["stiffness"], **props)
        except ValueError as exc:
            raise CaseError(f"materials[{i}]", str(exc)) from None
    return w


def generate_packing(case: dict):
    """The initial packing of the case's generator (a ``tidem.generate.Packing``)."""
    from . import generate as gen

    g = case["particles"]["generator"]
    dim = case["dim"]
    rng = np.random.default_rng(case["seed"])
    where = "particles.generator"
    try:
        if g["type"] == "random_box":
            return gen.random_box(g["lo"], g["hi"], gen.psd_from_spec(g["psd"]), rng,
                                  count=g["count"], porosity=g["porosity"], dim=dim)
        if g["type"] == "random_cylinder":
            return gen.random_cylinder(g["center"], g["radius"], g["height"],
                                       gen.psd_from_spec(g["psd"]), rng,
                                       count=g["count"], porosity=g["porosity"])
        if g["type"] == "lattice":
            return gen.lattice(g["lo"], g["hi"], g["spacing"], g["radius"], jitter=g["jitter"],
                               rng=rng, dim=dim)
        if g["type"] == "file":
            where = "particles.generator.path"
            x, r, _ = gen.read_xyzr(g["path"])
            if len(r) and x.shape[1] != dim:
                raise ValueError(f"{g['path']} has {x.shape[1]} coordinates per particle, "
                                 f"the case is {dim}D")
            return gen.Packing(x.reshape(-1, dim), r)
    except OSError as exc:
        raise CaseError(where, f"cannot read {g.get('path')!r} ({exc.strerror or exc})") from None
    except (ValueError, gen.InsertionError) as exc:
        raise CaseError(where, str(exc)) from None
    raise CaseError("particles.generator.type", f"unsupported generator {g['type']!r}")


@dataclass
class GrowthPlan:
    """Radius expansion: ``increments`` multiplications of every radius, the first at
    step 0, then one every ``relax_steps``, reaching ``factor`` in all."""

    factor: float = 1.0
    increments: int = 0
    relax_steps: int = GROWTH_RELAX_STEPS

    @classmethod
    def for_factor(cls, factor: float) -> "GrowthPlan":
        if not factor > 1.0 + 1e-12:
            return cls()
        return cls(float(factor), max(1, math.ceil(math.log(factor) / math.log(GROWTH_MAX_FACTOR))))

    @property
    def per_increment(self) -> float:
        return self.factor ** (1.0 / self.increments) if self.increments else 1.0

    @property
    def end(self) -> int:
        return self.increments * self.relax_steps

    def due(self, step: int) -> bool:
        return step < self.end and step % self.relax_steps == 0

    def next_after(self, step: int) -> int | None:
        nxt = (step // self.relax_steps + 1) * self.relax_steps
        return nxt if nxt < self.end else None


def _grow(w, factor: float) -> float:
    """Multiply every radius by ``factor`` at constant density; return the energy jump."""
    before = w.energy()
    w.set_radii(w.radii * factor)
    after = w.energy()
    return (after["kinetic"] + after["strain"]) - (before["kinetic"] + before["strain"])


# ------------------------------------------------------------------ measurements
DISSIPATION = ("friction", "dashpot", "local_damping", "viscous_damping")
ENERGY_COLUMNS = ("kinetic", "strain", "potential", "friction", "dashpot", "local_damping",
                  "viscous_damping", "gravity_work", "wall_work")


def energy_balance_error(e: dict, e0: float, growth_work: float = 0.0) -> float:
    """|E_now + dissipated - E_in| / E_in, E = kinetic + strain and
    E_in = E(start) + gravity work + wall work (+ the radius-expansion jumps)."""
    e_in = e0 + e["gravity_work"] + e["wall_work"] + growth_work
    residual = e["kinetic"] + e["strain"] + sum(e[k] for k in DISSIPATION) - e_in
    if e_in > 0:
        return abs(residual) / e_in
    return 0.0 if residual == 0 else math.inf


def _volumes(radii, dim):
    return (4.0 / 3.0 * math.pi * radii ** 3) if dim == 3 else math.pi * radii ** 2


def _vertical(case) -> tuple[int, float] | None:
    """Axis and sign of gravity when it points along a coordinate axis."""
    g = np.asarray(case["engine"]["gravity"], float)
    if not np.any(g):
        return None
    k = int(np.argmax(np.abs(g)))
    return (k, float(np.sign(g[k]))) if abs(g[k]) > (1 - 1e-9) * np.linalg.norm(g) else None


def base_wall(case, walls: list[_Wall]) -> _Wall | None:
    """The planar wall facing gravity (its normal within ~25 degrees of -g)."""
    g = np.asarray(case["engine"]["gravity"], float)
    if not np.any(g):
        return None
    up = -g / np.linalg.norm(g)
    best = max((wl for wl in walls if wl.normal is not None), key=lambda wl: wl.normal @ up,
               default=None)
    return best if best is not None and best.normal @ up > 0.9 else None


@dataclass
class _Container:
    """Where the bed lies: vertical axis, floor level, and the horizontal section."""

    axis: int
    sign: float                 # -1: gravity points to -axis, the floor is at the low end
    floor: float
    area: float
    origin: np.ndarray          # bounding box of the horizontal section
    extent: np.ndarray
    inside: np.ndarray          # particles whose centre lies within the section
    centre: np.ndarray | None = None   # cylinder axis (horizontal coordinates)
    radius: float | None = None

    def height_above_floor(self, z):
        return -self.sign * (z - self.floor)


def _container(case, x) -> _Container | None:
    """The case's container (a box wall with a floor, else a cylinder along gravity)."""
    vert = _vertical(case)
    if vert is None:
        return None
    k, sign = vert
    horiz = [a for a in range(case["dim"]) if a != k]
    floor_face = f"{'xyz'[k]}{'min' if sign < 0 else 'max'}"
    box = next((s for s in case["walls"] if s["type"] == "box" and floor_face not in s["open"]), None)
    if box is not None:
        lo, hi = np.asarray(box["lo"], float), np.asarray(box["hi"], float)
        inside = np.all((x[:, horiz] >= lo[horiz]) & (x[:, horiz] <= hi[horiz]), axis=1)
        return _Container(k, sign, lo[k] if sign < 0 else hi[k], float(np.prod(hi[horiz] - lo[horiz])),
                          lo[horiz], hi[horiz] - lo[horiz], inside)
    cyl = next((s for s in case["walls"] if s["type"] == "cylinder"
                and _axis_name(s["axis"], 3) == "xyz"[k]), None)
    if cyl is not None:
        c, radius = np.asarray(cyl["center"], float), cyl["radius"]
        inside = np.linalg.norm(x[:, horiz] - c[horiz], axis=1) <= radius
        return _Container(k, sign, c[k], math.pi * radius ** 2, c[horiz] - radius,
                          np.full(2, 2 * radius), inside, c[horiz], radius)
    return None


def _bed_height(box: _Container, xs, rs) -> float:
    """Mean, over columns about four radii wide, of the top of the highest particle."""
    top = box.height_above_floor(xs[:, box.axis]) + rs
    horiz = [a for a in range(xs.shape[1]) if a != box.axis]
    cells = np.maximum(1, np.floor(box.extent / (4.0 * float(rs.mean())))).astype(int)
    idx = np.clip(((xs[:, horiz] - box.origin) / box.extent * cells).astype(int), 0, cells - 1)
    highest = np.full(int(np.prod(cells)), -np.inf)
    np.maximum.at(highest, np.ravel_multi_index(idx.T, cells), top)
    return float(highest[np.isfinite(highest)].mean())


def bulk_porosity(case, positions, radii) -> tuple[float | None, float | None]:
    """Porosity of the whole bed in its container (solid volume over the container
    section times the bed height) and the bed height; ``(None, None)`` without a
    container. Includes the looser layers at the walls and the rough surface."""
    x, radii = np.asarray(positions, float), np.asarray(radii, float)
    box = _container(case, x) if len(radii) else None
    if box is None or not box.inside.any():
        return None, None
    xs, rs = x[box.inside], radii[box.inside]
    height = _bed_height(box, xs, rs)
    if height <= 0:
        return None, None
    return 1.0 - float(_volumes(rs, case["dim"]).sum()) / (box.area * height), height


def interior_porosity(case, positions, radii, max_points: int = 200_000) -> float | None:
    """Void fraction sampled on a jittered grid inside the bed, two largest diameters
    away from the walls, the floor and the surface (like a PFC measurement region);
    None when the bed is too small for such a region."""
    from scipy.spatial import cKDTree

    x, radii = np.asarray(positions, float), np.asarray(radii, float)
    box = _container(case, x) if len(radii) else None
    if box is None or not box.inside.any():
        return None
    xs, rs = x[box.inside], radii[box.inside]
    margin = 4.0 * float(rs.max())
    dim = case["dim"]
    if box.radius is not None:      # the square inscribed in the circular section
        half = box.radius / math.sqrt(2.0) - margin
        h_lo, h_hi = box.centre - half, box.centre + half
    else:
        h_lo, h_hi = box.origin + margin, box.origin + box.extent - margin
    v_lo, v_hi = margin, _bed_height(box, xs, rs) - margin
    if v_hi <= v_lo or np.any(h_hi <= h_lo):
        return None
    lo = np.insert(h_lo, box.axis, v_lo)
    hi = np.insert(h_hi, box.axis, v_hi)
    spacing = max((float(np.prod(hi - lo)) / max_points) ** (1.0 / dim), float(rs.min()) / 8.0)
    axes = [np.arange(a, b - 0.5 * spacing, spacing) for a, b in zip(lo, hi)]
    points = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, dim)
    # one point at random in each grid cell: a plain grid aliases with lattice packings
    points += np.random.default_rng(0).random(points.shape) * spacing
    # heights above the floor -> coordinates
    points[:, box.axis] = box.floor - box.sign * points[:, box.axis]
    dist, idx = cKDTree(xs).query(points, k=min(8, len(xs)), distance_upper_bound=float(rs.max()))
    dist, idx = dist.reshape(len(points), -1), idx.reshape(len(points), -1)
    covered = (dist < np.append(rs, 0.0)[idx]).any(axis=1)
    return 1.0 - float(covered.mean())


# ------------------------------------------------------------------ wall geometry
def _box_edges(lo, hi):
    dim = len(lo)
    for a in range(dim):
        others = [b for b in range(dim) if b != a]
        for corner in np.ndindex(*(2,) * (dim - 1)):
            p0 = np.array(lo, float)
            for b, bit in zip(others, corner):
                p0[b] = hi[b] if bit else lo[b]
            p1 = p0.copy()
            p1[a] = hi[a]
            yield p0, p1


def _plane_in_box(point, normal, lo, hi) -> np.ndarray | None:
    """Vertices of a plane (3D) or line (2D) clipped to the box lo..hi."""
    pts = []
    for p0, p1 in _box_edges(lo, hi):
        d = p1 - p0
        den = d @ normal
        if abs(den) < 1e-14:
            continue
        t = ((point - p0) @ normal) / den
        if -1e-9 <= t <= 1 + 1e-9:
            q = p0 + min(1.0, max(0.0, t)) * d
            if not any(np.allclose(q, o, atol=1e-12) for o in pts):
                pts.append(q)
    if len(pts) < 2:
        return None
    pts = np.array(pts)
    if len(lo) == 2:
        t = (pts - pts.mean(0)) @ np.array([-normal[1], normal[0]])
        return pts[[np.argmin(t), np.argmax(t)]]
    u = np.cross(normal, [1.0, 0, 0] if abs(normal[0]) < 0.9 else [0, 1.0, 0])
    u /= np.linalg.norm(u)
    v = np.cross(normal, u)
    rel = pts - pts.mean(0)
    return pts[np.argsort(np.arctan2(rel @ v, rel @ u))]


def _axis_span(centre, axis, height, lo, hi) -> tuple[float, float]:
    """Extent along a cylinder's axis: its height, or the axis clipped to the domain."""
    if height:
        return -0.5 * height, 0.5 * height
    corners = np.array([[(hi if b else lo)[d] for d, b in enumerate(bits)]
                        for bits in np.ndindex(2, 2, 2)])
    proj = (corners - centre) @ axis
    return float(proj.min()), float(proj.max())


def _cylinder_band(centre, axis, radius, height, lo, hi, segments=32):
    a0, a1 = _axis_span(centre, axis, height, lo, hi)
    u = np.cross(axis, [1.0, 0, 0] if abs(axis[0]) < 0.9 else [0, 1.0, 0])
    u /= np.linalg.norm(u)
    v = np.cross(axis, u)
    ang = np.linspace(0, 2 * math.pi, segments + 1)
    ring = radius * (np.outer(np.cos(ang), u) + np.outer(np.sin(ang), v))
    return centre + a0 * axis + ring, centre + a1 * axis + ring


def _cylinder_radius(w, wl) -> float:
    s = w.wall_specs[wl.id]
    return s["radius"] + s.get("radial_velocity", 0.0) * w.time


def wall_geometry(w, walls: list[_Wall], lo, hi, closed: bool = True) -> list[np.ndarray]:
    """Current wall shapes as vertex arrays: lines in 2D, polygons in 3D (planes
    clipped to the domain, cylinders as a band of quads)."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    points = w.wall_positions()
    out = []

    def close(poly):
        return np.vstack([poly, poly[:1]]) if closed and len(poly) > 2 else poly

    for wl in walls:
        p = points[wl.id]
        s = w.wall_specs[wl.id]
        if wl.kind == "plane":
            poly = _plane_in_box(p, wl.normal, lo, hi)
            if poly is not None:
                out.append(close(poly))
        elif wl.kind == "segment":
            out.append(np.array([p, p + s["e1"]]))
        elif wl.kind == "rect":
            out.append(close(np.array([p, p + s["e1"], p + s["e1"] + s["e2"], p + s["e2"]])))
        elif wl.kind == "cylinder":
            bottom, top = _cylinder_band(p, wl.axis, _cylinder_radius(w, wl), wl.spec["height"], lo, hi)
            for k in range(len(bottom) - 1):
                out.append(close(np.array([bottom[k], bottom[k + 1], top[k + 1], top[k]])))
    return out


def _view_outlines(w, walls, lo, hi, depth_axis: int) -> list[np.ndarray]:
    """Walls worth drawing in a view along ``depth_axis``: planar walls seen edge-on
    (one facing the viewer would cover the picture) and cylinder silhouettes."""
    shapes = wall_geometry(w, [wl for wl in walls if wl.kind != "cylinder"
                               and abs(wl.normal[depth_axis]) < 0.5], lo, hi)
    depth = np.zeros(3)
    depth[depth_axis] = 1.0
    for wl in walls:
        if wl.kind == "cylinder" and abs(wl.axis @ depth) < 1e-9:
            c = w.wall_positions()[wl.id]
            a0, a1 = _axis_span(c, wl.axis, wl.spec["height"], np.asarray(lo, float), np.asarray(hi, float))
            off = _cylinder_radius(w, wl) * np.cross(wl.axis, depth)
            for sgn in (1.0, -1.0):
                shapes.append(np.array([c + a0 * wl.axis + sgn * off, c + a1 * wl.axis + sgn * off]))
    return shapes


# ------------------------------------------------------------------ the run
HISTORY_COLUMNS = ("step", "time") + ENERGY_COLUMNS + (
    "energy_balance_error", "coordination", "n_out_of_domain")


def _stderr_log(message: str) -> None:
    print(f"tidem: {message}", file=sys.stderr, flush=True)


def _finite_or_none(value):
    return value if value is not None and math.isfinite(value) else None


class _Runner:
    """State of one invocation of :func:`run_case`."""

    def __init__(self, case: dict, out_dir, arch, steps, log):
        self.case = case
        self.out = Path(out_dir)
        self.arch = arch
        self.main_steps = steps or case["run"]["steps"]
        self.log = log
        self.dim = case["dim"]
        self.lo = np.asarray(case["domain"]["lo"], float)
        self.hi = np.asarray(case["domain"]["hi"], float)
        self.checkpoints = self.out / "checkpoints"
        self.w = None
        self.walls: list[_Wall] = []
        self.plan = GrowthPlan()
        self.e0 = 0.0
        self.growth_work = 0.0
        self.target: int | None = None
        self.last_row = None
        self.warned_out = False
        self.resumed_from = None
        self.t_start = _time.perf_counter()
        self.stepping = []          # (steps, seconds) of each w.run segment

    # ---------------------------------------------------------------- set-up
    def _new_world(self, n: int, max_radius: float | None = None):
        self.w = build_world(self.case, self.arch, capacity=n, max_radius=max_radius)
        self.walls = _add_walls(self.w, self.case)
        self.base = base_wall(self.case, self.walls)
        self.material = self.case["particles"]["generator"]["material"]

    def start_fresh(self):
        packing = generate_packing(self.case)
        if len(packing) == 0:
            raise CaseError("particles.generator", "the generator placed no particles")
        self.plan = GrowthPlan.for_factor(packing.radius_expansion)
        # cells sized for the grown radii: growing then needs no new grid or kernels
        self._new_world(len(packing), max_radius=float(np.max(packing.radii)) * self.plan.factor)
        try:
            self.w.add_particles(packing.positions, packing.radii, material=self.material)
        except ValueError as exc:
            raise CaseError("particles", str(exc)) from None
        if not self.case["particles"]["deposit"]["enabled"]:
            self.log("note: particles.deposit.enabled is false, but this job is a deposit: "
                     "the packing runs under engine.gravity")
        e = self.w.energy()
        self.e0 = e["kinetic"] + e["strain"]

    def start_resume(self):
        path = tio.latest_checkpoint(self.checkpoints)
        if path is None:
            raise CaseError("--resume", f"no checkpoint in {self.checkpoints} to resume from")
        state, meta = tio.load_checkpoint(path)
        if meta.get("case_name") != self.case["name"] or meta.get("dim") != self.dim:
            raise CaseError("--resume", f"{path} belongs to case {meta.get('case_name')!r} "
                                        f"({meta.get('dim')}D), not to {self.case['name']!r} ({self.dim}D)")
        self._new_world(len(state["x"]), max_radius=meta.get("max_radius"))
        if meta.get("skin"):
            self.w.skin_user = float(meta["skin"])   # the same grid as the run it continues
        self.w.add_particles(state["x"], state["radius"], material=state["material"])
        self.w.load_state(state)
        self.e0 = float(meta["e0"])
        self.growth_work = float(meta["growth_work"])
        self.plan = GrowthPlan(**meta["growth"])
        self.resumed_from = int(meta["step"])
        self.last_row = self.resumed_from

    # ---------------------------------------------------------------- outputs
    def clear_outputs(self):
        """Remove what an earlier run left in the folder, so that no stale snapshot
        or checkpoint (which --resume would pick) survives a fresh start."""
        for folder, patterns in ((self.checkpoints, ("checkpoint_*.npz",)),
                                 (self.out / "snapshots", ("snap_*.png",)),
                                 (self.out / "vtk", ("particles_*.vtp", "walls_*.vtp", "*.pvd"))):
            for pattern in patterns:
                for path in folder.glob(pattern):
                    path.unlink()

    def open_outputs(self):
        tio.atomic_write_text(self.out / "case.resolved.yaml",
                              "# the case as run: defaults filled, --smoke and --set applied\n"
                              + yaml.safe_dump(self.case, sort_keys=False, default_flow_style=None))
        columns = list(HISTORY_COLUMNS) + [wl.column for wl in self.walls]
        self.history = tio.HistoryWriter(self.out / "history.csv", columns,
                                         resume_step=self.resumed_from)
        self.vtk = self.vtk_walls = None
        if self.case["run"]["vtk"]:
            self.vtk = tio.VtkSeries(self.out / "vtk", "particles", resume_step=self.resumed_from)
            if self.walls:
                self.vtk_walls = tio.VtkSeries(self.out / "vtk", "walls", resume_step=self.resumed_from)

    def _meta(self) -> dict:
        return {"case_name": self.case["name"], "dim": self.dim, "n": self.w.n, "time": self.w.time,
                "tidem_version": __version__, "e0": self.e0, "growth_work": self.growth_work,
                "max_radius": self.w.max_radius, "skin": self.w.N.skin if self.w.N else None,
                "growth": {"factor": self.plan.factor, "increments": self.plan.increments,
                           "relax_steps": self.plan.relax_steps},
                "target": self.target, "case": self.case}

    def checkpoint(self, step: int) -> Path:
        return tio.write_checkpoint(self.checkpoints, step, self.w.state(), self._meta(),
                                    keep=CHECKPOINTS_KEPT)

    def error_checkpoint(self, message: str) -> Path | None:
        path = self.checkpoints / "checkpoint_error.npz"
        try:
            tio.save_checkpoint(path, self.w.state(),
                                {**self._meta(), "step": self.w.step_count, "error": message})
        except Exception:   # a failing dump must not hide the simulation error
            return None
        return path

    def _out_of_domain(self) -> int:
        from .core import OUT_OF_DOMAIN

        out = np.flatnonzero(self.w.flags & OUT_OF_DOMAIN)
        if out.size and not self.warned_out:
            self.warned_out = True
            x = self.w.positions[out[0]]
            self.log(f"warning: {out.size} particle(s) left the domain {self.lo.tolist()}..{self.hi.tolist()} "
                     f"by step {self.w.step_count} (first: particle {out[0]} at "
                     f"{np.array2string(x, precision=4)})")
        return int(out.size)

    def _coordination(self) -> float:
        with np.errstate(invalid="ignore", divide="ignore"):   # normals of coincident centres
            return self.w.coordination_number()

    def _check_finite(self, since: int):
        """Host-side NaN guard, once per output interval (the in-kernel comparison
        can be optimised away under fast math)."""
        from .core import SimulationError

        w = self.w
        x, v = w.positions, w.velocities
        bad = np.flatnonzero(~(np.isfinite(x).all(axis=1) & np.isfinite(v).all(axis=1)))
        if bad.size:
            i = int(bad[0])
            err = SimulationError(
                f"step {w.step_count}: particle {i} at {np.array2string(x[i], precision=4)} "
                f"position or velocity became NaN (during steps {since + 1}..{w.step_count}); "
                f"check the time step, the stiffness and overlaps in the initial packing")
            err.step, err.particle = w.step_count, i
            raise err

    def row(self) -> dict:
        from .core import SimulationError

        w = self.w
        e = w.energy()
        forces = w.wall_forces()
        track = self.case["engine"]["track_energy"]
        row = {"step": w.step_count, "time": w.time, **{k: e[k] for k in ENERGY_COLUMNS},
               "energy_balance_error": energy_balance_error(e, self.e0, self.growth_work) if track
               else math.nan,
               "coordination": self._coordination(), "n_out_of_domain": self._out_of_domain()}
        row.update({wl.column: wl.force_component(forces[wl.id]) for wl in self.walls})
        self.history.append(row)
        self.last_row = w.step_count
        limit = self.case["engine"]["max_kinetic_energy"]
        if limit != "auto" and e["kinetic"] > limit:
            err = SimulationError(f"step {w.step_count}: total kinetic energy {e['kinetic']:.4g} J exceeds "
                                  f"engine.max_kinetic_energy = {limit:.4g} J")
            err.step, err.particle = w.step_count, None
            raise err
        return row

    def _values(self, x, v):
        field = self.case["run"]["snapshot_field"]
        w = self.w
        if field == "speed":
            return np.linalg.norm(v, axis=1), "speed [m/s]", 0.0
        if field == "radius":
            return w.radii, "radius [m]", None
        if field == "z":
            return x[:, -1], f"{'zy'[3 - self.dim]} [m]", None
        if field == "material":
            names = [m["name"] for m in self.case["materials"]]
            return np.full(w.n, float(names.index(self.material))), "material", None
        with np.errstate(invalid="ignore", divide="ignore"):
            c = w.contacts()
        return np.bincount(np.concatenate([c["i"], c["j"]]), minlength=w.n).astype(float), \
            "contacts", 0.0

    def snapshot(self, step: int):
        w = self.w
        x, v, r = w.positions, w.velocities, w.radii
        values, label, vmin = self._values(x, v)
        title = f"{self.case['name']}  step {step}  t = {w.time:.4g} s"
        base = self.out / "snapshots" / f"snap_{step:08d}"
        if self.dim == 2:
            tio.snapshot_2d(f"{base}.png", x, r, values, self.lo, self.hi, label=label, vmin=vmin,
                            walls=wall_geometry(w, self.walls, self.lo, self.hi), title=title)
        else:
            outlines = _view_outlines(w, self.walls, self.lo, self.hi, depth_axis=1)
            tio.snapshot_3d(f"{base}.png", x, r, values, self.lo, self.hi, view="xz",
                            label=label, vmin=vmin, walls=outlines, title=title + "  (projection)")
            tio.snapshot_3d(f"{base}_slice.png", x, r, values, self.lo, self.hi, view="xz",
                            mode="slice", label=label, vmin=vmin, walls=outlines,
                            title=title + f"  (slice y = {0.5 * (self.lo[1] + self.hi[1]):.4g} m)")
        if self.vtk is not None:
            self.vtk.write(step, w.time, x, radius=r, velocity=v, angular_velocity=w.angular_velocities,
                           speed=np.linalg.norm(v, axis=1), id=np.arange(w.n, dtype=np.int64))
            if self.vtk_walls is not None:
                self.vtk_walls.write_walls(step, w.time, wall_geometry(w, self.walls, self.lo, self.hi,
                                                                       closed=False))

    # ---------------------------------------------------------------- stepping
    def _resolve_target(self) -> int:
        if self.main_steps is None:
            self.w.run(steps=0)       # resolves the time step of the grown packing
            main = int(math.ceil(self.case["run"]["time"] / self.w.dt - 1e-9))
        else:
            main = int(self.main_steps)
        return self.plan.end + main

    def _next_stop(self, step: int) -> int:
        run = self.case["run"]
        stops = [(step // run["history_every"] + 1) * run["history_every"]]
        for every in (run["snapshot_every"], run["checkpoint_every"]):
            if every:
                stops.append((step // every + 1) * every)
        if self.target is None:
            stops.append(self.plan.end)
            nxt = self.plan.next_after(step)
            if nxt is not None:
                stops.append(nxt)
        else:
            stops.append(self.target)
        return min(s for s in stops if s > step)

    def _estimated_total(self) -> int:
        if self.target is not None:
            return self.target
        if self.main_steps is not None:
            return self.plan.end + int(self.main_steps)
        self.w.run(steps=0)
        return self.plan.end + int(math.ceil(self.case["run"]["time"] / self.w.dt))

    def loop(self):
        w, run = self.w, self.case["run"]
        start = w.step_count
        total = self._estimated_total() - start
        bar = tio.progress(total, enabled=run["progress"] and total >= PROGRESS_MIN_STEPS,
                           desc=self.case["name"])
        try:
            while True:
                step = w.step_count
                if self.plan.due(step):
                    self.growth_work += _grow(w, self.plan.per_increment)
                if self.target is None and step >= self.plan.end:
                    self.target = self._resolve_target()
                    if hasattr(bar, "total"):
                        bar.total = self.target - start
                        bar.refresh()
                if self.target is not None and step >= self.target:
                    break
                stop = self._next_stop(step)
                t0 = _time.perf_counter()
                w.run(steps=stop - step)
                self.stepping.append((stop - step, _time.perf_counter() - t0))
                self._check_finite(step)
                bar.update(stop - step)
                if stop == self.target:
                    continue    # the final outputs come from finish()
                if stop % run["history_every"] == 0:
                    self.row()
                if run["snapshot_every"] and stop % run["snapshot_every"] == 0:
                    self.snapshot(stop)
                if run["checkpoint_every"] and stop % run["checkpoint_every"] == 0:
                    self.checkpoint(stop)
                    # a restart point: rebuild the neighbour list here, as a resumed run
                    # does, so both continue from identical engine state
                    w.positions = w.positions
        finally:
            bar.close()

    def finish(self) -> dict:
        w = self.w
        step = w.step_count
        if self.last_row != step:
            self.row()
        self.history.close()
        self.snapshot(step)
        if self.stepping or tio.checkpoint_path(self.checkpoints, step).name not in \
                [p.name for _, p in tio.list_checkpoints(self.checkpoints)]:
            self.checkpoint(step)
        self.energy_plot()
        summary = self.summary()
        tio.atomic_write_text(self.out / "summary.json", json.dumps(summary, indent=2) + "\n")
        return summary

    def energy_plot(self):
        try:
            import matplotlib  # noqa: F401
        except ImportError:
            self.log("matplotlib is not installed: energy.png skipped (pip install 'tidem[plot]')")
            return
        h = tio.read_history(self.out / "history.csv")
        ys = {"kinetic": h["kinetic"], "strain": h["strain"], "friction": h["friction"],
              "dashpot": h["dashpot"], "local damping": h["local_damping"]}
        if np.any(h["viscous_damping"]):
            ys["viscous damping"] = h["viscous_damping"]
        ys["work in (gravity + walls)"] = h["gravity_work"] + h["wall_work"]
        tio.plot_xy(self.out / "energy.png", h["time"], ys, xlabel="time [s]", ylabel="energy [J]",
                    title=f"{self.case['name']}: energy budget")

    def summary(self) -> dict:
        w = self.w
        e = w.energy()
        steps_run = sum(n for n, _ in self.stepping)
        seconds = sum(t for _, t in self.stepping)
        # the first segment carries the kernel compilation; leave it out when possible
        timed = self.stepping[1:] if len(self.stepping) > 1 else self.stepping
        timed_steps, timed_s = sum(n for n, _ in timed), sum(t for _, t in timed)
        weight = float(w.masses.sum()) * float(np.linalg.norm(self.case["engine"]["gravity"]))
        ratio = None
        if self.base is not None and weight > 0:
            g = np.asarray(self.case["engine"]["gravity"], float)
            ratio = float(w.wall_forces()[self.base.id] @ (g / np.linalg.norm(g))) / weight
        x, r = w.positions, w.radii
        bulk, height = bulk_porosity(self.case, x, r)
        balance = energy_balance_error(e, self.e0, self.growth_work) \
            if self.case["engine"]["track_energy"] else None
        return {
            "case": self.case["name"], "dim": self.dim, "n_particles": w.n,
            "steps": w.step_count, "steps_this_run": steps_run, "simulated_time": w.time,
            "dt": w.dt, "critical_dt": w.critical_timestep(),
            "wall_seconds": round(_time.perf_counter() - self.t_start, 3),
            "stepping_seconds": round(seconds, 3),
            "particle_steps_per_s": float(f"{w.n * timed_steps / timed_s:.4g}") if timed_s > 0 else None,
            "coordination_number": self._coordination(), "kinetic_energy": e["kinetic"],
            "energy_balance_error": _finite_or_none(balance),
            "base_wall": self.base.name if self.base is not None else None,
            "base_force_to_weight": ratio, "porosity": interior_porosity(self.case, x, r),
            "bulk_porosity": bulk, "bed_height": height,
            "n_out_of_domain": self._out_of_domain(), "radius_expansion": self.plan.factor,
            "resumed_from_step": self.resumed_from, "arch": w.arch, "precision": self.case["precision"],
            "tidem_version": __version__,
        }


def _run_lab_case(case, out_dir, steps, resume, arch, log) -> dict:
    """A lab case (a ``test:`` section): :func:`tidem.lab.cases.run_lab_case`."""
    if steps is not None:
        raise CaseError("--steps", "a lab test runs to the end of its phases; shorten it with "
                                   "--set (e.g. test.max_strain, test.stages, test.cycles)")
    if resume:
        raise CaseError("--resume", "lab tests do not write checkpoints; run the case again")
    from .lab.cases import run_lab_case

    return run_lab_case(case, out_dir, arch=arch, log=log or _stderr_log)


def _run_stability_case(case, out_dir, steps, resume, arch, log) -> dict:
    """A slope (``slope:``) or dyke (``shaking:``) case: tidem.stability / tidem.seismic."""
    if steps is not None:
        raise CaseError("--steps", "a slope or dyke case runs until its verdict; shorten it with "
                                   "--set judge.max_steps=N")
    if "shaking" in case:
        from .seismic.cases import run_dyke_case

        return run_dyke_case(case, out_dir, arch=arch, log=log or _stderr_log, resume=resume)
    if resume:
        raise CaseError("--resume", "slope cases do not write checkpoints; run again")
    from .stability.cases import run_slope_case

    return run_slope_case(case, out_dir, arch=arch, log=log or _stderr_log)


def run_case(case_or_path, out_dir, steps: int | None = None, resume: bool = False,
             smoke: bool = False, overrides=(), arch: str | None = None, log=None) -> dict:
    """Run a case (a file, a built-in name or a dict from :func:`load_case`) and
    write its outputs in ``out_dir``; returns the summary.  A lab case (with a
    ``test:`` section) runs its test through :func:`tidem.lab.cases.run_lab_case`.

    ``steps`` replaces ``run.steps`` / ``run.time``; ``arch`` replaces the case's
    ``arch``; ``resume`` continues from the newest checkpoint in ``out_dir``.
    Raises ``CaseError`` for problems in the input and ``SimulationError`` when the
    run blows up (after writing ``checkpoints/checkpoint_error.npz``, whose path is
    the exception's ``checkpoint`` attribute).
    """
    if isinstance(case_or_path, dict):
        if overrides or smoke:
            raise ValueError("apply overrides and smoke with load_case, or pass a case path")
        case = case_or_path
    else:
        case = load_case(case_or_path, overrides, smoke)
    if tio.is_lab_case(case):
        return _run_lab_case(case, out_dir, steps, resume, arch, log)
    if "slope" in case or "shaking" in case:
        return _run_stability_case(case, out_dir, steps, resume, arch, log)
    from .core import SimulationError
    if steps is not None:
        if int(steps) < 1:
            raise CaseError("--steps", f"must be at least 1, got {steps}")
        case = {**case, "run": {**case["run"], "steps": int(steps), "time": None}}
    runner = _Runner(case, out_dir, arch, steps, log or _stderr_log)
    try:
        try:
            if resume:
                runner.start_resume()
            else:
                runner.start_fresh()
                runner.clear_outputs()
            runner.open_outputs()
            if not resume:
                runner.row()
                runner.snapshot(0)
            runner.loop()
            return runner.finish()
        except SimulationError as exc:
            if runner.w is not None and runner.w.P is not None:
                exc.checkpoint = runner.error_checkpoint(str(exc))
            raise
        finally:
            if getattr(runner, "history", None) is not None:
                runner.history.close()
    finally:
        if runner.w is not None:
            runner.w.destroy()
