"""Bonds between particles: the parallel bond (Potyondy & Cundall 2004, PFC's
``linearpbond``) and a contact bond (force only).

A bond joins two particles by id (``Particles.slot_of`` finds them after every
permutation) and acts in parallel with the contact law, which keeps acting
wherever the particles overlap and acts alone once the bond has broken.

Parallel bond: a cemented disk of radius
``R = lambda min(R1, R2)`` at the contact point, with (3D) ``A = pi R^2,
I = pi R^4 / 4, J = pi R^4 / 2`` and (2D, unit thickness) ``A = 2R, I = 2R^3 / 3``.
Its forces and moments grow incrementally from the relative motion:

    dFn = kn A dUn,  dFs = ks A dUs,  dMb = kn I dtheta_b,  dMt = ks J dtheta_t,

(``Fn`` > 0 in tension here, as in PFC5), the shear force and bending moment rotated
onto the current contact plane each step.  It breaks in tension when
``sigma = Fn/A + |Mb| R / I >= sigma_c``, else in shear when ``tau = |Fs|/A +
|Mt| R / J >= c - (Fn/A) tan(phi)`` (PFC5: the shear strength grows under
compression).  A contact bond is a point spring of stiffness kn, ks (N/m) that
carries force only and breaks when ``Fn >= normal_strength`` (tension) or
``|Fs| >= shear_strength``; unlike PFC's linearcbond it is a spring of its own beside
the contact law (which keeps its friction), not the contact law extended into tension.
The bond radius and section are fixed when the bond is installed.

Determinism: one loop computes each bond's force and moments into per-bond buffers;
the particle loop gathers them through a per-particle list of bonds (CSR over ids,
built on the host), so no float atomics touch particle state.
"""

import math

import numpy as np
import taichi as ti

from .contact.linear import onto_plane
from .vector import cross_rf, cross_wr

MODELS = {"parallel": 0, "contact": 1}
PARALLEL, CONTACT = 0, 1
INTACT, BROKEN_TENSION, BROKEN_SHEAR = 0, 1, 2
MODE_NAMES = {BROKEN_TENSION: "tension", BROKEN_SHEAR: "shear"}

# per-bond parameters: stiffness (parallel: per unit area, Pa/m; contact: N/m, with
# A = 1), bond radius and section, strengths (parallel: sigma_c, c, tan phi;
# contact: normal and shear strength in N)
K_N, K_S, B_R, B_A, B_I, B_J, S_1, S_2, S_3 = range(9)
NPRM = 9


def section(dim: int, radius: np.ndarray) -> tuple:
    """Area and second moments A, I, J of the bond cross-section (2D: unit thickness)."""
    if dim == 3:
        return math.pi * radius**2, 0.25 * math.pi * radius**4, 0.5 * math.pi * radius**4
    return 2.0 * radius, 2.0 / 3.0 * radius**3, np.zeros_like(radius)


def state_size(dim: int) -> int:
    """Bond state: Fn, Fs (dim), Mb (1 in 2D, 3 in 3D), Mt (3D)."""
    return 1 + dim + (1 if dim == 2 else 4)


def candidate_pairs(x: np.ndarray, r: np.ndarray, gap: float) -> tuple:
    """Pairs (a < b, row indices) whose surface gap is at most ``gap`` (cKDTree)."""
    from scipy.spatial import cKDTree

    if len(x) < 2:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    pairs = cKDTree(x).query_pairs(2.0 * float(r.max()) + max(gap, 0.0), output_type="ndarray")
    d = np.linalg.norm(x[pairs[:, 1]] - x[pairs[:, 0]], axis=1)
    keep = d - r[pairs[:, 0]] - r[pairs[:, 1]] <= gap
    return pairs[keep, 0].astype(np.int64), pairs[keep, 1].astype(np.int64)


