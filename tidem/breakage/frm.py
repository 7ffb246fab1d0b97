"""Fragment replacement (seed 003 §2.2): crushable disks and spheres.

Every check (``check_every`` steps) each particle's average stress tensor is
computed from its contact forces (Bagi 1996, seed 003 eq. 4),

    sigma_ij = -(1 / V_p) sum_c f_i^c l_j^c      (compression positive),

with ``f`` the elastic force on the particle at contact c (particle-particle
and particle-wall contacts alike) and ``l`` the arm from its centre to the
contact point, symmetrised; its octahedral shear stress (eq. 3) is
``q = sqrt(s:s / 3)`` with s the deviator (in 2D the in-plane deviator: eq. 3
with sigma_3 the in-plane mean).  A particle breaks when q exceeds its strength,
drawn once by the Weibull law with size effect (eq. 5-6),

    sigma_f = [ln(1 / P_s)]^(1/m) (d / d0)^(-n_d / m) sigma0,   P_s uniform in (0, 1],

provided its diameter exceeds the smallest breakable size ``d_min``.

A broken particle of radius R is replaced by the Apollonian set
(:mod:`tidem.breakage.apollonian`: 14 balls in 3D, 6 disks in 2D) in a random
orientation, inside the parent.  Fragment 0 (a largest one) keeps the parent's
id; the others get new ids.  Every contact of the parent ends (its contact and
wall histories are zeroed).  Each fragment takes its share of the parent's mass
at once, ``m_i = M r_i^dim / sum r_j^dim`` (so the mass is the parent's to
round-off), the rigid-body velocity of the parent at its centre and the parent's
spin; the set's centre of mass is the parent's centre, so momentum is kept too.
The fragments then grow towards the size of their mass, ``r_i -> s r_i`` with
``sum (s r_i)^dim = R^dim``, in ``expand_stages`` equal radius steps (seed 003:
four) ``expand_interval`` steps apart, relax for ``relax_steps`` steps, and
fragments faster than ``clamp_speed`` have their velocity and spin set to zero
after each stage and after the relaxation (seed 003: "the angular and
translational velocity of particles whose velocities are too large will be set to
zero").  Only then may a fragment break in turn, with its own strength drawn for
its final size.

How far they grow (``growth``).  The tangent set already fills the parent's
sphere as far as spheres can without overlapping (53 % of its volume in 3D), so
grown to their mass they must overlap one another (the two largest by 0.22 R;
in the crushable triaxial ten and more times the sample's contact forces),
which bursts the set apart and pushes the assembly and its confining walls
outwards (measured in triaxial_frm_3d at 300 kPa: sigma3 to 3.6 times its
target, porosity 0.310 to 0.384, and a cascade of breakages).
``growth="free"`` (the default) lets each stage grow a fragment only into the
free space around it (half the gap to its nearest neighbour, particle or wall,
so two growing neighbours cannot meet), so a breakage never makes a new
overlap: the fragments keep filling the parent's volume, carry its whole mass
at once (mass and momentum are kept whatever they reach), and grow as their
neighbours make room.  A fragment that ends smaller than its mass's sphere
keeps the breaking force of the rock piece of that mass: its Bagi stress
(eq. 4) over its smaller volume is (r_mass / r)^(dim - 1) times that of the
rock piece under the same forces, so its strength is scaled by that factor.
``growth="full"`` grows every fragment to the size of its mass whatever it
overlaps (seed 003 read literally).  The tangent set leaves a fragment no free
space (each touches a sibling), so ``free`` grows none unless the set is pulled
apart; ``growth="capped"`` lets each stage grow a fragment into half the gap to its
nearest neighbour plus ``growth_overlap`` of its radius (an overlap of up to about
twice that with the nearest, which the relaxation between stages pushes apart),
never beyond the size of its mass: more stages (``expand_stages``) let it go further.

>>> frm = FragmentReplacement(world, WeibullStrength(m=2.65, sigma0=12e6, d0=0.028),
...                           d_min=0.008, check_every=50)
>>> frm.attach()              # checks during every world.run from now on
>>> world.run(steps=10000)
>>> frm.events_table()["q"], frm.generation, frm.strength
"""


import math
from dataclasses import dataclass

import numpy as np
import taichi as ti

