"""The calibration driver: measured curves in, calibrated parameters out.

Two methods, both on normalised parameters x_bar = x / x_tilde around the current
guess x_tilde (seed 000 eq. 4-5):

``seed000`` (seed 000 §3, exactly, pass by pass): the 7-point one-factor design
  with delta = 0.1 (eq. 6-12; 2 n + 1 points for n parameters), a quadratic
  surface without cross terms per load step (eq. 3), the RMS objective on the
  surface (eq. 13) minimised by BFGS without bounds.  The paper makes one pass
  from a guess close to the answer; here the pass is repeated from its optimum
  (``iterations``) until the optimum moves less than ``tol``, each move held
  within ``3 delta`` (the surface is not extrapolated further than that).

``improved``: a central composite (or Box-Behnken) design with cross terms,
  fitted by least squares to every point simulated so far near the centre,
  minimised by L-BFGS-B inside the parameter bounds and a trust region of
  ``2 delta`` that halves when the optimum lies well inside it; then a
  surrogate-free refinement: Levenberg-Marquardt steps on the simulator itself
  (n + 1 parallel simulations a step: the point and its forward-difference
  neighbours), the residuals and Jacobian fitted to every point simulated near
  the step (``jacobian_radius``; 0: two-point forward differences), whose last
  Jacobian gives each parameter's standard error.

``pressure_dependence``: ``independent`` fits one parameter set to every
curve together (residuals scaled by each curve's peak deviator);
``per_pressure`` calibrates each confining pressure alone, as seed 000 does,
and fits the power laws k = alpha (sigma3 / Pa)^beta of seed 000 eq. 14-16
(:func:`tidem.calibrate.fits.fit_pressure_dependence`) to the results.
"""

from __future__ import annotations

import copy
import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .cache import PointCache
from .design import SEED000_DELTA, make_design
from .executors import make_executor, run_batch
from .objective import LoadSteps
from .optimise import finite_difference_points, lm_step, minimise, uncertainty
from .surface import QuadraticSurface, n_terms

__all__ = ["Parameter", "Method", "Calibration", "calibrate_curves", "surface_objective", "simulate_points",
           "prepare_lab_case", "run_calibration", "resolve_calibrate_case", "builtin_calibrate_cases"]


@dataclass
class Parameter:
    """One calibrated parameter: its name (:mod:`.simulator`), starting value and bounds."""

    name: str
    initial: float
    lower: float | None = None
    upper: float | None = None


@dataclass
class Method:
    type: str = "improved"               # seed000 | improved
    design: str | None = None            # default: one_factor (seed000), central_composite (improved)
    delta: float = SEED000_DELTA
    cross_terms: bool | None = None      # default: False (seed000), True (improved)
    iterations: int = 8
    tol: float | None = None             # default: 0.005 (seed000), 0.02 (improved: refinement follows)
    trust: float | None = None           # move limit per pass in delta units (3 seed000, 2 improved)
    refine_iterations: int = 3           # improved only
    fd_step: float = 0.02
    min_delta: float = 0.025
    jacobian_radius: float = 1.5         # improved: refinement fit radius in fd_step units (0: forward differences)

    def __post_init__(self):
        if self.type not in ("seed000", "improved"):
            raise ValueError(f"method.type must be seed000 or improved, got {self.type!r}")
        seed = self.type == "seed000"
        if self.design is None:
            self.design = "one_factor" if seed else "central_composite"
        if self.cross_terms is None:
            self.cross_terms = not seed
        if self.tol is None:
            self.tol = 0.005 if seed else 0.02
        if self.trust is None:
            self.trust = 3.0 if seed else 2.0
        if seed:
            self.refine_iterations = 0


def surface_objective(steps: LoadSteps, surface: QuadraticSurface):
    """J(x_bar) of eq. 13 on the surface and its gradient (for BFGS)."""
    m = steps.measured.size

    def fun(x):
        r = steps.residuals(surface(x))
        value = math.sqrt(float(r @ r) / m)
        grad = (surface.jacobian(x) / steps.scales[:, None]).T @ r / (m * max(value, 1e-300))
        return value, grad

    return fun


