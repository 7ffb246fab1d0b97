"""Check 9: rigid clumps of pebbles (PFC's clumps) against the closed forms of
rigid-body mechanics.

Two kinds of worlds, built once each (module fixtures):

- ``spin``: 3D, no gravity, no contacts.  An asymmetric clump tumbling freely and
  an axisymmetric (elongated) clump spinning about a tilted axis.
  (a) Torque-free motion (Euler's equations, e.g. Landau & Lifshitz, Mechanics
      §35-37): the world angular momentum L = R diag(I) R^T w is constant and so
      is the kinetic energy L.w / 2.  The engine's scheme keeps L exactly (a
      leapfrog in L) and the energy without drift (a symplectic splitting).  The
      body-frame angular velocity is also compared with Euler's equations
      integrated to 1e-12 by scipy: the motion, not only its invariants.
  (b) Symmetric top (I1 = I2 != I3; Landau & Lifshitz §33): the symmetry axis
      precesses about L at Omega = |L| / I1 (space frame), and the transverse part
      of w turns about the symmetry axis at w3 (I3 - I1) / I1 in the body frame.
  (c) A checkpoint (state / load_state) restores the clumps bit for bit.
  (d) Clumps placed by a sphere packing (generate.random_box), each scaled so that
      its bounding radius is its sphere's radius, do not touch; a clump's own
      (overlapping) pebbles are no contacts, and nothing moves them.
- ``drop`` (2D and 3D): gravity, a floor, an elongated and an angular clump.
  (e) Free fall before the first contact: the centre follows the leapfrog's
      exact discrete free fall z_n = z_0 - g dt^2 n (n + 1) / 2 = z_0 - g (t^2 + t dt) / 2
      to round-off (the stored velocity lags by dt/2: g t^2/2 plus g t dt / 2), and
      the clump does not turn.
  (f) 2D only, gravity off: a frictionless elastic disk hits the tip of a clump at
      rest, perpendicular to its long axis (impulse J at lever arm b).  Rigid-body
      impact (e.g. Brach, Mechanical Impact Dynamics, 1991): J = (1 + e) v0 /
      (1/m + 1/M + b^2/I) with e = 1; the clump leaves at J/M, spinning at J b / I
      with I the template's computed inertia; the disk at v0 - J/m.
  (g) The clumps come to rest (PFC local damping) on a flat side: the elongated one
      lying along the floor, the angular one on a face (3D: three vertex pebbles
      touching; 2D: two), and each clump's floor contacts carry its weight M g.
  (h) The energy budget closes as for free particles (check 7): kinetic (body,
      not pebbles) + strain + potential + dissipation stays at its start value
      within 1 % of the gravity work.
"""
import math

import numpy as np
import pytest

from physics_helpers import rel, report

G = 9.81


# ---------------------------------------------------------------- 3D free rotation
SPIN_DT = 1.0e-4          # s; |w| dt <= 2.5e-3
SPIN_STEPS = 24_000       # ~2.3 precession periods of the top
SPIN_SAMPLE = 100         # steps between samples
ASYM_PEBBLES = (np.array([[0.0, 0.0, 0.0], [0.9, 0.0, 0.0], [0.0, 0.7, 0.0], [-0.3, -0.2, 0.6]]),
                np.array([1.0, 0.6, 0.5, 0.45]))


def _quat_matrix(q):
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


