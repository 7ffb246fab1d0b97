"""Binary impacts against the linear spring-dashpot closed forms (checks 1-3, and
the second-order time convergence of check 4).

One world per dimension holds every experiment, far apart so that none touches
another: particle pairs in the middle of a box, single particles next to four of
its walls, particle pairs of stiffer materials for the time-step study, and a free
cluster for momentum conservation.  No gravity.  Phase 1 steps them all and records
every step; phase 2 holds them fixed and books single damped collisions (dissipation
bookkeeping); phase 3 adds a particle overlapping a wall (strain energy at set-up).

Closed forms (linear spring-dashpot, e.g. Schwager & Poeschel 2007, Granular
Matter 9:465; seed 000 eq. 1 for Fn = kn Un): with m* = mi mj / (mi + mj)
(wall: m* = m), w0 = sqrt(kn / m*), c = 2 zeta sqrt(m* kn),

    contact duration  tc = pi / sqrt(kn/m* - (c / 2m*)^2) = pi / (w0 sqrt(1 - zeta^2))
    restitution       e  = exp(-zeta pi / sqrt(1 - zeta^2))

Coulomb sliding (Cundall & Strack 1979, seed 000 eq. 2 with the slip cap
|Fs| <= mu Fn): while the contact slides throughout, the tangential impulse is mu
times the normal impulse, so the tangential velocity changes by mu (1 + e) vn.
The moment of the tangential impulse J about the centre spins the particle:
I dw = r n x J.  Sticking tangential spring (mu -> infinity; Maw, Barber &
Fawcett 1976; Schaefer, Dippel & Wolf 1996 eq. 20): the contact-point tangential
velocity is a harmonic oscillator of frequency wt = sqrt(ks (1/m + r^2/I)) during
the contact, so it leaves at vt cos(wt tc).
"""
import math

import numpy as np
import pytest

from physics_helpers import (RADIUS, cross2, inertia_factor, mass_of, rel, report, spin_velocity,
                             vec)

TAU = 1.0e-4          # s, sqrt(m / k0) of the base material
DT_FRACTION = 0.005   # dt = 0.005 sqrt(m / k0): 0.005 sqrt(m*/k) at a wall, 0.0071 for a pair
V = 0.1               # m/s, normal approach speed of every particle
L = 0.5               # m, box side
E_DAMPED = 0.5        # restitution of the damped material
MU_SLIDE = 0.1
MU_STICK = 100.0      # "infinite" friction: the contact never slips
CONV_STEPS = (31, 63, 127)   # contact durations of the convergence pairs, in steps (+ 1/2)
CONV_PHASES = 16             # entry phases averaged at each level
BOOK_W0DT = (0.1, 0.05)      # w0 dt of the dissipation-bookkeeping collisions


def zeta_of(e: float) -> float:
    """Damping ratio of restitution e: inverse of e = exp(-zeta pi / sqrt(1 - zeta^2))."""
    le = math.log(e)
    return -le / math.sqrt(le * le + math.pi**2)


def duration(zeta: float, k: float, m_eff: float) -> float:
    """tc = pi / sqrt(k/m* - (c/2m*)^2), c = 2 zeta sqrt(m* k)."""
    c = 2.0 * zeta * math.sqrt(m_eff * k)
    return math.pi / math.sqrt(k / m_eff - (c / (2.0 * m_eff)) ** 2)


def crossings(t: np.ndarray, overlap: np.ndarray) -> tuple[float, float]:
    """Times the overlap turns positive and back, interpolated linearly between steps."""
    pos = np.flatnonzero(overlap > 0)
    assert pos.size, "the particles never touched"
    a, b = pos[0], pos[-1]
    assert np.all(overlap[a:b + 1] > 0), "the contact opened and closed more than once"
    assert b + 1 < len(t), "the contact had not ended by the end of the run"

    def cross(i, j):
        return t[i] + (t[j] - t[i]) * (0.0 - overlap[i]) / (overlap[j] - overlap[i])

    return cross(a - 1, a), cross(b, b + 1)