from ..core.state import CLUMP_MEMBER, FIXED, INACTIVE, VELOCITY
from ..core.walls import wall_contact
from . import apollonian

GROWTH_MODES = ("free", "capped", "full")

__all__ = ["WeibullStrength", "ParticleStress", "FragmentReplacement", "octahedral_shear_stress",
           "crushing_force", "reserved_capacity"]


def reserved_capacity(n: int, reserve: float) -> int:
    """The particle capacity a fragment replacement reserves for ``n`` particles: a
    sample built with it from the start never grows its containers when the
    replacement attaches (growing them compiles every kernel again)."""
    return int(math.ceil(reserve * n))


# ---------------------------------------------------------------------- strength
@dataclass
class WeibullStrength:
    """Weibull strength with size effect (seed 003 eq. 5-6): modulus ``m``,
    characteristic strength ``sigma0`` [Pa] (37 % survive it) at diameter ``d0``
    [m], size exponent ``n_d`` (the characteristic strength goes as
    d^(-n_d / m); n_d = 3, a volume effect, after McDowell & Bolton 1998: seed 003
    Table 1 gives m = 2.65, sigma0 = 12 MPa, d0 = 28 mm but no n_d)."""

    m: float = 2.65
    sigma0: float = 12.0e6
    d0: float = 0.028
    n_d: float = 3.0

    def __post_init__(self):
        for name in ("m", "sigma0", "d0"):
            if not getattr(self, name) > 0:
                raise ValueError(f"weibull: {name} must be > 0, got {getattr(self, name)}")
        if not self.n_d >= 0:
            raise ValueError(f"weibull: n_d must be >= 0, got {self.n_d}")

    def characteristic(self, d) -> np.ndarray:
        """Strength that 37 % of particles of diameter d survive."""
        return self.sigma0 * (np.asarray(d, float) / self.d0) ** (-self.n_d / self.m)

    def from_survival(self, d, survival) -> np.ndarray:
        """Eq. 6: the strength of survival probability ``survival`` at diameter d."""
        return np.log(1.0 / np.asarray(survival, float)) ** (1.0 / self.m) * self.characteristic(d)

    def survival(self, sigma, d) -> np.ndarray:
        """P_s(d) = exp(-(d / d0)^n_d (sigma / sigma0)^m), the inverse of eq. 6."""
        return np.exp(-(np.asarray(sigma, float) / self.characteristic(d)) ** self.m)

    def draw(self, d, rng: np.random.Generator) -> np.ndarray:
        d = np.atleast_1d(np.asarray(d, float))
        return self.from_survival(d, 1.0 - rng.random(len(d)))   # P_s in (0, 1]


def octahedral_shear_stress(sigma: np.ndarray) -> np.ndarray:
    """Eq. 3 from stress tensors (..., dim, dim): sqrt(s:s / 3), s the deviator."""
    sig = 0.5 * (sigma + np.swapaxes(sigma, -1, -2))
    dim = sig.shape[-1]
    dev = sig - np.trace(sig, axis1=-2, axis2=-1)[..., None, None] / dim * np.eye(dim)
    return np.sqrt(np.einsum("...ab,...ab->...", dev, dev) / 3.0)


def crushing_force(q: float, radius: float, dim: int = 3) -> float:
    """Diametral force F that gives q in a sphere (disk) squeezed between two plates:
    sigma_axial = 2 F r / V, q = sqrt(2) / 3 sigma_axial (3D) or sigma / sqrt(6) (2D)."""
    vol = 4.0 / 3.0 * math.pi * radius ** 3 if dim == 3 else math.pi * radius ** 2
    factor = math.sqrt(2.0) / 3.0 if dim == 3 else 1.0 / math.sqrt(6.0)
    return q / factor * vol / (2.0 * radius)