@pytest.fixture(scope="module")
def spin():
    import tidem
    from tidem.generate import Uniform, random_box
    from tidem.generate.clumps import ClumpTemplate, angular, elongated

    w = tidem.World(dim=3, domain=((-0.1, -0.05, -0.05), (0.1, 0.15, 0.05)), gravity=(0, 0, 0),
                    dt=SPIN_DT, capacity=128)
    w.add_material("grain", density=2500.0, kn=1e2, friction=0.5, restitution=0.5)
    asym = ClumpTemplate.from_pebbles(*ASYM_PEBBLES)
    top = elongated(3.0, 5)
    q0 = np.array([0.9, 0.1, 0.3, 0.2])
    w.add_clumps(asym, [[-0.05, 0, 0]], diameter=0.04, orientations=q0 / np.linalg.norm(q0),
                 angular_velocities=[[3.0, -7.0, 11.0]])
    # the top: spin w3 = 20 rad/s about its axis (body x), 5 rad/s across it, axis tilted
    tilt = 0.4
    qt = np.array([math.cos(tilt / 2), 0.0, math.sin(tilt / 2), 0.0])
    axis = _quat_matrix(qt)[:, 0]
    across = _quat_matrix(qt)[:, 1]
    w.add_clumps(top, [[0.05, 0, 0]], diameter=0.04, orientations=qt,
                 angular_velocities=[20.0 * axis + 5.0 * across])
    # (d) clumps placed by a sphere packing, each scaled to its sphere, at rest aside
    pack = random_box((-0.1, 0.05, -0.05), (0.1, 0.15, 0.05), Uniform(0.008, 0.012),
                      np.random.default_rng(3), count=12)
    placed = w.add_clumps(angular("tetrahedron"), pack.positions, diameter=2 * pack.radii, seed=5)
    reach = [np.max(np.linalg.norm(w.positions[w.clump_members(c)] - w.clump_positions[c], axis=1)
                    + w.radii[w.clump_members(c)]) for c in placed]
    packed = {"radii": pack.radii, "reach": np.array(reach), "x0": w.clump_positions[placed],
              "contacts0": len(w.contacts()["i"]), "ids": placed}
    rec = {"t": [], "q": [], "w": [], "L_state": [], "e_rot": []}

    def sample(world):
        rec["t"].append(world.time)
        rec["q"].append(world.clump_orientations[:2])
        rec["w"].append(world.clump_angular_velocities[:2])
        rec["L_state"].append(world.clump_angular_momenta[:2])
        rec["e_rot"].append(world.energy()["kinetic_rotational"])

    sample(w)
    w.add_callback(sample, every=SPIN_SAMPLE)
    w.run(steps=SPIN_STEPS)
    w.callbacks.clear()
    out = {k: np.array(v) for k, v in rec.items()}
    out.update(inertia=w.clump_inertias[:2], mass=w.clump_masses[:2], dt=w.dt)
    packed["x1"] = w.clump_positions[placed]
    packed["contacts1"] = len(w.contacts()["i"])
    out["packed"] = packed
    # (c) checkpoint: run on, come back, run the same steps again
    saved = w.state()
    w.run(steps=500)
    first = (w.clump_positions, w.clump_orientations, w.clump_angular_velocities, w.positions)
    w.load_state(saved)
    w.run(steps=500)
    again = (w.clump_positions, w.clump_orientations, w.clump_angular_velocities, w.positions)
    out.update(saved_keys=sorted(k for k in saved if k.startswith("clump_")), first=first,
               again=again)
    out["critical"] = w.critical_timestep()
    out["pebble_masses"] = w.masses
    w.destroy()
    return out


def _world_L(q, inertia, wv):
    """L = R diag(I) R^T w from the views (independent of the stored L)."""
    R = _quat_matrix(q)
    return R @ (inertia * (R.T @ wv))


def test_torque_free_asymmetric_clump_keeps_L_and_energy(spin):
    from scipy.integrate import solve_ivp

    inertia = spin["inertia"][0]
    assert inertia[0] < inertia[1] < inertia[2]           # three distinct moments
    L = np.array([_world_L(q, inertia, wv) for q, wv in zip(spin["q"][:, 0], spin["w"][:, 0])])
    L_err = np.abs(L - L[0]).max() / np.linalg.norm(L[0])
    e = 0.5 * np.einsum("ni,ni->n", L, spin["w"][:, 0])   # rotational kinetic energy
    e_err = np.abs(e / e[0] - 1.0).max()
    # body-frame angular velocity against Euler's equations I w' = (I w) x w
    wb = np.array([_quat_matrix(q).T @ wv for q, wv in zip(spin["q"][:, 0], spin["w"][:, 0])])

    def euler(_, y):
        return np.cross(inertia * y, y) / inertia

    ref = solve_ivp(euler, (0.0, spin["t"][-1]), wb[0], t_eval=spin["t"], rtol=1e-12,
                    atol=1e-12, method="DOP853").y.T
    w_err = np.abs(wb - ref).max() / np.linalg.norm(wb[0])
    tumble = np.abs(wb - wb[0]).max() / np.linalg.norm(wb[0])
    report("clump torque-free 3D", steps=SPIN_STEPS, w_dt=np.linalg.norm(wb[0]) * spin["dt"],
           L_rel_err=L_err, energy_rel_err=e_err, w_body_vs_euler=w_err, tumble=tumble)
    assert tumble > 0.3                        # the body frame really moves
    assert L_err < 1e-12                       # exact: a leapfrog in L
    assert e_err < 1e-6                        # symplectic splitting: bounded, O((w dt)^2)
    assert w_err < 1e-3                        # the motion is Euler's
    # the engine's energy view counts each body once: sum of 0.5 w.L over the clumps
    e_views = sum(0.5 * np.array([wv @ _world_L(q, spin["inertia"][c], wv) for q, wv in
                                  zip(spin["q"][:, c], spin["w"][:, c])]) for c in (0, 1))
    assert np.abs(spin["e_rot"] / e_views - 1.0).max() < 1e-12


