"""Rigid clumps: the body state of clumps of pebbles, and its rotation kinematics.

A clump is a rigid body made of overlapping pebbles (PFC's clumps).  Its pebbles
are ordinary engine particles that carry the clump's index (``Particles.clump``,
-1 for a free particle) and the ``CLUMP_MEMBER`` flag: they get contact forces
from the pair loop and the walls, but are moved only by their clump.  Pebbles of
one clump never interact (the neighbour list leaves such pairs out).

The body state lives here, indexed by clump id: centre of mass ``x``, velocity
``v``, orientation ``q`` (2D: an angle; 3D: a unit quaternion (w, x, y, z) taking
body-frame vectors to the world frame), angular velocity ``w`` (world frame),
3D angular momentum ``L`` (world frame), mass and principal moments ``inertia``
(body frame).  The pebbles of clump c are ``member[start[c] .. start[c] +
count[c])`` (particle ids, so the slot permutation of the particles never
touches them) at body-frame offsets ``offset``.

3D rotation (World._clump_step): a leapfrog in the angular momentum, L(n+1/2) =
L(n-1/2) + dt T(n), then a free-rotor drift of the orientation over dt split
into exact rotations about the principal axes, 3(dt/2) 2(dt/2) 1(dt) 2(dt/2)
3(dt/2) (Dullweber, Leimkuhler & McLachlan 1997, J. Chem. Phys. 107:5840; the
NO_SQUISH scheme of Miller et al. 2002, J. Chem. Phys. 116:8649, which LAMMPS
fix rigid/nve uses).  Each sub-rotation keeps the world angular momentum and
its own part of the kinetic energy exactly; the composition is second order,
symplectic and time-reversible, so torque-free motion conserves L to round-off
and the energy without drift.
"""

import math

import numpy as np
import taichi as ti

from .. import backend
from .state import CLUMP_MEMBER, FIXED, NO_ROTATION, VELOCITY, angular_dim, orientation_dim


@ti.data_oriented
class Clumps:
    """Body state of the clumps and the ids and body offsets of their pebbles."""

    NUMPY_FIELDS = ("x", "v", "w", "q", "L", "mass", "inertia", "flags", "start", "count",
                    "template")
    MEMBER_FIELDS = ("member", "offset")

    def __init__(self, dim: int, capacity: int, member_capacity: int, dtype):
        self.dim, self.dtype = dim, dtype
        self.capacity, self.member_capacity = int(capacity), int(member_capacity)
        adim, odim = angular_dim(dim), orientation_dim(dim)
        fb = ti.FieldsBuilder()
        self.x, self.v = ti.Vector.field(dim, dtype), ti.Vector.field(dim, dtype)
        self.w, self.L, self.inertia = (ti.Vector.field(adim, dtype) for _ in range(3))
        self.q = ti.Vector.field(odim, dtype)
        self.mass = ti.field(dtype)
        self.flags, self.start, self.count, self.template = (ti.field(ti.i32) for _ in range(4))
        fb.dense(ti.i, self.capacity).place(self.x, self.v, self.w, self.L, self.q, self.mass,
                                            self.inertia, self.flags, self.start, self.count,
                                            self.template)
        self.member = ti.field(ti.i32)
        self.offset = ti.Vector.field(dim, dtype)
        fb.dense(ti.i, self.member_capacity).place(self.member, self.offset)
        self.n_clumps, self.n_members = ti.field(ti.i32), ti.field(ti.i32)
        fb.place(self.n_clumps, self.n_members)
        self._tree = fb.finalize()

    def destroy(self):
        if self._tree is not None:
            self._tree.destroy()
            self._tree = None

    @property
    def n(self) -> int:
        return int(self.n_clumps[None])

    @property
    def m(self) -> int:
        return int(self.n_members[None])

    def to_numpy(self) -> dict:
        n, m = self.n, self.m
        out = {k: getattr(self, k).to_numpy()[:n] for k in self.NUMPY_FIELDS}
        out.update({k: getattr(self, k).to_numpy()[:m] for k in self.MEMBER_FIELDS})
        return out

    def from_numpy(self, data: dict, n: int, m: int, start: int = 0, mstart: int = 0):
        """Write clumps ``start .. n-1`` and members ``mstart .. m-1`` from arrays
        shaped like :meth:`to_numpy` (rows from 0)."""
        if n > self.capacity or m > self.member_capacity:
            raise ValueError(f"{n} clumps / {m} pebbles exceed capacity "
                             f"{self.capacity} / {self.member_capacity}")
        for name, arr in data.items():
            field = getattr(self, name)
            full = field.to_numpy()
            lo, hi = (mstart, m) if name in self.MEMBER_FIELDS else (start, n)
            full[lo:hi] = np.asarray(arr)[: hi - lo]
            field.from_numpy(full)
        self.n_clumps[None] = n
        self.n_members[None] = m