# ---------------------------------------------------------------------- particle stress
@ti.data_oriented
class ParticleStress:
    """Each particle's average stress and octahedral shear stress (eq. 3-4), on request.

    One kernel: every listed pair in contact adds ``f (x) l`` to its owner and
    keeps the partner's term in a per-pair buffer; the partner gathers those
    through a reverse index (counting sort, each particle's entries in pair order),
    so the sums are deterministic on the CPU and need no float atomics on a GPU.
    Wall contacts add theirs from the particle's wall-contact slots.  Elastic
    forces only (dashpots left out, as ``World.contact_forces``)."""

    def __init__(self, world):
        self.world = world
        self._key = None
        self._tree = None
        self._strength_host = None

    def destroy(self):
        if self._tree is not None:
            self._tree.destroy()
            self._tree = None
        self._key = None

    def _ensure(self):
        w = self.world
        w._prepare()
        key = (id(w.P), id(w.N), id(w.W), id(w.law), w.P.capacity, w.N.slots)
        if key == self._key:
            return
        self.destroy()
        cap, slots, dim, dt = w.P.capacity, w.N.slots, w.dim, w.dtype
        fb = ti.FieldsBuilder()
        self.sig = ti.Matrix.field(dim, dim, dt)                  # by slot
        self.q, self.strength = ti.field(dt), ti.field(dt)       # by id
        fb.dense(ti.i, cap).place(self.sig)
        fb.dense(ti.i, cap).place(self.q, self.strength)
        self.pf, self.parm = ti.Vector.field(dim, dt), ti.Vector.field(dim, dt)
        self.pj = ti.field(ti.i32)
        fb.dense(ti.ij, (cap, slots)).place(self.pf, self.parm, self.pj)
        self.rcnt, self.rstart, self.rfill = (ti.field(ti.i32) for _ in range(3))
        fb.dense(ti.i, cap + 1).place(self.rcnt, self.rstart, self.rfill)
        self.rev = ti.field(ti.i32)
        fb.dense(ti.i, cap * slots).place(self.rev)
        self.over = ti.field(ti.i32)
        fb.place(self.over)
        self._tree = fb.finalize()
        self.strength.fill(math.inf)
        if self._strength_host is not None:
            self.set_strengths(self._strength_host)
        self._build_kernels()
        self._key = key

    def set_strengths(self, strength: np.ndarray):
        """Strength of each particle, by id (inf: never breaks)."""
        self._strength_host = np.asarray(strength, float)
        if self._tree is None:
            return
        if self.strength.shape[0] != self.world.P.capacity:   # the world grew: new fields
            self.destroy()                                      # at the next compute
            return
        full = np.full(self.world.P.capacity, math.inf)
        full[: len(strength)] = strength
        self.strength.from_numpy(full)

    def _build_kernels(self):
        w = self.world
        P, N, W, law = w.P, w.N, w.W, w.law
        dim, dtype, slots = w.dim, w.dtype, N.slots
        sig, pf, parm, pj = self.sig, self.pf, self.parm, self.pj
        rcnt, rstart, rfill, rev = self.rcnt, self.rstart, self.rfill, self.rev
        qf, strength, over = self.q, self.strength, self.over
        periodic = w.any_periodic
        cell = w.C
        vol_factor = 4.0 / 3.0 * math.pi if dim == 3 else math.pi
        skip = INACTIVE | FIXED | VELOCITY | CLUMP_MEMBER

        @ti.func
        def owner_side(i, b):
            """Pairs listed by i (keeping each partner's term) and i's wall contacts."""
            acc = ti.Matrix.zero(dtype, dim, dim)
            xi = P.x[i]
            ri = P.radius[i]
            mi = P.material[i]
            for s in range(ti.min(N.cnt[b, i], slots)):
                j = N.nbr[b, i, s]
                dx = P.x[j] - xi
                if ti.static(periodic):
                    shift, dv = cell.image(N.img[b, i, s])
                    dx += shift
                rj = P.radius[j]
                rs = ri + rj
                d2 = dx.dot(dx)
                pj[i, s] = -1
                if d2 < rs * rs:
                    dist = ti.sqrt(d2)
                    nrm = dx / dist
                    delta = rs - dist
                    kn, ks = law.stiffness(law.table[mi, P.material[j]], ri, rj)
                    F = -kn * delta * nrm + law.shear(N.hist[b, i, s])   # on i
                    acc += F.outer_product((ri - 0.5 * delta) * nrm)
                    # on j: -F at the arm -(rj - delta/2) n, the same product sign
                    pf[i, s] = F
                    parm[i, s] = (rj - 0.5 * delta) * nrm
                    pj[i, s] = j
                    ti.atomic_add(rcnt[j], 1)
            for ws in ti.static(range(P.wall_slots)):
                k = P.wall_id[i, ws]
                if k >= 0:
                    delta, nw, vw = wall_contact(W, k, xi, ri)
                    if delta > 0.0:
                        kn, ks = law.stiffness(law.table[mi, W.material[k]], ri, 0.0)
                        F = -kn * delta * nw + law.shear(P.wall_hist[i, ws])
                        acc += F.outer_product((ri - delta) * nw)
            sig[i] = acc

        @ti.func
        def gather(j):
            """j's terms as a partner, in pair order (sorted: deterministic sums)."""
            a = rstart[j]
            e = rstart[j + 1]
            for k in range(a + 1, e):
                key = rev[k]
                m = k - 1
                while m >= a and rev[m] > key:
                    rev[m + 1] = rev[m]
                    m -= 1
                rev[m + 1] = key
            acc = sig[j]
            for k in range(a, e):
                code = rev[k]
                i = code // slots
                s = code % slots
                acc += pf[i, s].outer_product(parm[i, s])
            r = P.radius[j]
            sym = -0.5 * (acc + acc.transpose()) / (vol_factor * r ** dim)
            sig[j] = sym
            tr = 0.0
            for d in ti.static(range(dim)):
                tr += sym[d, d]
            dev = sym - (tr / dim) * ti.Matrix.identity(dtype, dim)
            ss = 0.0
            for a_, b_ in ti.static(ti.ndrange(dim, dim)):
                ss += dev[a_, b_] * dev[a_, b_]
            return ti.sqrt(ss / 3.0)

        @ti.kernel
        def compute() -> ti.i32:
            b = N.cur[None]
            n = P.count[None]
            over[None] = 0
            for i in range(n + 1):
                rcnt[i] = 0
                rfill[i] = 0
            for i in range(n):
                owner_side(i, b)
            total = 0
            ti.loop_config(serialize=True)
            for j in range(n):
                rstart[j] = total
                total += rcnt[j]
            rstart[n] = total
            for i in range(n):
                for s in range(ti.min(N.cnt[b, i], slots)):
                    j = pj[i, s]
                    if j >= 0:
                        rev[rstart[j] + ti.atomic_add(rfill[j], 1)] = i * slots + s
            for j in range(n):
                q = gather(j)
                pid = P.pid[j]
                qf[pid] = q
                if P.flags[j] & skip == 0 and q > strength[pid]:
                    ti.atomic_add(over[None], 1)
            return over[None]

        self._compute = compute

    # ------------------------------------------------------------------ host side
    def compute(self) -> int:
        """Stresses now; returns how many breakable particles exceed their strength."""
        self._ensure()
        return int(self._compute())

    def octahedral(self) -> np.ndarray:
        """q of every particle at the last :meth:`compute`, by id."""
        return self.q.to_numpy()[: self.world.n]

    def tensors(self) -> np.ndarray:
        """Stress tensor of every particle at the last :meth:`compute`, by id."""
        w = self.world
        out = np.empty((w.n, w.dim, w.dim))
        out[w._pid()] = self.sig.to_numpy()[: w.n]
        return out


