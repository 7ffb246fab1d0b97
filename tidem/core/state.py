"""Particle and wall containers: Taichi fields with a capacity and a live count.

Every World builds its own fields through ``ti.FieldsBuilder`` so that several
worlds live in one process and are destroyed with the world.  Separate fields
rather than one ``ti.Struct`` field: measured faster on the CPU backend.
"""

import numpy as np
import taichi as ti

# particle flags (bit field)
FIXED = 1            # neither translates nor rotates
VELOCITY = 2         # translational velocity prescribed, not integrated
NO_ROTATION = 4      # angular velocity held at its value
OUT_OF_DOMAIN = 8    # set by the engine when the centre leaves the domain
INACTIVE = 16        # empty slot (removed particle)
CLUMP_MEMBER = 32    # a pebble of a clump: moved by its clump, not integrated alone

# wall kinds
PLANE = 0       # infinite plane (3D) / line (2D): point, outward normal
FACET = 1       # finite rectangle (3D) / segment (2D), two-sided
CYLINDER = 2    # inner surface of a cylinder (3D), radius may move


def angular_dim(dim: int) -> int:
    """Rotational degrees of freedom: an angle in 2D, a vector in 3D."""
    return 1 if dim == 2 else 3


def orientation_dim(dim: int) -> int:
    """Orientation storage: angle in 2D, unit quaternion (w, x, y, z) in 3D."""
    return 1 if dim == 2 else 4