class Bench:
    """The impact world of one dimension and its per-step record."""

    def __init__(self, dim: int):
        import tidem

        self.dim = dim
        self.m = mass_of(dim)
        self.k0 = self.m / TAU**2
        self.dt = DT_FRACTION * TAU
        centre = 0.5 * L
        w = tidem.World(dim=dim, domain=(np.zeros(dim), np.full(dim, L)), gravity=np.zeros(dim),
                        dt=self.dt, capacity=256)
        self.w = w
        k0 = self.k0
        w.add_material("elastic", density=2500.0, kn=k0, friction=0.0, damping_ratio=0.0)
        w.add_material("damped", density=2500.0, kn=k0, friction=0.0, restitution=E_DAMPED)
        w.add_material("slide", density=2500.0, kn=k0, friction=MU_SLIDE, restitution=E_DAMPED)
        w.add_material("stick", density=2500.0, kn=k0, friction=MU_STICK, damping_ratio=0.0)
        # convergence pairs: w0 dt = 2 sin(pi / (2 N + 1)) makes the discrete contact last
        # N + 1/2 steps exactly (leapfrog frequency (2/dt) asin(w0 dt / 2)), so the error
        # pattern over entry phases is the same at every level and only its size scales
        self.conv_k = {}
        for n in CONV_STEPS:
            wdt = 2.0 * math.sin(math.pi / (2 * n + 1))
            self.conv_k[n] = 0.5 * self.m * (wdt / self.dt) ** 2      # k = m* w0^2, m* = m / 2
            w.add_material(f"conv{n}", density=2500.0, kn=self.conv_k[n], friction=0.0,
                           damping_ratio=0.0)
        # walls: x = 0 elastic, y = 0 damped, x = L sliding, y = L sticking
        self.walls = {}
        for name, point, normal, mat in (
                ("elastic", vec(dim, 0, 0, 0), vec(dim, 1, 0, 0), "elastic"),
                ("damped", vec(dim, 0, 0, 0), vec(dim, 0, 1, 0), "damped"),
                ("slide", vec(dim, L, L, L), vec(dim, -1, 0, 0), "slide"),
                ("stick", vec(dim, L, L, L), vec(dim, 0, -1, 0), "stick")):
            w.add_plane(point, normal, material=mat)
            self.walls[name] = (point, normal)
        self.ids = {}
        r = RADIUS
        # first contact about 10 steps in, at a fractional step
        gap_wall = 10.37 * V * self.dt
        gap_pair = 10.37 * 2 * V * self.dt

        def pair(name, mat, c, gap):
            self.ids[name] = self._add_pair(c, gap, mat)

        pair("pair_elastic", "elastic", vec(dim, centre, 0.35, centre), gap_pair)
        pair("pair_damped", "damped", vec(dim, centre, 0.40, centre), gap_pair)
        ex, ey = vec(dim, 1, 0, 0), vec(dim, 0, 1, 0)
        for name, mat, x, v in (
                ("wall_elastic", "elastic", vec(dim, r + gap_wall, 0.3, centre), -V * ex),
                ("wall_damped", "damped", vec(dim, 0.3, r + gap_wall, centre), -V * ey),
                # sliding: |vt| = 2 vn, well above the 3.5 mu (1 + e) vn a sphere needs
                # (disk: 3 mu (1 + e) vn) to slide through the whole contact
                ("slide", "slide", vec(dim, L - r - gap_wall, 0.3, centre),
                 V * (vec(dim, 1, -2, 0) if dim == 2 else vec(dim, 1, -1.2, 1.6))),
                ("stick", "stick", vec(dim, 0.3, L - r - gap_wall, centre),
                 V * (vec(dim, 1, 1, 0) if dim == 2 else vec(dim, 0.6, 1, 0.8)))):
            self.ids[name] = w.add_particles(x[None], r, material=mat, velocities=v[None])
        # convergence pairs on a grid, entry phases (i + 1/2) / CONV_PHASES of a step
        self.conv = {n: [] for n in CONV_STEPS}
        for a, n in enumerate(CONV_STEPS):
            for i in range(CONV_PHASES):
                c = vec(dim, 0.08 + 0.05 * (i % 8), 0.1 + 0.04 * (2 * a + i // 8), centre)
                gap = (3.0 + (i + 0.5) / CONV_PHASES) * 2 * V * self.dt
                pair(f"conv{n}_{i}", f"conv{n}", c, gap)
                self.conv[n].append(self.ids[f"conv{n}_{i}"])
        # free cluster (check 4, momentum): rough stiff particles converging on a point
        # with random spins, far from every wall and every other experiment
        w.add_material("rough", density=2500.0, kn=self.conv_k[CONV_STEPS[0]], friction=0.5,
                       restitution=0.8)
        rng = np.random.default_rng(4)
        side = 5 if dim == 2 else 3
        grid = np.stack(np.meshgrid(*[np.arange(side)] * dim, indexing="ij"), -1).reshape(-1, dim)
        self.cluster_centre = vec(dim, 0.1, 0.4, 0.1)
        xc = self.cluster_centre + (grid - 0.5 * (side - 1)) * 2.3 * r
        xc += rng.uniform(-0.1, 0.1, xc.shape) * r
        # converge at 40 m/s per 0.02 m plus noise: many collisions within the run
        vc = -(xc - self.cluster_centre) * 2000.0 + rng.normal(0.0, 10.0, xc.shape)
        self.ids["cluster"] = w.add_particles(xc, r, material="rough", velocities=vc)
        wc = rng.normal(0.0, 1000.0, (len(xc), 1 if dim == 2 else 3))
        omega = np.zeros((w.n, wc.shape[1]))
        omega[self.ids["cluster"]] = wc
        w.angular_velocities = omega
        # phase 2 materials: damped pair contacts at w0 dt = 0.1 and 0.05 (m* = m / 2)
        self.book_k = {wdt: 0.5 * self.m * (wdt / self.dt) ** 2 for wdt in BOOK_W0DT}
        for wdt, k in self.book_k.items():
            w.add_material(f"book{wdt}", density=2500.0, kn=k, friction=0.0,
                           restitution=E_DAMPED)
        self.rec_x, self.rec_v, self.rec_w = [], [], []
        self._recording = True
        self._record(w)
        w.add_callback(self._record, every=1)
        # the longest contact: a wall contact, damped, pi / (w0 sqrt(1 - zeta^2)) = 643 steps
        w.run(steps=760)
        self.t = np.arange(len(self.rec_x)) * self.dt
        self.x = np.array(self.rec_x)
        self.v = np.array(self.rec_v)
        self.omega = np.array(self.rec_w)
        self._recording = False
        self._phase2(centre)
        self._phase3(centre)

    def _phase2(self, centre):
        """Dissipation bookkeeping of damped pair collisions, one at a time: every
        particle of phase 1 is held fixed at rest, so the kinetic energy a pair loses
        is the dashpot's work."""
        w, dim = self.w, self.dim
        n1 = w.n
        w.velocities = np.zeros((n1, dim))
        w.angular_velocities = np.zeros((n1, 1 if dim == 2 else 3))
        w.set_flags(np.arange(n1), fixed=True)
        self.phase2 = {}
        for a, wdt in enumerate(BOOK_W0DT):
            c = vec(dim, 0.35 + 0.06 * a, 0.45, centre)
            ids = self._add_pair(c, 3.37 * 2 * V * self.dt, f"book{wdt}")
            e1 = w.energy()
            w.run(steps=int(1.2 * math.pi / wdt) + 10)       # approach, contact, separation
            e2 = w.energy()
            vel = w.velocities[ids]
            self.phase2[wdt] = {"ke_lost": e1["kinetic"] - e2["kinetic"],
                                "dashpot": e2["dashpot"] - e1["dashpot"],
                                "strain_change": e2["strain"] - e1["strain"],
                                "e": (vel[1, 0] - vel[0, 0]) / (2 * V)}

    def _phase3(self, centre):
        """A particle placed overlapping a wall by 1 % of its radius, before any step."""
        w, dim, r = self.w, self.dim, RADIUS
        delta = 0.01 * r
        e1 = w.energy()
        w.add_particles(vec(dim, r - delta, 0.45, centre)[None], r, material="elastic")
        e2 = w.energy()
        self.phase3 = {"strain": e2["strain"] - e1["strain"], "expected": 0.5 * self.k0 * delta**2}

    def _add_pair(self, c, gap, material):
        """Two particles on the x axis through c, a gap apart, approaching at V each."""
        ex = vec(self.dim, 1, 0, 0)
        x = np.stack([c - (RADIUS + 0.5 * gap) * ex, c + (RADIUS + 0.5 * gap) * ex])
        v = np.stack([V * ex, -V * ex])
        return self.w.add_particles(x, RADIUS, material=material, velocities=v)

    def _record(self, w):
        if not self._recording:
            return
        self.rec_x.append(w.positions)
        self.rec_v.append(w.velocities)
        self.rec_w.append(w.angular_velocities)

    def pair_overlap(self, name):
        i, j = self.ids[name]
        return 2 * RADIUS - np.linalg.norm(self.x[:, j] - self.x[:, i], axis=1)

    def wall_overlap(self, name, wall):
        (i,) = self.ids[name]
        p, n = self.walls[wall]
        return RADIUS - (self.x[:, i] - p) @ n


@pytest.fixture(scope="module", params=[2, 3], ids=["2d", "3d"])
def bench(request):
    b = Bench(request.param)
    yield b
    b.w.destroy()


def check_duration_and_restitution(label, tc, tc_expected, e, zeta):
    """Contact duration and restitution within 1 % of the linear spring-dashpot closed
    forms; e = exp(-zeta pi / sqrt(1 - zeta^2)): 1 for zeta = 0, 0.5 for the damped one."""
    e_expected = math.exp(-zeta * math.pi / math.sqrt(1 - zeta * zeta))
    report(label, tc=tc, tc_expected=tc_expected, tc_rel_err=rel(tc, tc_expected), e=e,
           e_expected=e_expected, e_rel_err=rel(e, e_expected))
    assert rel(tc, tc_expected) < 0.01
    assert rel(e, e_expected) < 0.01


@pytest.mark.parametrize("kind", ["elastic", "damped"])
def test_pair_normal_impact(bench, kind):
    """Check 1: two equal particles, head on, friction 0."""
    zeta = 0.0 if kind == "elastic" else zeta_of(E_DAMPED)
    m_eff = 0.5 * bench.m                       # m* = m m / (m + m)
    name = f"pair_{kind}"
    t_in, t_out = crossings(bench.t, bench.pair_overlap(name))
    tc_expected = duration(zeta, bench.k0, m_eff)
    i, j = bench.ids[name]
    vrel_in = 2 * V
    vrel_out = (bench.v[-1, j] - bench.v[-1, i])[0]       # separating: > 0
    e = vrel_out / vrel_in
    check_duration_and_restitution(f"impact pair {kind} dim={bench.dim}", t_out - t_in,
                                   tc_expected, e, zeta)
    # momentum of the pair: equal and opposite contact forces
    p = bench.m * (bench.v[-1, i] + bench.v[-1, j])
    assert np.all(np.abs(p) < 1e-12 * bench.m * V)


@pytest.mark.parametrize("kind", ["elastic", "damped"])
def test_wall_normal_impact(bench, kind):
    """Check 2: a particle on a plane wall of the same material, m* = m."""
    zeta = 0.0 if kind == "elastic" else zeta_of(E_DAMPED)
    name = f"wall_{kind}"
    t_in, t_out = crossings(bench.t, bench.wall_overlap(name, kind))
    tc_expected = duration(zeta, bench.k0, bench.m)
    (i,) = bench.ids[name]
    n = bench.walls[kind][1]
    e = (bench.v[-1, i] @ n) / V
    check_duration_and_restitution(f"impact wall {kind} dim={bench.dim}", t_out - t_in,
                                   tc_expected, e, zeta)


def _impulses(bench, name, wall):
    (i,) = bench.ids[name]
    n_wall = bench.walls[wall][1]                 # points into the particle side
    v0, v1 = bench.v[0, i], bench.v[-1, i]
    dv = v1 - v0
    dvn = dv @ n_wall
    dvt = dv - dvn * n_wall
    vt0 = v0 - (v0 @ n_wall) * n_wall
    w1 = bench.omega[-1, i]
    return i, n_wall, v0, v1, dvn, dvt, vt0, w1


def test_oblique_impact_sliding(bench):
    """Check 3, small friction: the contact slides from first touch to separation."""
    dim, m, r = bench.dim, bench.m, RADIUS
    i, n_wall, v0, v1, dvn, dvt, vt0, w1 = _impulses(bench, "slide", "slide")
    jn = m * dvn                                   # normal impulse on the particle
    jt = m * dvt                                   # tangential impulse
    vn = -(v0 @ n_wall)
    e = (v1 @ n_wall) / vn
    # |Jt| = mu Jn while sliding (Coulomb, cap mu Fn: Cundall & Strack 1979), so
    # |dvt| = mu (1 + e) vn, directed against the initial tangential velocity
    dvt_expected = -MU_SLIDE * (1 + E_DAMPED) * vn * vt0 / np.linalg.norm(vt0)
    # I dw = r n x Jt, n from the centre to the contact point (-n_wall)
    inertia = inertia_factor(dim) * m * r * r
    dw_expected = cross2(dim, -r * n_wall, jt) / inertia
    report(f"oblique sliding dim={dim}", Jt_over_muJn=np.linalg.norm(jt) / (MU_SLIDE * jn),
           dvt=np.linalg.norm(dvt), dvt_expected=np.linalg.norm(dvt_expected),
           dvt_rel_err=np.linalg.norm(dvt - dvt_expected) / np.linalg.norm(dvt_expected),
           e=e, dw_rel_err=np.linalg.norm(w1 - dw_expected) / np.linalg.norm(dw_expected))
    assert rel(e, E_DAMPED) < 0.01
    assert rel(np.linalg.norm(jt), MU_SLIDE * jn) < 0.01
    assert np.linalg.norm(dvt - dvt_expected) < 0.01 * np.linalg.norm(dvt_expected)
    assert np.linalg.norm(w1 - dw_expected) < 0.01 * np.linalg.norm(dw_expected)
    # the contact point still slides forward at separation: sliding throughout
    u1 = vt0 + dvt + spin_velocity(dim, w1, -r * n_wall)
    assert u1 @ vt0 > 0


def test_oblique_impact_sticking(bench):
    """Check 3, large friction: a sticking tangential spring; the sphere leaves spinning."""
    dim, m, r = bench.dim, bench.m, RADIUS
    i, n_wall, v0, v1, dvn, dvt, vt0, w1 = _impulses(bench, "stick", "stick")
    jn = m * dvn
    jt = m * dvt
    inertia = inertia_factor(dim) * m * r * r
    # tangential impulse inside the friction cone
    assert np.linalg.norm(jt) < MU_STICK * jn
    # angular momentum about the contact point is conserved: I dw = r n x Jt
    dw_expected = cross2(dim, -r * n_wall, jt) / inertia
    assert np.linalg.norm(w1 - dw_expected) < 0.01 * np.linalg.norm(dw_expected)
    # contact-point tangential velocity u = vt + w x (r n_c) leaves at u0 cos(wt tc),
    # wt = sqrt(ks (1/m + r^2/I)), tc = pi sqrt(m / kn) (zeta = 0, ks = kn)
    wt = math.sqrt(bench.k0 * (1.0 / m + r * r / inertia))
    tc = math.pi * math.sqrt(m / bench.k0)
    # 3D: cos(pi sqrt(3.5)) = 0.9188; 2D: cos(pi sqrt(3)) = 0.6661
    ratio_expected = math.cos(wt * tc)
    u1 = (v1 - (v1 @ n_wall) * n_wall) + spin_velocity(dim, w1, -r * n_wall)
    ratio = (u1 @ vt0) / (vt0 @ vt0)
    report(f"oblique sticking dim={dim}", Jt_over_muJn=np.linalg.norm(jt) / (MU_STICK * jn),
           w=np.linalg.norm(w1), u_ratio=ratio, u_ratio_expected=ratio_expected,
           u_ratio_rel_err=rel(ratio, ratio_expected),
           dw_rel_err=np.linalg.norm(w1 - dw_expected) / np.linalg.norm(dw_expected))
    assert rel(ratio, ratio_expected) < 0.01
    # it leaves spinning: |w| = r m_t (1 - cos(wt tc)) |u0| / I, 1/m_t = 1/m + r^2/I
    m_t = 1.0 / (1.0 / m + r * r / inertia)
    spin_expected = r * m_t * (1.0 - ratio_expected) * np.linalg.norm(vt0) / inertia
    assert rel(np.linalg.norm(w1), spin_expected) < 0.01
    # the tangential velocity stays along its initial direction
    assert np.linalg.norm(u1 - ratio * vt0) < 1e-6 * np.linalg.norm(vt0)


def test_collision_energy_error_is_second_order(bench):
    """Check 4 (time step): kinetic energy error of one elastic collision ~ dt^2.

    The centred-difference scheme (leapfrog, e.g. Allen & Tildesley 1987) conserves a
    shadow energy inside the contact; the error of the kinetic energy after one elastic
    collision comes from entering and leaving the contact between steps and is
    O((w0 dt)^2): it shrinks 4x when dt halves (expected ratio 4, accepted [2.5, 6]).
    Mean |error| over CONV_PHASES entry phases at three levels w0 dt = 0.0997, 0.0495,
    0.0246 (contact lasting N + 1/2 steps, N = 31, 63, 127).
    """
    errs = {}
    for n in CONV_STEPS:
        e = []
        for i, j in bench.conv[n]:
            v_end = bench.v[-1, j] - bench.v[-1, i]
            e.append(abs((v_end @ v_end) / (2 * V) ** 2 - 1.0))
        errs[n] = float(np.mean(e))
    ratios = [errs[a] / errs[b] for a, b in zip(CONV_STEPS, CONV_STEPS[1:])]
    wdt = {n: 2.0 * math.sin(math.pi / (2 * n + 1)) for n in CONV_STEPS}
    report(f"collision energy error dim={bench.dim}",
           **{f"err_w0dt_{wdt[n]:.4f}": errs[n] for n in CONV_STEPS},
           **{f"ratio_{a}_{b}": q for (a, b), q in zip(zip(CONV_STEPS, CONV_STEPS[1:]), ratios)})
    for q in ratios:
        assert 2.5 < q < 6.0
    # and small: mean |dKE/KE| about 0.12 (w0 dt)^2 (the leapfrog value of this set-up)
    assert errs[CONV_STEPS[0]] < 0.3 * wdt[CONV_STEPS[0]] ** 2


def test_free_cluster_conserves_momentum(bench):
    """Check 4 (momentum): particles colliding in free space with friction and damping.

    Contact forces are equal and opposite and act along the line of centres plus at
    the contact point, so sum m v and sum (m x x v + I w) are constant (Newton's third
    law; e.g. Poeschel & Schwager 2005, ch. 2).  The centred-difference update keeps
    both exactly (the positions the forces were evaluated at are the ones whose
    moments enter); the tolerance is round-off: relative 1e-10.
    """
    dim = bench.dim
    ids = bench.ids["cluster"]
    m = bench.m
    inertia = inertia_factor(dim) * m * RADIUS**2
    x, v, om = bench.x[:, ids], bench.v[:, ids], bench.omega[:, ids]
    p = m * v.sum(axis=1)                                         # (steps, dim)
    if dim == 2:
        orbital = m * (x[..., 0] * v[..., 1] - x[..., 1] * v[..., 0])[..., None]
    else:
        orbital = m * np.cross(x, v)
    ang = (orbital + inertia * om).sum(axis=1)
    p_scale = m * np.linalg.norm(v[0], axis=1).sum()
    l_scale = (np.linalg.norm(np.atleast_3d(orbital)[0], axis=-1).sum()
               + inertia * np.linalg.norm(om[0], axis=1).sum())
    dp = np.abs(p - p[0]).max() / p_scale
    dl = np.abs(ang - ang[0]).max() / l_scale
    # the cluster collided (friction and dashpots took energy, spins changed) and
    # stayed isolated: no particle came near a wall or another experiment
    ke = 0.5 * m * (v**2).sum(axis=(1, 2)) + 0.5 * inertia * (om**2).sum(axis=(1, 2))
    others = np.setdiff1d(np.arange(bench.x.shape[1]), ids)
    gap_other = np.linalg.norm(x[:, :, None, :] - bench.x[:, None, others, :], axis=-1).min()
    report(f"free cluster dim={dim}", particles=len(ids), dP_rel=dp, dL_rel=dl,
           ke_lost=1 - ke[-1] / ke[0])
    assert 1 - ke[-1] / ke[0] > 0.05
    assert gap_other > 4 * RADIUS
    assert x.min() > 2 * RADIUS and x.max() < L - 2 * RADIUS
    assert dp < 1e-10
    assert dl < 1e-10


@pytest.mark.parametrize("wdt", BOOK_W0DT)
def test_dashpot_dissipation_equals_kinetic_energy_lost(bench, wdt):
    """Energy balance of one damped collision (e = 0.5): with every other particle
    fixed, the kinetic energy the pair loses is the dashpot's work, the only channel
    (the strain returns to its value before the contact).

    The leapfrog changes the kinetic energy by F(k).(v(k-1/2) + v(k+1/2))/2 dt, so a
    dashpot booked as cn vn^2 dt with the lagged velocity alone is biased by
    zeta w0 dt (1.1 % at w0 dt = 0.05, 2.2 % at 0.1: first order); booked consistently
    the residual is the O((w0 dt)^2) energy error of the integrator.  Tolerance 0.3 %
    at w0 dt = 0.05, 1 % at 0.1.
    """
    p = bench.phase2[wdt]
    err = p["dashpot"] / p["ke_lost"] - 1.0
    report(f"dashpot bookkeeping dim={bench.dim}", w0dt=wdt, e=p["e"], ke_lost=p["ke_lost"],
           dashpot=p["dashpot"], rel_err=err, first_order_bias=zeta_of(E_DAMPED) * wdt)
    assert abs(p["strain_change"]) < 1e-9 * p["ke_lost"]
    assert abs(err) < (0.003 if wdt <= 0.05 else 0.01)


def test_strain_energy_of_an_initial_wall_overlap(bench):
    """energy() counts a particle-wall overlap made by set-up, before any step:
    strain = kn delta^2 / 2 (seed 000 eq. 1, Fn = kn Un, integrated)."""
    p = bench.phase3
    report(f"initial wall overlap dim={bench.dim}", strain=p["strain"], expected=p["expected"])
    assert rel(p["strain"], p["expected"]) < 1e-6