# ------------------------------------------------------------------ kernel maths
@ti.func
def quat_mul(a, b):
    """Hamilton product of quaternions (w, x, y, z)."""
    return ti.Vector([a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
                      a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
                      a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
                      a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0]])


@ti.func
def quat_rotate(q, v):
    """q v q*: a body-frame vector in the world frame (q a unit quaternion)."""
    u = ti.Vector([q[1], q[2], q[3]])
    return v + 2.0 * u.cross(u.cross(v) + q[0] * v)


@ti.func
def quat_rotate_inv(q, v):
    """q* v q: a world-frame vector in the body frame."""
    u = ti.Vector([-q[1], -q[2], -q[3]])
    return v + 2.0 * u.cross(u.cross(v) + q[0] * v)


@ti.func
def body_to_world(q, b):
    """A body-frame offset in the world frame (2D: q is the angle)."""
    out = b
    if ti.static(b.n == 2):
        c = ti.cos(q[0])
        s = ti.sin(q[0])
        out = ti.Vector([c * b[0] - s * b[1], s * b[0] + c * b[1]])
    else:
        out = quat_rotate(q, b)
    return out


@ti.func
def quat_from_rotation(phi):
    """Unit quaternion of the rotation by the vector ``phi`` (angle |phi|)."""
    a = phi.norm()
    s = 0.5 - a * a / 48.0             # sin(a/2) / a, series below 1e-4
    if a > 1e-4:
        s = ti.sin(0.5 * a) / a
    return ti.Vector([ti.cos(0.5 * a), s * phi[0], s * phi[1], s * phi[2]])


@ti.func
def free_rotation(q, lb, inertia, dt):
    """Drift a free rigid body over ``dt``: the body-frame angular momentum ``lb``
    and orientation ``q`` after the symmetric split 3(dt/2) 2(dt/2) 1(dt) 2(dt/2)
    3(dt/2) into exact rotations about principal axes (Dullweber et al. 1997).

    Under the part L_k^2 / (2 I_k) of the energy the body turns about its axis k
    at the rate L_k / I_k: q <- q (cos a/2, sin a/2 e_k), and the body components
    of L turn the other way, lb <- R_k(-a) lb (Euler's equations, dL/dt = L x w)."""
    for step in ti.static(((2, 0.5), (1, 0.5), (0, 1.0), (1, 0.5), (2, 0.5))):
        k = ti.static(step[0])
        ang = lb[k] / inertia[k] * (step[1] * dt)
        r = ti.Vector([ti.cos(0.5 * ang), 0.0, 0.0, 0.0])
        r[k + 1] = ti.sin(0.5 * ang)
        q = quat_mul(q, r)
        a, b = ti.static((k + 1) % 3, (k + 2) % 3)
        c = ti.cos(ang)
        s = ti.sin(ang)
        la = lb[a]
        lbb = lb[b]
        lb[a] = c * la + s * lbb
        lb[b] = c * lbb - s * la
    return q / q.norm(), lb


# ------------------------------------------------------------------ host side (numpy)
def rotate_np(q, b):
    """Body-frame vectors ``b`` (..., dim) in the world frame; ``q`` (..., 4) unit
    quaternions (w, x, y, z) in 3D or angles (..., 1) in 2D."""
    q = np.asarray(q, float)
    b = np.asarray(b, float)
    if b.shape[-1] == 2:
        th = q[..., 0]
        c, s = np.cos(th), np.sin(th)
        return np.stack([c * b[..., 0] - s * b[..., 1], s * b[..., 0] + c * b[..., 1]], -1)
    u = q[..., 1:]
    t = np.cross(u, b) + q[..., :1] * b
    return b + 2.0 * np.cross(u, t)