@ti.data_oriented
class Particles:
    """Per-particle state, including each particle's wall-contact history slots."""

    NUMPY_FIELDS = ("x", "v", "w", "q", "radius", "mass", "inertia", "material", "flags", "group",
                    "pid", "clump", "f_ext", "t_ext")

    def __init__(self, dim: int, capacity: int, dtype, hist_size: int, wall_slots: int = 3):
        self.dim, self.capacity, self.dtype = dim, int(capacity), dtype
        self.hist_size, self.wall_slots = hist_size, wall_slots
        adim, odim = angular_dim(dim), orientation_dim(dim)
        fb = ti.FieldsBuilder()
        vec = lambda n: ti.Vector.field(n, dtype)  # noqa: E731
        self.x, self.v, self.f = vec(dim), vec(dim), vec(dim)
        self.x0 = vec(dim)                      # position at the last neighbour build
        self.w, self.t = vec(adim), vec(adim)   # angular velocity, torque
        self.q = vec(odim)
        self.radius, self.mass, self.inertia = (ti.field(dtype) for _ in range(3))
        self.material, self.flags, self.group = (ti.field(ti.i32) for _ in range(3))
        self.pid = ti.field(ti.i32)   # user-facing particle id; slots are reordered by cell
        self.near_walls = ti.field(ti.i32)   # bit k: wall k within reach at the last build
        # inverse of pid: the current slot of particle id k (bonds and clumps refer
        # to particles by id; the rebuild permutes slots and refreshes this map)
        self.slot_of = ti.field(ti.i32)
        self.clump = ti.field(ti.i32)   # index of the particle's clump, -1 for a free particle
        # external force and torque held on each particle, indexed by id like slot_of
        # (so the permutation leaves them alone)
        self.f_ext, self.t_ext = vec(dim), vec(adim)
        # Interleave what the pair loop gathers from a partner together (one or two
        # cache lines per partner instead of one per field); the rest stays apart.
        groups = ((self.x, self.radius), (self.v, self.w, self.mass, self.material),
                  (self.f, self.t), (self.x0,), (self.q,), (self.inertia,), (self.flags,),
                  (self.group,), (self.pid,), (self.near_walls,), (self.slot_of,), (self.clump,),
                  (self.f_ext, self.t_ext))
        for grp in groups:
            fb.dense(ti.i, self.capacity).place(*grp)
        # particle-wall contact history: a few slots keyed by wall id (-1 = free)
        self.wall_id = ti.field(ti.i32)
        self.wall_hist = ti.Vector.field(hist_size, dtype)
        fb.dense(ti.ij, (self.capacity, wall_slots)).place(self.wall_id, self.wall_hist)
        self.count = ti.field(ti.i32)
        fb.place(self.count)
        self._tree = fb.finalize()
        self.wall_id.fill(-1)
        self.flags.fill(INACTIVE)
        self.clump.fill(-1)

    def permuted_fields(self):
        """What the cell-order permutation must carry, as ``(field, kind)`` with kind
        0 scalar, 1 vector, 2 per-wall-slot vector, 3 per-wall-slot scalar.  Forces,
        torques, build positions and wall masks are zero or rebuilt at a rebuild."""
        floats = [(self.x, 1), (self.v, 1), (self.w, 1), (self.q, 1), (self.radius, 0),
                  (self.mass, 0), (self.inertia, 0), (self.wall_hist, 2)]
        ints = [(self.material, 0), (self.flags, 0), (self.group, 0), (self.pid, 0),
                (self.clump, 0), (self.wall_id, 3)]
        return floats, ints

    def destroy(self):
        if self._tree is not None:
            self._tree.destroy()
            self._tree = None

    @property
    def n(self) -> int:
        return int(self.count[None])

    def to_numpy(self) -> dict:
        """Every per-particle array of the live range (copies; ``f_ext``, ``t_ext``
        by id, the others by slot)."""
        n = self.n
        out = {name: getattr(self, name).to_numpy()[:n] for name in self.NUMPY_FIELDS}
        out["wall_id"] = self.wall_id.to_numpy()[:n]
        out["wall_hist"] = self.wall_hist.to_numpy()[:n]
        return out

    def from_numpy(self, data: dict, n: int, start: int = 0):
        """Write particles ``start .. n-1`` from arrays shaped like :meth:`to_numpy`
        (rows ``0 .. n-start-1``), one field at a time to keep host copies small."""
        if n > self.capacity:
            raise ValueError(f"{n} particles exceed capacity {self.capacity}")
        for name, arr in data.items():
            field = getattr(self, name)
            full = field.to_numpy()
            arr = np.asarray(arr)
            rows = n - start
            if name in ("wall_hist", "wall_id"):
                k = min(arr.shape[1], full.shape[1])
                full[start:n, :k] = arr[:rows, :k]
            else:
                full[start:n] = arr[:rows]
            field.from_numpy(full)
            del full
        self.count[None] = n
        self.refresh_slot_of()

    def refresh_slot_of(self):
        n = self.n
        pid = self.pid.to_numpy()[:n]
        full = self.slot_of.to_numpy()
        full[pid] = np.arange(n, dtype=full.dtype)
        self.slot_of.from_numpy(full)


@ti.data_oriented
class Walls:
    """Wall geometry, motion and per-wall force accumulators."""

    def __init__(self, dim: int, capacity: int, dtype):
        self.dim, self.capacity, self.dtype = dim, int(capacity), dtype
        fb = ti.FieldsBuilder()
        vec = lambda: ti.Vector.field(dim, dtype)  # noqa: E731
        self.kind, self.material, self.active = (ti.field(ti.i32) for _ in range(3))
        self.p, self.n, self.e1, self.e2, self.vel = (vec() for _ in range(5))
        self.radius, self.radial_vel, self.half_height = (ti.field(dtype) for _ in range(3))
        fb.dense(ti.i, self.capacity).place(
            self.kind, self.material, self.active, self.p, self.n, self.e1, self.e2, self.vel,
            self.radius, self.radial_vel, self.half_height)
        # force on each wall and contact count, double-buffered by step parity so a
        # step can zero next step's buffer without a separate launch
        self.force = ti.Vector.field(dim, dtype)
        self.contacts = ti.field(ti.i32)
        fb.dense(ti.ij, (2, self.capacity)).place(self.force, self.contacts)
        self.count = ti.field(ti.i32)
        fb.place(self.count)
        self._tree = fb.finalize()

    def destroy(self):
        if self._tree is not None:
            self._tree.destroy()
            self._tree = None

    @property
    def n_live(self) -> int:
        return int(self.count[None])