def bond_parameters(dim: int, model: str, ri, rj, radius_multiplier=1.0, kn=None, ks=None,
                    tensile_strength=math.inf, cohesion=math.inf, friction_angle=0.0,
                    normal_strength=math.inf, shear_strength=math.inf) -> np.ndarray:
    """Per-bond parameter rows (``NPRM`` columns) for new bonds of one model."""
    if model not in MODELS:
        raise ValueError(f"bond model {model!r} is not one of {', '.join(MODELS)}")
    if kn is None or not kn > 0:
        raise ValueError(f"{model} bond: kn must be > 0, got {kn}")
    ks = kn if ks is None else ks
    if not ks > 0:
        raise ValueError(f"{model} bond: ks must be > 0, got {ks}")
    n = len(ri)
    prm = np.zeros((n, NPRM))
    prm[:, K_N], prm[:, K_S] = kn, ks
    if model == "parallel":
        if not radius_multiplier > 0:
            raise ValueError(f"parallel bond: radius_multiplier must be > 0, "
                             f"got {radius_multiplier}")
        for name, val in (("tensile_strength", tensile_strength), ("cohesion", cohesion)):
            if not val > 0:
                raise ValueError(f"parallel bond: {name} must be > 0, got {val}")
        if not 0.0 <= friction_angle < 90.0:
            raise ValueError(f"parallel bond: friction_angle must be in [0, 90) degrees, "
                             f"got {friction_angle}")
        rad = radius_multiplier * np.minimum(ri, rj)
        prm[:, B_R] = rad
        prm[:, B_A], prm[:, B_I], prm[:, B_J] = section(dim, rad)
        prm[:, S_1], prm[:, S_2] = tensile_strength, cohesion
        prm[:, S_3] = math.tan(math.radians(friction_angle))
    else:
        for name, val in (("normal_strength", normal_strength), ("shear_strength", shear_strength)):
            if not val > 0:
                raise ValueError(f"contact bond: {name} must be > 0, got {val}")
        prm[:, B_A] = 1.0          # kn, ks are already forces per unit displacement
        prm[:, S_1], prm[:, S_2] = normal_strength, shear_strength
    return prm


def csr_by_id(ij: np.ndarray, id_capacity: int) -> tuple:
    """Per-particle list of bonds: ``start[id] .. start[id + 1]`` index ``members``
    (bond indices in increasing order, so the gather sums in a fixed order)."""
    owners = ij.reshape(-1)
    bond = np.repeat(np.arange(len(ij)), 2)
    order = np.argsort(owners, kind="stable")
    counts = np.bincount(owners, minlength=id_capacity)
    start = np.zeros(id_capacity + 1, np.int64)
    np.cumsum(counts, out=start[1:])
    return start.astype(np.int32), bond[order].astype(np.int32)


def unpack_np(dim: int, st: np.ndarray) -> tuple:
    adim = 1 if dim == 2 else 3
    fn = st[:, 0]
    fs = st[:, 1:1 + dim]
    mb = st[:, 1 + dim:1 + dim + adim]
    mt = st[:, 1 + dim + adim] if dim == 3 else np.zeros(len(st))
    return fn, fs, mb, mt


def stresses_np(dim: int, model, prm, st) -> tuple:
    """Largest tensile and shear stress of each bond (parallel), or its normal and
    shear force (contact), as the breaking test compares them."""
    fn, fs, mb, mt = unpack_np(dim, st)
    fs_mag = np.linalg.norm(fs, axis=1)
    par = model == PARALLEL
    with np.errstate(divide="ignore", invalid="ignore"):
        sigma = fn / prm[:, B_A] + np.linalg.norm(mb, axis=1) * prm[:, B_R] / prm[:, B_I]
        tau = fs_mag / prm[:, B_A] + (np.abs(mt) * prm[:, B_R] / prm[:, B_J] if dim == 3 else 0.0)
    return np.where(par, sigma, fn), np.where(par, tau, fs_mag)