@dataclass
class Calibration:
    """The result of one calibration (one set of curves)."""

    names: list[str]
    values: np.ndarray
    std: np.ndarray
    objective: float
    per_curve: list[dict]
    simulations: int
    passes: list[dict] = field(default_factory=list)
    final_result: dict | None = None
    method: str = ""

    def as_dict(self) -> dict:
        return {"method": self.method,
                "parameters": {n: {"value": float(v), "std": float(s)}
                               for n, v, s in zip(self.names, self.values, self.std)},
                "objective": float(self.objective), "per_curve": self.per_curve,
                "simulations": int(self.simulations), "passes": self.passes}


def simulation_key(sim) -> str:
    """What identifies ``sim``'s simulations apart from the parameters (the cache's key)."""
    return sim.key() if hasattr(sim, "key") else getattr(sim, "__name__", "simulation")


def simulate_points(sim, points: list[dict], executor, cache=None, progress=True, desc="design points",
                    log=None) -> list:
    """The results of ``sim`` at ``points``, in order, through the executor and the
    cache.  A simulator with replicates (:meth:`.simulator.LabSimulator.replicate_points`)
    has each replicate run as a job of its own (``sim.simulate``) and cached apart;
    a point's result is their mean (``sim.combine``)."""
    expand = getattr(sim, "replicate_points", None)
    groups = [expand(p) for p in points] if expand is not None else [[p] for p in points]
    jobs = [job for group in groups for job in group]
    run = sim.simulate if expand is not None else sim          # one packing a job
    done = run_batch(executor, run, jobs, cache, simulation_key(sim), progress=progress, desc=desc, log=log)
    if expand is None:
        return done
    results, k = [], 0
    for group in groups:
        results.append(sim.combine(done[k:k + len(group)]))
        k += len(group)
    return results


class _Runner:
    """Runs points through the executor and the cache; counts distinct points."""

    def __init__(self, sim, names, executor, cache, log, progress):
        self.sim, self.names, self.executor, self.cache = sim, names, executor, cache
        self.log, self.progress = log, progress
        self.seen: dict = {}

    def __call__(self, X: np.ndarray, desc: str) -> list:
        points = [dict(zip(self.names, map(float, x))) for x in np.atleast_2d(X)]
        results = simulate_points(self.sim, points, self.executor, self.cache, self.progress, desc, self.log)
        for p, r in zip(points, results):
            self.seen[tuple(p.values())] = r
        return results

    @property
    def count(self) -> int:
        return len(self.seen)


def _bounds_box(params, centre):
    lo = np.array([(p.lower if p.lower is not None else 1e-300) for p in params]) / centre
    hi = np.array([(p.upper if p.upper is not None else np.inf) for p in params]) / centre
    return lo, hi


def _surface_pass(method, steps, runner, params, centre, delta):
    """One design around ``centre``: simulate, fit, minimise; returns the new
    centre (physical), the surface optimum's J and the pass record."""
    n = len(params)
    design = make_design(method.design, n, delta)
    results = runner(centre * design, f"pass around {_short(centre)}")
    X, Y = design, np.array([steps.response(r) for r in results])
    if method.type == "improved":        # every point already simulated near the centre counts
        X, Y = _nearby_points(runner, steps, centre, 1.5 * delta + 1e-12)
    surface = QuadraticSurface.fit(X, Y, cross=method.cross_terms)
    fun = surface_objective(steps, surface)
    radius = method.trust * delta
    lo, hi = _bounds_box(params, centre)
    if method.type == "seed000":
        best = minimise(fun, np.ones(n), jac=True)           # seed 000: BFGS, unconstrained
        x_star = np.clip(best.x, np.maximum(1.0 - radius, lo), np.minimum(1.0 + radius, hi))
    else:
        box = [(max(1.0 - radius, l), min(1.0 + radius, h)) for l, h in zip(lo, hi)]
        best = minimise(fun, np.ones(n), jac=True, bounds=box)
        x_star = best.x
    J_centre = steps.objective(steps.response(results[0]))
    record = {"centre": centre.tolist(), "delta": delta, "design_points": len(design),
              "fit_points": len(X), "J_centre": J_centre, "J_surface_optimum": float(fun(x_star)[0]),
              "step": float(np.max(np.abs(x_star - 1.0))), "simulations_so_far": runner.count}
    return centre * x_star, surface, record


