"""World: particles, walls, a contact law, bonds and the time loop.

The step is one kernel: contact forces over the half neighbour list, then bond
forces into per-bond buffers (bonds.py), then a fused particle loop (wall contacts,
the particle's bonds, gravity and external loads, damping, centred-difference
update, guards).
On the CPU the pair loop runs even x-slabs then odd x-slabs, each slab a task
writing both partners' forces with plain stores (no atomics, deterministic);
on a GPU it runs one thread per particle with atomic adds.

A periodic axis makes the domain's extent along it a periodic cell (cell.py),
which may deform at a prescribed velocity gradient.
"""

import math
import os
from dataclasses import dataclass, field as dc_field

import numpy as np
import taichi as ti

from .. import backend
from . import spin
from .cell import Cell, cell_widths, image_vectors_np, periodic_pairs_np
from .contact import damping_ratio_from_restitution, law_class, make_law, max_normal_stiffness
from . import bonds as bondlib
from .bonds import Bonds
from .neighbors import NeighborList
from .clumps import (ClumpMethods, body_to_world, free_rotation, quat_from_rotation, quat_mul,
                     quat_rotate, quat_rotate_inv)
from .vector import cross_rf, cross_wr
from .state import (CLUMP_MEMBER, CYLINDER, FACET, FIXED, INACTIVE, NO_ROTATION, OUT_OF_DOMAIN,
                    PLANE, VELOCITY, Particles, Walls, angular_dim)
from .walls import box_planes, unit, wall_contact

SLAB_BLOCK = 1024   # iterations per slab task: the CPU backend hands out blocks, not iterations

# energy accumulators (cumulative, J)
E_SLIP, E_DASHPOT, E_LOCAL, E_VISCOUS, W_GRAVITY, W_WALLS, E_ROLL, W_EXTERNAL, E_BOND = range(9)
N_ACC = 9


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
    rolling_friction: float = 0.0      # mu_r of the rolling law (seed 003 eq. 2)
    rolling_stiffness: float | None = None   # k_r [N m/rad]; default ks R_eff^2 (PFC)

    def resolved(self) -> dict:
        if self.density <= 0:
            raise ValueError(f"material {self.name!r}: density must be > 0, got {self.density}")
        if self.friction < 0:
            raise ValueError(f"material {self.name!r}: friction must be >= 0")
        if self.rolling_friction < 0:
            raise ValueError(f"material {self.name!r}: rolling_friction must be >= 0")
        if self.rolling_stiffness is not None and not self.rolling_stiffness > 0:
            raise ValueError(f"material {self.name!r}: rolling_stiffness must be > 0")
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
                "modulus": self.modulus or 0.0, "stiffness_ratio": self.stiffness_ratio,
                "rolling_friction": self.rolling_friction,
                "rolling_stiffness": self.rolling_stiffness}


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
        # the affine field damping leaves alone in a non-periodic world (World.set_damping_reference)
        self.damp_grad = ti.Matrix.field(dim, dim, dtype)
        self.damp_origin = ti.Vector.field(dim, dtype)
        fb.place(self.damp_grad, self.damp_origin)
        self.maxdisp2, self.vmax2 = ti.field(dtype), ti.field(dtype)
        self.parity, self.bad, self.runaway, self.n_out, self.wall_overflow = (
            ti.field(ti.i32) for _ in range(5))
        self.acc = ti.field(ti.f64)
        self.clock = ti.field(ti.f64)          # simulated time, advanced by the step kernel
        self.has_external = ti.field(ti.i32)   # some particle carries an external load
        fb.place(self.clock, self.has_external)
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


# ==================================================================== servo-controlled walls
SERVO_OFF, SERVO_MEASURE, SERVO_CONTROL = 0, 1, 2
SERVO_WALLS = 32          # walls are masked in 32 bits (near_walls)


@ti.data_oriented
class ServoBlock:
    """Servo control of walls inside the step kernel (seed 001 eq. 9-14).

    Per wall: ``mode`` (off, measure, control), ``group`` (walls of one group move
    together), ``target`` force F_t = sigma_target A (refreshed from Python as A
    changes), ``gain`` alpha / kn_wall, ``cap`` (largest speed).  Each step the
    normal force F the particles exert on a measured wall is summed; a controlled
    wall then moves outwards at u = gain (F - F_t) / (Nc dt) (eq. 9 with G of
    eq. 14 written for forces), over its group's sums, |u| <= cap.  F is summed in
    fixed point: int64 atomics are exact, so the sum does not depend on the order
    of the particles and the CPU run stays deterministic although it moves walls.

    Feed-forward (``feed_rate`` beta > 0; 0 is the plain law of seed 001): the wall
    moves at u = u_ff + G (F - F_t) / (Nc dt), where u_ff, the wall's servo velocity
    averaged over the last ~1/beta steps (u_ff += beta (u - u_ff)), predicts that the
    specimen keeps deforming at its current rate.  The proportional term then only
    corrects the change of that rate, and the steady lag G^-1 u of eq. 9 at a
    constant wall speed u vanishes (PI control in velocity form; u_ff follows the
    capped u, so it cannot wind up past the cap)."""

    def __init__(self, dtype):
        self.dtype = dtype
        fb = ti.FieldsBuilder()
        self.mode, self.group, self.contacts = (ti.field(ti.i32) for _ in range(3))
        self.target, self.gain, self.cap, self.quantum, self.force = (ti.field(dtype)
                                                                      for _ in range(5))
        self.feed, self.feed_rate = ti.field(dtype), ti.field(dtype)
        self.sum = ti.field(ti.i64)
        fb.dense(ti.i, SERVO_WALLS).place(self.mode, self.group, self.contacts, self.target,
                                          self.gain, self.cap, self.quantum, self.force, self.sum,
                                          self.feed, self.feed_rate)
        self._tree = fb.finalize()
        self.quantum.fill(1.0)

    def destroy(self):
        if self._tree is not None:
            self._tree.destroy()
            self._tree = None

    @ti.func
    def accumulate(self, k, fn):
        if k < SERVO_WALLS:
            if self.mode[k] != SERVO_OFF:
                ti.atomic_add(self.sum[k], ti.cast(ti.floor(fn / self.quantum[k] + 0.5), ti.i64))

    @ti.func
    def control_body(self, wl: ti.template(), par, dt):
        ti.loop_config(serialize=True)
        for k in range(ti.min(wl.count[None], SERVO_WALLS)):
            if self.mode[k] != SERVO_OFF:
                self.force[k] = ti.cast(self.sum[k], self.dtype) * self.quantum[k]
                self.contacts[k] = wl.contacts[par, k]
                self.sum[k] = ti.i64(0)
        ti.loop_config(serialize=True)
        for k in range(ti.min(wl.count[None], SERVO_WALLS)):
            if self.mode[k] == SERVO_CONTROL:
                f = 0.0
                target = 0.0
                nc = 0
                for j in range(ti.min(wl.count[None], SERVO_WALLS)):
                    if self.mode[j] != SERVO_OFF and self.group[j] == self.group[k]:
                        f += self.force[j]
                        target += self.target[j]
                        nc += self.contacts[j]
                u = self.feed[k] + self.gain[k] * (f - target) / (ti.max(nc, 1) * dt)
                u = ti.min(self.cap[k], ti.max(-self.cap[k], u))
                self.feed[k] += self.feed_rate[k] * (u - self.feed[k])
                if wl.kind[k] == CYLINDER:
                    wl.radial_vel[k] = u
                else:   # the normal points into the specimen: outwards is -n
                    nk = wl.n[k]
                    v = wl.vel[k]
                    wl.vel[k] = v - (v.dot(nk) + u) * nk


@ti.func
def not_finite(a):
    """NaN or inf, tested on the bits: fast-math lets the compiler assume floats
    are finite, which folds ``a != a`` away."""
    bits = ti.bit_cast(ti.cast(a, ti.f64), ti.u64)
    return (bits >> ti.u64(52)) & ti.u64(0x7FF) == ti.u64(0x7FF)


def present(obj) -> bool:
    """For ``ti.static``: an optional container (bonds) is there."""
    return obj is not None