def rotate_inv_np(q, v):
    """World-frame vectors in the body frame (inverse of :func:`rotate_np`)."""
    q = np.asarray(q, float)
    if np.asarray(v).shape[-1] == 2:
        return rotate_np(-q, v)
    conj = q * np.array([1.0, -1.0, -1.0, -1.0])
    return rotate_np(conj, v)


def cross_np(w, r):
    """w x r with the engine's angular convention (2D: w is a 1-vector)."""
    if r.shape[-1] == 2:
        return np.stack([-w[..., 0] * r[..., 1], w[..., 0] * r[..., 0]], -1)
    return np.cross(w, r)


def random_orientations(n: int, dim: int, rng) -> np.ndarray:
    """Uniformly random orientations: angles (n, 1) in 2D, unit quaternions (n, 4) in 3D
    (normalised 4D Gaussians are uniform on the unit 3-sphere)."""
    if dim == 2:
        return rng.uniform(0.0, 2.0 * math.pi, (n, 1))
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return q * np.where(q[:, :1] < 0.0, -1.0, 1.0)


def orientations_np(orientations, n: int, dim: int) -> np.ndarray:
    """Validated orientations: angles (n, 1) in 2D, unit quaternions (n, 4) in 3D;
    one orientation is given to all."""
    width = 1 if dim == 2 else 4
    q = np.asarray(orientations, float)
    what = "angles" if dim == 2 else "quaternions (w, x, y, z)"
    if q.size % width != 0 or len(q.reshape(-1, width)) not in (1, n):
        raise ValueError(f"orientations must be 1 or {n} {what}, got shape {q.shape}")
    q = np.broadcast_to(q.reshape(-1, width), (n, width)).copy()
    if not np.all(np.isfinite(q)):
        raise ValueError("orientations must be finite")
    if dim == 3:
        norm = np.linalg.norm(q, axis=1, keepdims=True)
        if np.any(~(norm > 0)):
            raise ValueError(f"clump {int(np.flatnonzero(~(norm[:, 0] > 0))[0])}: "
                             "orientation quaternion is zero")
        q /= norm
    return q


def angular_momentum_np(q, inertia, w):
    """World angular momentum R diag(I) R^T w (3D) or I w (2D)."""
    if w.shape[-1] == 1:
        return inertia * w
    return rotate_np(q, inertia * rotate_inv_np(q, w))


def angular_velocity_np(q, inertia, L):
    """World angular velocity R diag(I)^-1 R^T L (3D) or L / I (2D)."""
    if L.shape[-1] == 1:
        return L / inertia
    return rotate_np(q, rotate_inv_np(q, L) / inertia)


def pebble_states_np(x, v, w, q, offsets):
    """Positions and velocities of pebbles at body offsets ``offsets`` of clumps
    with centres ``x``, velocities ``v``, angular velocities ``w`` and
    orientations ``q`` (all rows per pebble): x + R b and v + w x R b."""
    arm = rotate_np(q, offsets)
    return x + arm, v + cross_np(w, arm)


def critical_timestep_np(mass, inertia, offsets, radii, kn, kmax, counts):
    """Critical step of each clump, PFC-like: translation ``sqrt(M / sum kn)`` and
    rotation about each principal axis ``sqrt(I_k / sum k d_k^2)``, the sums over
    the clump's pebbles (every pebble carrying one contact of the stiffest kind)
    and ``d_k`` the largest lever of a pebble about axis k (distance of its centre
    from the axis plus its radius).  Rows of ``offsets``, ``radii``, ``kn``,
    ``kmax`` are pebbles in clump order, ``counts`` pebbles per clump."""
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    k_tran = np.add.reduceat(kn, starts)
    dt = np.sqrt(mass / k_tran)
    dim = offsets.shape[1]
    if dim == 2:
        levers = (np.linalg.norm(offsets, axis=1) + radii)[:, None]
    else:
        sq = offsets**2
        perp = np.stack([sq[:, 1] + sq[:, 2], sq[:, 0] + sq[:, 2], sq[:, 0] + sq[:, 1]], 1)
        levers = np.sqrt(perp) + radii[:, None]
    k_rot = np.add.reduceat(kmax[:, None] * levers**2, starts, axis=0)
    return np.minimum(dt, np.sqrt(inertia / k_rot).min(axis=1))


def _member_order(st: dict) -> np.ndarray:
    """Rows of the member arrays clump by clump (clump 0's pebbles first)."""
    return np.concatenate([np.arange(a, a + k) for a, k in zip(st["start"], st["count"])])