def _nearby_points(runner, steps, centre, radius):
    X, Y = [], []
    for values, result in runner.seen.items():
        x = np.asarray(values) / centre
        if np.max(np.abs(x - 1.0)) <= radius:
            X.append(x)
            Y.append(steps.response(result))
    return np.array(X), np.array(Y)


def _short(x) -> str:
    return "(" + ", ".join(f"{v:.4g}" for v in x) + ")"


def _local_linear(runner, steps, x, radius, around=()):
    """Residuals r ~ c + G (x_k / x - 1) fitted by least squares to every point
    simulated within ``radius`` (normalised, max-norm) of ``x`` or of a point of
    ``around``: the intercept c (the residuals at x), the Jacobian G = d r / d
    x_bar and the number of points, the noise of single points averaged out."""
    U, R = [], []
    for values, result in runner.seen.items():
        v = np.asarray(values)
        if any(np.max(np.abs(v / c - 1.0)) <= radius for c in (x, *around)):
            U.append(v / x - 1.0)
            R.append(steps.residuals(steps.response(result)))
    F = np.column_stack([np.ones(len(U)), np.array(U)])
    coef = np.linalg.lstsq(F, np.array(R), rcond=None)[0]
    return coef[0], coef[1:].T, len(U)


def _refine(method, steps, runner, params, x, log):
    """Levenberg-Marquardt on the simulator (no surface); returns x, its J, Jacobian and residuals.

    Each step simulates x and x + h e_i.  With ``jacobian_radius`` > 0 the
    residuals at x and the Jacobian come from a linear least-squares fit to every
    point simulated within ``jacobian_radius * h`` of x (those n + 1 and the
    design points and earlier steps nearby; :func:`_local_linear`) instead of
    two-point forward differences, and a step is accepted when one such fit over
    the neighbourhoods of both points puts J lower at the new one: one
    simulation's curves scatter about the trend by about as much as a 10 % step
    of a weak parameter moves them (docs/calibration.md "One specimen"), so single
    differences, and the J of single points that accept or reject a step, would
    follow that scatter."""
    h, damping = method.fd_step, 1e-2
    lo = np.array([p.lower if p.lower is not None else 0.0 for p in params])
    hi = np.array([p.upper if p.upper is not None else np.inf for p in params])
    radius = method.jacobian_radius * h
    smooth = radius >= h
    record = []
    jac = r = x_prev = None
    J = math.inf
    for it in range(method.refine_iterations + 1):
        fd = finite_difference_points(np.ones(len(x)), h) * x
        results = runner(fd, f"refinement {it + 1}")
        rs = [steps.residuals(steps.response(res)) for res in results]
        J_point = float(np.sqrt(np.mean(rs[0] ** 2)))
        if not smooth:
            accept = J_point <= J
            J_new = J_point
        elif x_prev is None:
            accept, J_new = True, None
        else:                               # one fit over both neighbourhoods judges the step
            c, G, _ = _local_linear(runner, steps, x_prev, radius, around=(x,))
            J_old = float(np.sqrt(np.mean(c ** 2)))
            r_step = c + G @ (x / x_prev - 1.0)
            J_new = float(np.sqrt(np.mean(r_step ** 2)))
            accept = J_new <= J_old
        if accept:
            if smooth:
                r, jac, used = _local_linear(runner, steps, x, radius)
                J = float(np.sqrt(np.mean(r ** 2)))
            else:
                r, used, J = rs[0], len(rs), J_point
                jac = np.column_stack([(ri - rs[0]) / h for ri in rs[1:]])     # d r / d x_bar
            x_prev, r_point = x.copy(), rs[0]
            damping = max(damping / 3.0, 1e-6)
            record.append({"x": x.tolist(), "J": J, "J_point": J_point, "fit_points": used, "accepted": True})
        else:                               # rejected: back to the last point, damp more
            damping *= 10.0
            record.append({"x": x.tolist(), "J": J_new, "J_point": J_point, "accepted": False})
            x = x_prev
            if smooth:                      # the rejected point's simulations sharpen the fit there
                r, jac, used = _local_linear(runner, steps, x_prev, radius)
        if it == method.refine_iterations:
            break
        delta = lm_step(jac, r, damping, lo / x_prev, hi / x_prev, np.ones(len(x)))
        x = x_prev * (1.0 + delta)
        if log:
            log(f"refinement {it + 1}: J = {J:.4g} (fit to {used} points; {J_point:.4g} at the last point) "
                f"at {_short(x_prev)}")
    # the point's own residuals for J and the standard errors (the fit's intercept is smoother)
    return x_prev, float(np.sqrt(np.mean(r_point ** 2))), jac, r_point, record


