"""Fragment replacement: a test on a restored sample draws what it drew alone, with the
breakage settings it was given.

Expected: the strengths drawn at each attach and the fragment sets' orientations of the
breaks after it are bitwise the same after reset() as on the first run (the random
generator restarts at the seed), and another seed draws other strengths.  The lab
runner's replacement kept on a sample (tidem.lab.cases.start_breakage) is made again
when a run's breakage section differs (another Weibull sigma0: every strength then
scales with it, the same quantiles drawn), on the same particle-stress kernels.

Why it matters: a lab case shears every confining pressure on a copy of one prepared
sample, and the gap diagnosis's point cache holds each pressure's curve alone
(tidem.gap.diagnosis._Evaluator).  A generator that went on from the previous test would
give a pressure's crushable curve strengths that depend on which pressures, and which
points, the process ran before it.
"""
from types import SimpleNamespace

import numpy as np
import pytest

from tidem.breakage import FragmentReplacement, WeibullStrength

R = 0.01
SIGMA0 = 1e12          # strength far above any load: only the explicit breaks happen


def _run(frm, world, saved):
    """One test on the restored sample: attach (draw strengths), break two grains; the
    strengths and the fragments' positions."""
    world.load_state(saved)
    frm.reset()
    frm.attach()
    strengths = frm.strength.copy()
    events = frm.break_particles([0, 1])
    frags = np.concatenate([e["fragments"] for e in events])
    placed = world.positions[frags].copy()
    frm.detach()
    return strengths, placed


@pytest.fixture(scope="module")
def world():
    import tidem

    w = tidem.World(dim=2, domain=([-0.1, -0.1], [0.1, 0.1]), gravity=[0, 0], dt=1e-6, capacity=64, seed=0)
    w.add_material("rock", 2650.0, kn=1e7, friction=0.5)
    w.add_particles(np.c_[np.linspace(-0.08, 0.08, 6), np.zeros(6)], R, material="rock")
    yield w, w.state()
    w.destroy()


def test_reset_restarts_the_random_draws(world):
    w, saved = world
    law = WeibullStrength(m=2.65, sigma0=SIGMA0, d0=2 * R)
    frm = FragmentReplacement(w, law, d_min=0.0, seed=3, reserve=8.0)
    first, second = _run(frm, w, saved), _run(frm, w, saved)
    other = FragmentReplacement(w, law, d_min=0.0, seed=4, reserve=8.0, stress=frm.stress)
    drawn_other, _ = _run(other, w, saved)
    w.load_state(saved)
    assert first[0].shape == (6,) and np.array_equal(first[0], second[0])
    assert first[1].shape == (12, 2) and np.array_equal(first[1], second[1])
    assert not np.array_equal(first[0], drawn_other)


def test_a_run_with_another_strength_gets_a_replacement_of_its_own(world):
    from tidem.lab.cases import start_breakage

    w, saved = world
    w.load_state(saved)
    sample = SimpleNamespace(world=w, material="rock")
    section = {"model": "frm", "m": 2.65, "sigma0": SIGMA0, "d0": 2 * R, "n_d": 3.0, "d_min": 0.0,
               "check_every": 50, "expand_stages": 4, "expand_interval": 20, "relax_steps": 100,
               "clamp_speed": None, "reserve": 8.0, "growth": "free", "growth_overlap": 0.02}
    runs = []
    for sigma0 in (SIGMA0, SIGMA0, 0.5 * SIGMA0):
        frm = start_breakage({"breakage": {**section, "sigma0": sigma0}, "seed": 3}, sample)[0]
        runs.append((frm, frm.strength.copy()))
        frm.detach()
    (first, s1), (again, s2), (weaker, s3) = runs
    assert again is first and np.array_equal(s1, s2)
    assert weaker is not first and weaker.stress is first.stress and weaker.strength_law.sigma0 == 0.5 * SIGMA0
    assert s3 == pytest.approx(0.5 * s1, rel=1e-12)
