"""The diagnosis: calibrate the base model, locate the residual, score each effect on held-out data.

1. The measured curves are split into a calibration part and a held-out part (by confining
   pressure).  The base parameters are calibrated on the calibration part; the held-out
   gap G0 is the RMS of the scaled residual (seed 000 eq. 13 with q / q_peak and
   eps_v / max|eps_v|, :class:`tidem.calibrate.objective.LoadSteps`) on the held-out part.
   Or every pressure is held out in turn and the figures pooled (``"each"``,
   :func:`_cross_validate`).
2. Where the gap lies: the features of every curve (:mod:`.features`) measured against
   simulated, and the shares of the squared residual per strain range.
3. Each catalogued effect is added with its strength free and the base parameters
   refitted, on the calibration part only; its score is the held-out gap G_e it leaves.
4. The noise floor N is read off the data: the scatter of each scaled measured series
   from its second differences (for independent scatter of standard deviation s on a
   smooth curve the second difference has standard deviation sqrt(6) s; its median
   absolute value, times 1.4826, estimates that robustly against kinks such as a peak).  A model
   exact up to that scatter leaves an RMS of about N; the gap is called closed when it is
   below ``threshold = max(threshold_factor N, tolerance)`` (3 N by default: a residual
   three times the scatter is not scatter).  With repeat samples (DEM, ``seeds``) N is
   what they show instead: the held-out gap a base calibrated on a repeat sample's own
   curves leaves (:func:`null_gap`, with the screen), or their pairwise scatter at the
   held-out pressures (:func:`seed_noise`).
5. Verdict: ``none needed`` when G0 <= threshold; ``explained`` by the best effect when it
   helps (G0 - G_e > max(min_reduction G0, N)) and brings the gap below the threshold;
   otherwise ``unexplained remainder`` (naming the best effect's partial reduction when it
   helps at all) - the diagnosis never forces an effect onto a gap it does not close.

Fits run through a :class:`tidem.calibrate.cache.PointCache` (one file per point), by a
bounded least-squares on the simulator (``fitter: least_squares``, for smooth models) or
by :func:`tidem.calibrate.calibration.calibrate_curves` (``fitter: calibrate``: response
surfaces then Levenberg-Marquardt, for DEM curves and the calibration executors).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from ..calibrate.cache import PointCache
from ..calibrate.calibration import Method, Parameter, calibrate_curves
from ..calibrate.objective import LoadSteps
from ..io import CaseError
from .effects import Effect
from .features import curve_features, feature_gaps, residual_location

__all__ = ["Options", "noise_floor", "diagnose", "split_curves"]


@dataclass
class Options:
    load_steps: int = 20
    targets: tuple = ("q", "eps_v")
    threshold_factor: float = 3.0
    tolerance: float = 0.0
    min_reduction: float = 0.25
    fitter: str = "least_squares"        # least_squares | calibrate | screen
    method: dict = field(default_factory=dict)   # tidem.calibrate Method fields (fitter: calibrate)
    dim: int = 2
    fd_step: float = 0.1                 # fitter: screen (tidem.gap.screen)
    trust: float = 0.3
    refine: bool = True                  # fitter: screen: a chord step for the base and the leading effect
    search: int = 1                      # fitter: screen: fits per effect simulated (the best kept)
    seeds: tuple = ()                    # DEM: lab seeds of the repeat samples for the noise floor
    scan: dict = field(default_factory=dict)   # fitter: screen: effect name -> its scan doses (Effect.scan)

    def __post_init__(self):
        if self.fitter not in ("least_squares", "calibrate", "screen"):
            raise ValueError(f"diagnosis.fitter must be least_squares, calibrate or screen, got {self.fitter!r}")
        self.seeds = tuple(int(s) for s in self.seeds)
        if not isinstance(self.scan, dict):
            raise ValueError(f"diagnosis.scan must map effect names to lists of doses, got {self.scan!r}")
        try:
            self.scan = {str(k): tuple(sorted(float(d) for d in v)) for k, v in self.scan.items()}
        except (TypeError, ValueError):
            raise ValueError(f"diagnosis.scan must map effect names to lists of doses, got {self.scan!r}") from None

    def scanned(self, effects: list[Effect]) -> list[Effect]:
        """``effects`` with the scan doses of ``scan`` (which doses a DEM form can take
        depends on the lab case: the largest grain a box holds, how many grains break)."""
        import dataclasses

        return [dataclasses.replace(e, scan=self.scan[e.name]) if e.name in self.scan else e for e in effects]


def split_curves(curves, holdout_pressures):
    """(calibration curves, held-out curves): held out are those at ``holdout_pressures``."""
    held = [c for c in curves if any(math.isclose(c.sigma3, p, rel_tol=1e-6) for p in holdout_pressures)]
    if not held:
        raise CaseError("holdout.pressures", f"no curve at {', '.join(f'{p:g}' for p in holdout_pressures)} Pa "
                                             f"(the data have {', '.join(f'{c.sigma3:g}' for c in curves)})")
    cal = [c for c in curves if c not in held]
    if not cal:
        raise CaseError("holdout.pressures", "every curve is held out; none is left to calibrate on")
    return cal, held


def noise_floor(curves, targets=("q", "eps_v")) -> float:
    """RMS scatter of the scaled measured series, from their second differences (robust)."""
    variances = []
    for c in curves:
        for t in targets:
            y = np.asarray(c.q if t == "q" else c.eps_v, float)
            scale = c.q_peak if t == "q" else max(float(np.max(np.abs(y))), 1e-12)
            d2 = np.diff(y / scale, 2)
            if d2.size:
                variances.append((1.4826 * float(np.median(np.abs(d2)))) ** 2 / 6.0)
    return float(np.sqrt(np.mean(variances))) if variances else 0.0


class _Evaluator:
    """A simulator at ``pressures`` behind the point cache, one entry per pressure.

    Each pressure's curve is sheared on its own copy of the prepared sample, so it does
    not depend on which other pressures run with it: a point simulated for the
    calibration part at 200 and 400 kPa serves every part and cross-validation fold that
    needs either, and only the pressures missing from the cache are simulated
    (``make_sim(pressures)``: the simulator for those pressures)."""

    def __init__(self, make_sim, pressures, cache: PointCache):
        self.make_sim, self.pressures, self.cache = make_sim, tuple(float(p) for p in pressures), cache
        self.keys = {p: _sim_key(make_sim((p,))) for p in self.pressures}
        self.runs = 0

    def __call__(self, values: dict) -> dict:
        found = {p: self.cache.get(self.keys[p], values) for p in self.pressures}
        missing = tuple(p for p, hit in found.items() if hit is None)
        if missing:
            result = self.make_sim(missing)(values)
            self.runs += 1
            for p in missing:
                curve = next(c for c in result["curves"] if math.isclose(c["sigma3"], p, rel_tol=1e-9))
                found[p] = {**result, "curves": [curve]}
                self.cache.put(self.keys[p], values, found[p])
        first = found[self.pressures[0]]
        return {**first, "curves": [found[p]["curves"][0] for p in self.pressures]}


def _sim_key(sim) -> str:
    return sim.key() if hasattr(sim, "key") else type(sim).__name__


def _least_squares(steps, evaluate, params: list[Parameter]) -> dict:
    from scipy.optimize import least_squares

    x0 = np.array([p.initial for p in params], float)
    lo = np.array([p.lower if p.lower is not None else -np.inf for p in params]) / x0
    hi = np.array([p.upper if p.upper is not None else np.inf for p in params]) / x0
    names = [p.name for p in params]

    def residuals(x):
        values = dict(zip(names, map(float, np.clip(x, lo, hi) * x0)))
        return steps.residuals(steps.response(evaluate(values)))

    start = np.clip(np.ones(len(params)), lo + 1e-9, hi - 1e-9)
    best = least_squares(residuals, start, bounds=(lo, hi), diff_step=1e-4, x_scale=1.0, max_nfev=400)
    return dict(zip(names, map(float, best.x * x0)))


def _fit(steps, sim, evaluate, params, options, cache, log) -> dict:
    if options.fitter == "least_squares":
        return _least_squares(steps, evaluate, params)
    cal = calibrate_curves(steps, sim, params, Method(**options.method), cache=cache, log=log, progress=False)
    return dict(zip(cal.names, map(float, cal.values)))


def _strength_starts(effect: Effect, fitter: str) -> list[float]:
    """Where fits of an effect's strength start: its initial value, and for the cheap
    least-squares fitter also two points further into its range (a strong effect is
    otherwise missed from a start near neutral: the refitted base parameters absorb part
    of it first and the fit stops in a local minimum)."""
    if fitter != "least_squares":
        return [effect.initial]
    span = effect.upper - effect.lower
    return [effect.initial, effect.lower + 0.25 * span, effect.lower + 0.6 * span]


def _fit_effect(steps, sim, evaluate, starts, effect, options, cache, log) -> dict:
    best, best_J = None, math.inf
    cheap = options.fitter == "least_squares"
    for start in starts if cheap else starts[:1]:
        for s0 in _strength_starts(effect, options.fitter):
            params = start + [Parameter(effect.parameter, s0, effect.lower, effect.upper)]
            values = _fit(steps, sim, evaluate, params, options, cache, log)
            J = steps.objective(steps.response(evaluate(values)))
            if J < best_J:
                best, best_J = values, J
    return best


def _features(steps, result, dim) -> list[dict]:
    """Per curve: measured and simulated features and their normalised gaps."""
    out = []
    for c, s in zip(steps.curves, steps.match(result)):
        m = curve_features(c.eps1, c.q, c.eps_v, dim)
        f = curve_features(s["eps1"], s["q"], s.get("eps_v"), dim)
        out.append({"sigma3": c.sigma3, "measured": m, "simulated": f, "gap": feature_gaps(m, f)})
    return out


def _judge(part_steps, evaluate, values, dim) -> dict:
    result = evaluate(values)
    response = part_steps.response(result)
    return {"rms": part_steps.objective(response), "result": result,
            "location": residual_location(part_steps, response),
            "features": _features(part_steps, result, dim)}


def seed_noise(steps: dict, evaluate: dict, replicates: list, values: dict) -> float:
    """The noise floor from repeat samples: the RMS of the scaled difference between the
    responses of every pair of samples at the same ``values``, the simulator's own
    (``evaluate``) and the repeat ones (``replicates``: evaluators by part, for the parts
    they hold): what a model exact but for its sample leaves (a DEM sample's curve is
    chaotic in its parameters and packing).  Every pair counts (three pairs from two
    repeat samples, not two).  The diagnosis asks it of the held-out part, whose RMS it
    is compared with (a small sample's scatter differs much between pressures, docs/gap.md)."""
    from itertools import combinations

    parts = [part for part in steps if all(part in rep for rep in replicates)]
    # one sample after the other (a DEM simulator prepares a sample again when the seed changes)
    samples = [{part: steps[part].response(evaluate[part](values)) for part in parts}]
    samples += [{part: steps[part].response(rep[part](values)) for part in parts} for rep in replicates]
    squares = [float(np.mean(((a[part] - b[part]) / steps[part].scales) ** 2))
               for a, b in combinations(samples, 2) for part in parts]
    return float(np.sqrt(np.mean(squares)))


def null_gap(own_steps: dict, evaluate: dict, replicates: list, base_params: list[Parameter],
             options: Options) -> float:
    """The noise floor of a screened diagnosis (``fitter: screen``) from repeat samples:
    each repeat sample's curves at the base's start (``replicates``: evaluators by part)
    taken as the measured data (on the strain range of ``own_steps``, the real data's),
    the base calibrated on their calibration part by the screen (the same shared points,
    so nothing more is simulated for it) and its fitted point simulated on the held-out
    part: the RMS over the repeat samples of the held-out gap it leaves.  That is the gap calibration leaves where no effect is
    missing: the samples' scatter and what a fit to scattered calibration curves adds
    to it (a small sample's sensitivities are themselves partly scatter)."""
    from ..calibrate.data import Curve
    from .screen import Screen

    start = {p.name: p.initial for p in base_params}
    # a repeat sample's curves resampled to the measured curves' strain range (41 points),
    # so every simulated curve reaches their load steps
    grid = {part: np.linspace(0.0, s.max_strain, 41) for part, s in own_steps.items()}

    def measured(part, c):
        x, g = np.asarray(c["eps1"], float), grid[part]
        return Curve(c["sigma3"], g, np.interp(g, x, c["q"]), np.interp(g, x, c["eps_v"]))

    squares = []
    for rep in replicates:
        steps = {part: LoadSteps([measured(part, c) for c in rep[part](start)["curves"]],
                                 options.load_steps, tuple(options.targets)) for part in ("calibration", "held_out")}
        values = Screen(steps, evaluate, base_params, [], options.fd_step, options.trust).fit_base()["values"]
        squares.append(steps["held_out"].objective(steps["held_out"].response(evaluate["held_out"](values))) ** 2)
    return float(np.sqrt(np.mean(squares)))


def _or_failed(cal, values, log) -> float:
    """The calibration RMS of a searched point, infinite where its case cannot be made
    (a new grain size whose sample the random insertion cannot place, say)."""
    try:
        return cal(values)
    except CaseError as exc:
        log(f"not simulated ({exc})")
        return math.inf


def _fit_screen(steps, evaluate, base_params, effects, options, log):
    """Base values and per effect the fitted values (``fitter: screen``, :mod:`.screen`)."""
    from .screen import Screen

    screen = Screen(steps, evaluate, base_params, effects, options.fd_step, options.trust, log=log)
    cal = lambda v: steps["calibration"].objective(steps["calibration"].response(evaluate["calibration"](v)))
    first = screen.fit_base()["values"]
    base = min((first, screen.chord(first)), key=cal) if options.refine else first
    fitted = {}
    for e in effects:
        # the best few fits by the linear model, simulated; the one of least calibration
        # RMS kept (search 1: the interpolated optimum alone, not simulated here)
        found = [f["values"] for f in screen.candidates(e, options.search)]
        fitted[e.name] = found[0] if len(found) == 1 else min(found, key=lambda v: _or_failed(cal, v, log))
        if len(found) > 1:
            log(f"{e.name}: {len(found)} doses simulated ("
                + ", ".join(f"{v[e.parameter]:.3g}" for v in found) + f"), {fitted[e.name][e.parameter]:.3g} kept")
    return screen, base, fitted, cal


def _diagnose_split(curves, make_sim, base_params, effects, holdout_pressures, options, cache, log,
                    replicates) -> dict:
    """The diagnosis on one split: calibrated without the curves at ``holdout_pressures``,
    judged on them."""
    t0 = time.perf_counter()
    cal_curves, held_curves = split_curves(curves, holdout_pressures)
    steps = {"calibration": LoadSteps(cal_curves, options.load_steps, tuple(options.targets)),
             "held_out": LoadSteps(held_curves, options.load_steps, tuple(options.targets))}
    sims = {part: make_sim(s.pressures) for part, s in steps.items()}
    evaluate = {part: _Evaluator(make_sim, s.pressures, cache) for part, s in steps.items()}
    scatter = None
    if replicates:
        # on the held-out part: the verdict compares the held-out RMS with it
        reps = [{"held_out": _Evaluator(r, steps["held_out"].pressures, cache)} for r in replicates]
        noise = scatter = seed_noise(steps, evaluate, reps, {p.name: p.initial for p in base_params})
        log(f"sample scatter of {len(reps) + 1} samples at the held-out "
            + ", ".join(f"{p / 1e3:g}" for p in steps["held_out"].pressures) + f" kPa: {scatter:.3g}")
        if options.fitter == "screen":
            for rep, r in zip(reps, replicates):
                rep["calibration"] = _Evaluator(r, steps["calibration"].pressures, cache)
            noise = null_gap(steps, evaluate, reps, base_params, options)
            log(f"noise floor (held-out RMS the base leaves when calibrated on a repeat sample): {noise:.3g}")
    else:
        noise = noise_floor(curves, options.targets)
    threshold = max(options.threshold_factor * noise, options.tolerance)

    log("calibrating the base model on " + ", ".join(f"{p / 1e3:g}" for p in steps["calibration"].pressures)
        + " kPa")
    if options.fitter == "screen":
        screen, base_values, fitted, cal_rms = _fit_screen(steps, evaluate, base_params, effects, options, log)
    else:
        base_values = _fit(steps["calibration"], sims["calibration"], evaluate["calibration"], base_params,
                           options, cache, log)
    base = {"parameters": base_values,
            **{part: _judge(steps[part], evaluate[part], base_values, options.dim) for part in steps}}
    G0 = base["held_out"]["rms"]
    log(f"base: held-out RMS {G0:.4g} (calibration {base['calibration']['rms']:.4g}; noise floor {noise:.3g}, "
        f"threshold {threshold:.3g})")

    scored = []
    # base parameters start at their calibrated values, and (least squares) at the user's start
    starts = [[Parameter(p.name, base_values[p.name], p.lower, p.upper) for p in base_params], base_params]

    def score(effect, values):
        judged = {part: _judge(steps[part], evaluate[part], values, options.dim) for part in steps}
        G = judged["held_out"]["rms"]
        helps = (G0 - G) > max(options.min_reduction * G0, noise)
        log(f"{effect.name}: {effect.parameter} = {values[effect.parameter]:.4g}, held-out RMS {G:.4g} "
            f"({100 * (1 - G / G0):.0f} % less)")
        return {"effect": effect.name, "parameter": effect.parameter, "strength": values[effect.parameter],
                "parameters": values, "held_out_rms": G, "calibration_rms": judged["calibration"]["rms"],
                "reduction": 1.0 - G / G0 if G0 > 0 else 0.0, "helps": bool(helps), **judged}

    for effect in effects:
        if options.fitter == "screen":
            values = fitted[effect.name]
        else:
            values = _fit_effect(steps["calibration"], sims["calibration"], evaluate["calibration"], starts,
                                 effect, options, cache, log)
        try:
            scored.append(score(effect, values))
        except CaseError as exc:     # its fitted case cannot be made (a grain size the box cannot hold)
            log(f"{effect.name}: {effect.parameter} = {values[effect.parameter]:.4g} not simulated, left out ({exc})")
    scored.sort(key=lambda s: s["held_out_rms"])
    if options.fitter == "screen" and options.refine and scored:
        # the leading candidate's refit: a chord step from its screened point, kept when it
        # fits the calibration curves better (never judged on the held-out ones)
        effect = next(e for e in effects if e.name == scored[0]["effect"])
        refined = screen.chord(scored[0]["parameters"], effect)
        if cal_rms(refined) < scored[0]["calibration_rms"]:
            log(f"{effect.name}: refined")
            scored[0] = score(effect, refined)
            scored.sort(key=lambda s: s["held_out_rms"])
    runs = sum(e.runs for e in evaluate.values())
    return {**_verdict(G0, scored, noise, threshold), "sample_scatter": scatter,
            "calibration_pressures": steps["calibration"].pressures,
            "held_out_pressures": steps["held_out"].pressures,
            "base": base, "ranking": scored, "simulations": runs, "cache_hits": cache.hits,
            "wall_seconds": round(time.perf_counter() - t0, 2), "_steps": steps}


def _verdict(G0, ranking, noise, threshold) -> dict:
    """None needed, explained by the best effect, or an unexplained remainder (module docstring, 5)."""
    best = ranking[0] if ranking else None
    if G0 <= threshold:
        verdict, explanation = "none needed", None
    elif best is not None and best["helps"] and best["held_out_rms"] <= threshold:
        verdict, explanation = "explained", best["effect"]
    else:
        verdict, explanation = "unexplained remainder", None
    return {"verdict": verdict, "effect": explanation,
            "best_partial": best["effect"] if best is not None and best["helps"] and explanation is None else None,
            "noise_floor": noise, "threshold": threshold}


def _pooled(values) -> float:
    """The RMS over folds of per-fold RMS values: the RMS over all their residuals (every
    fold holds out one curve of the same number of load steps)."""
    return float(np.sqrt(np.mean(np.square(values))))


def _out_of_fold(steps, entries, dim) -> dict:
    """Every curve judged as simulated by the fit that did not see it (``entries``: per
    fold, the judged entry whose held-out part is that fold's)."""
    curves = [c for e in entries for c in e["held_out"]["result"]["curves"]]
    result = {"curves": curves}
    response = steps.response(result)
    return {"rms": steps.objective(response), "result": result, "location": residual_location(steps, response),
            "features": _features(steps, result, dim)}


def _cross_validate(curves, make_sim, base_params, effects, options, cache, log, replicates) -> dict:
    """Leave-one-pressure-out: one diagnosis per confining pressure, calibrated on the
    others and judged on it; the base's and each effect's held-out RMS, the noise floor
    and the sample scatter pooled over the folds, and the verdict on the pooled figures.
    An effect that acts at some pressures only is judged where it acts (a single split
    judges it at one pressure), at about as many simulations again per fold as one split
    (the screen's points are shared: the cache holds one entry per pressure)."""
    t0 = time.perf_counter()
    pressures = sorted({c.sigma3 for c in curves})
    if len(pressures) < 3:
        raise CaseError("holdout.pressures", f"each: cross-validation needs at least 3 confining pressures "
                                             f"(the data have {len(pressures)})")
    folds = []
    for p in pressures:
        log(f"fold: {p / 1e3:g} kPa held out")
        folds.append(_diagnose_split(curves, make_sim, base_params, effects, [p], options, cache,
                                     lambda m, p=p: log(f"[{p / 1e3:g} kPa] {m}"), replicates))
    steps = LoadSteps([f["_steps"]["held_out"].curves[0] for f in folds], options.load_steps,
                      tuple(options.targets))
    noise = _pooled([f["noise_floor"] for f in folds])
    threshold = max(options.threshold_factor * noise, options.tolerance)
    scatter = [f["sample_scatter"] for f in folds]
    mean = lambda dicts: {k: float(np.mean([d[k] for d in dicts])) for k in dicts[0]}
    base = {"parameters": mean([f["base"]["parameters"] for f in folds]),
            "calibration": {"rms": _pooled([f["base"]["calibration"]["rms"] for f in folds])},
            "held_out": _out_of_fold(steps, [f["base"] for f in folds], options.dim)}
    G0 = base["held_out"]["rms"]
    scored = []
    for name in [r["effect"] for r in folds[0]["ranking"]]:
        per = [next((r for r in f["ranking"] if r["effect"] == name), None) for f in folds]
        if any(r is None for r in per):      # left out of a fold (its case could not be made)
            continue
        held = _out_of_fold(steps, per, options.dim)
        G, calibration = held["rms"], _pooled([r["calibration_rms"] for r in per])
        scored.append({"effect": name, "parameter": per[0]["parameter"],
                       "strength": float(np.mean([r["strength"] for r in per])),
                       "fold_strengths": [r["strength"] for r in per],
                       "parameters": mean([r["parameters"] for r in per]), "held_out_rms": G,
                       "calibration_rms": calibration, "reduction": 1.0 - G / G0 if G0 > 0 else 0.0,
                       "helps": bool((G0 - G) > max(options.min_reduction * G0, noise)),
                       "calibration": {"rms": calibration}, "held_out": held})
    scored.sort(key=lambda s: s["held_out_rms"])
    log(f"pooled over {len(folds)} folds: base held-out RMS {G0:.4g}, noise floor {noise:.3g}, threshold "
        f"{threshold:.3g}; " + ", ".join(f"{r['effect']} {r['held_out_rms']:.4g}" for r in scored))
    return {**_verdict(G0, scored, noise, threshold),
            "sample_scatter": None if None in scatter else _pooled(scatter),
            "calibration_pressures": pressures, "held_out_pressures": pressures,
            "folds": [_fold_summary(f) for f in folds],
            "base": base, "ranking": scored, "simulations": sum(f["simulations"] for f in folds),
            "cache_hits": cache.hits, "wall_seconds": round(time.perf_counter() - t0, 2),
            "_steps": {"held_out": steps}}


def _fold_summary(fold) -> dict:
    return {"held_out_pressures": fold["held_out_pressures"], "noise_floor": fold["noise_floor"],
            "verdict": fold["verdict"], "effect": fold["effect"],
            "base": {"parameters": fold["base"]["parameters"], "calibration_rms": fold["base"]["calibration"]["rms"],
                     "held_out_rms": fold["base"]["held_out"]["rms"]},
            "ranking": [{k: r[k] for k in ("effect", "strength", "parameters", "held_out_rms", "calibration_rms")}
                        for r in fold["ranking"]]}


EACH = "each"   # holdout.pressures: each: every pressure held out in turn


def diagnose(curves, make_sim, base_params: list[Parameter], effects: list[Effect], holdout_pressures,
             options: Options | None = None, cache: PointCache | None = None, log=None,
             replicates=()) -> dict:
    """The gap diagnosis of measured ``curves`` (see the module docstring).

    ``holdout_pressures``: the confining pressures held out, or ``"each"`` for
    leave-one-pressure-out cross-validation (:func:`_cross_validate`);
    ``make_sim(pressures)``: the simulator for those confining pressures, taking the
    base parameters and the effects' parameters (:mod:`.effects`); ``replicates``: the
    same for repeat samples (other lab seeds), whose scatter at the base's starting
    values is then the noise floor (:func:`seed_noise`) instead of the data's own."""
    options = options or Options()
    effects = options.scanned(effects)
    cache = PointCache(None) if cache is None else cache   # an empty cache is falsy (len 0)
    log = log or (lambda message: None)
    if isinstance(holdout_pressures, str):
        if holdout_pressures != EACH:
            raise CaseError("holdout.pressures", f"a list of pressures or {EACH!r}, got {holdout_pressures!r}")
        return _cross_validate(curves, make_sim, base_params, effects, options, cache, log, replicates)
    return _diagnose_split(curves, make_sim, base_params, effects, holdout_pressures, options, cache, log,
                           replicates)