def calibrate_curves(steps: LoadSteps, sim, params: list[Parameter], method: Method,
                     executor=None, cache=None, log=None, progress=True) -> Calibration:
    """Calibrate ``params`` so that ``sim`` (:class:`.simulator.LabSimulator` or any
    picklable callable returning its result layout) reproduces the curves of ``steps``."""
    own = executor is None
    executor = executor or make_executor("serial")
    runner = _Runner(sim, [p.name for p in params], executor, cache, log, progress)
    centre = np.array([p.initial for p in params], float)
    delta, passes = method.delta, []
    try:
        surface = None
        for it in range(method.iterations):
            new, surface, record = _surface_pass(method, steps, runner, params, centre, delta)
            passes.append(record)
            if log:
                log(f"{method.type} pass {it + 1}: J(centre) = {record['J_centre']:.4g}, surface optimum "
                    f"{record['J_surface_optimum']:.4g} at {_short(new)}, {runner.count} simulations")
            step, centre = record["step"], new
            if step < method.tol:
                break
            if method.type == "improved" and step < 0.5 * method.trust * delta:
                delta = max(0.5 * delta, method.min_delta)
        if method.refine_iterations:
            centre, J, jac, r, record = _refine(method, steps, runner, params, centre, log)
            passes.append({"refinement": record})
            std = centre * uncertainty(jac, r)
        else:
            res = runner(centre[None, :], "final point")[0]
            r = steps.residuals(steps.response(res))
            J = float(np.sqrt(np.mean(r ** 2)))
            jac = surface.jacobian(np.ones(len(params))) / steps.scales[:, None]
            std = centre * uncertainty(jac, r)
        final = runner.seen[tuple(map(float, centre))]
        return Calibration([p.name for p in params], centre, std, J, steps.per_curve(steps.response(final)),
                           runner.count, passes, final, method.type)
    finally:
        if own:
            executor.close()


# ---------------------------------------------------------------------- from a case
def builtin_calibrate_cases() -> list[str]:
    """Names of the calibrate cases shipped with tidem."""
    from ..io.packaged import builtin_names

    return builtin_names("calibrate")


def resolve_calibrate_case(name_or_path) -> Path:
    """A calibrate case file as given, or a built-in one by bare name."""
    from ..io.packaged import resolve_builtin

    return resolve_builtin(name_or_path, "calibrate", "calibrate case")


def prepare_lab_case(lab: dict, curves, max_strain_margin: float = 1.02) -> dict:
    """The lab case the simulator runs: the measured pressures, strained to the
    largest measured strain (times ``max_strain_margin``: no further, the rest would
    be simulated for nothing); no outputs."""
    from ..io import load_case

    data = copy.deepcopy(lab)
    data.pop("smoke", None)
    data["test"]["sigma3"] = [c.sigma3 for c in curves]
    need = max_strain_margin * max(float(np.max(c.eps1)) for c in curves)
    data["test"]["max_strain"] = need
    data.setdefault("output", {}).update(snapshots=False, plots=False)
    return load_case(data)


def select_curves(curves, pressures=(), max_strain=None, where="data"):
    """The curves at ``pressures`` (all when empty), cut at ``max_strain``."""
    from .data import Curve, DataError

    if pressures:
        missing = [p for p in pressures if not any(math.isclose(c.sigma3, p, rel_tol=1e-9) for c in curves)]
        if missing:
            raise DataError(f"data file {where}: no curve at sigma3 = {missing[0]:g} Pa "
                            f"(it has {', '.join(f'{c.sigma3:g}' for c in curves)})")
        curves = [c for c in curves if any(math.isclose(c.sigma3, p, rel_tol=1e-9) for p in pressures)]
    if max_strain is None:
        return curves
    out = []
    for c in curves:
        on = c.eps1 <= max_strain * (1 + 1e-9)
        if on.sum() < 3:
            raise DataError(f"data file {where}: fewer than 3 points of the curve at {c.label()} "
                            f"below data.max_strain = {max_strain:g}")
        pick = lambda a: None if a is None else a[on]
        out.append(Curve(c.sigma3, c.eps1[on], c.q[on], pick(c.eps_v), pick(c.cycle), c.source, c.meta))
    return out