@ti.data_oriented
class World(ClumpMethods):
    """A DEM simulation in 2D (disks) or 3D (spheres).

    >>> w = World(dim=3, domain=((0, 0, 0), (1, 1, 1)))
    >>> w.add_material("grain", density=2650, kn=1e5, friction=0.5, restitution=0.5)
    >>> w.add_particles(xyz, radii, material="grain")
    >>> w.add_box((0, 0, 0), (1, 1, 1))
    >>> w.run(time=0.1)

    ``periodic=True`` (or one flag per axis) makes the domain along those axes a
    periodic cell: no walls needed, particles re-enter on the other side, contacts
    act through the faces.  ``set_cell_strain_rate`` / ``set_cell_velocity_gradient``
    deform it; ``cell_size()``, ``cell_matrix()`` and ``stress()`` (Love-Weber) measure
    it.  Walls have no periodic images, and with gravity along a periodic axis the
    potential energy is not defined.
    """

    def __init__(self, dim: int = 3, domain=None, gravity=None, dt: float | None = None,
                 dt_safety: float = 0.2, skin: float | None = None, local_damping: float = 0.0,
                 viscous_damping: float = 0.0, precision: str = "f64", contact: str = "linear",
                 track_energy: bool = True, capacity: int = 1024, arch: str | None = None,
                 seed: int | None = None, neighbor_slots: int | None = None,
                 pair_loop: str = "auto", max_radius: float | None = None, periodic=False):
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
        # periodic axes: the domain along them is a periodic cell (PFC periodic space,
        # YADE Cell); compiled in, so a world's periodicity is fixed at creation
        per = np.broadcast_to(np.asarray(periodic, bool), (dim,)) if np.ndim(periodic) == 0 \
            else np.asarray(periodic, bool)
        if per.shape != (dim,):
            raise ValueError(f"periodic must be one flag or {dim} flags, got {periodic!r}")
        self.periodic = tuple(bool(p) for p in per)
        self.any_periodic = any(self.periodic)
        self.C = Cell(dim, self.dtype, self.lo, self.hi - self.lo, self.periodic) \
            if self.any_periodic else None
        self._cell_speed = 0.0   # bound on how fast an image moves (cell.Cell.speed)
        g = gravity if gravity is not None else ([0.0, -9.81] if dim == 2 else [0.0, 0.0, -9.81])
        self.gravity = np.asarray(g, float).reshape(dim)
        self.dt_user = dt
        self.dt_safety = float(dt_safety)
        if not 0.0 < self.dt_safety <= 1.0:
            raise ValueError(f"dt_safety must be in (0, 1], got {dt_safety}")
        self.skin_user = skin
        self.local_damping = float(local_damping)
        self.viscous_damping = float(viscous_damping)
        self._damping_reference = (np.zeros((dim, dim)), np.zeros(dim))   # L, origin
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
        self.K = None                     # rigid clumps of pebbles (Clumps, add_clumps)
        self.clump_templates: list = []
        self.W: Walls | None = None
        self.N: NeighborList | None = None
        self.law = None
        self.B: Bonds | None = None
        self.E = Engine(dim, self.dtype)
        self._dirty_law = True
        self._dirty_list = True
        self._dirty_dt = True
        self.n_out_reported = 0
        self._wall_travel = 0.0
        self.S = None              # servo block of the walls (enable_servo)
        self.servo_compiled = False
        self._servo_caps = {}      # wall -> speed cap, while its servo moves it
        self._servo_modes = {}     # wall -> servo mode (a copy of S.mode)

    # ================================================================ model set-up
    def add_material(self, name: str, density: float, **props) -> int:
        """Register a material; returns its id.  See :class:`Material` for the keys."""
        if any(m["name"] == name for m in self.materials):
            raise ValueError(f"material {name!r} already exists")
        unknown = sorted(set(props) - set(Material.__dataclass_fields__) - {"name", "density"})
        if unknown:
            raise ValueError(f"material {name!r}: unknown properties {unknown}")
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
        # the list refers to slots, which only a build permutes: it is valid (and its
        # contact histories are to be kept) even when particles were added or moved
        # since, as when fragments replace a broken particle during a run
        nb = self.N.export() if self.N is not None else None
        self.P = Particles(self.dim, capacity, self.dtype, old.hist_size, old.wall_slots)
        self.P.from_numpy(data, n)
        old.destroy()
        self._replace_neighbor_list(self.P.capacity, nb, n)
        if nb is not None:       # the carried list is the previous one: build the current
            self._dirty_list = True
        if self.B is not None:   # the per-particle bond lists span the id capacity
            self._install_bonds(self.B.to_numpy())

    def add_particles(self, positions, radii, material=0, velocities=None, group=0,
                      fixed=False, masses=None, inertias=None,
                      angular_velocities=None) -> np.ndarray:
        """Add disks (2D) or spheres (3D); returns their ids (the next free ones).

        ``group`` one value or one per particle.  ``masses`` / ``inertias`` default
        to the material's density (a disk of unit thickness in 2D); given, they are
        taken as they are (fragments of a broken particle share its mass exactly
        while they grow to their size, tidem.breakage.frm)."""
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
        shape = 0.4 if self.dim == 3 else 0.5      # I = shape m r^2
        if masses is not None:
            mass = np.broadcast_to(np.asarray(masses, float), (len(x),)).copy()
            bad = np.flatnonzero(~(mass > 0))
            if bad.size:
                raise ValueError(f"particle {bad[0]}: mass must be > 0, got {mass[bad[0]]}")
        elif self.dim == 3:
            mass = rho * 4.0 / 3.0 * np.pi * r**3
        else:   # disks of unit thickness, as PFC2D
            mass = rho * np.pi * r**2
        inertia = shape * mass * r**2 if inertias is None else \
            np.broadcast_to(np.asarray(inertias, float), (len(x),)).copy()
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
        w = np.zeros((len(x), self.adim)) if angular_velocities is None else \
            np.asarray(angular_velocities, float).reshape(-1, self.adim)
        new = {"x": x, "v": v, "w": np.broadcast_to(w, (len(x), self.adim)), "q": q,
               "radius": r, "mass": mass, "inertia": inertia, "material": mat,
               "flags": flags.astype(np.int32),
               "group": np.broadcast_to(np.asarray(group, np.int32), (len(x),)),
               "pid": ids.astype(np.int32),
               "f_ext": np.zeros((len(x), self.dim)), "t_ext": np.zeros((len(x), self.adim)),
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

    def set_wall_material(self, wall: int, material):
        """Give a wall another (defined) material, e.g. a soft membrane; no recompile."""
        if not 0 <= wall < len(self.wall_specs):
            raise ValueError(f"wall {wall} does not exist")
        self.wall_specs[wall]["material"] = self.material_id(material)
        self.W.material[wall] = self.wall_specs[wall]["material"]
        self._dirty_dt = True

    def wall_names(self) -> list:
        return [s.get("name") or f"wall{k}" for k, s in enumerate(self.wall_specs)]

    # ================================================================ time step
    def critical_timestep(self) -> float:
        """Critical step of the centred-difference scheme, PFC style:
        ``min(sqrt(m/kn), sqrt(I/(ks r^2 + k_r)))`` over free particles (not removed), with the
        stiffest contact a particle can form (k_r: the rolling spring where rolling
        friction is on); a bonded particle adds its stiffest bond to that contact.
        Clumps from their own mass and principal moments
        (:func:`clumps.critical_timestep_np`)."""
        if self.P is None or self.P.n == 0:
            raise SimulationError("no particles: the critical time step is undefined")
        n = self.P.n
        r = self.P.radius.to_numpy()[:n]
        m = self.P.mass.to_numpy()[:n]
        inertia = self.P.inertia.to_numpy()[:n]
        mats = self.P.material.to_numpy()[:n]
        cls = law_class(self.contact_model)
        tab = cls.pair_table(self.materials)
        dt = self._clump_critical_timestep(tab)
        # clumps: their own estimate; removed particles take no part
        free = self.P.flags.to_numpy()[:n] & (CLUMP_MEMBER | INACTIVE) == 0
        if not free.any():
            return dt
        kn_p, kr_p = np.zeros(n), np.zeros(n)
        ks_p = np.zeros(n)
        for k in np.unique(mats[free]):
            sel = (mats == k) & free
            r_max = float(r[sel].max())
            kn_p[sel], ks_p[sel] = max_normal_stiffness(tab[k][None], r_max)
            kr_p[sel] = cls.max_rolling_stiffness(tab[k][None], r_max)
        k_rot = ks_p * r**2 + kr_p
        if self.B is not None:
            kb_t, kb_r = self._bond_stiffness_by_slot(r)
            kn_p, k_rot = kn_p + kb_t, k_rot + kb_r
        return float(min(dt, np.sqrt(m[free] / kn_p[free]).min(),
                         np.sqrt(inertia[free] / k_rot[free]).min()))

    def _bond_stiffness_by_slot(self, r) -> tuple:
        """Stiffest intact bond of each particle: translational kn A, rotational
        ks A r^2 + kn I (2D and 3D alike), by slot."""
        d = self.B.to_numpy()
        live = d["state"] == bondlib.INTACT
        ij, prm = d["ij"][live], d["prm"][live]
        slot = self.slots_of(np.arange(self.n))
        kt, kr = np.zeros(self.n), np.zeros(self.n)
        for side in (0, 1):
            s_ = slot[ij[:, side]]
            np.maximum.at(kt, s_, prm[:, bondlib.K_N] * prm[:, bondlib.B_A])
            np.maximum.at(kr, s_, prm[:, bondlib.K_S] * prm[:, bondlib.B_A] * r[s_]**2
                          + np.where(d["model"][live] == bondlib.PARALLEL,
                                     prm[:, bondlib.K_N] * prm[:, bondlib.B_I], 0.0))
        return kt, kr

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
        e_roll = 0.0
        for s in range(ti.min(nb.cnt[b, i], nb.slots)):
            j = nb.nbr[b, i, s]
            dx = p.x[j] - xi
            dv = ti.Vector.zero(self.dtype, self.dim)   # the partner image's velocity shift
            if ti.static(self.any_periodic):
                shift, dv = self.C.image(nb.img[b, i, s])
                dx += shift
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
                if ti.static(self.any_periodic):
                    vrel += dv
                mj = p.mass[j]
                m_eff = mi * mj / (mi + mj)
                F, M, h, es, ed, er = law.force(mati, p.material[j], ri, rj, m_eff, delta, n,
                                                vrel, p.w[j] - wi, dt, nb.hist[b, i, s])
                nb.hist[b, i, s] = h
                fi += F
                ti_ += cross_rf(rci * n, F)
                tj = cross_rf(rcj * n, F)
                if ti.static(law.has_moment):   # M on i, -M on j
                    ti_ += M
                    tj -= M
                    e_roll += er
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
                        if ti.static(self.any_periodic):
                            vn += dv.dot(n)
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
            if ti.static(law.has_moment):
                ti.atomic_add(self.E.acc[E_ROLL], e_roll)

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
        e_roll = 0.0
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
                    # walls do not spin: the relative angular velocity is -w
                    Fw, Mw, hn, es, ed, er = law.force(mat, wl.material[k], r, 0.0, m, delta, n,
                                                       vrel, -w, dt, h)
                    if slot >= 0:
                        p.wall_id[i, slot] = k
                        p.wall_hist[i, slot] = hn
                    else:
                        self.E.wall_overflow[None] = 1
                    F += Fw
                    T += cross_rf(rc * n, Fw)
                    if ti.static(law.has_moment):
                        T += Mw
                        e_roll += er
                    ti.atomic_add(wl.force[par, k], -Fw)
                    ti.atomic_add(wl.contacts[par, k], 1)
                    if ti.static(self.servo_compiled):
                        self.S.accumulate(k, -Fw.dot(n))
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
            if ti.static(law.has_moment):
                ti.atomic_add(self.E.acc[E_ROLL], e_roll)
        return F, T

    @ti.func
    def _integrate(self, p: ti.template(), wl: ti.template(), law: ti.template(),
                   bd: ti.template(), i, par, dt):
        flags = p.flags[i]
        if flags & INACTIVE == 0:
            Fw, Tw = self._wall_forces(p, wl, law, i, par, dt)
            F = p.f[i] + Fw
            T = p.t[i] + Tw
            if ti.static(present(bd)):
                Fb, Tb = bd.gather(p, i)
                F += Fb
                T += Tb
            # external load held by set_external (by id: the slots are permuted)
            external = self.E.has_external[None] != 0
            f_ext = ti.Vector.zero(self.dtype, self.dim)
            t_ext = ti.Vector.zero(self.dtype, self.adim)
            if external:
                f_ext = p.f_ext[p.pid[i]]
                t_ext = p.t_ext[p.pid[i]]
            p.f[i] = ti.Vector.zero(self.dtype, self.dim)
            p.t[i] = ti.Vector.zero(self.dtype, self.adim)
            if flags & CLUMP_MEMBER != 0:   # left for its clump to sum (_clump_step)
                p.f[i] = F + f_ext
                p.t[i] = T + t_ext
            x = p.x[i]
            v = p.v[i]
            w = p.w[i]
            m = p.mass[i]
            alpha = self.E.local_damping[None]
            if flags & (FIXED | CLUMP_MEMBER) == 0:
                v_new = self._new_velocity(F, f_ext, external, x, v, m, flags, dt)
                x_new = x + v_new * dt
                if flags & NO_ROTATION == 0:
                    T += t_ext
                    Td = -alpha * ti.abs(T) * ti.math.sign(w)
                    w_new = w + (T + Td) * (dt / p.inertia[i])
                    if ti.static(self.track_energy):
                        wm = 0.5 * (w + w_new)
                        ti.atomic_add(self.E.acc[E_LOCAL], -Td.dot(wm) * dt)
                        if external:
                            ti.atomic_add(self.E.acc[W_EXTERNAL], t_ext.dot(wm) * dt)
                    self._rotate(p, i, w_new, dt)
                    p.w[i] = w_new
                if ti.static(self.track_energy):
                    ti.atomic_add(self.E.acc[W_GRAVITY], m * self.E.gravity[None].dot(x_new - x))
                self._move(p, i, flags, x, x_new, v_new)

    @ti.func
    def _new_velocity(self, F, f_ext, external, x, v, m, flags, dt):
        """Velocity after one step under the force ``F`` (contacts), gravity, the
        external load ``f_ext``, viscous and PFC local damping; a prescribed velocity
        stays as it is."""
        v_new = v
        if flags & VELOCITY == 0:
            # damping acts on the velocity relative to the deforming cell's affine
            # field (as YADE's NewtonIntegrator), not on the imposed deformation;
            # without periodic axes relative to the field set_damping_reference gives
            vf = v
            if ti.static(self.any_periodic):
                vf = v - self.C.affine_velocity(x)
            else:
                vf = v - self.E.damp_grad[None] @ (x - self.E.damp_origin[None])
            F += m * self.E.gravity[None] + f_ext
            if ti.static(self.viscous_damping > 0.0):
                F -= self.E.viscous[None] * m * vf
            # PFC local non-viscous damping: each component opposes its velocity
            Fd = -self.E.local_damping[None] * ti.abs(F) * ti.math.sign(vf)
            v_new = v + (F + Fd) * (dt / m)
            if ti.static(self.track_energy):
                vm = 0.5 * (v + v_new) - (v - vf)
                ti.atomic_add(self.E.acc[E_LOCAL], -Fd.dot(vm) * dt)
                if ti.static(self.viscous_damping > 0.0):
                    ti.atomic_add(self.E.acc[E_VISCOUS],
                                  self.E.viscous[None] * m * vf.dot(vm) * dt)
                if external:
                    ti.atomic_add(self.E.acc[W_EXTERNAL], f_ext.dot(v_new) * dt)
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
            if ti.static(not self.periodic[d]):   # a periodic axis wraps instead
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
                   bd: ti.template(), cl: ti.template()):
        dt = self.E.dt[None]
        b = nb.cur[None]
        par = self.E.parity[None]
        ti.loop_config(serialize=True)
        for k in range(wl.capacity):
            wl.force[par, k] = ti.Vector.zero(self.dtype, self.dim)
            wl.contacts[par, k] = 0
        if ti.static(self.coloured):
            nslab = nb.n_slabs()
            paired = nslab   # slabs of the two colours
            if ti.static(self.periodic[0]):
                # a ring of slabs: the last writes into slab 0, so an odd ring's last
                # slab is a third colour of its own
                paired = nslab - nslab % 2
            for colour in ti.static(range(3 if self.periodic[0] else 2)):
                ti.loop_config(block_dim=SLAB_BLOCK)
                for t in range((((paired - colour + 1) // 2) if ti.static(colour < 2)
                                else nslab - paired) * SLAB_BLOCK):
                    if t % SLAB_BLOCK == 0:
                        s = 2 * (t // SLAB_BLOCK) + colour if ti.static(colour < 2) else paired
                        for i in range(nb.slab_start[s], nb.slab_start[s + 1]):
                            self._pair_forces(p, nb, law, i, b, dt, False)
        else:
            for i in range(nb.n_sorted[None]):
                self._pair_forces(p, nb, law, i, b, dt, True)
        if ti.static(present(bd)):   # per-bond buffers, gathered by the particle loop
            bd.step_body(p, self.E.acc, E_BOND, self.E.clock[None], dt)
        for i in range(p.count[None]):
            self._integrate(p, wl, law, bd, i, par, dt)
        if ti.static(present(cl)):
            for c in range(cl.n_clumps[None]):
                self._clump_step(p, cl, c, dt)
        if ti.static(self.servo_compiled):
            self.S.control_body(wl, par, dt)
        ti.loop_config(serialize=True)
        for k in range(wl.count[None]):
            wl.p[k] = wl.p[k] + wl.vel[k] * dt
            wl.radius[k] = wl.radius[k] + wl.radial_vel[k] * dt
        if ti.static(self.any_periodic):
            self.C.advance(dt)
        self.E.parity[None] = 1 - par
        self.E.clock[None] += dt

    # clumps ---------------------------------------------------------------------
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
            # pebbles' external loads are already in F and T (_integrate)
            v_new = self._new_velocity(F, ti.Vector.zero(self.dtype, self.dim), False, xc,
                                       cl.v[c], m, flags, dt)
            x_new = xc + v_new * dt
            if ti.static(self.track_energy):
                ti.atomic_add(self.E.acc[W_GRAVITY], m * self.E.gravity[None].dot(x_new - xc))
            self._clump_rotate(cl, c, T, flags, dt)
            cl.x[c] = x_new
            cl.v[c] = v_new
            self._place_pebbles(p, cl, c, dt)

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
    def _place_pebbles(self, p: ti.template(), cl: ti.template(), c, dt):
        """Pebbles of clump c at x + R b, moving at v + w x R b and spinning at w;
        books the work of the pebbles' external loads at their new velocities."""
        xc = cl.x[c]
        v = cl.v[c]
        w = cl.w[c]
        q = cl.q[c]
        external = self.E.has_external[None] != 0
        for k in range(cl.start[c], cl.start[c] + cl.count[c]):
            pid = cl.member[k]
            i = p.slot_of[pid]
            arm = body_to_world(q, cl.offset[k])
            v_i = v + cross_wr(w, arm)
            if ti.static(self.track_energy):
                if external:
                    ti.atomic_add(self.E.acc[W_EXTERNAL], (p.f_ext[pid].dot(v_i)
                                                           + p.t_ext[pid].dot(w)) * dt)
            self._move(p, i, p.flags[i], p.x[i], xc + arm, v_i)
            p.w[i] = w
            p.q[i] = q

    @ti.func
    def _check_body(self, p: ti.template()):
        """Largest displacement since the last build and largest speed (squared),
        the guard flags and the clock: one launch and one read every few steps."""
        self.E.maxdisp2[None] = 0.0
        self.E.vmax2[None] = 0.0
        for i in range(p.count[None]):
            if p.flags[i] & INACTIVE == 0:
                dd = p.x[i] - p.x0[i]
                v = p.v[i]
                ti.atomic_max(self.E.maxdisp2[None], dd.dot(dd))
                ti.atomic_max(self.E.vmax2[None], v.dot(v))
        return ti.Vector([self.E.maxdisp2[None], self.E.vmax2[None], self.E.bad[None],
                          self.E.runaway[None], self.E.n_out[None], self.E.wall_overflow[None],
                          self.E.clock[None]],
                         dt=ti.f64)

    @ti.func
    def _energy_body(self, p: ti.template(), nb: ti.template(), wl: ti.template(),
                     law: ti.template(), bd: ti.template(), cl: ti.template()):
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
                    if ti.static(self.any_periodic):
                        shift, dv = self.C.image(nb.img[b, i, s])
                        dx += shift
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
        if ti.static(present(cl)):
            for c in range(cl.n_clumps[None]):
                v = cl.v[c]
                ti.atomic_add(self.E.now[0], 0.5 * cl.mass[c] * v.dot(v))
                # 0.5 w.L (3D: L = R diag(I) R^T w; 2D: L = I w)
                ti.atomic_add(self.E.now[1], 0.5 * cl.w[c].dot(cl.L[c]))
                ti.atomic_add(self.E.now[3], -cl.mass[c] * self.E.gravity[None].dot(cl.x[c]))
        if ti.static(present(bd)):
            for k in range(bd.count[None]):
                if bd.state[k] == bondlib.INTACT:
                    ti.atomic_add(self.E.now[2], bd.strain_energy(k))

    @ti.func
    def _wrap_body(self, p: ti.template()):
        """Particles that left the periodic cell re-enter it on the other side (at a
        rebuild: until then the image stored with each pair keeps forces right).
        A free particle moved by ``-H k`` takes the velocity of that image,
        ``v - dH/dt k`` (the images of a deforming cell move at ``v + dH/dt k``):
        kept at ``v``, it would hit its new neighbours at the cell's face speed."""
        for i in range(p.count[None]):
            if p.flags[i] & INACTIVE == 0:
                k = self.C.outside(p.x[i])
                p.x[i] = p.x[i] - self.C.h[None] @ k
                if p.flags[i] & (FIXED | VELOCITY) == 0:
                    p.v[i] = p.v[i] - self.C.hdot[None] @ k

    @ti.func
    def _retarget_body(self, p: ti.template(), lg):
        """A new velocity gradient: the cell velocity becomes ``L H`` and each free
        particle takes the change of the affine field at its position (YADE's
        homothetic velocity resize).  Returns the cell speed bound (Cell.speed)."""
        C = self.C
        hdot = lg @ C.h[None]
        dl = lg - C.laff[None]
        C.hdot[None] = hdot
        C.laff[None] = lg
        C.dl[None] = dl
        speed = 0.0
        for a, b in ti.static(ti.ndrange(self.dim, self.dim)):
            speed += ti.abs(hdot[a, b])
        lo = ti.Vector(C.lo, dt=self.dtype)
        for i in range(p.count[None]):
            if p.flags[i] & (INACTIVE | FIXED | VELOCITY) == 0:
                p.v[i] = p.v[i] + dl @ (p.x[i] - lo)
        return speed

    def _kernels(self) -> dict:
        """Argument-free kernels bound to this world's current containers.

        Launching a kernel with data-oriented template arguments costs a walk over
        their attributes on every call (~0.3 ms); closures over the containers cost
        nothing, and are recompiled only when a container is replaced."""
        key = (id(self.P), id(self.N), id(self.W), id(self.law), id(self.B), id(self.S),
               id(self.K))
        if getattr(self, "_kernel_key", None) == key:
            return self._kernel_cache
        world, P, N, W, L, B, K = self, self.P, self.N, self.W, self.law, self.B, self.K

        @ti.kernel
        def step():
            world._step_body(P, N, W, L, B, K)

        @ti.kernel
        def check() -> ti.types.vector(7, ti.f64):
            return world._check_body(P)

        @ti.kernel
        def energy():
            world._energy_body(P, N, W, L, B, K)

        @ti.kernel
        def build():
            if ti.static(world.any_periodic):
                world._wrap_body(P)
            N.sort_body(P)
            N.permute_body(P)
            N.list_body(P, L, W)

        self._kernel_cache = {"step": step, "check": check, "energy": energy, "build": build}
        if self.any_periodic:
            @ti.kernel
            def retarget(lg: ti.types.matrix(self.dim, self.dim, self.dtype)) -> ti.f64:
                return world._retarget_body(P, lg)

            self._kernel_cache["retarget"] = retarget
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
        reach = 2.0 * float(r.max()) + skin
        if self.any_periodic:   # neighbours through the cell's faces count too
            a, b, _, _ = periodic_pairs_np(x, self.lo, self.C.matrix(), self.periodic, reach)
            counts = np.bincount(np.concatenate([a, b]), minlength=n)
        else:
            # full neighbour counts (self excluded) without materialising the pairs
            counts = cKDTree(x).query_ball_point(x, reach, return_length=True) - 1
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
        hi = self.hi
        if self.any_periodic:   # a periodic axis: the grid spans the cell as it is now
            widths = cell_widths(self.C.matrix())
            hi = np.where(self.periodic, self.lo + widths, self.hi)
        try:
            self.N = NeighborList(self.dim, capacity, slots, self.P.hist_size, self.dtype,
                                  self.lo, hi, cell, skin, periodic=self.periodic)
        except ValueError as err:
            self.N = None
            raise SimulationError(str(err)) from None
        self._r_max_listed = rmax
        if carry is not None:
            self.N.import_previous(carry, n)

    def _fit_grid_to_cell(self):
        """Fit the neighbour grid to the periodic cell as it is now (it deforms)."""
        h = self.C.matrix()
        why = self.N.set_cell(h, cell_widths(h))
        if why is not None:
            raise SimulationError(f"step {self.step_count}: {why}")

    def _rebuild(self):
        if self.N is None or self.N.capacity != self.P.capacity or \
                self._cell_and_skin()[0] > self.N.cell:
            carry = self.N.export() if self.N is not None and self.N.builds else None
            self._replace_neighbor_list(self.P.capacity, carry, self.P.n)
        if self.any_periodic:
            self._fit_grid_to_cell()
        self._kernels()["build"]()
        self.N.builds += 1
        self._wall_travel = 0.0
        while self.N.overflowed():
            need = int(self.N.max_count[None])
            # the list before this build still holds every history; renumber and carry it
            carry = self.N.previous_in_current_order(self.P.n)
            new_slots = int(math.ceil(need * 1.25)) + 2
            self._replace_neighbor_list(self.P.capacity, carry, self.P.n, slots=new_slots)
            if self.any_periodic:
                self._fit_grid_to_cell()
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
        E.damp_grad[None], E.damp_origin[None] = self._damping_reference
        if self._dirty_dt:
            self._resolve_dt()
        if self._dirty_list:
            self._rebuild()

    # ================================================================ running
    def add_callback(self, fn, every: int = 1):
        """Call ``fn(world)`` every ``every`` steps during :meth:`run`; returns the
        callback's handle (its ``every`` may be changed from inside ``fn``: the next
        call comes ``every`` steps after this one).  A callback may add particles
        or change radii: the run rebuilds what that needs before it goes on."""
        if every < 1:
            raise ValueError("callback interval must be >= 1 step")
        cb = _Callback(fn, int(every), self.step_count + int(every))
        self.callbacks.append(cb)
        return cb

    def remove_callback(self, handle):
        """Stop a callback of :meth:`add_callback` (by its handle)."""
        self.callbacks = [cb for cb in self.callbacks if cb is not handle]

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
            # an image pair also closes in as the cell deforms: count the cell's travel
            wall_speed = self._max_wall_speed() + self._cell_speed
            self._wall_travel += chunk * self.dt * wall_speed
            if bar is not None:
                bar.update(chunk)
            status = check()
            self.time = float(status[6])   # the kernel's clock (bond breakage times use it)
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
            for cb in list(self.callbacks):
                if self.step_count >= cb.next_step:
                    cb.fn(self)
                    cb.next_step = self.step_count + max(1, int(cb.every))
            if self._dirty_list or self._dirty_dt:   # a callback added or resized particles
                self._prepare()
                kernels = self._kernels()
                step, check = kernels["step"], kernels["check"]

    def _max_wall_speed(self) -> float:
        # a servo sets its wall's speed inside the step: bound it by the servo's cap
        return max((float(np.linalg.norm(s["velocity"])) + abs(s.get("radial_velocity", 0.0))
                    + self._servo_caps.get(k, 0.0) for k, s in enumerate(self.wall_specs)),
                   default=0.0)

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

    # ================================================================ external loads
    def set_external(self, ids, force=None, torque=None):
        """Hold a constant external force and/or torque (2D: a scalar) on particles,
        added to gravity and contacts at every step until changed (zero removes
        it); its work is ``energy()["external_work"]``.  Not applied to a fixed
        particle, nor the force to one whose velocity is prescribed."""
        ids = self._checked_ids(ids, "set_external")
        for field, val, width, what in ((self.P.f_ext, force, self.dim, "force"),
                                        (self.P.t_ext, torque, self.adim, "torque")):
            if val is None:
                continue
            arr = np.asarray(val, float)
            if arr.ndim == 1 and arr.size != width:   # one value per particle (2D torque)
                arr = arr.reshape(-1, 1)
            try:
                arr = np.broadcast_to(arr, (len(ids), width))
            except ValueError:
                raise ValueError(f"set_external: {what} of shape {np.shape(val)} does not fit "
                                 f"{len(ids)} particles x {width} components") from None
            full = field.to_numpy()
            full[ids] = arr
            field.from_numpy(full)
        self._refresh_external_flag()

    def external_loads(self) -> dict:
        """The held external force and torque of every particle, by id."""
        n = self.n
        return {"force": self.P.f_ext.to_numpy()[:n], "torque": self.P.t_ext.to_numpy()[:n]}

    def _refresh_external_flag(self):
        n = self.n
        on = bool(np.any(self.P.f_ext.to_numpy()[:n]) or np.any(self.P.t_ext.to_numpy()[:n]))
        self.E.has_external[None] = int(on)

    def _checked_ids(self, ids, where: str) -> np.ndarray:
        ids = np.atleast_1d(np.asarray(ids, np.int64))
        bad = ids[(ids < 0) | (ids >= self.n)]
        if bad.size:
            raise ValueError(f"{where}: particle id {int(bad[0])} does not exist (0..{self.n - 1})")
        return ids

    # ================================================================ bonds
    def add_bonds(self, ids=None, group=None, gap: float = 0.0, model: str = "parallel",
                  radius_multiplier: float | None = None, kn: float | None = None,
                  ks: float | None = None, tensile_strength: float | None = None,
                  cohesion: float | None = None, friction_angle: float | None = None,
                  normal_strength: float | None = None, shear_strength: float | None = None) -> int:
        """Bond every pair of the selected particles (``ids``, or a ``group``, or all)
        whose surface gap is at most ``gap``, and not bonded yet; returns how many.

        ``model="parallel"`` (Potyondy & Cundall 2004): ``kn``, ``ks`` per unit area
        (Pa/m), ``radius_multiplier`` (lambda, bond radius lambda min(R1, R2)),
        ``tensile_strength``, ``cohesion`` (Pa) and ``friction_angle`` (degrees).
        ``model="contact"``: ``kn``, ``ks`` in N/m, ``normal_strength`` and
        ``shear_strength`` in N.  Strengths left out are infinite (never break);
        ks defaults to kn.  Bonds start unloaded."""
        if model not in bondlib.MODELS:
            raise ValueError(f"add_bonds: model {model!r} is not one of "
                             f"{', '.join(bondlib.MODELS)}")
        given = {k: v for k, v in (("radius_multiplier", radius_multiplier),
                                   ("tensile_strength", tensile_strength), ("cohesion", cohesion),
                                   ("friction_angle", friction_angle),
                                   ("normal_strength", normal_strength),
                                   ("shear_strength", shear_strength)) if v is not None}
        own = {"parallel": ("radius_multiplier", "tensile_strength", "cohesion", "friction_angle"),
               "contact": ("normal_strength", "shear_strength")}[model]
        foreign = sorted(set(given) - set(own))
        if foreign:
            raise ValueError(f"add_bonds: {', '.join(foreign)} not used by {model} bonds")
        sel = self._bond_selection(ids, group)
        x, r = self.positions[sel], self.radii[sel]
        a, b = bondlib.candidate_pairs(x, r, float(gap))
        i, j = np.minimum(sel[a], sel[b]), np.maximum(sel[a], sel[b])
        old = self.B.to_numpy() if self.B is not None else Bonds.empty(self.dim)
        if len(old["ij"]):
            live = old["ij"][old["state"] == bondlib.INTACT].astype(np.int64)
            known = set(zip(live.min(1).tolist(), live.max(1).tolist()))
            fresh = np.array([(p, q) not in known for p, q in zip(i.tolist(), j.tolist())], bool)
            i, j, a, b = i[fresh], j[fresh], a[fresh], b[fresh]
        prm = bondlib.bond_parameters(self.dim, model, r[a], r[b], kn=kn, ks=ks, **given)
        k = len(i)
        new = {"ij": np.stack([i, j], 1).astype(np.int32),
               "model": np.full(k, bondlib.MODELS[model], np.int32),
               "state": np.zeros(k, np.int32), "prm": prm,
               "st": np.zeros((k, bondlib.state_size(self.dim))),
               "t_break": np.zeros(k), "x_break": np.zeros((k, self.dim))}
        self._install_bonds({key: np.concatenate([old[key], new[key]]) for key in new})
        return k

    def _bond_selection(self, ids, group) -> np.ndarray:
        if self.P is None or self.n == 0:
            raise ValueError("add_bonds: add particles first")
        if ids is not None and group is not None:
            raise ValueError("add_bonds: give ids or group, not both")
        if ids is not None:
            return np.unique(self._checked_ids(ids, "add_bonds"))
        if group is not None:
            return np.flatnonzero(self._live(self.P.group) == int(group))
        return np.arange(self.n)

    def _install_bonds(self, data: dict):
        """The bond list from host arrays: refilled in place where it fits (the
        compiled kernels stay), else a new container."""
        n = len(data["ij"])
        if self.B is not None and n and self.B.capacity >= n and \
                self.B.id_capacity == self.P.capacity:
            self.B.upload(data)
        else:
            if self.B is not None:
                self.B.destroy()
            self.B = Bonds(self.dim, self.dtype, data, self.P.capacity) if n else None
        self._dirty_dt = True

    @property
    def n_bonds(self) -> int:
        return 0 if self.B is None else self.B.n

    def bonds(self) -> dict:
        """Every bond now: ids ``i``, ``j``, ``model`` (name), ``intact``, the bond's
        ``normal_force`` (tension > 0), ``shear_force``, ``bending_moment`` and
        ``twisting_moment`` (3D) as carried by particle i, ``force`` (exerted by i on
        j), ``radius``, and the ``tensile_stress`` / ``shear_stress`` the breaking
        test compares (contact bonds: normal and shear force).  Broken bonds carry
        zero."""
        d = self.B.to_numpy() if self.B is not None else Bonds.empty(self.dim)
        intact = d["state"] == bondlib.INTACT
        fn, fs, mb, mt = bondlib.unpack_np(self.dim, d["st"] * intact[:, None])
        sigma, tau = bondlib.stresses_np(self.dim, d["model"], d["prm"], d["st"])
        x = self.positions
        ij = d["ij"].astype(np.int64)
        dx = x[ij[:, 1]] - x[ij[:, 0]]
        nrm = dx / np.maximum(np.linalg.norm(dx, axis=1, keepdims=True), 1e-300)
        names = np.array(list(bondlib.MODELS))
        out = {"i": ij[:, 0], "j": ij[:, 1], "model": names[d["model"]], "intact": intact,
               "normal_force": fn, "shear_force": fs, "bending_moment": mb,
               "force": -(fn[:, None] * nrm + fs), "radius": d["prm"][:, bondlib.B_R],
               "tensile_stress": np.where(intact, sigma, 0.0),
               "shear_stress": np.where(intact, tau, 0.0)}
        if self.dim == 3:
            out["twisting_moment"] = mt
        return out

    def broken_bonds(self) -> dict:
        """Bonds broken so far, in the order they broke: bond ``index``, ids ``i``,
        ``j``, ``time``, ``position`` (the contact point), ``mode`` ("tension" or
        "shear"), and the ``tensile_stress`` / ``shear_stress`` at breakage."""
        d = self.B.to_numpy() if self.B is not None else Bonds.empty(self.dim)
        idx = np.flatnonzero(d["state"] != bondlib.INTACT)
        idx = idx[np.lexsort((idx, d["t_break"][idx]))]
        sigma, tau = bondlib.stresses_np(self.dim, d["model"][idx], d["prm"][idx], d["st"][idx])
        ij = d["ij"][idx].astype(np.int64)
        return {"index": idx, "i": ij[:, 0], "j": ij[:, 1], "time": d["t_break"][idx],
                "position": d["x_break"][idx],
                "mode": np.array([bondlib.MODE_NAMES[m] for m in d["state"][idx]], dtype="<U7"),
                "tensile_stress": sigma, "shear_stress": tau}

    def bond_counts(self) -> dict:
        """Numbers of bonds: ``total``, ``intact``, broken in ``tension`` and in ``shear``."""
        st = self.B.state.to_numpy()[: self.B.n] if self.B is not None else np.zeros(0, int)
        return {"total": int(len(st)), "intact": int(np.sum(st == bondlib.INTACT)),
                "tension": int(np.sum(st == bondlib.BROKEN_TENSION)),
                "shear": int(np.sum(st == bondlib.BROKEN_SHEAR))}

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
        if self.any_periodic:   # through the nearest image (branch vectors x_j + H k - x_i)
            a, b, d, _ = periodic_pairs_np(x, self.lo, self.C.matrix(), self.periodic,
                                           2.0 * float(r.max()))
            pairs = np.stack([a, b], axis=1)
        else:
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
        gives ``force . normal > 0``), ``image`` (integer cell image k of j: the
        branch is ``x_j + H k - x_i``; zero without periodic axes).  With ``walls``,
        the particle-wall contacts: ``wall_particle``, ``wall``, ``wall_normal`` (particle to wall),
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
        if self.any_periodic:   # the partner's image stored with the pair
            img = image_vectors_np(nb["img"][own, sl], self.dim)
            d = d + img @ self.C.matrix().T
        dist = np.linalg.norm(d, axis=1)
        delta = r[own] + r[oth] - dist
        sel = delta > 0
        own, oth, h, d, dist, delta = own[sel], oth[sel], h[sel], d[sel], dist[sel], delta[sel]
        img = img[sel] if self.any_periodic else np.zeros((len(own), self.dim), int)
        nrm = d / dist[:, None]
        tab = law_class(self.contact_model).pair_table(self.materials)
        cls = law_class(self.contact_model)
        f_own = cls.stored_force_np(tab, mat[own], mat[oth], r[own], r[oth], delta, nrm, h)
        out = {"i": pid[own], "j": pid[oth], "normal": nrm, "branch": d,
               "point": x[own] + (r[own] - 0.5 * delta)[:, None] * nrm, "force": -f_own,
               "overlap": delta, "image": img}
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
            tab = law_class(self.contact_model).pair_table(self.materials)
            if getattr(self.law, "uses_modulus", False) == bool(np.any(tab[..., 0] == 1)):
                self.law.update_table(tab)
                return
        self._dirty_law = True

    # ================================================================ periodic cell
    def _need_cell(self, what: str):
        if not self.any_periodic:
            raise ValueError(f"{what}: this world has no periodic axis (World(periodic=...))")

    def cell_matrix(self) -> np.ndarray:
        """The cell's base vectors as columns (``H``); a non-periodic axis holds
        the domain extent."""
        self._need_cell("cell_matrix")
        return self.C.matrix()

    def cell_size(self) -> np.ndarray:
        """Size of the cell along each axis (the diagonal of ``H``; the box edges
        of an unsheared cell)."""
        return np.diag(self.cell_matrix()).copy()

    def cell_volume(self) -> float:
        """Volume of the cell (2D: area times unit thickness)."""
        return float(abs(np.linalg.det(self.cell_matrix())))

    def cell_velocity_gradient(self) -> np.ndarray:
        """The affine velocity gradient ``dH/dt H^-1`` now."""
        self._need_cell("cell_velocity_gradient")
        return self.C.laff.to_numpy()

    def set_cell_velocity_gradient(self, gradient):
        """Deform the periodic cell at the velocity gradient ``L`` (dim x dim, L[a, b]
        = dv_a / dx_b; e.g. simple shear L[0, 1] = shear rate): the cell velocity
        becomes ``dH/dt = L H`` and stays so until the next setting, and every free
        particle receives the change of the affine velocity ``L (x - lo)`` (see cell.py
        for why).  Only entries between periodic axes may be non-zero."""
        self._need_cell("set_cell_velocity_gradient")
        lg = np.asarray(gradient, float)
        if lg.shape != (self.dim, self.dim) or not np.all(np.isfinite(lg)):
            raise ValueError(f"set_cell_velocity_gradient: need a finite {self.dim}x{self.dim} "
                             f"matrix, got shape {lg.shape}")
        self.C.check_gradient(lg, "set_cell_velocity_gradient")
        if self.P is not None and self.P.n > 0:
            self._prepare()
            self._cell_speed = float(self._kernels()["retarget"](lg))
        else:
            self.C.set_velocity_gradient(lg)
            self._cell_speed = self.C.speed()

    def set_cell_strain_rate(self, rates):
        """Strain rate per axis (1/s, negative shrinks), from the cell as it is now:
        ``set_cell_velocity_gradient(diag(rates))``."""
        r = np.broadcast_to(np.asarray(rates, float), (self.dim,))
        self.set_cell_velocity_gradient(np.diag(r))

    def set_damping_reference(self, gradient=None, origin=None):
        """Damping (local and viscous) of a non-periodic world acts on the velocity
        relative to the affine field ``L (x - origin)`` (``gradient`` L, dim x dim,
        L[a, b] = dv_a / dx_b; None: no field, the default).  A periodic world
        always uses its cell's own field.

        Why: local damping opposes each velocity component with a force
        ``alpha |F|``; a sample deformed by moving walls has particles moving with
        the deformation, so on the absolute velocity the damping is a drag against
        the imposed motion, a body force that grows with the distance from the
        sample's centre and makes the wall stresses differ from the stress the
        contacts carry (as in a periodic cell, the deformation itself is not the
        motion to be damped)."""
        if self.any_periodic:
            raise ValueError("set_damping_reference: a periodic world damps relative to its cell")
        lg = np.zeros((self.dim, self.dim)) if gradient is None else np.asarray(gradient, float)
        x0 = np.zeros(self.dim) if origin is None else np.asarray(origin, float)
        if lg.shape != (self.dim, self.dim) or x0.shape != (self.dim,) or \
                not (np.all(np.isfinite(lg)) and np.all(np.isfinite(x0))):
            raise ValueError(f"set_damping_reference: need a finite {self.dim}x{self.dim} "
                             f"gradient and a point, got shapes {lg.shape}, {x0.shape}")
        self._damping_reference = (lg, x0)
        self.E.damp_grad[None], self.E.damp_origin[None] = lg, x0

    def stress(self, walls: bool = True) -> np.ndarray:
        """Love-Weber mean stress in the cell, compression positive:
        ``sigma = (1/V) sum_c f_c (x) l_c`` over pair contacts (f exerted by i on j,
        l = x_j + H k - x_i through the stored image; Christoffersen et al. 1981,
        as YADE's ``getStress``), plus, with ``walls``, ``f_w (x) (x_c - x_p)`` for
        the force f_w a particle puts on a wall at the contact point x_c.  V is the
        cell volume (2D: area, unit thickness); a non-periodic axis counts with its
        domain extent.  Elastic forces only (quasi-static stress)."""
        c = self.contact_forces(walls=walls)
        sig = np.einsum("ca,cb->ab", c["force"], c["branch"])
        if walls and len(c.get("wall_force", ())):
            x = self.positions[c["wall_particle"]]
            sig += np.einsum("ca,cb->ab", c["wall_force"], c["wall_point"] - x)
        vol = self.cell_volume() if self.any_periodic else float(np.prod(self.hi - self.lo))
        return sig / vol

    def coordination_number(self) -> float:
        c = self.contacts()
        return 2.0 * len(c["i"]) / max(1, self.n)

    def energy(self) -> dict:
        """Energies now (J): kinetic, strain (contacts, rolling springs, intact
        bonds), gravity potential; and cumulative dissipation (friction, dashpot,
        local and viscous damping, rolling_friction, bond_break) and work (gravity,
        walls, external loads) since the start."""
        self._prepare()
        self._kernels()["energy"]()
        now = self.E.now.to_numpy()
        acc = self.E.acc.to_numpy()
        out = {"kinetic": float(now[0] + now[1]), "kinetic_translational": float(now[0]),
               "kinetic_rotational": float(now[1]), "strain": float(now[2]),
               "potential": float(now[3]), "friction": float(acc[E_SLIP]),
               "dashpot": float(acc[E_DASHPOT]), "local_damping": float(acc[E_LOCAL]),
               "viscous_damping": float(acc[E_VISCOUS]), "gravity_work": float(acc[W_GRAVITY]),
               "wall_work": float(acc[W_WALLS]), "rolling_friction": float(acc[E_ROLL]),
               "bond_break": float(acc[E_BOND]), "external_work": float(acc[W_EXTERNAL])}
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
        if self.B is not None:
            d.update({f"bond_{k}": v for k, v in self.B.to_numpy().items()})
        if self.any_periodic:
            d["cell_h"], d["cell_hdot"] = self.C.matrix(), self.C.velocity()
        if self.S is not None:
            d["servo_feed"] = self.S.feed.to_numpy()
        return d

    def load_state(self, d: dict):
        """Restore :meth:`state` (particles, contact history, walls, clock)."""
        n = len(d["x"])
        keys = [k for k in Particles.NUMPY_FIELDS + ("wall_id", "wall_hist") if k in d]
        if self.P is None or self.P.capacity < n:
            if self.P is not None:
                self.P.destroy()
            self.P = Particles(self.dim, max(self._capacity0, n), self.dtype,
                               law_class(self.contact_model).history_size(self.dim,
                                                                          self.track_energy))
        data = {k: d[k] for k in keys}
        data.setdefault("clump", np.full(n, -1, np.int32))   # states saved before clumps
        self.P.from_numpy(data, n)
        for k in ("f_ext", "t_ext"):
            if k not in d:   # a state saved before external loads existed
                getattr(self.P, k).fill(0.0)
        self._load_clump_state(d)
        for k in range(len(self.wall_specs)):
            self.W.p[k] = d["wall_p"][k]
            self.W.radius[k] = d["wall_radius"][k]
            self.wall_specs[k]["point"] = d["wall_p"][k]
        acc = np.zeros(N_ACC)
        acc[: len(d["energy_acc"])] = d["energy_acc"]     # older states have fewer terms
        self.E.acc.from_numpy(acc)
        self.step_count, self.time = int(d["clock"][0]), float(d["clock"][1])
        self.E.clock[None] = self.time
        self._refresh_external_flag()
        bonds = {k: d[f"bond_{k}"] for k in Bonds.HOST_FIELDS if f"bond_{k}" in d}
        self._install_bonds(bonds if len(bonds) == len(Bonds.HOST_FIELDS)
                            else Bonds.empty(self.dim))
        if self.any_periodic and "cell_h" in d:
            self.C.load(np.asarray(d["cell_h"], float), np.asarray(d["cell_hdot"], float))
            self._cell_speed = self.C.speed()
        if self.S is not None and "servo_feed" in d:
            feed = self.S.feed
            feed.from_numpy(np.asarray(d["servo_feed"]).astype(feed.to_numpy().dtype))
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

    def reserve(self, capacity: int):
        """Make room for ``capacity`` particles now (one regrowth, contacts and their
        histories kept), so that particles added later during a run (fragments of
        broken particles) need no new kernels."""
        if self.P is None:
            self._capacity0 = max(self._capacity0, int(capacity))
        elif int(capacity) > self.P.capacity:
            self._regrow_particles(int(capacity))

    @ti.kernel
    def _end_contacts_kernel(self, p: ti.template(), nb: ti.template(),
                             mark: ti.types.ndarray(dtype=ti.i32, ndim=1)):
        """Zero the pair histories of every listed pair with a marked slot, and the
        wall-contact slots of the marked particles (their contacts start afresh)."""
        b = nb.cur[None]
        for i in range(p.count[None]):
            mi = mark[i]
            for s in range(ti.min(nb.cnt[b, i], nb.slots)):
                if mi != 0 or mark[nb.nbr[b, i, s]] != 0:
                    nb.hist[b, i, s] = ti.Vector.zero(self.dtype, nb.hist_size)
            if mi != 0:
                for ws in ti.static(range(p.wall_slots)):
                    p.wall_id[i, ws] = -1
                    p.wall_hist[i, ws] = ti.Vector.zero(self.dtype, p.hist_size)

    def end_contacts(self, ids):
        """End every contact of particles ``ids``, with particles and walls: their
        shear (and rolling) histories are zeroed, so a contact that goes on restarts
        from no tangential force (a broken particle's fragments start afresh)."""
        ids = self._checked_ids(ids, "end_contacts")
        self._prepare()
        mark = np.zeros(self.P.capacity, np.int32)
        mark[self.slots_of(ids)] = 1
        self._end_contacts_kernel(self.P, self.N, mark)

    def remove_particles(self, ids):
        """Take particles out of the simulation: their contacts end, they stop
        moving and interacting (their slots are inactive; ids are never reused, so
        ``n`` and the per-id arrays still count them: :attr:`active` tells which
        are in).  Their mass leaves the energy sums."""
        ids = self._checked_ids(ids, "remove_particles")
        if self.K is not None and np.any(self.clump_of[ids] >= 0):
            raise ValueError("remove_particles: a clump's pebble cannot be removed alone")
        self.end_contacts(ids)
        slots = self.slots_of(ids)
        fl = self.P.flags.to_numpy()
        fl[slots] |= INACTIVE
        self.P.flags.from_numpy(fl)
        for field in (self.P.v, self.P.w):
            a = field.to_numpy()
            a[slots] = 0.0
            field.from_numpy(a)
        self._dirty_list = True

    @property
    def active(self) -> np.ndarray:
        """True for every particle id still in the simulation (not removed)."""
        return (self.flags & INACTIVE) == 0

    @property
    def capacity(self) -> int:
        """Particles the containers hold before they must grow."""
        return self._capacity0 if self.P is None else self.P.capacity

    def set_particles(self, ids, positions=None, velocities=None, angular_velocities=None,
                      radii=None, masses=None, inertias=None):
        """Overwrite the state of some particles, by id (one row each, or one row
        for all); mass and inertia are taken as given, not from the density."""
        ids = self._checked_ids(ids, "set_particles")
        slots = self.slots_of(ids)
        P = self.P
        for field, val, what, positive in (
                (P.x, positions, "position", False), (P.v, velocities, "velocity", False),
                (P.w, angular_velocities, "angular velocity", False),
                (P.radius, radii, "radius", True), (P.mass, masses, "mass", True),
                (P.inertia, inertias, "inertia", True)):
            if val is None:
                continue
            full = field.to_numpy()
            try:
                rows = np.broadcast_to(np.asarray(val, float).reshape(
                    (-1,) + full.shape[1:]) if full.ndim > 1 else np.asarray(val, float),
                    full[slots].shape)
            except ValueError:
                raise ValueError(f"set_particles: {what} of shape {np.shape(val)} does not fit "
                                 f"{len(ids)} particles") from None
            bad = np.flatnonzero(~np.isfinite(rows).reshape(len(rows), -1).all(1) |
                                 (~(rows > 0) if positive else False))
            if bad.size:
                raise ValueError(f"set_particles: particle {ids[bad[0]]}: {what} "
                                 f"{rows[bad[0]]} is not {'> 0' if positive else 'finite'}")
            full[slots] = rows
            field.from_numpy(full)
        if positions is not None or radii is not None:
            self._dirty_list = True
        if radii is not None or masses is not None or inertias is not None:
            self._dirty_dt = True

    def set_radii(self, radii, ids=None, keep_mass: bool = False):
        """Change radii at constant density (mass and inertia follow), e.g. for the
        radius-expansion method of sample preparation; with ``keep_mass`` mass and
        inertia stay as they are (fragments growing to the size of their mass)."""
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
        scale = np.ones_like(r_new) if keep_mass else r_new / r[slots]
        r[slots] = r_new
        m[slots] *= scale ** self.dim
        inertia[slots] *= scale ** (self.dim + 2)
        self.P.radius.from_numpy(r)
        self.P.mass.from_numpy(m)
        self.P.inertia.from_numpy(inertia)
        self._dirty_list = self._dirty_dt = True

    # ================================================================ servo-controlled walls
    def enable_servo(self):
        """Compile the servo block into the step (once; before the first run avoids
        a second compilation).  See :class:`ServoBlock` and :meth:`set_servo`."""
        if self.S is None:
            self.S = ServoBlock(self.dtype)
            self.S.group.from_numpy(np.arange(SERVO_WALLS, dtype=np.int32))
            self.servo_compiled = True

    def set_servo(self, wall: int, mode: str | None = None, target_force: float | None = None,
                  gain: float | None = None, cap: float | None = None, group: int | None = None,
                  quantum: float | None = None, feed_rate: float | None = None):
        """Servo of one wall; only what is given changes.  ``mode`` off | measure |
        control; ``target_force`` [N] (normal, compression positive), ``gain``
        alpha / kn_wall [m/N], ``cap`` [m/s], ``group`` (walls of one group move by
        their summed force), ``quantum`` [N] (resolution of the force sum),
        ``feed_rate`` in [0, 1) (the feed-forward of :class:`ServoBlock`; 0: off).
        Entering control starts the feed-forward velocity at 0; leaving control
        restores the velocity of the wall's last :meth:`set_wall_velocity`."""
        self.enable_servo()
        if not 0 <= wall < min(len(self.wall_specs), SERVO_WALLS):
            raise ValueError(f"servo: wall {wall} does not exist (or is beyond wall {SERVO_WALLS - 1})")
        modes = {"off": SERVO_OFF, "measure": SERVO_MEASURE, "control": SERVO_CONTROL}
        if mode is not None and mode not in modes:
            raise ValueError(f"servo mode {mode!r} is not one of {', '.join(modes)}")
        if mode == "control" and self.wall_specs[wall]["kind"] != "cylinder" and \
                not np.any(self.wall_specs[wall].get("normal", 0.0)):
            raise ValueError(f"servo: wall {wall} has no normal to move along")
        for name, val in (("gain", gain), ("cap", cap), ("quantum", quantum)):
            if val is not None and not val > 0:
                raise ValueError(f"servo: wall {wall}: {name} must be > 0, got {val}")
        if feed_rate is not None and not 0.0 <= feed_rate < 1.0:
            raise ValueError(f"servo: wall {wall}: feed_rate must be in [0, 1), got {feed_rate}")
        S = self.S
        for fld, val in ((S.target, target_force), (S.gain, gain), (S.cap, cap),
                         (S.quantum, quantum), (S.group, group), (S.feed_rate, feed_rate)):
            if val is not None:
                fld[wall] = val
        if cap is not None and wall in self._servo_caps:
            self._servo_caps[wall] = float(cap)
        if mode is None or self._servo_modes.get(wall, "off") == mode:
            return
        S.mode[wall] = modes[mode]
        self._servo_modes[wall] = mode
        if mode == "control":
            self._servo_caps[wall] = float(S.cap[wall])
            S.feed[wall] = 0.0
        elif self._servo_caps.pop(wall, None) is not None:
            s = self.wall_specs[wall]
            self.set_wall_velocity(wall, s["velocity"], s.get("radial_velocity", 0.0))

    def wall_radii(self) -> np.ndarray:
        """Current radius of each wall (cylinders; 0 for the others)."""
        return self.W.radius.to_numpy()[: len(self.wall_specs)]

    def move_wall(self, wall: int, point=None, radius=None):
        """Place a wall (its reference point, or a cylinder's radius), e.g. when a
        specimen is contracted during preparation."""
        s = self.wall_specs[wall]
        if point is not None:
            s["point"] = np.asarray(point, float).reshape(self.dim)
            self.W.p[wall] = s["point"]
        if radius is not None:
            if not radius > 0:
                raise ValueError(f"wall {wall}: radius must be > 0, got {radius}")
            s["radius"] = float(radius)
            self.W.radius[wall] = float(radius)
        self._dirty_list = True

    def servo_forces(self) -> tuple[np.ndarray, np.ndarray]:
        """Normal force [N] on each measured wall in the last step and its contact
        count (order-independent sums; zero for walls not measured)."""
        nw = min(len(self.wall_specs), SERVO_WALLS)
        if self.S is None:
            return np.zeros(nw), np.zeros(nw, int)
        on = np.array([self._servo_modes.get(k, "off") != "off" for k in range(nw)], bool)
        return (np.where(on, self.S.force.to_numpy()[:nw], 0.0),
                np.where(on, self.S.contacts.to_numpy()[:nw], 0))

    def destroy(self):
        """Free this world's Taichi memory."""
        for obj in (self.P, self.W, self.N, self.law, self.B, self.E, self.S, self.C, self.K):
            if obj is not None:
                obj.destroy()
        self.P = self.W = self.N = self.law = self.B = self.S = self.C = self.K = None
        self.servo_compiled = False
