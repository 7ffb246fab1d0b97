"""Check 5: a particle on an inclined plane (the gravity vector is tilted by the
slope angle, the plane is the floor).

Closed forms (rigid-body mechanics with Coulomb friction, e.g. Goldstein or any
mechanics text; the DEM model: Cundall & Strack 1979, seed 000 eq. 2 with the slip
cap |Fs| <= mu kn Un), slope angle a, g = 9.81 m/s^2:

* rotation held fixed (no_rotation): static iff tan a <= mu, else it slides with
  acceleration g (sin a - mu cos a).  While static, the tangential spring ks takes
  the load F = m g sin a suddenly, so the particle oscillates undamped between 0 and
  2 F / ks (if mu >= 2 tan a the spring never reaches the cap); for
  tan a < mu < 2 tan a the spring slips once, the particle slides to a stop and stays:
  largest displacement  C / ks + C (2F - C) / (2 ks (C - F)), C = mu m g cos a
  (step load on a spring with Coulomb slider, derived in docs/verification.md);
* free: rolls without slipping, acceleration g sin a / (1 + I / (m r^2)):
  (5/7) g sin a for a sphere, (2/3) g sin a for a disk, iff mu >= tan a / (1 + m r^2 / I)
  = (2/7) tan a (sphere), (1/3) tan a (disk); else it slips, translational acceleration
  g (sin a - mu cos a) and angular acceleration mu m g cos a r / I.

Every particle starts at rest on the plane with the equilibrium overlap
m g cos a / kn, far enough from the others (ordered by acceleration downhill, so
they only move apart).
"""
import math

import numpy as np
import pytest

from physics_helpers import RADIUS, inertia_factor, mass_of, rel, report, vec

TAU = 1.0e-3          # s, sqrt(m / kn)
DT = 0.05 * TAU       # small enough for the stick-slip transients (w dt = 0.05)
ANGLE = math.radians(30.0)
G = 9.81
T_END = 0.2           # s
EARLY = 400           # steps recorded one by one (the static transients)
TAN = math.tan(ANGLE)

# name: (friction, rotation free)
CASES = {
    "hold": (1.2, False),           # mu > 2 tan a: never slips
    "hold_near": (1.1 * TAN, False),
    "slide_near": (0.9 * TAN, False),
    "slide": (0.3, False),
    "roll": (0.5, True),
    "slip": (0.1, True),
}


@pytest.fixture(scope="module", params=[2, 3], ids=["2d", "3d"])
def slope(request):
    import tidem

    dim = request.param
    m = mass_of(dim)
    kn = m / TAU**2
    g = vec(dim, G * math.sin(ANGLE), -G * math.cos(ANGLE), 0.0) if dim == 2 else \
        vec(dim, G * math.sin(ANGLE), 0.0, -G * math.cos(ANGLE))
    up = vec(dim, 0, 1, 0) if dim == 2 else vec(dim, 0, 0, 1)
    lo = -0.05 * np.ones(dim)
    hi = vec(dim, 0.6, 0.1, 0.1)
    w = tidem.World(dim=dim, domain=(lo, hi), gravity=g, dt=DT, capacity=64)
    w.add_material("floor", density=2500.0, kn=kn, friction=10.0, damping_ratio=0.3)
    delta0 = m * G * math.cos(ANGLE) / kn                   # equilibrium overlap
    ids = {}
    for k, (name, (mu, free)) in enumerate(CASES.items()):
        w.add_material(name, density=2500.0, kn=kn, friction=mu, damping_ratio=0.3)
        x = vec(dim, 0.05 + 0.06 * k, 0.0, 0.0) + (RADIUS - delta0) * up
        ids[name] = int(w.add_particles(x[None], RADIUS, material=name)[0])
        if not free:
            w.set_flags(ids[name], no_rotation=True)
    w.add_plane(np.zeros(dim), up, material="floor")
    t, xs, vs, ws = [], [], [], []

    def record():
        t.append(w.time)
        xs.append(w.positions)
        vs.append(w.velocities)
        ws.append(w.angular_velocities)

    record()
    for _ in range(EARLY):
        w.run(steps=1)
        record()
    while w.time < T_END:
        w.run(steps=50)
        record()
    out = {"dim": dim, "m": m, "kn": kn, "ids": ids, "t": np.array(t), "x": np.array(xs),
           "v": np.array(vs), "w": np.array(ws), "x0": np.array(xs[0])}
    w.destroy()
    return out


def _fit_slope(t, y, t_from):
    sel = t >= t_from
    return np.polyfit(t[sel], y[sel], 1)[0]


@pytest.mark.parametrize("name", ["slide", "slide_near"])
def test_held_rotation_slides_when_tan_exceeds_mu(slope, name):
    mu = CASES[name][0]
    i = slope["ids"][name]
    a = _fit_slope(slope["t"], slope["v"][:, i, 0], 0.25 * T_END)
    a_expected = G * (math.sin(ANGLE) - mu * math.cos(ANGLE))   # g (sin a - mu cos a)
    report(f"incline {name} dim={slope['dim']}", mu=mu, tan=TAN, a=a, a_expected=a_expected,
           rel_err=rel(a, a_expected))
    assert rel(a, a_expected) < 0.01