def _simulator_factory(case: dict, lab: dict):
    """``make(pressures)``: the simulator of the case for those confining pressures
    (None: the lab case's), the DEM lab test or the closed-form stand-in."""
    from .simulator import LabSimulator
    from .synthetic import ClosedFormBiaxial

    if case["simulator"] == "closed_form":
        return lambda pressures: ClosedFormBiaxial(tuple(pressures or lab["test"]["sigma3"]),
                                                   max_strain=lab["test"]["max_strain"])
    return lambda pressures: LabSimulator(lab, pressures=pressures, replicates=case["replicates"],
                                          preparation=case["preparation"])


def run_calibration(case: dict, out_dir, executor=None, log=None, progress=True) -> dict:
    """Run a resolved calibrate case (:mod:`tidem.io.calibrate_schema`): writes
    ``material.yaml``, ``report.md``, the plots and ``calibration.json`` in
    ``out_dir`` (the point cache in ``out_dir/cache``); returns the summary."""
    from ..io import jsonable
    from . import fits
    from .data import read_curves
    from .material import write_material
    from .report import write_report
    t0 = time.perf_counter()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    log = log or (lambda message: None)
    d = case["data"]
    curves = select_curves(read_curves(d["file"], d["units"]), d["pressures"], d["max_strain"], d["file"])
    lab = prepare_lab_case(case["lab"], curves)
    make_sim = _simulator_factory(case, lab)
    params = [Parameter(name, **spec) for name, spec in case["parameters"].items()]
    m = case["method"]
    method = Method(**{k: v for k, v in m.items() if k != "pressure_dependence"})
    cache = PointCache(out / "cache")
    ex = case["executor"]
    own = executor is None
    executor = executor or make_executor(ex["type"], ex["workers"], ex["address"])
    results, dependence = [], None
    try:
        if m["pressure_dependence"] == "per_pressure":
            for c in curves:
                steps = LoadSteps([c], d["load_steps"], tuple(d["targets"]))
                log(f"calibrating at {c.label()}")
                cal = calibrate_curves(steps, make_sim((c.sigma3,)), params, method,
                                       executor, cache, log, progress)
                results.append((steps, cal))
            if len(curves) > 1:
                table = {n: [cal.values[i] for _, cal in results] for i, n in enumerate(results[0][1].names)}
                pd = fits.fit_pressure_dependence([c.sigma3 for c in curves], table, pa=fits.PA_SEED000)
                dependence = {n: {"coefficient": f["coefficient"], "exponent": f["exponent"],
                                  "pa": fits.PA_SEED000, "r2": f.r2} for n, f in pd.items()}
        else:
            steps = LoadSteps(curves, d["load_steps"], tuple(d["targets"]))
            cal = calibrate_curves(steps, make_sim(None), params, method, executor, cache, log, progress)
            results.append((steps, cal))
    finally:
        if own:
            executor.close()
    summary = {"case": case["name"], "method": method.type, "design": method.design,
               "pressure_dependence": m["pressure_dependence"],
               "calibrations": [dict(cal.as_dict(), pressures=steps.pressures) for steps, cal in results],
               "pressure_laws": dependence,
               "simulations": sum(cal.simulations for _, cal in results),
               "replicates": case["replicates"], "preparation": case["preparation"],
               "lab_runs": case["replicates"] * sum(cal.simulations for _, cal in results),
               "executor": executor.name, "wall_seconds": round(time.perf_counter() - t0, 2)}
    summary = jsonable(summary)
    from ..io import atomic_write_text

    atomic_write_text(out / "calibration.json", json.dumps(summary, indent=2) + "\n")
    material_path = write_material(out / "material.yaml", case, lab, curves, results, dependence)
    report = write_report(out, case, curves, results, summary)
    summary.update(material=str(material_path), report=str(report))
    return summary
