"""Check 4: a closed box of elastic, frictionless particles under gravity conserves
energy over 1e5 steps at the default time step.

Closed form: with no dashpot (zeta = 0), no friction and fixed walls the linear
contact is conservative, so E = kinetic + strain + potential (= -sum m g.x) is
constant (seed 000 eq. 1, Fn = kn Un, derives from the potential kn Un^2 / 2).
The centred-difference scheme is symplectic: the energy error stays bounded and
random-walks with the number of collisions (no systematic drift); each collision
contributes O((w0 dt)^2), see test_impacts.py::test_collision_energy_error_is_second_order.
Tolerance (check 4): relative error of the total energy |E(t) - E(0)| / E(0) < 1e-2 at
every sample (every 1000 steps), the potential measured from the floor (z = 0), and no
trend: the mean error of the last fifth of the run minus that of the first fifth is
below 5e-3 E(0).  The error relative to the initial kinetic energy alone (the stricter,
gauge-free scale) is reported too.
"""
import numpy as np
import pytest

from physics_helpers import RADIUS, mass_of, report

TAU = 1.0e-4        # s, sqrt(m / kn)
STEPS = 100_000
SAMPLE = 1000       # steps between energy samples
N = {2: 100, 3: 150}
BOX = {2: 0.4, 3: 0.16}


@pytest.fixture(scope="module", params=[2, 3], ids=["2d", "3d"])
def gas(request):
    import tidem

    dim = request.param
    m = mass_of(dim)
    lb = BOX[dim]
    g = np.zeros(dim)
    g[-1] = -9.81
    w = tidem.World(dim=dim, domain=(np.zeros(dim), np.full(dim, lb)), gravity=g, capacity=256)
    w.add_material("gas", density=2500.0, kn=m / TAU**2, friction=0.0, damping_ratio=0.0)
    rng = np.random.default_rng(7)
    side = int(np.ceil(N[dim] ** (1.0 / dim)))
    ticks = (np.arange(side) + 0.5) / side * lb
    x = np.stack(np.meshgrid(*[ticks] * dim, indexing="ij"), -1).reshape(-1, dim)[: N[dim]]
    x += rng.uniform(-0.2, 0.2, x.shape) * RADIUS
    v = rng.normal(0.0, 1.0, x.shape)          # m/s; a collision overlaps about 1 % of r
    w.add_particles(x, RADIUS, material="gas", velocities=v)
    w.add_box(np.zeros(dim), np.full(dim, lb), material="gas", open_sides=())
    e = w.energy()
    e0 = e["kinetic"] + e["strain"] + e["potential"]
    samples, contacts = [], 0
    for _ in range(STEPS // SAMPLE):
        w.run(steps=SAMPLE)
        e = w.energy()
        samples.append(e["kinetic"] + e["strain"] + e["potential"] - e0)
        contacts += len(w.contacts()["i"])
    out = {"dim": dim, "dt": w.dt, "tau": TAU, "ke0": 0.5 * m * (v**2).sum(), "e0": e0,
           "dE": np.array(samples), "contacts_seen": contacts, "wall_work": e["wall_work"]}
    w.destroy()
    return out


def test_box_energy_has_no_drift(gas):
    de = gas["dE"]
    err = np.abs(de) / gas["e0"]
    k = len(de) // 5                     # first and last fifths: no systematic trend
    trend = (de[-k:].mean() - de[:k].mean()) / gas["e0"]
    report(f"box energy dim={gas['dim']}", steps=STEPS, dt_over_tau=gas["dt"] / gas["tau"],
           max_rel_err=err.max(), final_rel_err=err[-1], trend=trend,
           max_err_over_ke0=np.abs(de).max() / gas["ke0"], contacts_seen=gas["contacts_seen"])
    assert gas["contacts_seen"] > 0          # the particles do collide
    assert gas["wall_work"] == 0.0           # fixed walls do no work
    assert err.max() < 1e-2
    assert abs(trend) < 5e-3