def test_symmetric_top_precesses_at_the_closed_form_rate(spin):
    i_axial, i_perp, i_perp2 = spin["inertia"][1]
    assert i_perp == i_perp2                   # axisymmetric template: equal moments exactly
    q, wv = spin["q"][:, 1], spin["w"][:, 1]
    L = _world_L(q[0], spin["inertia"][1], wv[0])
    lhat = L / np.linalg.norm(L)
    e1 = np.cross(lhat, [0.0, 0.0, 1.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(lhat, e1)
    axis = np.array([_quat_matrix(qq)[:, 0] for qq in q])      # symmetry axis, world
    phi = np.unwrap(np.arctan2(axis @ e2, axis @ e1))
    rate_space = np.polyfit(spin["t"], phi, 1)[0]
    expect_space = np.linalg.norm(L) / i_perp                   # L / I1
    cone = axis @ lhat
    wb = np.array([_quat_matrix(qq).T @ ww for qq, ww in zip(q, wv)])
    psi = np.unwrap(np.arctan2(wb[:, 2], wb[:, 1]))
    rate_body = np.polyfit(spin["t"], psi, 1)[0]
    expect_body = wb[0, 0] * (i_axial - i_perp) / i_perp       # w3 (I3 - I1) / I1
    report("clump symmetric top", periods=abs(phi[-1] - phi[0]) / (2 * math.pi),
           space_rate=rate_space, expected=expect_space, err=rel(rate_space, expect_space),
           body_rate=rate_body, body_expected=expect_body, body_err=rel(rate_body, expect_body),
           cone_spread=np.ptp(cone))
    assert abs(phi[-1] - phi[0]) > 2 * 2 * math.pi             # two turns at least
    assert rel(rate_space, expect_space) < 1e-2
    assert rel(rate_body, expect_body) < 1e-2
    assert np.ptp(cone) < 1e-6                                 # steady precession


def test_checkpoint_restores_clumps(spin):
    assert {"clump_x", "clump_q", "clump_L", "clump_member", "clump_offset"} <= set(
        spin["saved_keys"])
    for a, b in zip(spin["first"], spin["again"]):
        assert np.array_equal(a, b)


def test_clumps_placed_from_a_sphere_packing(spin):
    s = spin["packed"]
    # each clump fills its sphere (bounding radius = sphere radius): they do not touch,
    # and a clump's own pebbles (which overlap) are no contacts
    assert np.allclose(s["reach"], s["radii"], rtol=1e-12)
    assert s["contacts0"] == 0 and s["contacts1"] == 0
    assert np.array_equal(s["x0"], s["x1"])          # no force moved them


def test_clump_time_step_uses_the_clump_mass_and_inertia(spin):
    # pebbles carry their clump's mass (what their contacts' dashpots see)
    m = spin["pebble_masses"]
    assert np.allclose(m[:4], spin["mass"][0]) and np.allclose(m[4:9], spin["mass"][1])
    # every pebble is a contact of stiffness kn = 100 N/m at most: the elongated clump's
    # translation sqrt(M / (5 kn)) bounds the estimate from above
    assert spin["critical"] <= math.sqrt(spin["mass"][1] / (5 * 1e2)) * (1 + 1e-12)
    assert spin["critical"] >= SPIN_DT


# ---------------------------------------------------------------- drop on a floor
DROP_TAU = 2.0e-3          # s, sqrt(M / kn) of the elongated clump
DROP_SIZE = 0.04           # m, bounding diameter of every clump
FREE_FALL_GAP = 0.02       # m, lowest pebble above the floor at the start
SETTLE_TIME = 0.8          # s with local damping after the free fall


def _elongated_orientation(dim, tilt):
    if dim == 2:
        return np.array([tilt])
    return np.array([math.cos(tilt / 2), 0.0, math.sin(tilt / 2), 0.0])   # about y


def _lowest_point(w, clump):
    ids = w.clump_members(clump)
    return float((w.positions[ids, -1] - w.radii[ids]).min())


@pytest.fixture(scope="module", params=[2, 3], ids=["2d", "3d"])
def drop(request):
    import tidem
    from tidem.generate.clumps import angular, elongated

    dim = request.param
    rod = elongated(3.0, 4, dim=dim)
    grain = angular("tetrahedron" if dim == 3 else 3, dim=dim)
    rho = 2500.0
    scale = 0.5 * DROP_SIZE / rod.bounding_radius
    kn = rho * rod.volume * scale**dim / DROP_TAU**2
    lo = np.array([-0.15, -0.05, 0.0][:dim] if dim == 3 else [-0.15, 0.0])
    hi = np.array([0.2, 0.05, 0.12][:dim] if dim == 3 else [0.2, 0.12])
    g = np.zeros(dim)
    g[-1] = -G
    w = tidem.World(dim=dim, domain=(lo, hi), gravity=g, capacity=64, local_damping=0.0)
    w.add_material("grain", density=rho, kn=kn, friction=0.5, restitution=0.3)
    w.add_material("smooth", density=rho, kn=kn, friction=0.0, damping_ratio=0.0)
    floor = w.add_plane(np.zeros(dim), np.eye(dim)[-1], material="grain")
    centre = np.zeros(dim)
    centre[-1] = FREE_FALL_GAP + 0.5 * DROP_SIZE
    x_rod, x_grain = centre.copy(), centre.copy()
    x_rod[0], x_grain[0] = -0.10, -0.04
    w.add_clumps(rod, [x_rod], diameter=DROP_SIZE, material="grain",
                 orientations=_elongated_orientation(dim, 0.5))
    q_grain = np.array([0.3]) if dim == 2 else np.array([0.8, 0.3, -0.4, 0.33])
    w.add_clumps(grain, [x_grain], diameter=DROP_SIZE, material="grain", orientations=q_grain)
    out = {"dim": dim, "floor": floor, "rod": 0, "grain": 1}
    held = _held_clumps(w, rod)
    t0 = w.time
    if dim == 2:
        out["impact"] = _impact_2d(w, rod)
    out.update(_free_fall(w))
    out.update(_settle(w))
    out["mass"] = w.clump_masses
    out["held"] = dict(held, t=w.time - t0, x=w.clump_positions[2:4], q=w.clump_orientations[2:4],
                       w=w.clump_angular_velocities[2:4], pebbles=w.positions[held["pebble_ids"]])
    w.destroy()
    return out


def _held_clumps(w, rod):
    """Clump 2 fixed, clump 3 moving at a prescribed velocity and spin, high above."""
    dim = w.dim
    x = np.zeros((2, dim))
    x[:, 0] = (-0.12, -0.06)
    x[:, -1] = 0.1
    v = np.zeros(dim)
    v[0] = 0.05
    spin = np.array([3.0]) if dim == 2 else np.array([0.0, 1.0, 2.0])
    ids = w.add_clumps(rod, x, diameter=DROP_SIZE, material="grain", seed=2,
                       velocities=[np.zeros(dim), v], angular_velocities=[spin, spin])
    w.set_clump_flags(ids[0], fixed=True)
    w.set_clump_flags(ids[1], velocity_controlled=True, no_rotation=True)
    return {"x0": w.clump_positions[2:4], "q0": w.clump_orientations[2:4], "v": v, "spin": spin,
            "pebble_ids": w.clump_members(2),
            "pebbles0": w.positions[w.clump_members(2)]}


def _impact_2d(w, rod):
    """Gravity off: a smooth disk at v0 hits the top pebble of a vertical rod at rest."""
    w.gravity = np.zeros(2)
    x_c = np.array([0.1, 0.07])
    c = w.add_clumps(rod, [x_c], diameter=DROP_SIZE, material="smooth",
                     orientations=[0.5 * math.pi])[0]           # long axis along y
    tip = w.clump_members(c)[-1]
    arm = w.positions[tip] - x_c                                # (0, b)
    r_tip = w.radii[tip]
    r_disk = r_tip
    v0 = 0.1
    disk = w.add_particles(x_c + arm - np.array([r_tip + r_disk + 1e-3, 0.0]), r_disk,
                           material="smooth", velocities=[v0, 0.0])[0]
    w.run(time=0.03)                                            # contact ~ 3 ms, at 10 ms
    out = {"v0": v0, "b": float(arm[1]), "m": float(w.masses[disk]),
           "M": float(w.clump_masses[c]), "I": float(w.clump_inertias[c][0]),
           "v_disk": w.velocities[disk], "v_clump": w.clump_velocities[c],
           "w_clump": float(w.clump_angular_velocities[c][0]),
           "touching": len(w.contacts()["i"])}
    w.gravity = np.array([0.0, -G])
    return out


def _free_fall(w):
    """Free fall of both clumps until just before the first touches the floor."""
    gap = min(_lowest_point(w, 0), _lowest_point(w, 1))
    w._prepare()
    steps = int(0.9 * math.sqrt(2.0 * gap / G) / w.dt)
    x0, q0 = w.clump_positions[:2].copy(), w.clump_orientations[:2].copy()
    zs = []
    w.add_callback(lambda world: zs.append(world.clump_positions[:2, -1]), every=1)
    w.run(steps=steps)
    w.callbacks.clear()
    return {"z0": x0[:, -1], "z": np.array(zs), "dt": w.dt, "steps": steps,
            "x_drift": np.abs(w.clump_positions[:2, :-1] - x0[:, :-1]).max(),
            "q_drift": np.abs(w.clump_orientations[:2] - q0).max(),
            "w_after": np.abs(w.clump_angular_velocities[:2]).max(),
            "touching_floor": int(w.wall_contacts().sum())}


def _settle(w):
    from physics_helpers import total_energy

    w.local_damping = 0.7
    e0 = w.energy()
    closure, work = [], []
    chunk = 500
    while w.time < SETTLE_TIME:
        w.run(steps=chunk)
        e = w.energy()
        closure.append(total_energy(e) - total_energy(e0))
        work.append(e["gravity_work"])
    cf = w.contact_forces()
    weights = []
    pebbles_down = []
    for c in (0, 1):
        ids = w.clump_members(c)
        on = np.isin(cf["wall_particle"], ids)
        weights.append(-cf["wall_force"][on].sum(axis=0))        # floor on the clump
        pebbles_down.append(np.unique(cf["wall_particle"][on]))
    v, wv, L = w.clump_velocities[:2], w.clump_angular_velocities[:2], w.clump_angular_momenta[:2]
    kinetic = float((0.5 * w.clump_masses[:2] * (v * v).sum(1) + 0.5 * (wv * L).sum(1)).sum())
    return {"closure": np.array(closure), "gravity_work": np.array(work), "kinetic": kinetic,
            "e_end": w.energy(), "floor_on_clump": np.array(weights),
            "pebbles_down": pebbles_down, "positions": w.positions, "radii": w.radii,
            "members": [w.clump_members(0), w.clump_members(1)],
            "orientations": w.clump_orientations, "clump_x": w.clump_positions}


def test_clump_free_fall(drop):
    n = np.arange(1, drop["steps"] + 1)[:, None]
    dt = drop["dt"]
    z_exact = drop["z0"][None, :] - G * dt * dt * n * (n + 1) / 2.0   # z0 - g (t^2 + t dt)/2
    err = np.abs(drop["z"] - z_exact).max()
    t = n[-1, 0] * dt
    report(f"clump free fall dim={drop['dim']}", steps=drop["steps"], fall=G * t * t / 2,
           err=err, half_step_offset=G * t * dt / 2, lateral=drop["x_drift"],
           turn=drop["q_drift"])
    assert drop["touching_floor"] == 0
    assert err < 1e-14 * drop["steps"]          # round-off of the summed increments
    assert drop["x_drift"] == 0.0 and drop["w_after"] == 0.0   # no torque, no sideways force
    assert drop["q_drift"] < 1e-14              # renormalisation round-off only


def test_2d_clump_impact_turns_it_with_its_computed_inertia(drop):
    if drop["dim"] != 2:
        pytest.skip("2D check")
    s = drop["impact"]
    J = 2.0 * s["v0"] / (1.0 / s["m"] + 1.0 / s["M"] + s["b"] ** 2 / s["I"])
    v_c, w_c, v_d = J / s["M"], -J * s["b"] / s["I"], s["v0"] - J / s["m"]
    disk_err = abs(s["v_disk"][0] - v_d) / s["v0"]      # v_d is a small difference: vs v0
    report("clump 2D impact", J=J, clump_v_err=rel(s["v_clump"][0], v_c),
           clump_w_err=rel(s["w_clump"], w_c), disk_v_err_over_v0=disk_err,
           clump_w=s["w_clump"], expected_w=w_c)
    assert s["touching"] == 0                   # the collision is over
    assert rel(s["v_clump"][0], v_c) < 1e-2
    assert rel(s["w_clump"], w_c) < 1e-2
    assert disk_err < 1e-2
    assert abs(s["v_clump"][1]) < 1e-3 * v_c    # the impulse is horizontal


def test_clumps_rest_on_a_flat_side_and_carry_their_weight(drop):
    dim = drop["dim"]
    up = np.eye(dim)[-1]
    weight_err = [rel(f @ up, m * G) for f, m in zip(drop["floor_on_clump"], drop["mass"][:2])]
    x, r = drop["positions"], drop["radii"]
    rod, grain = drop["members"]
    # the rod lies along the floor: its pebbles at one height, all touching
    rod_tilt = np.ptp(x[rod, -1]) / r[rod].mean()
    corners = len(drop["pebbles_down"][1])
    mgr = drop["mass"][:2].sum() * G * DROP_SIZE / 2
    report(f"clumps at rest dim={dim}", weight_err_rod=weight_err[0],
           weight_err_grain=weight_err[1], rod_height_spread_over_r=rod_tilt,
           rod_pebbles_down=len(drop["pebbles_down"][0]), grain_pebbles_down=corners,
           kinetic_over_MgR=drop["kinetic"] / mgr)
    assert drop["kinetic"] < 1e-6 * mgr
    assert max(weight_err) < 1e-3
    assert len(drop["pebbles_down"][0]) == len(rod) and rod_tilt < 1e-3
    assert corners == dim                       # a face (3D) / an edge (2D) of vertex pebbles
    assert np.ptp(x[drop["pebbles_down"][1], -1]) < 1e-3 * r[grain].mean()


def test_fixed_and_velocity_controlled_clumps(drop):
    from tidem.core.clumps import rotate_np

    h = drop["held"]
    # fixed: nothing moves, gravity or not
    assert np.array_equal(h["x"][0], h["x0"][0]) and np.array_equal(h["q"][0], h["q0"][0])
    assert np.array_equal(h["pebbles"], h["pebbles0"])
    # prescribed: x = x0 + v t (no fall), w held, turned by w t about w
    x_err = np.abs(h["x"][1] - (h["x0"][1] + h["v"] * h["t"])).max()
    assert x_err < 1e-12
    assert np.array_equal(h["w"][1], h["spin"])
    if drop["dim"] == 2:
        turn_err = abs(h["q"][1][0] - (h["q0"][1][0] + h["spin"][0] * h["t"]))
    else:
        ang = np.linalg.norm(h["spin"]) * h["t"]
        ax = h["spin"] / np.linalg.norm(h["spin"])
        rot = np.r_[math.cos(ang / 2), math.sin(ang / 2) * ax]
        expect = np.r_[rot[0] * h["q0"][1][0] - rot[1:] @ h["q0"][1][1:],
                       rot[0] * h["q0"][1][1:] + h["q0"][1][0] * rot[1:]
                       + np.cross(rot[1:], h["q0"][1][1:])]
        probe = np.eye(3)
        turn_err = np.abs(rotate_np(h["q"][1], probe) - rotate_np(expect, probe)).max()
    report(f"clump flags dim={drop['dim']}", prescribed_x_err=x_err, turn_err=turn_err)
    assert turn_err < 1e-9


def test_clump_energy_budget_closes(drop):
    closure = np.abs(drop["closure"]) / drop["gravity_work"]
    e = drop["e_end"]
    report(f"clump energy budget dim={drop['dim']}", max_closure=closure.max(),
           local_damping_share=e["local_damping"] / e["gravity_work"],
           friction_share=e["friction"] / e["gravity_work"])
    assert e["local_damping"] > 0.0 and e["gravity_work"] > 0.0
    assert closure.max() < 1e-2