# ---------------------------------------------------------------------- replacement
@dataclass
class _Growth:
    """Fragments of one batch of replacements, growing to their size."""

    ids: np.ndarray
    r0: np.ndarray
    r1: np.ndarray       # the radii of the fragments' masses
    stage: int
    due: int
    speed_limit: float
    relaxing: bool = False


class FragmentReplacement:
    """Crushable particles in any World (seed 003 §2.2); see the module's doc.

    ``strength``: a :class:`WeibullStrength` (or its keywords as a dict).
    ``d_min``: smallest breakable diameter [m] (seed 003: 8 mm).
    ``check_every``: steps between stress checks.  ``expand_stages``,
    ``expand_interval``, ``relax_steps``: the growth of the fragments.
    ``clamp_speed`` [m/s]: fragments faster than this are stopped after each
    growth stage; None = twice the largest of the parents' speeds and the rms
    speed of all particles at the break.  ``materials``: names or ids of the
    crushable materials (None: all).  ``seed``: the random generator of the
    strengths and orientations (reproducible runs).  ``reserve``: capacity to
    make room for at :meth:`attach`, as a multiple of the particle count (more
    is added by doubling when needed; each growth compiles the kernels again).
    ``central``: 2D, add the small central gap disk to the set.  ``growth``:
    "free" (fragments grow into the free space only), "capped" (into it plus
    ``growth_overlap`` of their radius per stage) or "full" (to the size of
    their mass whatever they overlap); see the module's doc.  ``stress``: the
    :class:`ParticleStress` of another fragment replacement of the same World to
    use (its fields and kernels; default: one of its own).
    """

    def __init__(self, world, strength: WeibullStrength | dict | None = None, d_min: float = 0.0,
                 check_every: int = 50, expand_stages: int = 4, expand_interval: int = 20,
                 relax_steps: int = 100, clamp_speed: float | None = None, materials=None,
                 seed: int = 0, reserve: float = 2.0, central: bool = False,
                 growth: str = "free", growth_overlap: float = 0.02, stress=None):
        if isinstance(strength, dict):
            strength = WeibullStrength(**strength)
        self.strength_law = strength or WeibullStrength()
        for name, val, low in (("check_every", check_every, 1), ("expand_stages", expand_stages, 1),
                               ("expand_interval", expand_interval, 1),
                               ("relax_steps", relax_steps, 0)):
            if not (isinstance(val, (int, np.integer)) and val >= low):
                raise ValueError(f"breakage: {name} must be a whole number >= {low}, got {val}")
        if not d_min >= 0:
            raise ValueError(f"breakage: d_min must be >= 0, got {d_min}")
        if clamp_speed is not None and not clamp_speed > 0:
            raise ValueError(f"breakage: clamp_speed must be > 0, got {clamp_speed}")
        if not reserve >= 1:
            raise ValueError(f"breakage: reserve must be >= 1, got {reserve}")
        if growth not in GROWTH_MODES:
            raise ValueError(f"breakage: growth {growth!r} is not one of {', '.join(GROWTH_MODES)}")
        if not growth_overlap >= 0:
            raise ValueError(f"breakage: growth_overlap must be >= 0, got {growth_overlap}")
        self.growth_mode = growth
        self.growth_overlap = float(growth_overlap)
        self.world = world
        self.d_min = float(d_min)
        self.check_every = int(check_every)
        self.expand_stages = int(expand_stages)
        self.expand_interval = int(expand_interval)
        self.relax_steps = int(relax_steps)
        self.clamp_speed = clamp_speed
        self.materials = materials
        self.seed = seed
        self.rng = np.random.default_rng(seed)
        self.reserve_factor = float(reserve)
        self.unit_centres, self.unit_radii = apollonian.fragment_set(world.dim, central)
        self.growth = apollonian.expansion_factor(self.unit_radii, world.dim)
        self.stress = stress if stress is not None else ParticleStress(world)
        self.events: list[dict] = []
        self.strength = np.zeros(0)       # each particle's drawn strength, by id
        self.generation = np.zeros(0, np.int32)
        self.parent = np.zeros(0, np.int64)   # the particle each fragment came from (-1: none)
        self._growing: list[_Growth] = []
        self._handle = None
        self._next_check = None
        self._crushable_mats = None
        self.checks = 0

    # ------------------------------------------------------------------ set-up
    def attach(self):
        """Draw the strengths of the particles there now and check during every
        ``world.run`` from now on (a World callback)."""
        w = self.world
        if self._handle is not None:
            return self
        if w.n == 0:
            raise ValueError("breakage: add the particles before attaching the fragment replacement")
        self._crushable_mats = self._material_ids()
        self._extend(w.n - len(self.strength), generation=0, parents=-1)
        w.reserve(reserved_capacity(w.n, self.reserve_factor))
        self._upload_strengths()
        self._next_check = w.step_count + self.check_every
        self._handle = w.add_callback(self._tick, every=self.check_every)
        w.frm = self
        return self

    def detach(self):
        """Stop checking (fragments still growing keep their current size)."""
        if self._handle is not None:
            self.world.remove_callback(self._handle)
            self._handle = None
        if getattr(self.world, "frm", None) is self:
            self.world.frm = None

    def reset(self):
        """Forget the events, generations and strengths (a new test on a restored
        sample); the next :meth:`attach` draws the strengths afresh, from the random
        generator restarted at ``seed``: a test's strengths and fragment orientations
        are the same whichever tests ran on the sample before it (each confining
        pressure of a lab case is then its own, reproducible alone)."""
        self.detach()
        self.rng = np.random.default_rng(self.seed)
        self.events = []
        self.strength = np.zeros(0)
        self.generation = np.zeros(0, np.int32)
        self.parent = np.zeros(0, np.int64)
        self._growing = []
        self.checks = 0

    def destroy(self):
        self.detach()
        self.stress.destroy()

    def _material_ids(self):
        if self.materials is None:
            return None
        names = [self.materials] if isinstance(self.materials, (str, int)) else self.materials
        return np.array([self.world.material_id(m) for m in names], int)

    def _extend(self, count: int, generation, parents, diameters=None):
        """Per-id arrays for ``count`` new particles, their strengths drawn for
        ``diameters`` (default: their diameters now)."""
        if count <= 0:
            return
        start = len(self.strength)
        ids = np.arange(start, start + count)
        self.generation = np.append(self.generation, np.broadcast_to(generation, count)).astype(np.int32)
        self.parent = np.append(self.parent, np.broadcast_to(parents, count)).astype(np.int64)
        d = 2.0 * self.world.radii[ids] if diameters is None else diameters
        self.strength = np.append(self.strength, self._draw(d, ids))

    def _draw(self, d, ids) -> np.ndarray:
        """Strengths of particles of diameters d (inf where they cannot break)."""
        s = self.strength_law.draw(d, self.rng)
        breakable = d > self.d_min
        if self._crushable_mats is not None:
            breakable &= np.isin(self.world.materials_of[ids], self._crushable_mats)
        return np.where(breakable, s, math.inf)

    def _upload_strengths(self):
        """The strengths the kernel compares with: inf for growing fragments."""
        s = self.strength.copy()
        for g in self._growing:
            s[g.ids] = math.inf
        self.stress.set_strengths(s)

    # ------------------------------------------------------------------ the callback
    def _tick(self, world):
        now = world.step_count
        for g in [g for g in self._growing if g.due <= now]:
            self._grow(g)
        if now >= self._next_check:
            self.check()
            self._next_check = now + self.check_every
        due = [g.due for g in self._growing] + [self._next_check]
        self._handle.every = max(1, min(due) - now)

    def check(self) -> list[dict]:
        """Compute the particle stresses and replace every particle whose q exceeds
        its strength; returns the new events (also in :attr:`events`)."""
        self.checks += 1
        if self.stress.compute() == 0:
            return []
        q = self.stress.octahedral()
        flags = self.world.flags
        cand = np.flatnonzero((q > self.stress._strength_host[: len(q)])
                              & (flags & (INACTIVE | FIXED | VELOCITY | CLUMP_MEMBER) == 0))
        return self.break_particles(cand, q=q[cand])

    def break_particles(self, ids, q=None) -> list[dict]:
        """Replace particles ``ids`` by their fragments now (whatever their stress)."""
        w = self.world
        ids = np.unique(np.asarray(ids, np.int64))
        if ids.size == 0:
            return []
        k = len(self.unit_radii)
        q = np.full(len(ids), math.nan) if q is None else np.asarray(q, float)
        need = w.n + len(ids) * (k - 1)
        if need > w.capacity:    # grow while the list is valid: no contact is lost
            w.reserve(max(need, 2 * w.capacity))
        w.end_contacts(ids)
        strength_before = self.strength[ids].copy()
        x, v, omega = w.positions[ids], w.velocities[ids], w.angular_velocities[ids]
        r, m = w.radii[ids], w.masses[ids]
        mats, groups = w.materials_of[ids], w._live(w.P.group)[ids]
        dim = w.dim
        weights = self.unit_radii ** dim / np.sum(self.unit_radii ** dim)
        shape = 0.4 if dim == 3 else 0.5
        frag = {key: [] for key in ("x", "r0", "r1", "m", "I", "v", "w")}
        for p in range(len(ids)):
            rot = apollonian.random_rotation(self.rng, dim)
            xc, rc = apollonian.place(x[p], r[p], rot, self.unit_centres, self.unit_radii)
            mass = m[p] * weights
            r1 = self.growth * rc
            arm = xc - x[p]
            if dim == 3:
                vel = v[p] + np.cross(omega[p], arm)
            else:
                vel = v[p] + omega[p][0] * np.stack([-arm[:, 1], arm[:, 0]], axis=1)
            for key, val in (("x", xc), ("r0", rc), ("r1", r1), ("m", mass),
                             ("I", shape * mass * r1 ** 2), ("v", vel),
                             ("w", np.broadcast_to(omega[p], (k, w.adim)))):
                frag[key].append(val)
        F = {key: np.stack(val) for key, val in frag.items()}   # (parents, k, ...)
        w.set_particles(ids, positions=F["x"][:, 0], velocities=F["v"][:, 0],
                        angular_velocities=F["w"][:, 0], radii=F["r0"][:, 0],
                        masses=F["m"][:, 0], inertias=F["I"][:, 0])
        rest = lambda key: F[key][:, 1:].reshape((-1,) + F[key].shape[2:])   # noqa: E731
        new = w.add_particles(rest("x"), rest("r0"), material=np.repeat(mats, k - 1),
                              velocities=rest("v"), group=np.repeat(groups, k - 1),
                              masses=rest("m"), inertias=rest("I"),
                              angular_velocities=rest("w"))
        # the fragments' own strengths, for their final sizes
        gen = self.generation[ids]
        self.generation[ids] = gen + 1
        self.parent[ids] = ids
        self.strength[ids] = self._draw(2.0 * F["r1"][:, 0], ids)
        self._extend(len(new), generation=np.repeat(gen + 1, k - 1), parents=np.repeat(ids, k - 1),
                     diameters=2.0 * F["r1"][:, 1:].ravel())
        frag_ids = np.concatenate([ids[:, None], new.reshape(len(ids), k - 1)], axis=1)
        events = []
        for p, pid in enumerate(ids):
            events.append({"time": w.time, "step": w.step_count, "parent": int(pid),
                           "radius": float(r[p]), "diameter": 2.0 * float(r[p]),
                           "mass": float(m[p]),
                           "q": float(q[p]), "strength": float(strength_before[p]),
                           "position": x[p].tolist(), "generation": int(gen[p]),
                           "fragments": frag_ids[p].tolist()})
        self.events.extend(events)
        limit = self.clamp_speed
        if limit is None:
            rms = float(np.sqrt(np.mean(np.sum(w.velocities ** 2, axis=1))))
            limit = 2.0 * max(rms, float(np.max(np.linalg.norm(v, axis=1))), 1e-12)
        self._growing.append(_Growth(frag_ids.ravel(), F["r0"].ravel(), F["r1"].ravel(), 0,
                                     w.step_count + self.expand_interval, limit))
        self._upload_strengths()
        return events

    def _grow(self, g: _Growth):
        """The next stage of a batch's growth, or the end of its relaxation."""
        w = self.world
        self._clamp(g)
        if g.relaxing:
            self._growing.remove(g)
            self._upload_strengths()
            return
        g.stage += 1
        target = g.r0 + (g.r1 - g.r0) * g.stage / self.expand_stages
        if self.growth_mode in ("free", "capped"):
            now = w.radii[g.ids]
            room = 0.5 * self._gaps(g.ids)
            if self.growth_mode == "capped":     # up to this overlap with the nearest, per stage
                room = room + self.growth_overlap * now
            target = np.maximum(now, np.minimum(target, now + np.maximum(room, 0.0)))
        w.set_radii(target, ids=g.ids, keep_mass=True)
        if g.stage == self.expand_stages:
            g.relaxing = True
            g.due = w.step_count + max(1, self.relax_steps)
            # the breaking force of the rock piece of the fragment's mass (module doc)
            self.strength[g.ids] *= (g.r1 / target) ** (w.dim - 1)
        else:
            g.due = w.step_count + self.expand_interval

    def _gaps(self, ids) -> np.ndarray:
        """Surface gap from each particle ``ids`` to its nearest neighbour, particle
        or wall, now (negative: an overlap).  Brute force over the active particles
        in blocks (a batch of fragments is small); no periodic images."""
        from ..core.walls import wall_contact_np

        w = self.world
        x, r = w.positions, w.radii
        others = np.flatnonzero(w.active)
        xi, ri = x[ids], r[ids]
        gap = np.full(len(ids), np.inf)
        block = max(1, 2_000_000 // max(1, len(others)))
        for a in range(0, len(ids), block):
            d = np.linalg.norm(x[others][None, :, :] - xi[a:a + block, None, :], axis=2)
            g = d - ri[a:a + block, None] - r[others][None, :]
            g[others[None, :] == np.asarray(ids[a:a + block])[:, None]] = np.inf   # itself
            gap[a:a + block] = g.min(axis=1)
        for k, spec in enumerate(w.wall_specs):
            now = dict(spec, point=w.W.p[k].to_numpy(), radius=float(w.W.radius[k]))
            delta, _, _ = wall_contact_np(now, xi, ri)
            near = delta < ri           # a plane's far side is no contact
            gap[near] = np.minimum(gap[near], -delta[near])
        return gap

    def _clamp(self, g: _Growth):
        """Stop the fragments of ``g`` that move faster than its speed limit."""
        w = self.world
        v = w.velocities[g.ids]
        fast = np.linalg.norm(v, axis=1) > g.speed_limit
        if np.any(fast):
            ids = g.ids[fast]
            w.set_particles(ids, velocities=np.zeros(w.dim), angular_velocities=np.zeros(w.adim))

    # ------------------------------------------------------------------ results
    @property
    def growing(self) -> bool:
        """Some fragments are still growing or relaxing."""
        return bool(self._growing)

    def settle(self, max_steps: int = 100_000):
        """Run the world until every fragment has its final size and has relaxed."""
        start = self.world.step_count
        while self._growing and self.world.step_count - start < max_steps:
            self.world.run(steps=max(1, min(g.due for g in self._growing) - self.world.step_count))
        return self

    def events_table(self) -> dict:
        """The event log as arrays: time, step, parent, radius, diameter, q,
        strength, position, generation."""
        keys = ("time", "step", "parent", "radius", "diameter", "mass", "q", "strength",
                "generation")
        out = {key: np.array([e[key] for e in self.events]) for key in keys}
        out["position"] = np.array([e["position"] for e in self.events]).reshape(-1, self.world.dim)
        return out

    def broken(self) -> np.ndarray:
        """1 for every particle that is a fragment, 0 for an original one, by id."""
        return (self.generation > 0).astype(np.int32)

    def equivalent_radii(self) -> np.ndarray:
        """Each particle's radius at its material's density (a growing fragment's
        final size), by id: the size a sieve sees."""
        w = self.world
        rho = np.array([m["density"] for m in w.materials])[w.materials_of]
        if w.dim == 3:
            return (w.masses / (rho * 4.0 / 3.0 * math.pi)) ** (1.0 / 3.0)
        return np.sqrt(w.masses / (rho * math.pi))

    def indices(self, radii0, masses0, sieves=None) -> dict:
        """Breakage indices now against the gradation ``radii0``, ``masses0`` (the
        sample when breakage began): Marsal's B_m (seed 003 eq. 11) and B_g,
        Hardin's B_r (cut-off: the smallest size of ``radii0`` / 10) and Einav's
        B_r* (tidem.breakage.metrics); removed particles left out."""
        from . import metrics

        w = self.world
        on = w.active
        r, m = self.equivalent_radii()[on], w.masses[on]
        s = metrics.sieve_sizes(radii0) if sieves is None else sieves
        d_cut = 0.2 * float(np.min(radii0))
        return {"B_m": metrics.marsal_breakage(radii0, r, s, masses0, m, w.dim),
                "B_g": metrics.marsal_bg(radii0, r, s, masses0, m, w.dim),
                "B_r": metrics.hardin_breakage(radii0, r, d_cut, masses0, m, w.dim),
                "B_r_einav": metrics.einav_breakage(radii0, r, d_cut, masses0=masses0, masses=m,
                                                    dim=w.dim)}

    def summary(self) -> dict:
        from .metrics import breakage_counts

        w = self.world
        frag = w.active & (self.generation[: w.n] > 0)
        # how far the fragments grew: their volume over that of their masses' spheres
        # (1 with growth "full"; with "free" what room their neighbours gave them)
        filled = (float(np.sum(w.radii[frag] ** w.dim) / np.sum(self.equivalent_radii()[frag] ** w.dim))
                  if np.any(frag) else math.nan)
        return {"events": len(self.events), "checks": self.checks,
                "n_particles": w.n, "fragment_volume_filled": filled, **breakage_counts(self.events)}