# ------------------------------------------------------------------ World methods
CLUMP_PREFIX = "clump_"     # keys of the clump state in World.state()


class ClumpMethods:
    """The clump part of :class:`tidem.World` (set-up, views, checkpoints)."""

    def add_clumps(self, template, positions, orientations=None, scale=None, diameter=None,
                   material=0, velocities=None, angular_velocities=None, group: int = 0,
                   fixed=False, seed: int | None = None) -> np.ndarray:
        """Add rigid clumps of ``template`` (a ``tidem.generate.clumps.ClumpTemplate``)
        with their centres of mass at ``positions``; returns the clump ids.

        orientations: 2D angles, 3D unit quaternions (w, x, y, z) taking the body
            frame (the template's principal axes) to the world; None draws uniformly
            random ones from ``seed`` (default: the process seed).
        scale: length factor per clump (or one for all); diameter: bounding
            diameter per clump instead (a packing of spheres gives
            ``diameter=2 * radii``: each clump fits its sphere).
        material: one per clump (or one for all); the clump's density is the
            material's, its mass that of the union of its pebbles.
        Each pebble becomes an engine particle (see :meth:`clump_members`); its
        ``masses`` entry is the clump's mass, which its contacts' dashpots see."""
        t = template
        for attr in ("centres", "radii", "volume", "inertia", "bounding_radius"):
            if not hasattr(t, attr):
                raise ValueError(f"add_clumps: template has no {attr!r}; make one with "
                                 "tidem.generate.clumps (ClumpTemplate.from_pebbles, elongated, "
                                 "angular)")
        dim = self.dim
        if self.any_periodic:   # pebbles would wrap one by one, away from their clump
            raise ValueError("add_clumps: clumps in a periodic cell are not supported")
        if t.centres.shape[1] != dim:
            raise ValueError(f"add_clumps: template is {t.centres.shape[1]}D, the world {dim}D")
        x = np.asarray(positions, float).reshape(-1, dim)
        n = len(x)
        if n == 0:
            return np.zeros(0, np.int64)
        if not np.all(np.isfinite(x)):
            raise ValueError(f"clump {int(np.flatnonzero(~np.isfinite(x).all(1))[0])}: "
                             "position is not finite")
        s = self._clump_scales(t, n, scale, diameter)
        q = (random_orientations(n, dim, backend.rng(seed)) if orientations is None
             else orientations_np(orientations, n, dim))
        mats = np.broadcast_to(np.asarray(
            [self.material_id(material)] if np.isscalar(material) or isinstance(material, str)
            else [self.material_id(m) for m in material]), (n,)).astype(np.int32)
        rho = np.array([self.materials[m]["density"] for m in mats])
        mass = rho * t.volume * s**dim
        inertia = (rho * s ** (dim + 2))[:, None] * np.asarray(t.inertia, float)[None, :]
        v = np.zeros((n, dim)) if velocities is None else np.broadcast_to(
            np.asarray(velocities, float), (n, dim)).copy()
        w = np.zeros((n, self.adim)) if angular_velocities is None else np.broadcast_to(
            np.asarray(angular_velocities, float), (n, self.adim)).copy()
        npb = len(t.radii)
        each = np.repeat(np.arange(n), npb)
        offsets = (s[:, None, None] * np.asarray(t.centres)[None]).reshape(-1, dim)
        radii = (s[:, None] * np.asarray(t.radii)[None]).ravel()
        xp, vp = pebble_states_np(x[each], v[each], w[each], q[each], offsets)
        c0 = self.n_clumps
        ids = self.add_particles(xp, radii, material=mats[each], velocities=vp, group=group)
        # pebbles: moved by their clump; contacts see the clump's mass
        self.P.from_numpy({"mass": mass[each], "inertia": inertia.min(axis=1)[each],
                           "clump": (c0 + each).astype(np.int32),
                           "flags": np.full(len(ids), CLUMP_MEMBER, np.int32),
                           "w": w[each], "q": q[each]}, self.P.n, start=int(ids[0]))
        self._ensure_clumps(n, len(ids))
        K = self.K
        m0 = K.m
        if not any(tt is t for tt in self.clump_templates):
            self.clump_templates.append(t)
        tid = next(k for k, tt in enumerate(self.clump_templates) if tt is t)
        L = angular_momentum_np(q, inertia, w)
        K.from_numpy({"x": x, "v": v, "w": w, "q": q, "L": L, "mass": mass, "inertia": inertia,
                      "flags": np.where(np.broadcast_to(np.asarray(fixed, bool), (n,)), FIXED,
                                        0).astype(np.int32),
                      "start": (m0 + npb * np.arange(n)).astype(np.int32),
                      "count": np.full(n, npb, np.int32), "template": np.full(n, tid, np.int32),
                      "member": ids.astype(np.int32), "offset": offsets},
                     c0 + n, m0 + len(ids), start=c0, mstart=m0)
        self._dirty_dt = self._dirty_list = True
        return np.arange(c0, c0 + n)

    def _clump_scales(self, t, n, scale, diameter) -> np.ndarray:
        if scale is not None and diameter is not None:
            raise ValueError("add_clumps: give scale or diameter, not both")
        if diameter is not None:
            s = np.broadcast_to(np.asarray(diameter, float), (n,)) / (2.0 * t.bounding_radius)
        else:
            s = np.broadcast_to(np.asarray(1.0 if scale is None else scale, float), (n,))
        bad = np.flatnonzero(~(s > 0) | ~np.isfinite(s))
        if bad.size:
            raise ValueError(f"clump {bad[0]}: scale / diameter must be > 0")
        return s.astype(float).copy()

    def _ensure_clumps(self, extra: int, extra_members: int):
        need = self.n_clumps + extra
        need_m = (self.K.m if self.K is not None else 0) + extra_members
        if self.K is not None and need <= self.K.capacity and need_m <= self.K.member_capacity:
            return
        old = self.K
        cap = max(16, need) if old is None else max(need, int(old.capacity * 1.5))
        mcap = max(64, need_m) if old is None else max(need_m, int(old.member_capacity * 1.5))
        self.K = Clumps(self.dim, cap, mcap, self.dtype)
        if old is not None:
            self.K.from_numpy(old.to_numpy(), old.n, old.m)
            old.destroy()

    # views ------------------------------------------------------------------
    @property
    def n_clumps(self) -> int:
        return 0 if self.K is None else self.K.n

    def _clump_field(self, name):
        if self.K is None:
            width = {"x": self.dim, "v": self.dim,
                     "q": 1 if self.dim == 2 else 4}.get(name, self.adim)
            return np.zeros((0, width)) if name != "mass" else np.zeros(0)
        return getattr(self.K, name).to_numpy()[: self.K.n]

    def _set_clump_field(self, name, values):
        if self.K is None:
            raise ValueError("no clumps in this world (add_clumps)")
        full = getattr(self.K, name).to_numpy()
        n = self.K.n
        full[:n] = np.broadcast_to(np.asarray(values, float), full[:n].shape)
        getattr(self.K, name).from_numpy(full)

    @property
    def clump_positions(self) -> np.ndarray:
        """Centres of mass (n_clumps, dim)."""
        return self._clump_field("x")

    @clump_positions.setter
    def clump_positions(self, x):
        self._set_clump_field("x", x)
        self._sync_pebbles()

    @property
    def clump_velocities(self) -> np.ndarray:
        return self._clump_field("v")

    @clump_velocities.setter
    def clump_velocities(self, v):
        self._set_clump_field("v", v)
        self._sync_pebbles()

    @property
    def clump_orientations(self) -> np.ndarray:
        """2D: angles (n, 1); 3D: unit quaternions (w, x, y, z), body to world."""
        return self._clump_field("q")

    @clump_orientations.setter
    def clump_orientations(self, q):
        w = self.clump_angular_velocities
        self._set_clump_field("q", orientations_np(q, self.n_clumps, self.dim))
        self._set_clump_field("L", angular_momentum_np(self.clump_orientations,
                                                        self.clump_inertias, w))
        self._sync_pebbles()

    @property
    def clump_angular_velocities(self) -> np.ndarray:
        """World-frame angular velocities (2D: (n, 1))."""
        return self._clump_field("w")

    @clump_angular_velocities.setter
    def clump_angular_velocities(self, w):
        w = np.broadcast_to(np.asarray(w, float), (self.n_clumps, self.adim))
        self._set_clump_field("w", w)
        self._set_clump_field("L", angular_momentum_np(self.clump_orientations,
                                                        self.clump_inertias, w))
        self._sync_pebbles()

    @property
    def clump_angular_momenta(self) -> np.ndarray:
        """World-frame angular momenta about the centres of mass."""
        return self._clump_field("L")

    @property
    def clump_masses(self) -> np.ndarray:
        return self._clump_field("mass")

    @property
    def clump_inertias(self) -> np.ndarray:
        """Principal moments of inertia in the body frame (2D: the polar moment)."""
        return self._clump_field("inertia")

    @property
    def clump_flags(self) -> np.ndarray:
        return self._clump_field("flags").astype(np.int32)

    def clump_members(self, clump: int) -> np.ndarray:
        """Particle ids of the pebbles of a clump."""
        if not 0 <= clump < self.n_clumps:
            raise ValueError(f"clump {clump} does not exist ({self.n_clumps} clumps)")
        a = int(self.K.start[clump])
        return self.K.member.to_numpy()[a: a + int(self.K.count[clump])].astype(np.int64)

    @property
    def clump_of(self) -> np.ndarray:
        """Clump index of every particle (by particle id), -1 for a free particle."""
        return self._live(self.P.clump)

    def set_clump_flags(self, clumps, fixed=None, velocity_controlled=None, no_rotation=None):
        """Hold clumps fixed, prescribe their velocity, or hold their angular velocity."""
        fl = self.K.flags.to_numpy()
        sel = np.atleast_1d(np.asarray(clumps, np.int64))
        if np.any((sel < 0) | (sel >= self.n_clumps)):
            raise ValueError(f"set_clump_flags: clump ids must be in 0..{self.n_clumps - 1}")
        for flag, on in ((FIXED, fixed), (VELOCITY, velocity_controlled),
                         (NO_ROTATION, no_rotation)):
            if on is True:
                fl[sel] |= flag
            elif on is False:
                fl[sel] &= ~flag
        self.K.flags.from_numpy(fl)

    def _sync_pebbles(self):
        """Place every pebble from its clump's state (after a view was set)."""
        K = self.K
        st = K.to_numpy()
        each = np.repeat(np.arange(K.n), st["count"])
        order = _member_order(st)
        members, offsets = st["member"][order], st["offset"][order]
        xp, vp = pebble_states_np(st["x"][each], st["v"][each], st["w"][each], st["q"][each],
                                  offsets)
        slots = self.slots_of(members)
        for name, vals in (("x", xp), ("v", vp), ("w", st["w"][each]), ("q", st["q"][each])):
            full = getattr(self.P, name).to_numpy()
            full[slots] = vals
            getattr(self.P, name).from_numpy(full)
        self._dirty_list = True

    # time step, checkpoints ---------------------------------------------------
    def _clump_critical_timestep(self, tab) -> float:
        """Smallest critical step of the clumps (see :func:`critical_timestep_np`)."""
        if self.n_clumps == 0:
            return math.inf
        from .contact import max_normal_stiffness

        st = self.K.to_numpy()
        order = _member_order(st)
        slots = self.slots_of(st["member"][order])
        r = self.P.radius.to_numpy()[slots]
        mats = self.P.material.to_numpy()[slots]
        kn = np.empty(len(r))
        kmax = np.empty(len(r))
        for k in np.unique(mats):
            sel = mats == k
            kn_k, ks_k = max_normal_stiffness(tab[k][None], float(r[sel].max()))
            kn[sel] = kn_k
            kmax[sel] = max(kn_k, ks_k)
        dts = critical_timestep_np(st["mass"], st["inertia"], st["offset"][order], r, kn, kmax,
                                   st["count"])
        return float(dts.min())

    def _clump_state(self) -> dict:
        if self.K is None:
            return {}
        return {CLUMP_PREFIX + k: v for k, v in self.K.to_numpy().items()}

    def _load_clump_state(self, d: dict):
        keys = [k for k in d if k.startswith(CLUMP_PREFIX)]
        if not keys:
            if self.K is not None:
                self.K.n_clumps[None] = 0
                self.K.n_members[None] = 0
            return
        st = {k[len(CLUMP_PREFIX):]: np.asarray(d[k]) for k in keys}
        n, m = len(st["x"]), len(st["member"])
        if self.K is not None:
            self.K.n_clumps[None] = 0
            self.K.n_members[None] = 0
        self._ensure_clumps(n, m)
        self.K.from_numpy(st, n, m)
