"""Checks 8 and 9: reproducibility on the CPU, and independence of several worlds.

Expected difference: exactly zero in both checks.

Check 8: the CPU step is deterministic (pair forces by x-slab colour with plain
stores, cells sorted by particle index: see world.py), so a second World with the
same set-up (same numpy seed, same materials and walls) and the same call sequence
reproduces the reference run bitwise: positions, velocities and spins.

Check 9: every World owns its fields (FieldsBuilder trees); a 2D and a 3D world
alive at the same time and stepped alternately, chunk by chunk, end bitwise equal
to the reference runs made one world at a time (conftest.settled).

To keep the World count (each compiles its kernels) small, the second runs of check
8 are the interleaved worlds of check 9: one comparison serves both, and a failure
of either property fails it.  The states are compared after SETTLE_DET_CHUNKS run()
calls of SETTLE_CHUNK steps: the grains have landed and collide with friction and
damping by then, so any change of summation order would show.
"""
import numpy as np
import pytest

from physics_helpers import (RADIUS, SETTLE_CHUNK, SETTLE_DET_CHUNKS, build_settle, report,
                             state_of)


@pytest.fixture(scope="module")
def rerun(arch):
    if arch != "cpu":
        pytest.skip("bitwise reproducibility is a property of the CPU backend "
                    "(the GPU pair loop adds forces atomically, in no fixed order)")
    worlds = {dim: build_settle(dim) for dim in (2, 3)}        # both alive from here on
    start = {dim: w.positions for dim, (w, _) in worlds.items()}
    schedule = []
    for w, _ in worlds.values():
        w.energy()
    for _ in range(SETTLE_DET_CHUNKS):
        for dim, (w, _) in worlds.items():
            w.run(steps=SETTLE_CHUNK)
            w.energy()
            schedule.append((dim, w.step_count))
    out = {dim: {"state": state_of(w), "start": start[dim]} for dim, (w, _) in worlds.items()}
    out["schedule"] = schedule
    for w, _ in worlds.values():
        w.destroy()
    return out


def _diff(a: dict, b: dict) -> dict:
    return {k: float(np.abs(a[k] - b[k]).max()) for k in a}


@pytest.mark.parametrize("dim", [2, 3], ids=["2d", "3d"])
def test_same_seed_same_state(settled, rerun, dim):
    """Check 8: the second run of the same set-up is bitwise the first."""
    diff = _diff(rerun[dim]["state"], settled[dim]["det_state"])
    moved = float(np.abs(rerun[dim]["state"]["x"] - rerun[dim]["start"]).max())
    report(f"repeat run dim={dim}", steps=SETTLE_DET_CHUNKS * SETTLE_CHUNK,
           largest_move_over_R=moved / RADIUS, **{f"max_abs_diff_{k}": d for k, d in diff.items()})
    assert moved > 1.0 * RADIUS            # the grains fell and collided: a real test
    assert all(d == 0.0 for d in diff.values())


def test_interleaved_2d_and_3d_worlds(settled, rerun):
    """Check 9: a 2D and a 3D world stepped alternately equal the separate runs."""
    dims = [d for d, _ in rerun["schedule"]]
    assert dims == [2, 3] * SETTLE_DET_CHUNKS                  # really interleaved
    for dim in (2, 3):
        diff = _diff(rerun[dim]["state"], settled[dim]["det_state"])
        report(f"interleaved worlds dim={dim}", **{f"max_abs_diff_{k}": d for k, d in diff.items()})
        assert all(d == 0.0 for d in diff.values())
