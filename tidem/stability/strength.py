"""Factor of safety by strength reduction: divide the contact friction by F and
raise F until the criteria declare the slope failed.

The friction coefficient mu is tan of the contact friction angle, so dividing
it by F is the strength reduction of a Coulomb material, tan(phi_F) = tan(phi) / F
(Dawson et al. 1999 for the continuum version).  The trials go stepwise from
the stable slope: F = 1 + step, 1 + 2 step, ... each continued from the state
the last one left (the slope creeps a little at every reduction, as in the
continuum method), or with ``restart`` each from the released slope; the first
trial judged failed (or not stable within its steps) brackets the FoS, and
``refine`` bisections, each restarted from the last stable state, narrow the
bracket.  The FoS reported is the bracket's
middle.  A trial can lower the strength gradually (``ramp_steps``) and let the
packing settle at it (``settle_steps``) before its displacements are measured,
so that it fails only when the slope finds no new equilibrium.

For a cohesionless infinite slope FoS = tan(phi) / tan(beta) with phi the bulk
friction angle; in DEM the bulk angle is not proportional to the contact
friction (geometric interlocking adds to it), so the FoS of dividing mu by F
(``mode="contact"``) exceeds the bulk one.  ``mode="bulk"`` reduces the bulk
strength instead: trial F sets the contact friction to the mu_F of a measured
table phi(mu) (tidem.stability.bulk.PhiTable) with tan(phi(mu_F)) =
tan(phi(mu)) / F, so the FoS found is the bulk one; with a table, a contact
search also reports its bulk equivalent tan(phi(mu)) / tan(phi(mu / F_c)).
"""

from __future__ import annotations

import math

from . import criteria as C
from .slope import Fill, judge

__all__ = ["MODES", "strength_reduction", "reduce_strength", "reduced_frictions",
           "infinite_slope_fos"]

MODES = ("bulk", "contact")


def reduced_frictions(factor: float, base: dict, table=None) -> dict:
    """The contact frictions of trial ``factor``: ``base`` / F (no table), or the
    bulk reduction of the table (PhiTable.friction_for_factor)."""
    if table is None or factor == 1.0:
        return {name: mu / factor for name, mu in base.items()}
    return {name: table.friction_for_factor(mu, factor) for name, mu in base.items()}


def reduce_strength(fill: Fill, factor: float, base: dict, table=None):
    """Set every particle material's friction to its reduced value (the walls
    keep theirs)."""
    w = fill.world
    for name, mu in reduced_frictions(factor, base, table).items():
        w.set_material(name, friction=mu)


