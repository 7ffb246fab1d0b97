"""Check 10: the rolling-resistance linear law (PFC rrlinear; seed 003 eq. 2).

Closed form (rigid-body statics with the rolling moment capped at
M* = mu_r R_eff Fn, R_eff = R1 R2 / (R1 + R2), a wall: R_eff = R1; Ai et al. 2011):

* a disk / sphere at rest on a plane carries an applied torque T about an axis in
  the plane with the rolling moment alone (M = -T, no shear force), so it stays
  while |T| < M* = mu_r r m g;
* above it the moment stays at M* and the particle rolls without slipping
  (friction ample): angular acceleration alpha = (T - M*) / (I + m rc^2), rc the
  lever arm r - delta0.  The measured alpha gives the threshold back:
  M*_measured = T - alpha (I + m rc^2), within 1 % of mu_r r m g.
* a particle resting on top of a fixed equal one (Fn = m g, R_eff = r / 2) stays
  under 0.985 mu_r (r / 2) m g and rolls off under 1.015 of it.

The torque is held by ``World.set_external`` and raised from 0 on a raised-cosine
ramp over RAMP seconds (7 periods of the rolling spring, so that its overshoot
stays far below the 1.5 % margins), then held.  The energy budget (kinetic +
strain + potential + dissipations - external work) closes, and with mu_r = 0 the
law is the linear law (check 10d).
"""
import math

import numpy as np
import pytest

from physics_helpers import (RADIUS, SETTLE_CHUNK, SETTLE_DET_CHUNKS, build_settle,
                             inertia_factor, mass_of, rel, report, state_of, total_energy, vec)

TAU = 1.0e-3          # s, sqrt(m / kn)
DT = 0.05 * TAU
MU_R = 0.1
G = 9.81
RAMP = 0.05           # s
T_END = 0.2           # s
EVERY = 10            # steps between torque updates and samples
# name: (torque / threshold, on the wall or on a fixed particle)
CASES = {"wall_hold": (0.985, "wall"), "wall_roll_near": (1.015, "wall"),
         "wall_roll": (1.5, "wall"), "pair_hold": (0.985, "pair"), "pair_roll": (1.015, "pair")}


def _ramp(t: float) -> float:
    return 0.5 * (1.0 - math.cos(math.pi * min(t, RAMP) / RAMP))


@pytest.fixture(scope="module", params=[2, 3], ids=["2d", "3d"])
def rolling(request):
    import tidem

    dim = request.param
    m = mass_of(dim)
    kn = m / TAU**2
    up = np.eye(dim)[-1]
    w = tidem.World(dim=dim, domain=(-0.1 * np.ones(dim), vec(dim, 0.5, 0.2, 0.2)),
                    gravity=-G * up, dt=DT, contact="rolling", capacity=64)
    w.add_material("ball", density=2500.0, kn=kn, friction=0.5, damping_ratio=0.3,
                   rolling_friction=MU_R)
    delta0 = m * G / kn                       # equilibrium overlap under the weight
    ids, torque, base = {}, {}, {}
    for k, (name, (factor, support)) in enumerate(CASES.items()):
        x0 = vec(dim, 0.06 * k, 0.0, 0.0) + (RADIUS - delta0) * up
        if support == "pair":                 # on top of a fixed particle resting on the floor
            base[name] = int(w.add_particles(x0[None], RADIUS, material="ball", fixed=True)[0])
            x0 = x0 + (2 * RADIUS - delta0) * up
        ids[name] = int(w.add_particles(x0[None], RADIUS, material="ball")[0])
        r_eff = RADIUS if support == "wall" else 0.5 * RADIUS
        torque[name] = factor * MU_R * r_eff * m * G
    w.add_plane(np.zeros(dim), up, material="ball")
    axis = np.array([1.0]) if dim == 2 else np.array([0.0, 1.0, 0.0])
    order = list(CASES)
    e0 = total_energy(w.energy())
    t, xs, ws = [], [], []
    while w.time < T_END - 0.5 * DT:
        s = _ramp(w.time)
        w.set_external([ids[n] for n in order], torque=[s * torque[n] * axis for n in order])
        w.run(steps=EVERY)
        t.append(w.time)
        xs.append(w.positions)
        ws.append(w.angular_velocities)
    e = w.energy()
    out = {"dim": dim, "m": m, "kn": kn, "delta0": delta0, "ids": ids, "torque": torque,
           "t": np.array(t), "x": np.array(xs), "w": np.array(ws) @ axis, "x0": xs[0],
           "closure": total_energy(e) - e0 - e["external_work"], "energy": e}
    w.destroy()
    return out


def _alpha(run, name):
    sel = run["t"] >= RAMP + 0.02
    return np.polyfit(run["t"][sel], run["w"][sel, run["ids"][name]], 1)[0]


