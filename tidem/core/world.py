"""World: particles, walls, a contact law and the time loop.

The step is one kernel: contact forces over the half neighbour list, then a fused
particle loop (wall contacts, gravity, damping, centred-difference update, guards).
On the CPU the pair loop runs even x-slabs then odd x-slabs, each slab a task
writing both partners' forces with plain stores (no atomics, deterministic);
on a GPU it runs one thread per particle with atomic adds.
"""

import math
import os
from dataclasses import dataclass, field as dc_field

import numpy as np
import taichi as ti

from .. import backend
from . import spin
from .contact import damping_ratio_from_restitution, law_class, make_law, max_normal_stiffness
from .neighbors import NeighborList
from .clumps import (ClumpMethods, body_to_world, free_rotation, quat_from_rotation, quat_mul,
                     quat_rotate, quat_rotate_inv)
from .state import (CLUMP_MEMBER, CYLINDER, FACET, FIXED, INACTIVE, NO_ROTATION, OUT_OF_DOMAIN,
                    PLANE, VELOCITY, Particles, Walls, angular_dim)
from .walls import box_planes, unit, wall_contact

SLAB_BLOCK = 1024   # iterations per slab task: the CPU backend hands out blocks, not iterations

# energy accumulators (cumulative, J)
E_SLIP, E_DASHPOT, E_LOCAL, E_VISCOUS, W_GRAVITY, W_WALLS = range(6)
N_ACC = 6


class SimulationError(RuntimeError):
    """A run cannot go on (blow-up, bad time step, ...); the message says where."""


@dataclass
class Material:
    name: str
    density: float
    kn: float = 1e6
    ks: float | None = None
    friction: float = 0.5
    restitution: float | None = None
    damping_ratio: float | None = None
    stiffness: str = "contact"         # contact | series | modulus
    modulus: float | None = None       # effective modulus E* [Pa] (stiffness="modulus")
    stiffness_ratio: float = 1.0       # kn / ks for stiffness="modulus"

    def resolved(self) -> dict:
        if self.density <= 0:
            raise ValueError(f"material {self.name!r}: density must be > 0, got {self.density}")
        if self.friction < 0:
            raise ValueError(f"material {self.name!r}: friction must be >= 0")
        if self.stiffness not in ("contact", "series", "modulus"):
            raise ValueError(f"material {self.name!r}: stiffness {self.stiffness!r} is not one of "
                             "contact, series, modulus")
        if self.stiffness == "modulus" and not (self.modulus and self.modulus > 0):
            raise ValueError(f"material {self.name!r}: stiffness 'modulus' needs modulus > 0")
        if self.stiffness != "modulus" and not self.kn > 0:
            raise ValueError(f"material {self.name!r}: kn must be > 0, got {self.kn}")
        if self.restitution is not None and self.damping_ratio is not None:
            raise ValueError(f"material {self.name!r}: give restitution or damping_ratio, not both")
        zeta = (damping_ratio_from_restitution(self.restitution) if self.restitution is not None
                else (self.damping_ratio or 0.0))
        if not 0.0 <= zeta < 1.0:
            raise ValueError(f"material {self.name!r}: damping ratio must be in [0, 1)")
        return {"name": self.name, "density": self.density, "kn": self.kn,
                "ks": self.kn if self.ks is None else self.ks, "friction": self.friction,
                "damping_ratio": zeta, "stiffness": self.stiffness,
                "modulus": self.modulus or 0.0, "stiffness_ratio": self.stiffness_ratio}


@dataclass
class _Callback:
    fn: object
    every: int
    next_step: int = dc_field(default=0)


@ti.data_oriented
class Engine:
    """Runtime scalars of a world (fields, so changing them never recompiles)."""

    def __init__(self, dim, dtype):
        fb = ti.FieldsBuilder()
        self.dt, self.local_damping, self.viscous = (ti.field(dtype) for _ in range(3))
        self.gravity = ti.Vector.field(dim, dtype)
        self.lo, self.hi = ti.Vector.field(dim, dtype), ti.Vector.field(dim, dtype)
        self.maxdisp2, self.vmax2 = ti.field(dtype), ti.field(dtype)
        self.parity, self.bad, self.runaway, self.n_out, self.wall_overflow = (
            ti.field(ti.i32) for _ in range(5))
        self.acc = ti.field(ti.f64)
        fb.place(self.dt, self.local_damping, self.viscous, self.gravity, self.lo, self.hi,
                 self.maxdisp2, self.vmax2, self.parity, self.bad, self.runaway, self.n_out,
                 self.wall_overflow)
        fb.dense(ti.i, N_ACC).place(self.acc)
        self.now = ti.field(ti.f64)   # instantaneous energies computed on request
        fb.dense(ti.i, 4).place(self.now)
        self._tree = fb.finalize()
        self.bad[None] = -1
        self.runaway[None] = -1

    def destroy(self):
        if self._tree is not None:
            self._tree.destroy()
            self._tree = None


@ti.func
def not_finite(a):
    """NaN or inf, tested on the bits: fast-math lets the compiler assume floats
    are finite, which folds ``a != a`` away."""
    bits = ti.bit_cast(ti.cast(a, ti.f64), ti.u64)
    return (bits >> ti.u64(52)) & ti.u64(0x7FF) == ti.u64(0x7FF)


@ti.func
def cross_wr(w, r):
    """Angular velocity times lever arm (2D: w is a 1-vector)."""
    if ti.static(r.n == 2):
        return ti.Vector([-w[0] * r[1], w[0] * r[0]])
    else:
        return w.cross(r)


@ti.func
def cross_rf(r, f):
    """Moment of a force about the centre (2D: a 1-vector)."""
    if ti.static(r.n == 2):
        return ti.Vector([r[0] * f[1] - r[1] * f[0]])
    else:
        return r.cross(f)


