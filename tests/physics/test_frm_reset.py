"""Fragment replacement: a test on a restored sample draws what it drew alone.

Expected: the strengths drawn at each attach and the fragment sets' orientations of the
breaks after it are bitwise the same after reset() as on the first run (the random
generator restarts at the seed), and another seed draws other strengths.

Why it matters: a lab case shears every confining pressure on a copy of one prepared
sample, and the gap diagnosis's point cache holds each pressure's curve alone
(tidem.gap.diagnosis._Evaluator).  A generator that went on from the previous test would
give a pressure's crushable curve strengths that depend on which pressures, and which
points, the process ran before it.
"""
import numpy as np

from tidem.breakage import FragmentReplacement, WeibullStrength

R = 0.01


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


def test_reset_restarts_the_random_draws():
    import tidem

    w = tidem.World(dim=2, domain=([-0.1, -0.1], [0.1, 0.1]), gravity=[0, 0], dt=1e-6, capacity=64, seed=0)
    w.add_material("rock", 2650.0, kn=1e7, friction=0.5)
    grains = np.c_[np.linspace(-0.08, 0.08, 6), np.zeros(6)]
    w.add_particles(grains, R, material="rock")
    saved = w.state()
    # strength far above any load: only the explicit breaks happen
    law = WeibullStrength(m=2.65, sigma0=1e12, d0=2 * R)
    frm = FragmentReplacement(w, law, d_min=0.0, seed=3, reserve=8.0)
    first, second = _run(frm, w, saved), _run(frm, w, saved)
    other = FragmentReplacement(w, law, d_min=0.0, seed=4, reserve=8.0)
    drawn_other, _ = _run(other, w, saved)
    w.destroy()
    assert first[0].shape == (6,) and np.array_equal(first[0], second[0])
    assert first[1].shape == (12, 2) and np.array_equal(first[1], second[1])
    assert not np.array_equal(first[0], drawn_other)