def _travel(run, name):
    i = run["ids"][name]
    return np.abs(run["x"][:, i, 0] - run["x"][0, i, 0]).max()


def test_stays_below_the_rolling_threshold(rolling):
    m, dim = rolling["m"], rolling["dim"]
    for name, r_eff in (("wall_hold", RADIUS), ("pair_hold", 0.5 * RADIUS)):
        # elastic rolling only: rotation T / k_r (k_r = ks R_eff^2, ks = kn) times the lever arm
        elastic = rolling["torque"][name] / (rolling["kn"] * r_eff**2) * RADIUS
        travel = _travel(rolling, name)
        late = rolling["t"] > RAMP
        w_late = np.abs(rolling["w"][late, rolling["ids"][name]]).max()
        report(f"rolling {name} dim={dim}", torque_over_threshold=CASES[name][0],
               travel=travel, elastic_travel=elastic, w_max_after_ramp=w_late)
        assert travel < 2.0 * elastic
        assert w_late < 0.01          # rad/s: no rolling (rolling at 1.015 reaches ~0.15 rad/s)


def test_rolls_above_the_threshold_at_the_closed_form_rate(rolling):
    m, dim = rolling["m"], rolling["dim"]
    inertia = inertia_factor(dim) * m * RADIUS**2
    rc = RADIUS - rolling["delta0"]
    threshold = MU_R * RADIUS * m * G                     # mu_r R_eff Fn, R_eff = r on a wall
    for name in ("wall_roll_near", "wall_roll"):
        T = rolling["torque"][name]
        alpha = _alpha(rolling, name)
        alpha_expected = (T - threshold) / (inertia + m * rc**2)
        measured = T - alpha * (inertia + m * rc**2)      # the threshold the motion implies
        report(f"rolling {name} dim={dim}", torque_over_threshold=CASES[name][0], alpha=alpha,
               alpha_expected=alpha_expected, threshold_measured=measured,
               threshold_expected=threshold, threshold_rel_err=rel(measured, threshold))
        assert rel(measured, threshold) < 0.01
        assert rel(alpha, alpha_expected) < (0.05 if name == "wall_roll" else 0.5)


def test_rolls_off_a_particle_above_its_threshold(rolling):
    """R_eff = r / 2 between equal particles: 1.5 % either side of mu_r R_eff m g
    separates an elastic tilt from rolling (at first alpha = (T - M*) / (I + m r^2)
    as on the wall, then the weight tips it further)."""
    hold, roll = _travel(rolling, "pair_hold"), _travel(rolling, "pair_roll")
    w_end = rolling["w"][-1, rolling["ids"]["pair_roll"]]
    report(f"rolling pair dim={rolling['dim']}", travel_at_0985=hold, travel_at_1015=roll,
           w_end_at_1015=w_end)
    assert roll > 30.0 * hold
    assert abs(w_end) > 0.1          # rad/s, against < 0.01 below the threshold


def test_rolling_energy_budget_closes(rolling):
    e = rolling["energy"]
    err = abs(rolling["closure"]) / e["external_work"]
    report(f"rolling energy dim={rolling['dim']}", external_work=e["external_work"],
           rolling_friction=e["rolling_friction"], closure_over_work=err)
    assert e["rolling_friction"] > 0.5 * e["external_work"]    # mostly spent on rolling slip
    assert err < 0.01


@pytest.mark.parametrize("dim", [2, 3], ids=["2d", "3d"])
def test_zero_rolling_friction_is_the_linear_law(settled, arch, dim):
    """Check 10d: mu_r = 0 reproduces the reference deposition (linear law) of
    conftest.settled.  Exactly in 2D; in 3D the compiler's fast-math reassociation
    rounds the two kernels' shared arithmetic differently (bitwise equal with
    fast_math off), so 3D is compared at round-off, amplified by the packing."""
    if arch != "cpu":
        pytest.skip("bitwise comparisons are for the CPU backend")
    w, _ = build_settle(dim, contact="rolling", rolling_friction=0.0)
    w.energy()
    for _ in range(SETTLE_DET_CHUNKS):
        w.run(steps=SETTLE_CHUNK)
        w.energy()
    got, ref = state_of(w), settled[dim]["det_state"]
    w.destroy()
    diff = {k: float(np.abs(got[k] - ref[k]).max() / (np.abs(ref[k]).max() + 1e-300)) for k in got}
    report(f"rolling mu_r=0 vs linear dim={dim}",
           **{f"max_rel_diff_{k}": d for k, d in diff.items()})
    if dim == 2:
        assert all(d == 0.0 for d in diff.values())
    else:
        assert all(d < 1e-6 for d in diff.values())
