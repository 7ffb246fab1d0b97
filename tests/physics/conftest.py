"""Shared set-up of the physics verification tests.

Every test compares a measured number with a closed form.  Taichi compiles the
kernels once per World object, so each module builds few worlds (module-scoped
fixtures, one per dimension) and runs several independent experiments in one
world where the physics allows it (particles far apart never interact).

Run with ``-s`` to see the measured values (lines starting with ``[verify]``);
docs/verification.md lists them.
"""
import numpy as np
import pytest

pytest.importorskip("taichi")


@pytest.fixture(scope="session")
def arch():
    """The Taichi arch every world of this test run uses."""
    from tidem import backend

    return backend.arch()


@pytest.fixture(scope="session")
def settled():
    """Reference deposition runs, 2D then 3D, each world alone (checks 6-9).

    Every world of the determinism checks repeats exactly this call sequence:
    SETTLE_CHUNK-step run() calls, each followed by energy() (chunking decides when
    the neighbour list is rebuilt, and with it the summation order).
    """
    from physics_helpers import (SETTLE_CHUNK, SETTLE_DET_CHUNKS, SETTLE_TIME, build_settle,
                                 state_of, total_energy)

    out = {}
    for dim in (2, 3):
        w, base = build_settle(dim)
        e = w.energy()
        rec = {"e0": total_energy(e), "e_init": e, "closure": [], "t": [], "gravity_work": [],
               "energy": []}
        c = 0
        while w.time < SETTLE_TIME:
            w.run(steps=SETTLE_CHUNK)
            c += 1
            e = w.energy()
            rec["t"].append(w.time)
            rec["closure"].append(total_energy(e) - rec["e0"])
            rec["gravity_work"].append(e["gravity_work"])
            rec["energy"].append(e)
            if c == SETTLE_DET_CHUNKS:
                rec["det_state"] = state_of(w)
        # static load on the floor: the wall force averaged over 200 steps
        floor = []
        w.add_callback(lambda w: floor.append(w.wall_forces()), every=1)
        w.run(steps=200)
        f = np.array(floor)                         # (steps, walls, dim)
        rec.update(dim=dim, base=base, wall_force_mean=f.mean(axis=0), weight=9.81 * w.masses.sum(),
                   kinetic_end=w.energy()["kinetic"], n=w.n, dt=w.dt,
                   mgr=9.81 * w.masses.sum() * w.radii.mean())
        w.destroy()
        out[dim] = rec
    return out