@ti.data_oriented
class World(ClumpMethods):
    """A DEM simulation in 2D (disks) or 3D (spheres).

    >>> w = World(dim=3, domain=((0, 0, 0), (1, 1, 1)))
    >>> w.add_material("grain", density=2650, kn=1e5, friction=0.5, restitution=0.5)
    >>> w.add_particles(xyz, radii, material="grain")
    >>> w.add_box((0, 0, 0), (1, 1, 1))
    >>> w.run(time=0.1)
    """

    def __init__(self, dim: int = 3, domain=None, gravity=None, dt: float | None = None,
                 dt_safety: float = 0.2, skin: float | None = None, local_damping: float = 0.0,
                 viscous_damping: float = 0.0, precision: str = "f64", contact: str = "linear",
                 track_energy: bool = True, capacity: int = 1024, arch: str | None = None,
                 seed: int | None = None, neighbor_slots: int | None = None,
                 pair_loop: str = "auto", max_radius: float | None = None):
        if dim not in (2, 3):
            raise ValueError(f"dim must be 2 or 3, got {dim}")
        self.arch = backend.init(arch=arch, seed=seed)
        self.dim = dim
        self.adim = angular_dim(dim)
        self.dtype = backend.dtype_of(precision)
        self.precision = precision
        self.contact_model = contact
        self.track_energy = bool(track_energy)
        # pair loop: "slabs" (even then odd x-slabs, plain stores; the CPU default) or
        # "atomic" (one thread per particle, atomic adds; the GPU default)
        if pair_loop not in ("auto", "slabs", "atomic"):
            raise ValueError(f"pair_loop {pair_loop!r} is not one of auto, slabs, atomic")
        self.coloured = (self.arch == "cpu") if pair_loop == "auto" else pair_loop == "slabs"
        if domain is None:
            domain = (np.full(dim, -1.0), np.full(dim, 1.0))
        self.lo = np.asarray(domain[0], float).reshape(dim)
        self.hi = np.asarray(domain[1], float).reshape(dim)
        if np.any(self.hi <= self.lo):
            raise ValueError(f"domain hi {self.hi} must exceed lo {self.lo} on every axis")
        g = gravity if gravity is not None else ([0.0, -9.81] if dim == 2 else [0.0, 0.0, -9.81])
        self.gravity = np.asarray(g, float).reshape(dim)
        self.dt_user = dt
        self.dt_safety = float(dt_safety)
        if not 0.0 < self.dt_safety <= 1.0:
            raise ValueError(f"dt_safety must be in (0, 1], got {dt_safety}")
        self.skin_user = skin
        self.local_damping = float(local_damping)
        self.viscous_damping = float(viscous_damping)
        self.neighbor_slots = neighbor_slots
        # largest radius the cell grid must allow for (radius expansion grows them):
        # cells sized for it up front avoid a new grid, hence new kernels, later
        self.max_radius = max_radius
        self.materials: list[dict] = []
        self.wall_specs: list[dict] = []
        self.callbacks: list[_Callback] = []
        self.step_count = 0
        self.time = 0.0
        self.dt = None
        self._capacity0 = max(16, int(capacity))
        self.P: Particles | None = None
        self.C = None                     # rigid clumps of pebbles (Clumps, add_clumps)
        self.clump_templates: list = []
        self.W: Walls | None = None
        self.N: NeighborList | None = None
        self.law = None
        self.E = Engine(dim, self.dtype)
        self._dirty_law = True
        self._dirty_list = True
        self._dirty_dt = True
        self.n_out_reported = 0
        self._wall_travel = 0.0

    # ================================================================ model set-up
    def add_material(self, name: str, density: float, **props) -> int:
        """Register a material; returns its id.  See :class:`Material` for the keys."""
        if any(m["name"] == name for m in self.materials):
            raise ValueError(f"material {name!r} already exists")
        self.materials.append(Material(name=name, density=density, **props).resolved())
        self._dirty_law = self._dirty_dt = True
        return len(self.materials) - 1

    def material_id(self, material) -> int:
        if isinstance(material, (int, np.integer)):
            if not 0 <= material < len(self.materials):
                raise ValueError(f"material id {material} does not exist")
            return int(material)
        for k, m in enumerate(self.materials):
            if m["name"] == material:
                return k
        raise ValueError(f"material {material!r} is not defined; known: "
                         f"{', '.join(m['name'] for m in self.materials) or 'none'}")

    def _ensure_particles(self, extra: int):
        hist = law_class(self.contact_model).history_size(self.dim, self.track_energy)
        need = (self.P.n if self.P else 0) + extra
        if self.P is None:
            self.P = Particles(self.dim, max(self._capacity0, need), self.dtype, hist)
        elif need > self.P.capacity:
            self._regrow_particles(max(need, int(self.P.capacity * 1.5)))

    def _regrow_particles(self, capacity: int):
        old = self.P
        n = old.n
        data = old.to_numpy()
        nb = self.N.export() if self.N is not None and not self._dirty_list else None
        self.P = Particles(self.dim, capacity, self.dtype, old.hist_size, old.wall_slots)
        self.P.from_numpy(data, n)
        old.destroy()
        self._replace_neighbor_list(self.P.capacity, nb, n)

    def add_particles(self, positions, radii, material=0, velocities=None, group: int = 0,
                      fixed=False) -> np.ndarray:
        """Add disks (2D) or spheres (3D); returns their ids."""
        x = np.asarray(positions, float)
        if x.ndim == 1:
            x = x.reshape(1, -1)
        if x.shape[1] != self.dim:
            raise ValueError(f"positions must have {self.dim} columns, got {x.shape[1]}")
        r = np.broadcast_to(np.asarray(radii, float), (len(x),)).copy()
        bad = np.flatnonzero(~(r > 0))
        if bad.size:
            raise ValueError(f"particle {bad[0]}: radius must be > 0, got {r[bad[0]]}")
        if not np.all(np.isfinite(x)):
            raise ValueError(f"particle {np.flatnonzero(~np.isfinite(x).all(1))[0]}: "
                             "position is not finite")
        if not self.materials:
            raise ValueError("define a material (add_material) before adding particles")
        mat = np.broadcast_to(np.asarray(
            [self.material_id(material)] if np.isscalar(material) or isinstance(material, str)
            else [self.material_id(m) for m in material]), (len(x),)).astype(np.int32)
        rho = np.array([self.materials[m]["density"] for m in mat])
        if self.dim == 3:
            mass = rho * 4.0 / 3.0 * np.pi * r**3
            inertia = 0.4 * mass * r**2
        else:   # disks of unit thickness, as PFC2D
            mass = rho * np.pi * r**2
            inertia = 0.5 * mass * r**2
        self._ensure_particles(len(x))
        P = self.P
        n0 = P.n
        ids = np.arange(n0, n0 + len(x))
        v = np.zeros_like(x) if velocities is None else np.broadcast_to(
            np.asarray(velocities, float), x.shape)
        q = np.zeros((len(x), 1 if self.dim == 2 else 4))
        if self.dim == 3:
            q[:, 0] = 1.0
        flags = np.where(np.broadcast_to(np.asarray(fixed, bool), (len(x),)), FIXED, 0)
        new = {"x": x, "v": v, "w": np.zeros((len(x), self.adim)), "q": q,
               "radius": r, "mass": mass, "inertia": inertia, "material": mat,
               "flags": flags.astype(np.int32), "group": np.full(len(x), group, np.int32),
               "pid": ids.astype(np.int32),
               "wall_id": np.full((len(x), P.wall_slots), -1, np.int32),
               "wall_hist": np.zeros((len(x), P.wall_slots, P.hist_size))}
        P.from_numpy(new, n0 + len(x), start=n0)
        self._dirty_list = self._dirty_dt = True
        self._r_max_listed = None
        return ids

    # walls ---------------------------------------------------------------------
    def _add_wall(self, spec: dict) -> int:
        spec = dict(spec)
        spec["material"] = self.material_id(spec.get("material", 0))
        spec.setdefault("velocity", np.zeros(self.dim))
        self.wall_specs.append(spec)
        if self.W is None or len(self.wall_specs) > self.W.capacity:
            old_state = self._wall_state() if self.W is not None else None
            if self.W is not None:
                self.W.destroy()
            self.W = Walls(self.dim, max(8, 2 * len(self.wall_specs)), self.dtype)
            if old_state is not None:
                self._restore_wall_state(old_state)
        self._upload_wall(len(self.wall_specs) - 1)
        self.W.count[None] = len(self.wall_specs)
        self._dirty_dt = self._dirty_list = True
        return len(self.wall_specs) - 1

    def _upload_wall(self, k: int):
        s, W, d = self.wall_specs[k], self.W, self.dim
        zero = np.zeros(d)
        kind = {"plane": PLANE, "facet": FACET, "cylinder": CYLINDER}[s["kind"]]
        W.kind[k] = kind
        W.material[k] = s["material"]
        W.active[k] = 1
        W.p[k] = s["point"]
        W.n[k] = s.get("normal", zero)
        W.e1[k] = s.get("e1", zero)
        W.e2[k] = s.get("e2", zero)
        W.vel[k] = np.asarray(s["velocity"], float)
        W.radius[k] = s.get("radius", 0.0)
        W.radial_vel[k] = s.get("radial_velocity", 0.0)
        W.half_height[k] = s.get("half_height", 0.0)

    def _wall_state(self) -> dict:
        W = self.W
        return {name: getattr(W, name).to_numpy() for name in
                ("kind", "material", "active", "p", "n", "e1", "e2", "vel", "radius",
                 "radial_vel", "half_height")}

    def _restore_wall_state(self, st: dict):
        for name, arr in st.items():
            f = getattr(self.W, name)
            full = f.to_numpy()
            full[: len(arr)] = arr[: len(full)]
            f.from_numpy(full)

    def add_plane(self, point, normal, material=0, velocity=None, name=None) -> int:
        """Infinite plane (3D) or line (2D); particles live on the side ``normal`` points to."""
        return self._add_wall({"kind": "plane", "point": np.asarray(point, float),
                               "normal": unit(normal), "material": material,
                               "velocity": np.zeros(self.dim) if velocity is None else velocity,
                               "name": name})

    def add_segment(self, a, b, material=0, velocity=None, name=None) -> int:
        """Finite segment (2D), two-sided."""
        if self.dim != 2:
            raise ValueError("segments are 2D walls; use add_rect in 3D")
        a, b = np.asarray(a, float), np.asarray(b, float)
        return self._add_wall({"kind": "facet", "point": a, "e1": b - a, "material": material,
                               "velocity": np.zeros(2) if velocity is None else velocity,
                               "name": name})

    def add_rect(self, corner, edge1, edge2, material=0, velocity=None, name=None) -> int:
        """Finite rectangle (3D) from a corner and two perpendicular edge vectors."""
        if self.dim != 3:
            raise ValueError("rectangles are 3D walls; use add_segment in 2D")
        e1, e2 = np.asarray(edge1, float), np.asarray(edge2, float)
        if abs(np.dot(e1, e2)) > 1e-9 * np.linalg.norm(e1) * np.linalg.norm(e2):
            raise ValueError("rectangle edges must be perpendicular")
        return self._add_wall({"kind": "facet", "point": np.asarray(corner, float), "e1": e1,
                               "e2": e2, "normal": unit(np.cross(e1, e2)), "material": material,
                               "velocity": np.zeros(3) if velocity is None else velocity,
                               "name": name})

    def add_cylinder(self, center, radius, axis=(0, 0, 1), height=None, material=0,
                     radial_velocity=0.0, velocity=None, name=None) -> int:
        """Inner surface of a cylinder (3D); ``radial_velocity`` moves its radius."""
        if self.dim != 3:
            raise ValueError("cylinders are 3D walls")
        if radius <= 0:
            raise ValueError(f"cylinder radius must be > 0, got {radius}")
        return self._add_wall({"kind": "cylinder", "point": np.asarray(center, float),
                               "normal": unit(axis), "radius": float(radius),
                               "half_height": 0.0 if height is None else 0.5 * float(height),
                               "radial_velocity": float(radial_velocity), "material": material,
                               "velocity": np.zeros(3) if velocity is None else velocity,
                               "name": name})

    def add_box(self, lo, hi, material=0, open_sides=("top",)) -> list[int]:
        """Planes bounding an axis-aligned box, normals inwards; returns wall ids."""
        return [self.add_plane(p["point"], p["normal"], material=material, name=p["name"])
                for p in box_planes(lo, hi, open_sides)]

    def set_wall_velocity(self, wall: int, velocity=None, radial_velocity=None):
        s = self.wall_specs[wall]
        if velocity is not None:
            s["velocity"] = np.asarray(velocity, float)
            self.W.vel[wall] = s["velocity"]
        if radial_velocity is not None:
            s["radial_velocity"] = float(radial_velocity)
            self.W.radial_vel[wall] = float(radial_velocity)

    def wall_names(self) -> list:
        return [s.get("name") or f"wall{k}" for k, s in enumerate(self.wall_specs)]

    # ================================================================ time step
    def critical_timestep(self) -> float:
        """Critical step of the centred-difference scheme, PFC style:
        ``min(sqrt(m/kn), sqrt(I/(ks r^2)))`` over particles, with the stiffest
        contact a particle can form; clumps from their own mass and principal
        moments (:func:`clumps.critical_timestep_np`)."""
        if self.P is None or self.P.n == 0:
            raise SimulationError("no particles: the critical time step is undefined")
        n = self.P.n
        free = self.P.flags.to_numpy()[:n] & CLUMP_MEMBER == 0   # clumps: their own estimate
        r = self.P.radius.to_numpy()[:n][free]
        m = self.P.mass.to_numpy()[:n][free]
        inertia = self.P.inertia.to_numpy()[:n][free]
        mats = self.P.material.to_numpy()[:n][free]
        from .contact import pair_table

        tab = pair_table(self.materials)
        dt = self._clump_critical_timestep(tab)
        for k in np.unique(mats):
            sel = mats == k
            kn, ks = max_normal_stiffness(tab[k][None], float(r[sel].max()))
            dt = min(dt, float(np.sqrt(m[sel] / kn).min()),
                     float(np.sqrt(inertia[sel] / (ks * r[sel] ** 2)).min()))
        return dt

    def _resolve_dt(self):
        crit = self.critical_timestep()
        if self.dt_user is not None:
            if self.dt_user > crit:
                raise SimulationError(
                    f"engine.dt = {self.dt_user:.4g} s exceeds the critical time step "
                    f"{crit:.4g} s (min over particles of sqrt(m/kn), sqrt(I/(ks r^2))); "
                    f"use dt <= {crit:.4g} or dt: auto")
            self.dt = float(self.dt_user)
        else:
            self.dt = self.dt_safety * crit
        self.E.dt[None] = self.dt
        self._dirty_dt = False

    # ================================================================ kernels
    @ti.func
    def _pair_forces(self, p: ti.template(), nb: ti.template(), law: ti.template(), i, b, dt,
                     atomic: ti.template()):
        xi = p.x[i]
        vi = p.v[i]
        wi = p.w[i]
        ri = p.radius[i]
        mi = p.mass[i]
        mati = p.material[i]
        fi = ti.Vector.zero(self.dtype, self.dim)
        ti_ = ti.Vector.zero(self.dtype, self.adim)
        e_slip = 0.0
        e_damp = 0.0
        for s in range(ti.min(nb.cnt[b, i], nb.slots)):
            j = nb.nbr[b, i, s]
            dx = p.x[j] - xi
            rj = p.radius[j]
            rs = ri + rj
            d2 = dx.dot(dx)
            if d2 < rs * rs:
                dist = ti.sqrt(d2)
                n = dx / dist
                delta = rs - dist
                rci = ri - 0.5 * delta
                rcj = rj - 0.5 * delta
                vrel = (p.v[j] + cross_wr(p.w[j], -rcj * n)) - (vi + cross_wr(wi, rci * n))
                mj = p.mass[j]
                m_eff = mi * mj / (mi + mj)
                F, h, es, ed = law.force(mati, p.material[j], ri, rj, m_eff, delta, n, vrel, dt,
                                         nb.hist[b, i, s])
                nb.hist[b, i, s] = h
                fi += F
                ti_ += cross_rf(rci * n, F)
                tj = cross_rf(rcj * n, F)
                if ti.static(atomic):
                    ti.atomic_add(p.f[j], -F)
                    ti.atomic_add(p.t[j], tj)
                else:
                    p.f[j] = p.f[j] - F
                    p.t[j] = p.t[j] + tj
                e_slip += es
                e_damp += ed
            else:
                if ti.static(self.track_energy):
                    h = nb.hist[b, i, s]
                    if h[self.dim] != 0.0:   # separated this step: book the dashpot's last work
                        n = dx / ti.sqrt(d2)
                        vn = (p.v[j] - vi).dot(n)
                        e_damp += law.separation_dissipation(h, vn, dt)
                nb.hist[b, i, s] = ti.Vector.zero(self.dtype, nb.hist_size)
        if ti.static(atomic):
            ti.atomic_add(p.f[i], fi)
            ti.atomic_add(p.t[i], ti_)
        else:
            p.f[i] = p.f[i] + fi
            p.t[i] = p.t[i] + ti_
        if ti.static(self.track_energy):
            ti.atomic_add(self.E.acc[E_SLIP], e_slip)
            ti.atomic_add(self.E.acc[E_DASHPOT], e_damp)

    @ti.func
    def _wall_forces(self, p: ti.template(), wl: ti.template(), law: ti.template(), i, par, dt):
        x = p.x[i]
        v = p.v[i]
        w = p.w[i]
        r = p.radius[i]
        m = p.mass[i]
        mat = p.material[i]
        F = ti.Vector.zero(self.dtype, self.dim)
        T = ti.Vector.zero(self.dtype, self.adim)
        e_slip = 0.0
        e_damp = 0.0
        work = 0.0
        mask = p.near_walls[i]
        for k in range(wl.count[None] if mask != 0 else 0):
            if (mask >> ti.min(k, 31)) & 1 != 0 and wl.active[k] != 0:
                delta, n, vw = wall_contact(wl, k, x, r)
                slot = -1
                free = -1
                for s in ti.static(range(p.wall_slots)):
                    if p.wall_id[i, s] == k:
                        slot = s
                    elif p.wall_id[i, s] < 0 and free < 0:
                        free = s
                if delta > 0.0:
                    h = ti.Vector.zero(self.dtype, p.hist_size)
                    if slot >= 0:
                        h = p.wall_hist[i, slot]
                    else:
                        slot = free
                    rc = r - delta
                    vrel = vw - (v + cross_wr(w, rc * n))
                    Fw, hn, es, ed = law.force(mat, wl.material[k], r, 0.0, m, delta, n, vrel, dt, h)
                    if slot >= 0:
                        p.wall_id[i, slot] = k
                        p.wall_hist[i, slot] = hn
                    else:
                        self.E.wall_overflow[None] = 1
                    F += Fw
                    T += cross_rf(rc * n, Fw)
                    ti.atomic_add(wl.force[par, k], -Fw)
                    ti.atomic_add(wl.contacts[par, k], 1)
                    e_slip += es
                    e_damp += ed
                    work += Fw.dot(vw) * dt
                elif slot >= 0:
                    if ti.static(self.track_energy):
                        e_damp += law.separation_dissipation(p.wall_hist[i, slot],
                                                             (vw - v).dot(n), dt)
                    p.wall_id[i, slot] = -1
                    p.wall_hist[i, slot] = ti.Vector.zero(self.dtype, p.hist_size)
        if ti.static(self.track_energy):
            ti.atomic_add(self.E.acc[E_SLIP], e_slip)
            ti.atomic_add(self.E.acc[E_DASHPOT], e_damp)
            ti.atomic_add(self.E.acc[W_WALLS], work)
        return F, T

    @ti.func
    def _integrate(self, p: ti.template(), wl: ti.template(), law: ti.template(), i, par, dt):
        flags = p.flags[i]
        if flags & INACTIVE == 0:
            Fw, Tw = self._wall_forces(p, wl, law, i, par, dt)
            F = p.f[i] + Fw
            T = p.t[i] + Tw
            p.f[i] = ti.Vector.zero(self.dtype, self.dim)
            p.t[i] = ti.Vector.zero(self.dtype, self.adim)
            if flags & CLUMP_MEMBER != 0:   # left for its clump to sum (_clump_step)
                p.f[i] = F
                p.t[i] = T
            x = p.x[i]
            v = p.v[i]
            w = p.w[i]
            m = p.mass[i]
            alpha = self.E.local_damping[None]
            if flags & (FIXED | CLUMP_MEMBER) == 0:
                v_new = self._new_velocity(F, v, m, flags, dt)
                x_new = x + v_new * dt
                if flags & NO_ROTATION == 0:
                    Td = -alpha * ti.abs(T) * ti.math.sign(w)
                    w_new = w + (T + Td) * (dt / p.inertia[i])
                    if ti.static(self.track_energy):
                        ti.atomic_add(self.E.acc[E_LOCAL], -Td.dot(0.5 * (w + w_new)) * dt)
                    self._rotate(p, i, w_new, dt)
                    p.w[i] = w_new
                if ti.static(self.track_energy):
                    ti.atomic_add(self.E.acc[W_GRAVITY], m * self.E.gravity[None].dot(x_new - x))
                self._move(p, i, flags, x, x_new, v_new)

    @ti.func
    def _new_velocity(self, F, v, m, flags, dt):
        """Velocity after one step under the force ``F`` (contacts), gravity,
        viscous and PFC local damping; a prescribed velocity stays as it is."""
        v_new = v
        if flags & VELOCITY == 0:
            F += m * self.E.gravity[None]
            if ti.static(self.viscous_damping > 0.0):
                F -= self.E.viscous[None] * m * v
            # PFC local non-viscous damping: each component opposes its velocity
            Fd = -self.E.local_damping[None] * ti.abs(F) * ti.math.sign(v)
            v_new = v + (F + Fd) * (dt / m)
            if ti.static(self.track_energy):
                vm = 0.5 * (v + v_new)
                ti.atomic_add(self.E.acc[E_LOCAL], -Fd.dot(vm) * dt)
                if ti.static(self.viscous_damping > 0.0):
                    ti.atomic_add(self.E.acc[E_VISCOUS],
                                  self.E.viscous[None] * m * v.dot(vm) * dt)
        return v_new

    @ti.func
    def _move(self, p: ti.template(), i, flags, x, x_new, v_new):
        """Store a particle's new position and velocity, with the guards: NaN/inf,
        a step longer than half a radius (a blow-up), leaving the domain."""
        step2 = (x_new - x).dot(x_new - x)
        r = p.radius[i]
        if not_finite(step2):
            self.E.bad[None] = i      # any offender will do: a plain store
        if step2 > 0.25 * r * r:
            self.E.runaway[None] = i
        p.x[i] = x_new
        p.v[i] = v_new
        outside = False
        for d in ti.static(range(self.dim)):
            if x_new[d] < self.E.lo[None][d] or x_new[d] > self.E.hi[None][d]:
                outside = True
        if outside and flags & OUT_OF_DOMAIN == 0:
            p.flags[i] = flags | OUT_OF_DOMAIN
            ti.atomic_add(self.E.n_out[None], 1)

    @ti.func
    def _rotate(self, p: ti.template(), i, w, dt):
        if ti.static(self.dim == 2):
            p.q[i] = p.q[i] + w * dt
        else:
            q = p.q[i]
            # dq/dt = 0.5 (0, w) * q, renormalised
            dq = 0.5 * dt * ti.Vector([
                -w[0] * q[1] - w[1] * q[2] - w[2] * q[3],
                w[0] * q[0] + w[1] * q[3] - w[2] * q[2],
                -w[0] * q[3] + w[1] * q[0] + w[2] * q[1],
                w[0] * q[2] - w[1] * q[1] + w[2] * q[0]])
            qn = q + dq
            p.q[i] = qn / qn.norm()

    @ti.func
    def _step_body(self, p: ti.template(), nb: ti.template(), wl: ti.template(), law: ti.template(),
                   cl: ti.template()):
        dt = self.E.dt[None]
        b = nb.cur[None]
        par = self.E.parity[None]
        ti.loop_config(serialize=True)
        for k in range(wl.capacity):
            wl.force[par, k] = ti.Vector.zero(self.dtype, self.dim)
            wl.contacts[par, k] = 0
        if ti.static(self.coloured):
            for colour in ti.static(range(2)):
                ti.loop_config(block_dim=SLAB_BLOCK)
                for t in range(((nb.nslab - colour + 1) // 2) * SLAB_BLOCK):
                    if t % SLAB_BLOCK == 0:
                        s = 2 * (t // SLAB_BLOCK) + colour
                        for i in range(nb.slab_start[s], nb.slab_start[s + 1]):
                            self._pair_forces(p, nb, law, i, b, dt, False)
        else:
            for i in range(nb.n_sorted[None]):
                self._pair_forces(p, nb, law, i, b, dt, True)
        for i in range(p.count[None]):
            self._integrate(p, wl, law, i, par, dt)
        if ti.static(self._has_clumps()):
            for c in range(cl.n_clumps[None]):
                self._clump_step(p, cl, c, dt)
        ti.loop_config(serialize=True)
        for k in range(wl.count[None]):
            wl.p[k] = wl.p[k] + wl.vel[k] * dt
            wl.radius[k] = wl.radius[k] + wl.radial_vel[k] * dt
        self.E.parity[None] = 1 - par

    # clumps ---------------------------------------------------------------------
    def _has_clumps(self) -> bool:
        return self.C is not None

    @ti.func
    def _clump_step(self, p: ti.template(), cl: ti.template(), c, dt):
        """One step of clump c, as PFC: sum its pebbles' contact forces and their
        moments about the centre of mass (a gather over the pebble ids, in a fixed
        order: deterministic), integrate the rigid body, then place the pebbles."""
        xc = cl.x[c]
        F = ti.Vector.zero(self.dtype, self.dim)
        T = ti.Vector.zero(self.dtype, self.adim)
        for k in range(cl.start[c], cl.start[c] + cl.count[c]):
            i = p.slot_of[cl.member[k]]
            f = p.f[i]
            F += f
            T += p.t[i] + cross_rf(p.x[i] - xc, f)
            p.f[i] = ti.Vector.zero(self.dtype, self.dim)
            p.t[i] = ti.Vector.zero(self.dtype, self.adim)
        flags = cl.flags[c]
        if flags & FIXED == 0:
            m = cl.mass[c]
            v_new = self._new_velocity(F, cl.v[c], m, flags, dt)
            x_new = xc + v_new * dt
            if ti.static(self.track_energy):
                ti.atomic_add(self.E.acc[W_GRAVITY], m * self.E.gravity[None].dot(x_new - xc))
            self._clump_rotate(cl, c, T, flags, dt)
            cl.x[c] = x_new
            cl.v[c] = v_new
            self._place_pebbles(p, cl, c)

    @ti.func
    def _clump_rotate(self, cl: ti.template(), c, T, flags, dt):
        """Rotation of a clump under the moment T about its centre, with PFC local
        damping.  2D: centred difference in the angle.  3D: leapfrog in the world
        angular momentum, then the free-rotor drift (clumps.free_rotation)."""
        w = cl.w[c]
        q = cl.q[c]
        inertia = cl.inertia[c]
        Td = -self.E.local_damping[None] * ti.abs(T) * ti.math.sign(w)
        if ti.static(self.dim == 2):
            if flags & NO_ROTATION == 0:
                w_new = w + (T + Td) * (dt / inertia[0])
                if ti.static(self.track_energy):
                    ti.atomic_add(self.E.acc[E_LOCAL], -Td.dot(0.5 * (w + w_new)) * dt)
                w = w_new
            cl.q[c] = q + w * dt
            cl.L[c] = inertia * w
        else:
            L = cl.L[c]
            if flags & NO_ROTATION == 0:
                dL = (T + Td) * dt
                if ti.static(self.track_energy):
                    # damping work over the kick, at the orientation it acts at
                    w_kick = w + quat_rotate(q, quat_rotate_inv(q, dL) / inertia)
                    ti.atomic_add(self.E.acc[E_LOCAL], -Td.dot(0.5 * (w + w_kick)) * dt)
                L += dL
                q, lb = free_rotation(q, quat_rotate_inv(q, L), inertia, dt)
                w = quat_rotate(q, lb / inertia)
            else:   # angular velocity held: turn at it
                q = quat_mul(quat_from_rotation(w * dt), q)
                q /= q.norm()
                L = quat_rotate(q, inertia * quat_rotate_inv(q, w))
            cl.q[c] = q
            cl.L[c] = L
        cl.w[c] = w

    @ti.func
    def _place_pebbles(self, p: ti.template(), cl: ti.template(), c):
        """Pebbles of clump c at x + R b, moving at v + w x R b and spinning at w."""
        xc = cl.x[c]
        v = cl.v[c]
        w = cl.w[c]
        q = cl.q[c]
        for k in range(cl.start[c], cl.start[c] + cl.count[c]):
            i = p.slot_of[cl.member[k]]
            arm = body_to_world(q, cl.offset[k])
            self._move(p, i, p.flags[i], p.x[i], xc + arm, v + cross_wr(w, arm))
            p.w[i] = w
            p.q[i] = q

    @ti.func
    def _check_body(self, p: ti.template()):
        """Largest displacement since the last build and largest speed (squared),
        with the guard flags: one launch and one read every few steps."""
        self.E.maxdisp2[None] = 0.0
        self.E.vmax2[None] = 0.0
        for i in range(p.count[None]):
            if p.flags[i] & INACTIVE == 0:
                dd = p.x[i] - p.x0[i]
                v = p.v[i]
                ti.atomic_max(self.E.maxdisp2[None], dd.dot(dd))
                ti.atomic_max(self.E.vmax2[None], v.dot(v))
        return ti.Vector([self.E.maxdisp2[None], self.E.vmax2[None], self.E.bad[None],
                          self.E.runaway[None], self.E.n_out[None], self.E.wall_overflow[None]],
                         dt=ti.f64)

    @ti.func
    def _energy_body(self, p: ti.template(), nb: ti.template(), wl: ti.template(),
                     law: ti.template(), cl: ti.template()):
        for k in ti.static(range(4)):
            self.E.now[k] = 0.0
        b = nb.cur[None]
        for i in range(p.count[None]):
            flags = p.flags[i]
            if flags & INACTIVE == 0:
                v = p.v[i]
                w = p.w[i]
                xi = p.x[i]
                if flags & CLUMP_MEMBER == 0:   # a pebble's motion is its clump's
                    ti.atomic_add(self.E.now[0], 0.5 * p.mass[i] * v.dot(v))
                    ti.atomic_add(self.E.now[1], 0.5 * p.inertia[i] * w.dot(w))
                    ti.atomic_add(self.E.now[3], -p.mass[i] * self.E.gravity[None].dot(xi))
                ri = p.radius[i]
                es = 0.0
                for s in range(ti.min(nb.cnt[b, i], nb.slots)):
                    j = nb.nbr[b, i, s]
                    dx = p.x[j] - xi
                    delta = ri + p.radius[j] - dx.norm()
                    if delta > 0.0:
                        es += law.strain_energy(p.material[i], p.material[j], ri, p.radius[j],
                                                delta, nb.hist[b, i, s])
                # every wall in reach, not only those with a history slot: an overlap
                # made by set-up or by moving particles holds energy before any step
                mask = p.near_walls[i]
                for k in range(wl.count[None] if mask != 0 else 0):
                    if (mask >> ti.min(k, 31)) & 1 != 0 and wl.active[k] != 0:
                        delta, n, vw = wall_contact(wl, k, xi, ri)
                        if delta > 0.0:
                            h = ti.Vector.zero(self.dtype, p.hist_size)
                            for s in ti.static(range(p.wall_slots)):
                                if p.wall_id[i, s] == k:
                                    h = p.wall_hist[i, s]
                            es += law.strain_energy(p.material[i], wl.material[k], ri, 0.0, delta, h)
                ti.atomic_add(self.E.now[2], es)
        if ti.static(self._has_clumps()):
            for c in range(cl.n_clumps[None]):
                v = cl.v[c]
                ti.atomic_add(self.E.now[0], 0.5 * cl.mass[c] * v.dot(v))
                # 0.5 w.L (3D: L = R diag(I) R^T w; 2D: L = I w)
                ti.atomic_add(self.E.now[1], 0.5 * cl.w[c].dot(cl.L[c]))
                ti.atomic_add(self.E.now[3], -cl.mass[c] * self.E.gravity[None].dot(cl.x[c]))

    def _kernels(self) -> dict:
        """Argument-free kernels bound to this world's current containers.

        Launching a kernel with data-oriented template arguments costs a walk over
        their attributes on every call (~0.3 ms); closures over the containers cost
        nothing, and are recompiled only when a container is replaced."""
        key = (id(self.P), id(self.N), id(self.W), id(self.law), id(self.C))
        if getattr(self, "_kernel_key", None) == key:
            return self._kernel_cache
        world, P, N, W, L, C = self, self.P, self.N, self.W, self.law, self.C

        @ti.kernel
        def step():
            world._step_body(P, N, W, L, C)

        @ti.kernel
        def check() -> ti.types.vector(6, ti.f64):
            return world._check_body(P)

        @ti.kernel
        def energy():
            world._energy_body(P, N, W, L, C)

        @ti.kernel
        def build():
            N.sort_body(P)
            N.permute_body(P)
            N.list_body(P, L, W)

        self._kernel_cache = {"step": step, "check": check, "energy": energy, "build": build}
        self._kernel_key = key
        return self._kernel_cache

    # ================================================================ neighbour list
    def _cell_and_skin(self):
        n = self.P.n
        r = self.P.radius.to_numpy()[:n]
        if self.skin_user is None:
            # fixed by the first list, so later radius changes keep the compiled kernels
            if getattr(self, "_auto_skin", None) is None:
                self._auto_skin = 0.4 * float(r.mean())
            skin = self._auto_skin
        else:
            skin = self.skin_user
        if skin <= 0:
            raise ValueError(f"engine.skin must be > 0, got {skin}")
        rmax = max(float(r.max()), self.max_radius or 0.0)
        return 2.0 * rmax + skin, skin, rmax

    def _estimate_slots(self, skin: float) -> int:
        """Slots per particle for the first list: the largest half-list count of the
        current packing plus a margin (overflow later regrows it)."""
        from scipy.spatial import cKDTree

        n = self.P.n
        x = self.P.x.to_numpy()[:n]
        r = self.P.radius.to_numpy()[:n]
        # full neighbour counts (self excluded) without materialising the pairs
        counts = cKDTree(x).query_ball_point(x, 2.0 * float(r.max()) + skin,
                                             return_length=True) - 1
        # the half list holds up to ~0.85 of the busiest particle's neighbours
        return int(max(10, math.ceil(0.75 * counts.max()) + 3))

    def _replace_neighbor_list(self, capacity, carry=None, n=0, slots=None):
        cell, skin, rmax = self._cell_and_skin()
        if slots is None:
            slots = self.N.slots if self.N is not None else (
                self.neighbor_slots or self._estimate_slots(skin))
        slots = max(slots, 10)   # the rebuild stages a particle's state in its slots
        if self.N is not None:
            self.N.destroy()
        self.N = NeighborList(self.dim, capacity, slots, self.P.hist_size, self.dtype,
                              self.lo, self.hi, cell, skin)
        self._r_max_listed = rmax
        if carry is not None:
            self.N.import_previous(carry, n)

    def _rebuild(self):
        if self.N is None or self.N.capacity != self.P.capacity or \
                self._cell_and_skin()[0] > self.N.cell:
            carry = self.N.export() if self.N is not None and self.N.builds else None
            self._replace_neighbor_list(self.P.capacity, carry, self.P.n)
        self._kernels()["build"]()
        self.N.builds += 1
        self._wall_travel = 0.0
        while self.N.overflowed():
            need = int(self.N.max_count[None])
            # the list before this build still holds every history; renumber and carry it
            carry = self.N.previous_in_current_order(self.P.n)
            new_slots = int(math.ceil(need * 1.25)) + 2
            self._replace_neighbor_list(self.P.capacity, carry, self.P.n, slots=new_slots)
            self._kernels()["build"]()
            self.N.builds += 1
        self._dirty_list = False

    def _prepare(self):
        if self.P is None or self.P.n == 0:
            raise SimulationError("no particles to simulate")
        if self.W is None:   # kernels need a (possibly empty) wall container
            self.W = Walls(self.dim, 8, self.dtype)
        if self._dirty_law or self.law is None:
            if self.law is not None:
                self.law.destroy()
            self.law = make_law(self.contact_model, self.dim, self.dtype, self.materials,
                                self.track_energy)
            self._dirty_law = False
        E = self.E
        E.gravity[None] = self.gravity
        E.lo[None] = self.lo
        E.hi[None] = self.hi
        E.local_damping[None] = self.local_damping
        E.viscous[None] = self.viscous_damping
        if self._dirty_dt:
            self._resolve_dt()
        if self._dirty_list:
            self._rebuild()

    # ================================================================ running
    def add_callback(self, fn, every: int = 1):
        """Call ``fn(world)`` every ``every`` steps during :meth:`run`."""
        if every < 1:
            raise ValueError("callback interval must be >= 1 step")
        self.callbacks.append(_Callback(fn, int(every), self.step_count + int(every)))

    def run(self, steps: int | None = None, time: float | None = None, progress: bool = False):
        """Advance ``steps`` steps or ``time`` seconds of simulated time."""
        self._prepare()
        if (steps is None) == (time is None):
            raise ValueError("give exactly one of steps or time")
        if steps is None:
            steps = int(math.ceil(time / self.dt - 1e-9))
        target = self.step_count + int(steps)
        bar = None
        if progress:
            from ..io.progress import progress as make_progress

            bar = make_progress(int(steps), enabled=True, desc="steps")
        spinning = self.arch == "cpu" and self.n <= spin.MAX_PARTICLES
        if spinning:
            spin.spin_on(backend._state["threads"] or os.cpu_count() or 1)
        try:
            self._advance(target, bar)
        finally:
            if spinning:
                spin.spin_off()
            if bar is not None:
                bar.close()
        return self

    def _advance(self, target: int, bar):
        half_skin = 0.5 * self.N.skin
        kernels = self._kernels()
        step, check = kernels["step"], kernels["check"]
        budget = 1
        while self.step_count < target:
            chunk = min(budget, target - self.step_count)
            for cb in self.callbacks:
                chunk = min(chunk, cb.next_step - self.step_count)
            chunk = max(1, chunk)
            for _ in range(chunk):
                step()
            self.step_count += chunk
            self.time += chunk * self.dt
            wall_speed = self._max_wall_speed()
            self._wall_travel += chunk * self.dt * wall_speed
            if bar is not None:
                bar.update(chunk)
            status = check()
            self._check_guards(status)
            disp = math.sqrt(float(status[0])) + self._wall_travel
            if disp > half_skin:
                self._rebuild()
                kernels = self._kernels()   # a rebuild may have regrown the list
                step, check = kernels["step"], kernels["check"]
                disp = 0.0
            # steps until the next check: half the remaining skin at twice the top
            # speed (room for acceleration), at most 32
            speed = 2.0 * math.sqrt(float(status[1])) + wall_speed
            room = half_skin - disp
            budget = 32 if speed == 0.0 else int(max(1, min(32, room / (speed * self.dt))))
            for cb in self.callbacks:
                if self.step_count >= cb.next_step:
                    cb.fn(self)
                    cb.next_step = self.step_count + cb.every

    def _max_wall_speed(self) -> float:
        return max((float(np.linalg.norm(s["velocity"])) + abs(s.get("radial_velocity", 0.0))
                    for s in self.wall_specs), default=0.0)

    def _check_guards(self, status):
        bad = int(status[2])
        run = int(status[3])
        if bad >= 0 or run >= 0:
            slot = bad if bad >= 0 else run
            x = self.P.x[slot].to_numpy()
            i = int(self.P.pid[slot])
            what = "position or velocity became NaN" if bad >= 0 else \
                "moved more than half its radius in one step (runaway kinetic energy)"
            self.E.bad[None] = -1
            self.E.runaway[None] = -1
            err = SimulationError(f"step {self.step_count}: particle {i} at "
                                  f"{np.array2string(x, precision=4)} {what}; "
                                  f"reduce the time step or check the contact stiffness")
            err.step, err.particle = self.step_count, i
            raise err
        if int(status[5]):
            self.E.wall_overflow[None] = 0
            raise SimulationError(f"step {self.step_count}: a particle touches more than "
                                  f"{self.P.wall_slots} walls at once")
        nout = int(status[4])
        if nout > self.n_out_reported:
            self.n_out_reported = nout
            for cb in getattr(self, "_out_listeners", []):
                cb(self, nout)

    # ================================================================ views
    # Slots are reordered by cell at every neighbour rebuild; ``pid`` maps each slot
    # to the particle's id, and every view below is indexed by id.
    def _pid(self) -> np.ndarray:
        return self.P.pid.to_numpy()[: self.P.n]

    def slots_of(self, ids) -> np.ndarray:
        """Current storage slots of particle ids."""
        pid = self._pid()
        slot = np.empty(len(pid), np.int64)
        slot[pid] = np.arange(len(pid))
        return slot[np.asarray(ids, np.int64)]

    def _live(self, field):
        arr = field.to_numpy()[: self.P.n]
        out = np.empty_like(arr)
        out[self._pid()] = arr
        return out

    def _set_live(self, field, values):
        full = field.to_numpy()
        n = self.n
        vals = np.asarray(values, full.dtype).reshape(full[:n].shape)
        full[:n] = vals[self._pid()]
        field.from_numpy(full)

    @property
    def n(self) -> int:
        return 0 if self.P is None else self.P.n

    @property
    def positions(self) -> np.ndarray:
        return self._live(self.P.x)

    @positions.setter
    def positions(self, x):
        self._set_live(self.P.x, x)
        self._dirty_list = True

    @property
    def velocities(self) -> np.ndarray:
        return self._live(self.P.v)

    @velocities.setter
    def velocities(self, v):
        self._set_live(self.P.v, v)

    @property
    def angular_velocities(self) -> np.ndarray:
        return self._live(self.P.w)

    @angular_velocities.setter
    def angular_velocities(self, w):
        self._set_live(self.P.w, w)

    @property
    def orientations(self) -> np.ndarray:
        return self._live(self.P.q)

    @property
    def radii(self) -> np.ndarray:
        return self._live(self.P.radius)

    @property
    def masses(self) -> np.ndarray:
        return self._live(self.P.mass)

    @property
    def flags(self) -> np.ndarray:
        return self._live(self.P.flags)

    @property
    def materials_of(self) -> np.ndarray:
        return self._live(self.P.material)

    def set_flags(self, ids, fixed=None, velocity_controlled=None, no_rotation=None):
        """Hold particles fixed, prescribe their velocity, or stop their rotation."""
        fl = self.P.flags.to_numpy()
        slots = self.slots_of(np.atleast_1d(ids))
        for flag, on in ((FIXED, fixed), (VELOCITY, velocity_controlled), (NO_ROTATION, no_rotation)):
            if on is True:
                fl[slots] |= flag
            elif on is False:
                fl[slots] &= ~flag
        self.P.flags.from_numpy(fl)

    def wall_forces(self) -> np.ndarray:
        """Total force on each wall during the last step, shape (nwalls, dim)."""
        if self.W is None:
            return np.zeros((0, self.dim))
        last = 1 - int(self.E.parity[None])
        return self.W.force.to_numpy()[last, : len(self.wall_specs)]

    def wall_contacts(self) -> np.ndarray:
        if self.W is None:
            return np.zeros(0, int)
        last = 1 - int(self.E.parity[None])
        return self.W.contacts.to_numpy()[last, : len(self.wall_specs)]

    def wall_positions(self) -> np.ndarray:
        return self.W.p.to_numpy()[: len(self.wall_specs)]

    def contacts(self) -> dict:
        """Particle-particle contacts now (overlap > 0): ids i < j, overlaps, unit
        normals from i to j.  Geometric, so it needs no neighbour list."""
        from scipy.spatial import cKDTree

        x, r = self.positions, self.radii
        if len(x) < 2:
            return {"i": np.zeros(0, int), "j": np.zeros(0, int), "overlap": np.zeros(0),
                    "normal": np.zeros((0, self.dim))}
        pairs = cKDTree(x).query_pairs(2.0 * float(r.max()), output_type="ndarray")
        d = x[pairs[:, 1]] - x[pairs[:, 0]]
        dist = np.linalg.norm(d, axis=1)
        ov = r[pairs[:, 0]] + r[pairs[:, 1]] - dist
        body = self.clump_of
        sel = (ov > 0) & ((body[pairs[:, 0]] < 0) | (body[pairs[:, 0]] != body[pairs[:, 1]]))
        return {"i": pairs[sel, 0], "j": pairs[sel, 1], "overlap": ov[sel],
                "normal": d[sel] / dist[sel, None]}

    def contact_forces(self, walls: bool = True) -> dict:
        """Contact forces now, from the stored contact state (elastic normal force
        plus the shear spring; dashpots left out, as for a quasi-static stress).

        Pairs: ids ``i``, ``j``, ``normal`` (unit, i to j), ``branch`` (x_j - x_i),
        ``point`` (contact point), ``force`` (exerted by i on j, so compression
        gives ``force . normal > 0``).  With ``walls``, the particle-wall contacts:
        ``wall_particle``, ``wall``, ``wall_normal`` (particle to wall),
        ``wall_point``, ``wall_force`` (exerted by the particle on the wall)."""
        self._prepare()
        from .contact import pair_table
        from .walls import wall_contact_np

        n = self.n
        x = self.P.x.to_numpy()[:n]
        r = self.P.radius.to_numpy()[:n]
        mat = self.P.material.to_numpy()[:n]
        pid = self._pid()
        nb = self.N.export()
        cnt = np.minimum(nb["cnt"][:n], self.N.slots)
        own = np.repeat(np.arange(n), cnt)
        sl = np.concatenate([np.arange(c) for c in cnt]) if n else np.zeros(0, int)
        oth = nb["nbr"][own, sl].astype(np.int64)
        h = nb["hist"][own, sl]
        d = x[oth] - x[own]
        dist = np.linalg.norm(d, axis=1)
        delta = r[own] + r[oth] - dist
        sel = delta > 0
        own, oth, h, d, dist, delta = own[sel], oth[sel], h[sel], d[sel], dist[sel], delta[sel]
        nrm = d / dist[:, None]
        tab = pair_table(self.materials)
        cls = law_class(self.contact_model)
        f_own = cls.stored_force_np(tab, mat[own], mat[oth], r[own], r[oth], delta, nrm, h)
        out = {"i": pid[own], "j": pid[oth], "normal": nrm, "branch": d,
               "point": x[own] + (r[own] - 0.5 * delta)[:, None] * nrm, "force": -f_own,
               "overlap": delta}
        if walls:
            wid = self.P.wall_id.to_numpy()[:n]
            wh = self.P.wall_hist.to_numpy()[:n]
            ps, ss = np.nonzero(wid >= 0)
            keep = {"wall_particle": [], "wall": [], "wall_normal": [], "wall_point": [],
                    "wall_force": []}
            for k, spec in enumerate(self.wall_specs):
                s_k = wid[ps, ss] == k
                if not np.any(s_k):
                    continue
                pk, sk = ps[s_k], ss[s_k]
                spec_now = dict(spec, point=self.W.p[k].to_numpy(), radius=float(self.W.radius[k]))
                dl, nw, pt = wall_contact_np(spec_now, x[pk], r[pk])
                on = dl > 0
                fp = cls.stored_force_np(tab, mat[pk[on]], np.full(on.sum(), spec["material"]),
                                         r[pk[on]], np.zeros(on.sum()), dl[on], nw[on],
                                         wh[pk[on], sk[on]])
                keep["wall_particle"].append(pid[pk[on]])
                keep["wall"].append(np.full(on.sum(), k))
                keep["wall_normal"].append(nw[on])
                keep["wall_point"].append(pt[on])
                keep["wall_force"].append(-fp)
            for key, parts in keep.items():
                width = () if key in ("wall_particle", "wall") else (self.dim,)
                out[key] = np.concatenate(parts) if parts else np.zeros((0,) + width)
        return out

    def set_material(self, material, **props):
        """Change a material's properties between runs (e.g. friction off during
        sample preparation, restored after); the compiled kernels are kept."""
        k = self.material_id(material)
        cur = {key: val for key, val in self.materials[k].items() if key != "damping_ratio"}
        cur["damping_ratio"] = self.materials[k]["damping_ratio"]
        if "restitution" in props:
            props["damping_ratio"] = damping_ratio_from_restitution(props.pop("restitution"))
        unknown = set(props) - set(cur)
        if unknown:
            raise ValueError(f"material {cur['name']!r}: unknown properties {sorted(unknown)}")
        cur.update(props)
        self.materials[k] = Material(**cur).resolved()
        self._dirty_dt = True
        if self.law is not None and not self._dirty_law:
            from .contact import pair_table

            tab = pair_table(self.materials)
            if getattr(self.law, "uses_modulus", False) == bool(np.any(tab[..., 0] == 1)):
                self.law.update_table(tab)
                return
        self._dirty_law = True

    def coordination_number(self) -> float:
        c = self.contacts()
        return 2.0 * len(c["i"]) / max(1, self.n)

    def energy(self) -> dict:
        """Energies now (J): kinetic, strain, gravity potential; and cumulative
        dissipation and work since the start.  ``balance`` is the relative
        closure error of the energy budget."""
        self._prepare()
        self._kernels()["energy"]()
        now = self.E.now.to_numpy()
        acc = self.E.acc.to_numpy()
        out = {"kinetic": float(now[0] + now[1]), "kinetic_translational": float(now[0]),
               "kinetic_rotational": float(now[1]), "strain": float(now[2]),
               "potential": float(now[3]), "friction": float(acc[E_SLIP]),
               "dashpot": float(acc[E_DASHPOT]), "local_damping": float(acc[E_LOCAL]),
               "viscous_damping": float(acc[E_VISCOUS]), "gravity_work": float(acc[W_GRAVITY]),
               "wall_work": float(acc[W_WALLS])}
        return out

    def reset_energy(self):
        self.E.acc.fill(0.0)

    def state(self) -> dict:
        """Everything that evolves, as numpy, for checkpoints."""
        d = self.P.to_numpy()
        if self.N is not None and not self._dirty_list:
            d.update({f"nb_{k}": v for k, v in self.N.export().items()})
        d["wall_p"] = self.W.p.to_numpy()[: len(self.wall_specs)] if self.W else np.zeros((0, self.dim))
        d["wall_radius"] = self.W.radius.to_numpy()[: len(self.wall_specs)] if self.W else np.zeros(0)
        d["energy_acc"] = self.E.acc.to_numpy()
        d["clock"] = np.array([self.step_count, self.time])
        d.update(self._clump_state())
        return d

    def load_state(self, d: dict):
        """Restore :meth:`state` (particles, contact history, walls, clock)."""
        n = len(d["x"])
        keys = [k for k in Particles.NUMPY_FIELDS] + ["wall_id", "wall_hist"]
        if self.P is None or self.P.capacity < n:
            if self.P is not None:
                self.P.destroy()
            self.P = Particles(self.dim, max(self._capacity0, n), self.dtype,
                               law_class(self.contact_model).history_size(self.dim,
                                                                          self.track_energy))
        data = {k: d[k] for k in keys if k in d}
        data.setdefault("clump", np.full(n, -1, np.int32))   # states saved before clumps
        self.P.from_numpy(data, n)
        self._load_clump_state(d)
        for k in range(len(self.wall_specs)):
            self.W.p[k] = d["wall_p"][k]
            self.W.radius[k] = d["wall_radius"][k]
            self.wall_specs[k]["point"] = d["wall_p"][k]
        self.E.acc.from_numpy(np.asarray(d["energy_acc"], np.float64))
        self.step_count, self.time = int(d["clock"][0]), float(d["clock"][1])
        carry = {k[3:]: d[k] for k in ("nb_cnt", "nb_nbr", "nb_hist")} if "nb_cnt" in d else None
        self._dirty_dt = True
        if self._list_fits(carry):
            # same grid and capacity: keep the list object and its compiled kernels
            if carry is not None:
                self.N.import_previous(carry, n)
            else:
                self.N.cnt.fill(0)
        else:
            self._replace_neighbor_list(self.P.capacity, carry, n,
                                        slots=None if carry is None else carry["nbr"].shape[1])
        self.N.builds = max(self.N.builds, 1)
        self._dirty_list = True

    def _list_fits(self, carry) -> bool:
        N = self.N
        if N is None or N.capacity != self.P.capacity or self.P.n == 0:
            return False
        if carry is not None and carry["nbr"].shape[1] > N.slots:
            return False
        cell, skin, rmax = self._cell_and_skin()
        return cell <= N.cell and skin == N.skin

    def set_radii(self, radii, ids=None):
        """Change radii at constant density (mass and inertia follow), e.g. for the
        radius-expansion method of sample preparation."""
        r_new = np.asarray(radii, float)
        ids = np.arange(self.n) if ids is None else np.atleast_1d(ids)
        r_new = np.broadcast_to(r_new, ids.shape)
        if np.any(~(r_new > 0)):
            k = ids[np.flatnonzero(~(r_new > 0))[0]]
            raise ValueError(f"particle {k}: radius must be > 0")
        slots = self.slots_of(ids)
        pebble = self.P.clump.to_numpy()[slots] >= 0
        if np.any(pebble):
            raise ValueError(f"particle {ids[np.flatnonzero(pebble)[0]]} is a clump pebble; "
                             "set_radii changes free particles only")
        r = self.P.radius.to_numpy()
        m = self.P.mass.to_numpy()
        inertia = self.P.inertia.to_numpy()
        scale = r_new / r[slots]
        r[slots] = r_new
        m[slots] *= scale ** self.dim
        inertia[slots] *= scale ** (self.dim + 2)
        self.P.radius.from_numpy(r)
        self.P.mass.from_numpy(m)
        self.P.inertia.from_numpy(inertia)
        self._dirty_list = self._dirty_dt = True

    def destroy(self):
        """Free this world's Taichi memory."""
        for obj in (self.P, self.W, self.N, self.law, self.E, self.C):
            if obj is not None:
                obj.destroy()
        self.P = self.W = self.N = self.law = self.C = None