def test_held_rotation_stays_when_mu_exceeds_twice_tan(slope):
    """mu >= 2 tan a: an undamped spring under a step load, u in [0, 2F/ks]."""
    i = slope["ids"]["hold"]
    u = slope["x"][:, i, 0] - slope["x0"][i, 0]
    f = slope["m"] * G * math.sin(ANGLE)
    u_max = 2 * f / slope["kn"]                       # ks = kn
    report(f"incline hold dim={slope['dim']}", mu=CASES["hold"][0], u_max=u.max(),
           u_max_expected=u_max, rel_err=rel(u.max(), u_max), u_final=u[-1])
    assert rel(u.max(), u_max) < 0.01
    assert u.min() > -0.01 * u_max


def test_held_rotation_stays_when_mu_just_exceeds_tan(slope):
    """tan a < mu < 2 tan a: one slip, then the particle stays."""
    i = slope["ids"]["hold_near"]
    u = slope["x"][:, i, 0] - slope["x0"][i, 0]
    m, kn = slope["m"], slope["kn"]
    f = m * G * math.sin(ANGLE)
    c = CASES["hold_near"][0] * m * G * math.cos(ANGLE)
    # stick until the spring reaches C at u = C/ks, slide until the kinetic energy
    # F u - ks u^2 / 2 is spent against C - F, then stick for good
    u_max = c / kn + c * (2 * f - c) / (2 * kn * (c - f))
    v = slope["v"][:, i, 0]
    report(f"incline hold_near dim={slope['dim']}", mu=CASES["hold_near"][0], tan=TAN,
           u_max=u.max(), u_max_expected=u_max, rel_err=rel(u.max(), u_max),
           v_late=np.abs(v[slope["t"] > 0.5 * T_END]).max())
    assert rel(u.max(), u_max) < 0.02
    # static for the second half: no creep (a sliding particle would move by ~1 cm)
    late = slope["t"] > 0.5 * T_END
    assert np.ptp(u[late]) < 2 * (c - f) / kn * 1.01


def test_free_particle_rolls_without_slipping(slope):
    dim = slope["dim"]
    i = slope["ids"]["roll"]
    k = inertia_factor(dim)
    assert CASES["roll"][0] >= TAN / (1 + 1 / k)                 # mu >= (2/7) tan, disk (1/3) tan
    a = _fit_slope(slope["t"], slope["v"][:, i, 0], 0.25 * T_END)
    a_expected = G * math.sin(ANGLE) / (1 + k)                  # (5/7) g sin a, disk (2/3) g sin a
    # rolling: the contact point sticks.  Its velocity u = v - w x r (about the axis into
    # the page in 2D: w < 0 rolling to +x) only oscillates on the undamped tangential
    # spring, which took the rolling friction f* = m g sin a k / (1 + k) as a step load:
    # |u| <= f* / sqrt(ks m_t) = g sin a tau sqrt(k / (1 + k)), m_t = m k / (1 + k)
    rc = RADIUS - slope["m"] * G * math.cos(ANGLE) / slope["kn"]     # lever arm r - delta0
    spin = slope["w"][:, i, 0] if dim == 2 else slope["w"][:, i, 1]
    sign = -1.0 if dim == 2 else 1.0
    late = slope["t"] >= 0.25 * T_END
    u = slope["v"][late, i, 0] - sign * spin[late] * rc
    u_amp = G * math.sin(ANGLE) * TAU * math.sqrt(k / (1 + k))
    report(f"incline roll dim={dim}", mu=CASES["roll"][0], a=a, a_expected=a_expected,
           rel_err=rel(a, a_expected), u_max=np.abs(u).max(), u_amp_expected=u_amp,
           u_mean=u.mean(), v_end=slope["v"][-1, i, 0])
    assert rel(a, a_expected) < 0.01
    assert np.abs(u).max() < 1.02 * u_amp
    assert abs(u.mean()) < 0.2 * u_amp        # no gross slip: u does not grow


def test_free_particle_slips_below_the_rolling_friction(slope):
    dim = slope["dim"]
    i = slope["ids"]["slip"]
    k = inertia_factor(dim)
    mu = CASES["slip"][0]
    assert mu < TAN / (1 + 1 / k)
    a = _fit_slope(slope["t"], slope["v"][:, i, 0], 0.25 * T_END)
    a_expected = G * (math.sin(ANGLE) - mu * math.cos(ANGLE))
    spin = slope["w"][:, i, 0] if dim == 2 else slope["w"][:, i, 1]
    sign = -1.0 if dim == 2 else 1.0
    alpha = sign * _fit_slope(slope["t"], spin, 0.25 * T_END)
    alpha_expected = mu * G * math.cos(ANGLE) / (k * RADIUS)    # mu m g cos a r / I
    report(f"incline slip dim={dim}", mu=mu, a=a, a_expected=a_expected,
           a_rel_err=rel(a, a_expected), alpha=alpha, alpha_expected=alpha_expected,
           alpha_rel_err=rel(alpha, alpha_expected))
    assert rel(a, a_expected) < 0.01
    assert rel(alpha, alpha_expected) < 0.01