@ti.data_oriented
class Bonds:
    """Bond list: particle ids, model, parameters, state, breakage record, and the
    per-particle bond lists by id.  Rebuilt (host side) when bonds are added."""

    HOST_FIELDS = ("ij", "model", "state", "prm", "st", "t_break", "x_break")

    def __init__(self, dim: int, dtype, data: dict, id_capacity: int):
        self.dim, self.dtype = dim, dtype
        self.adim = 1 if dim == 2 else 3
        self.nst = state_size(dim)
        n = len(data["ij"])
        self.capacity = max(1, n)
        self.id_capacity = int(id_capacity)
        fb = ti.FieldsBuilder()
        self.ij = ti.Vector.field(2, ti.i32)
        self.model, self.state = ti.field(ti.i32), ti.field(ti.i32)
        self.prm = ti.Vector.field(NPRM, dtype)
        self.st = ti.Vector.field(self.nst, dtype)
        self.t_break = ti.field(ti.f64)
        self.x_break = ti.Vector.field(dim, dtype)
        # this step's force on the first particle and torques on both
        self.f = ti.Vector.field(dim, dtype)
        self.ti, self.tj = ti.Vector.field(self.adim, dtype), ti.Vector.field(self.adim, dtype)
        fb.dense(ti.i, self.capacity).place(self.ij, self.model, self.state, self.prm, self.st)
        fb.dense(ti.i, self.capacity).place(self.t_break, self.x_break)
        fb.dense(ti.i, self.capacity).place(self.f, self.ti, self.tj)
        self.start = ti.field(ti.i32)
        fb.dense(ti.i, self.id_capacity + 1).place(self.start)
        self.members = ti.field(ti.i32)
        fb.dense(ti.i, 2 * self.capacity).place(self.members)
        self.count = ti.field(ti.i32)
        fb.place(self.count)
        self._tree = fb.finalize()
        self.upload(data)

    def destroy(self):
        if self._tree is not None:
            self._tree.destroy()
            self._tree = None

    @staticmethod
    def empty(dim: int) -> dict:
        return {"ij": np.zeros((0, 2), np.int32), "model": np.zeros(0, np.int32),
                "state": np.zeros(0, np.int32), "prm": np.zeros((0, NPRM)),
                "st": np.zeros((0, state_size(dim))), "t_break": np.zeros(0),
                "x_break": np.zeros((0, dim))}

    def upload(self, data: dict):
        n = len(data["ij"])
        self.n = n
        for name in self.HOST_FIELDS:
            field = getattr(self, name)
            full = field.to_numpy()
            full[:n] = np.asarray(data[name]).reshape(full[:n].shape)
            field.from_numpy(full)
        start, members = csr_by_id(np.asarray(data["ij"], np.int64), self.id_capacity)
        self.start.from_numpy(start)
        full = np.zeros(2 * self.capacity, np.int32)
        full[:len(members)] = members
        self.members.from_numpy(full)
        self.f.fill(0.0)
        self.ti.fill(0.0)
        self.tj.fill(0.0)
        self.count[None] = n

    def to_numpy(self) -> dict:
        n = self.n
        return {name: getattr(self, name).to_numpy()[:n] for name in self.HOST_FIELDS}

    # ------------------------------------------------------------------ kernels
    @ti.func
    def unpack(self, st):
        fn = st[0]
        fs = ti.Vector([st[1 + k] for k in ti.static(range(self.dim))])
        mb = ti.Vector([st[1 + self.dim + k] for k in ti.static(range(self.adim))])
        mt = 0.0
        if ti.static(self.dim == 3):
            mt = st[1 + self.dim + self.adim]
        return fn, fs, mb, mt

    @ti.func
    def pack(self, fn, fs, mb, mt):
        parts = [fn] + [fs[k] for k in ti.static(range(self.dim))] \
            + [mb[k] for k in ti.static(range(self.adim))]
        if ti.static(self.dim == 3):
            return ti.Vector(parts + [mt])
        else:
            return ti.Vector(parts)

    @ti.func
    def contact_frame(self, p: ti.template(), b):
        """Slots of the two particles, the unit normal from the first to the second,
        and the lever arms to the contact point (midway in the gap or overlap)."""
        si = p.slot_of[self.ij[b][0]]
        sj = p.slot_of[self.ij[b][1]]
        d = p.x[sj] - p.x[si]
        dist = d.norm()
        n = d / dist
        delta = p.radius[si] + p.radius[sj] - dist
        return si, sj, n, p.radius[si] - 0.5 * delta, p.radius[sj] - 0.5 * delta

    @ti.func
    def increment(self, prm, model, st, n, vrel, wrel, dt):
        """New bond state from the relative velocity of the contact points and the
        relative angular velocity (w_j - w_i) over one step (Potyondy & Cundall 2004)."""
        fn, fs, mb, mt = self.unpack(st)
        vn = vrel.dot(n)
        fn += prm[K_N] * prm[B_A] * vn * dt
        fs = onto_plane(fs, n) + prm[K_S] * prm[B_A] * dt * (vrel - vn * n)
        if model == PARALLEL:
            if ti.static(self.dim == 3):
                wn = wrel.dot(n)
                mb = onto_plane(mb, n) + prm[K_N] * prm[B_I] * dt * (wrel - wn * n)
                mt += prm[K_S] * prm[B_J] * dt * wn
            else:
                mb += prm[K_N] * prm[B_I] * dt * wrel
        return fn, fs, mb, mt

    @ti.func
    def failure(self, prm, model, fn, fs, mb, mt):
        """INTACT, BROKEN_TENSION or BROKEN_SHEAR (tension tested first, as PFC5)."""
        mode = INTACT
        if model == PARALLEL:
            sigma = fn / prm[B_A] + mb.norm() * prm[B_R] / prm[B_I]
            tau = fs.norm() / prm[B_A]
            if ti.static(self.dim == 3):
                tau += ti.abs(mt) * prm[B_R] / prm[B_J]
            if sigma >= prm[S_1]:
                mode = BROKEN_TENSION
            elif tau >= prm[S_2] - fn / prm[B_A] * prm[S_3]:
                mode = BROKEN_SHEAR
        else:
            if fn >= prm[S_1]:
                mode = BROKEN_TENSION
            elif fs.norm() >= prm[S_2]:
                mode = BROKEN_SHEAR
        return mode

    @ti.func
    def spring_product(self, prm, model, a, b):
        """Sum over the bond's springs of (load a . load b) / (2 stiffness)."""
        fna, fsa, mba, mta = self.unpack(a)
        fnb, fsb, mbb, mtb = self.unpack(b)
        e = 0.5 * fna * fnb / (prm[K_N] * prm[B_A]) + 0.5 * fsa.dot(fsb) / (prm[K_S] * prm[B_A])
        if model == PARALLEL:
            e += 0.5 * mba.dot(mbb) / (prm[K_N] * prm[B_I])
            if ti.static(self.dim == 3):
                e += 0.5 * mta * mtb / (prm[K_S] * prm[B_J])
        return e

    @ti.func
    def strain_energy(self, b):
        return self.spring_product(self.prm[b], self.model[b], self.st[b], self.st[b])

    @ti.func
    def step_body(self, p: ti.template(), acc: ti.template(), k_break: ti.template(), clock, dt):
        """Every intact bond: new forces into the per-bond buffers, or breakage
        (recorded, its strain energy booked into ``acc[k_break]``)."""
        for b in range(self.count[None]):
            if self.state[b] == INTACT:
                si, sj, n, rci, rcj = self.contact_frame(p, b)
                vrel = (p.v[sj] + cross_wr(p.w[sj], -rcj * n)) \
                    - (p.v[si] + cross_wr(p.w[si], rci * n))
                prm = self.prm[b]
                model = self.model[b]
                old = self.st[b]
                fn, fs, mb, mt = self.increment(prm, model, old, n, vrel, p.w[sj] - p.w[si], dt)
                self.st[b] = self.pack(fn, fs, mb, mt)
                mode = self.failure(prm, model, fn, fs, mb, mt)
                if mode == INTACT:
                    F = fn * n + fs        # on the first particle: tension pulls it to the second
                    moment = mb
                    if ti.static(self.dim == 3):
                        moment += mt * n
                    self.f[b] = F
                    self.ti[b] = cross_rf(rci * n, F) + moment
                    self.tj[b] = cross_rf(rcj * n, F) - moment
                else:
                    self.state[b] = mode
                    self.t_break[b] = clock
                    self.x_break[b] = p.x[si] + rci * n
                    # the particles lost (k/2) u_old u_new to the spring, not k u_new^2 / 2:
                    # with the leapfrog, the work of F_m = k u_m over the steps m < k
                    # telescopes to that product (this step's force is not applied)
                    ti.atomic_add(acc[k_break], self.spring_product(prm, model, old, self.st[b]))

    @ti.func
    def gather(self, p: ti.template(), i):
        """Force and torque of the intact bonds on the particle in slot i, summed in
        bond order."""
        F = ti.Vector.zero(self.dtype, self.dim)
        T = ti.Vector.zero(self.dtype, self.adim)
        pid = p.pid[i]
        for k in range(self.start[pid], self.start[pid + 1]):
            b = self.members[k]
            if self.state[b] == INTACT:
                if self.ij[b][0] == pid:
                    F += self.f[b]
                    T += self.ti[b]
                else:
                    F -= self.f[b]
                    T += self.tj[b]
        return F, T
