"""Factor of safety by strength reduction: divide the contact friction by F and
raise F until the criteria declare the slope failed.

The friction coefficient mu is tan of the contact friction angle, so dividing
it by F is the strength reduction of a Coulomb material, tan(phi_F) = tan(phi) / F
(Dawson et al. 1999 for the continuum version).  The trials go stepwise from
the stable slope: F = 1 + step, 1 + 2 step, ... each continued from the state
the last one left (the slope creeps a little at every reduction, as in the
continuum method); the first trial judged failed (or not stable within its
steps) brackets the FoS, and ``refine`` bisections, each restarted from the
last stable state, narrow the bracket.  The FoS reported is the bracket's
middle.

For a cohesionless infinite slope FoS = tan(phi) / tan(beta) with phi the bulk
friction angle; in DEM the bulk angle is not proportional to the contact
friction (geometric interlocking adds to it), so the micro FoS found here is an
upper estimate of the bulk one where interlocking is strong.
"""

from __future__ import annotations

import math

from . import criteria as C
from .slope import Fill, judge

__all__ = ["strength_reduction", "reduce_strength", "infinite_slope_fos"]


def reduce_strength(fill: Fill, factor: float, base: dict):
    """Set every particle material's friction to its ``base`` value / ``factor``
    (the walls keep theirs)."""
    w = fill.world
    for name, mu in base.items():
        w.set_material(name, friction=mu / factor)


def _trial(fill: Fill, factor: float, base: dict, th: C.Thresholds, steps: int,
           check_every: int, min_steps: int) -> str:
    reduce_strength(fill, factor, base)
    fill.x_ref = fill.world.positions.copy()     # failure: motion during this trial
    res = judge(fill, th, max_steps=steps, check_every=check_every, min_steps=min_steps)
    return res.verdict


def strength_reduction(fill: Fill, th: C.Thresholds | None = None, step: float = 0.1,
                       max_factor: float = 3.0, refine: int = 2, trial_steps: int = 20_000,
                       check_every: int = 500, min_steps: int | None = None, log=None) -> dict:
    """FoS of a released, stable fill (see the module docstring).  Returns
    ``fos``, ``bracket`` [F stable, F failed] (F failed is None when the slope
    stands at ``max_factor``), ``trials`` (F, verdict) in order, and the
    frictions used.  The fill is left in its last stable state, frictions
    restored."""
    th = th or C.Thresholds()
    if not step > 0:
        raise ValueError(f"strength reduction: step must be > 0, got {step}")
    if not max_factor > 1:
        raise ValueError(f"strength reduction: max_factor must be > 1, got {max_factor}")
    say = log or (lambda _m: None)
    w = fill.world
    base = {m["name"]: m["friction"] for m in w.materials if m["name"] != fill.walls_material}
    min_steps = min(th.window_steps, trial_steps) if min_steps is None else min_steps
    trials = []
    state = {"stable": 1.0, "failed": None, "saved": fill.save()}

    def attempt(f: float) -> bool:
        """One trial at F = f; keeps the bracket and the last stable state."""
        word = _trial(fill, f, base, th, trial_steps, check_every, min_steps)
        trials.append((f, word))
        say(f"strength reduction: F = {f:.3f}: {word}")
        if word == "stable":
            state.update(stable=f, saved=fill.save())
        else:
            state["failed"] = f
        return word == "stable"

    n = int(math.floor((max_factor - 1.0) / step + 1e-9))
    for k in range(1, n + 1):
        if not attempt(1.0 + k * step):
            break
    for _ in range(refine if state["failed"] is not None else 0):
        fill.restore(state["saved"])
        attempt(0.5 * (state["stable"] + state["failed"]))
    stable_f, failed_f, stable_state = state["stable"], state["failed"], state["saved"]
    fill.restore(stable_state)
    reduce_strength(fill, 1.0, base)
    fos = 0.5 * (stable_f + failed_f) if failed_f is not None else None
    return {"fos": fos, "bracket": [stable_f, failed_f], "trials": trials,
            "friction": base, "max_factor": max_factor, "step": step,
            "friction_at_failure": {k: v / failed_f for k, v in base.items()} if failed_f else None}


def infinite_slope_fos(phi_deg: float, beta_deg: float) -> float:
    """tan(phi) / tan(beta): FoS of a dry cohesionless infinite slope."""
    return math.tan(math.radians(phi_deg)) / math.tan(math.radians(beta_deg))
