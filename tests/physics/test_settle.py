"""Checks 6 and 7: a deposited packing carries its weight on the floor, and the
energy budget of the deposition closes.

Set-up (physics_helpers.build_settle): a few hundred grains (radii 0.9-1.0 R, friction
0.5, restitution 0.5) rain from a loose lattice onto the floor of a box, with PFC local
damping 0.3 to settle; the side walls are frictionless, so they carry no vertical load.

Check 6, closed form (static equilibrium, Newton's second law for the whole
packing): sum over walls of the vertical force on them = M g, and with frictionless
side walls the floor alone carries it: F_floor = M g.  The floor force is averaged
over 200 steps once the packing is at rest (residual kinetic energy < 1e-3 M g R).

Check 7, the energy balance (e.g. the PFC energy partition, Itasca PFC manual
"energy tracing"; Poeschel & Schwager 2005 ch. 2): with fixed walls

    E_total = kinetic + strain + potential + friction + dashpot + local_damping + viscous
            = E_total(0)

closure error |E_total(t) - E_total(0)| / gravity_work(t) < 1e-2 at every sample (every
250 steps), gravity_work(t) being the potential energy released so far.
"""
import numpy as np
import pytest

from physics_helpers import report


@pytest.mark.parametrize("dim", [2, 3], ids=["2d", "3d"])
def test_floor_carries_the_weight(settled, dim):
    s = settled[dim]
    f = s["wall_force_mean"]                 # force ON each wall, (walls, dim)
    vertical = dim - 1
    floor = -f[s["base"], vertical]          # the grains push the floor down
    sides = np.delete(f, s["base"], axis=0)[:, vertical]
    report(f"settled packing dim={dim}", grains=s["n"], weight=s["weight"], floor_force=floor,
           rel_err=floor / s["weight"] - 1.0, side_vertical=np.abs(sides).sum(),
           kinetic_over_MgR=s["kinetic_end"] / s["mgr"])
    assert s["kinetic_end"] < 1e-3 * s["mgr"]                       # at rest
    assert abs(floor / s["weight"] - 1.0) < 5e-3                    # F_floor = M g
    assert np.abs(sides).sum() < 1e-9 * s["weight"]                 # frictionless sides
    assert np.abs(f.sum(axis=0)[:vertical]).max() < 5e-3 * s["weight"]   # no net side push


@pytest.mark.parametrize("dim", [2, 3], ids=["2d", "3d"])
def test_energy_budget_of_the_deposition_closes(settled, dim):
    s = settled[dim]
    closure = np.abs(np.array(s["closure"])) / np.array(s["gravity_work"])
    e = s["energy"][-1]
    released = e["gravity_work"]
    report(f"energy budget dim={dim}", samples=len(closure), max_closure=closure.max(),
           final_closure=closure[-1], gravity_work=released,
           friction_share=e["friction"] / released, dashpot_share=e["dashpot"] / released,
           local_damping_share=e["local_damping"] / released)
    # every channel took part
    for k in ("friction", "dashpot", "local_damping"):
        assert e[k] > 0.01 * released
    # the work of gravity is the potential released: the two trackers agree (round-off)
    drop = s["e_init"]["potential"] - e["potential"]
    assert abs(released - drop) < 1e-8 * released
    assert closure.max() < 1e-2