def _trial(fill: Fill, factor: float, base: dict, th: C.Thresholds, steps: int,
           check_every: int, min_steps: int, table=None, start: float = 1.0,
           ramp_steps: int = 0, settle_steps: int = 0) -> str:
    # The strength goes from F = start to F = factor over ramp_steps (a ramp, not a
    # sudden drop that shakes the packing), then settle_steps at F: a packing whose
    # friction is lowered rearranges and settles to a new equilibrium, which is not
    # failure.  Displacements are judged from the state after that window, so the
    # trial fails when the slope finds no new equilibrium (goes on moving), as
    # continuum and PFC strength reduction judge it (Dawson et al. 1999).
    w = fill.world
    n = max(1, -(-ramp_steps // check_every)) if ramp_steps > 0 else 0
    for k in range(1, n + 1):
        reduce_strength(fill, start + (factor - start) * k / n, base, table)
        w.run(steps=ramp_steps // n)
    reduce_strength(fill, factor, base, table)
    if settle_steps > 0:
        w.run(steps=settle_steps)
    fill.x_ref = w.positions.copy()     # failure: motion during this trial (after settling)
    res = judge(fill, th, max_steps=steps, check_every=check_every, min_steps=min_steps)
    return res.verdict


def strength_reduction(fill: Fill, th: C.Thresholds | None = None, step: float = 0.1,
                       max_factor: float = 3.0, refine: int = 2, trial_steps: int = 20_000,
                       check_every: int = 500, min_steps: int | None = None, log=None,
                       mode: str = "contact", table=None, restart: bool = False,
                       ramp_steps: int = 0, settle_steps: int = 0) -> dict:
    """FoS of a released, stable fill (see the module docstring).  Returns
    ``fos``, ``bracket`` [F stable, F failed] (F failed is None when the slope
    stands at ``max_factor``), ``trials`` (F, verdict) in order, and the
    frictions used; ``mode`` "bulk" (needs ``table``, a PhiTable) or "contact";
    with a table, ``bulk`` (the bulk FoS, its bracket, the table's angles) and
    ``contact`` (the same for the contact friction).  ``restart``: every trial
    starts from the released slope (F = 1) instead of the last trial's state, so
    a face that ravels a little at each reduction is not flattened trial after
    trial.  ``ramp_steps``: each trial lowers the strength gradually from the
    state it starts from (F = 1 with ``restart``, else the last stable F) to its
    own over that many steps; ``settle_steps``: then holds it that long before
    the displacements are measured, so a packing that settles to a new
    equilibrium is not judged failed, only one that goes on moving.  The fill is
    left in its last stable state, frictions restored."""
    th = th or C.Thresholds()
    if mode not in MODES:
        raise ValueError(f"strength reduction: mode {mode!r} is not one of {', '.join(MODES)}")
    if mode == "bulk" and table is None:
        raise ValueError("strength reduction: mode bulk needs a table phi(mu)")
    if not step > 0:
        raise ValueError(f"strength reduction: step must be > 0, got {step}")
    if ramp_steps < 0 or settle_steps < 0:
        raise ValueError("strength reduction: ramp_steps and settle_steps must be >= 0")
    if not max_factor > 1:
        raise ValueError(f"strength reduction: max_factor must be > 1, got {max_factor}")
    say = log or (lambda _m: None)
    w = fill.world
    base = {m["name"]: m["friction"] for m in w.materials if m["name"] != fill.walls_material}
    if mode == "bulk":
        reach = min(table.max_factor(mu) for mu in base.values())     # ValueError off the table
        if max_factor > reach:
            say(f"strength reduction: the table phi(mu) reaches F = {reach:.3f} at most "
                f"(max_factor {max_factor:g})")
            max_factor = reach
    bulk_table = table if mode == "bulk" else None
    min_steps = min(th.window_steps, trial_steps) if min_steps is None else min_steps
    trials = []
    state = {"stable": 1.0, "failed": None, "saved": fill.save()}
    released = state["saved"]

    def attempt(f: float) -> bool:
        """One trial at F = f; keeps the bracket and the last stable state."""
        if restart:
            fill.restore(released)
        word = _trial(fill, f, base, th, trial_steps, check_every, min_steps, bulk_table,
                      start=1.0 if restart else state["stable"], ramp_steps=ramp_steps,
                      settle_steps=settle_steps)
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
        fill.restore(state["saved"])      # (restart: attempt goes back to F = 1 itself)
        attempt(0.5 * (state["stable"] + state["failed"]))
    stable_f, failed_f, stable_state = state["stable"], state["failed"], state["saved"]
    fill.restore(stable_state)
    reduce_strength(fill, 1.0, base)
    fos = 0.5 * (stable_f + failed_f) if failed_f is not None else None
    out = {"fos": fos, "mode": mode, "bracket": [stable_f, failed_f], "trials": trials,
           "friction": base, "max_factor": max_factor, "step": step,
           "friction_at_failure": (reduced_frictions(failed_f, base, bulk_table)
                                   if failed_f else None)}
    if table is not None:
        out.update(_both_measures(out, base, table))
    return out


def _both_measures(out: dict, base: dict, table) -> dict:
    """The bracket in bulk and in contact terms (the search's own and the other):
    the reduced contact friction mu_F of each end, F_contact = mu / mu_F and
    F_bulk = tan(phi(mu)) / tan(phi(mu_F)), for the fill's material (the first
    of ``base``)."""
    name, mu = next(iter(base.items()))
    bulk_table = table if out["mode"] == "bulk" else None

    def ends(f):
        if f is None:
            return None, None, None
        mu_f = reduced_frictions(f, {name: mu}, bulk_table)[name]
        # at the table's end mu_F is 0: no finite contact factor
        return mu_f, (mu / mu_f if mu_f > 0 else None), table.bulk_factor(mu, mu_f)

    (m0, c0, b0), (m1, c1, b1) = ends(out["bracket"][0]), ends(out["bracket"][1])
    middle = (lambda a, b: 0.5 * (a + b) if a is not None and b is not None else None)
    return {"bulk": {"fos": middle(b0, b1), "bracket": [b0, b1],
                     "phi_deg": float(table.phi_deg(mu)), "kind": table.kind,
                     "phi_at_failure_deg": float(table.phi_deg(m1)) if m1 is not None else None},
            "contact": {"fos": middle(c0, c1), "bracket": [c0, c1],
                        "friction_bracket": [m0, m1]}}


def infinite_slope_fos(phi_deg: float, beta_deg: float) -> float:
    """tan(phi) / tan(beta): FoS of a dry cohesionless infinite slope."""
    return math.tan(math.radians(phi_deg)) / math.tan(math.radians(beta_deg))
