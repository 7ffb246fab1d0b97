"""Command line: ``tidem run | validate | calibrate | gap | bench | info``.

Errors are one line on stderr, ``tidem: error: ...``; exit status 2 for problems
in the input (case file, arguments), 3 when a simulation fails.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from . import __version__

EXIT_INPUT = 2
EXIT_SIMULATION = 3


class _Parser(argparse.ArgumentParser):
    """argparse with its usage errors on one line."""

    def error(self, message):
        raise _UsageError(f"{message} (see '{self.prog} --help')")


class _UsageError(Exception):
    pass


def _parser() -> argparse.ArgumentParser:
    ap = _Parser(prog="tidem", description="tidem: discrete element simulations of granular "
                                           "materials on Taichi (2D disks, 3D spheres).")
    ap.add_argument("--version", action="version", version=f"tidem {__version__}")
    sub = ap.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    def case_args(p):
        p.add_argument("case", metavar="CASE", help="case file (YAML), or the name of a built-in case")
        p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY.PATH=VALUE",
                       help="override a case value, e.g. --set run.steps=5000 "
                            "--set materials[0].friction=0.3 (repeatable)")
        p.add_argument("--smoke", action="store_true",
                       help="apply the case's smoke: section (a small, quick version)")

    run = sub.add_parser("run", help="run a case and write its outputs",
                         description="Run a case; writes history.csv, snapshots/, energy.png, "
                                     "checkpoints/ and summary.json in the output folder (a lab "
                                     "case: one folder per run with history.csv and snapshots/, "
                                     "the test's plots and summary.json).")
    case_args(run)
    run.add_argument("--out", required=True, metavar="DIR", help="output folder")
    run.add_argument("--arch", choices=("cpu", "gpu", "auto"), help="compute backend (default: the case's)")
    run.add_argument("--steps", type=int, metavar="N", help="run N steps instead of run.time / run.steps")
    run.add_argument("--resume", action="store_true", help="continue from the newest checkpoint in DIR")

    cal = sub.add_parser("calibrate", help="calibrate micro-parameters against measured curves",
                         description="Calibrate the parameters of a calibrate case against its measured "
                                     "curves; writes material.yaml, report.md, fit.png, residuals.png, "
                                     "calibration.json and the point cache (cache/: a rerun in the same "
                                     "folder resumes without recomputing finished points).")
    case_args(cal)
    cal.add_argument("--out", required=True, metavar="DIR", help="output folder")
    cal.add_argument("--executor", choices=("local", "dask", "ray", "serial"),
                     help="where design points run (default: the case's executor.type)")
    cal.add_argument("--workers", type=int, metavar="N", help="worker processes (local pool or local cluster)")
    cal.add_argument("--address", metavar="ADDR", help="cluster address (default: DASK_SCHEDULER_ADDRESS or "
                                                       "RAY_ADDRESS)")
    cal.add_argument("--no-progress", dest="progress", action="store_false", help="no progress bar")

    gap = sub.add_parser("gap", help="diagnose the gap between a calibrated model and measured curves",
                         description="Calibrate the base model of a gap case, locate its residual, score "
                                     "each catalogued effect by the held-out gap it leaves and rank them; "
                                     "writes report.md, gap.json, overlays.png, features.png, location.png, "
                                     "ranking.png and the point cache (cache/).")
    case_args(gap)
    gap.add_argument("--out", required=True, metavar="DIR", help="output folder")

    chain = sub.add_parser("chain", help="the whole job at small size: biaxial test, calibration, "
                                         "slope verdict, dyke shake",
                           description="Run a biaxial test, calibrate kn, ks/kn and mu to its curves, "
                                       "judge a slope and shake a dyke built from the calibrated "
                                       "material file; writes biaxial/, calibration/, slope/, dyke/, "
                                       "chain.json and chain.md in the output folder.")
    chain.add_argument("--out", required=True, metavar="DIR", help="output folder")
    chain.add_argument("--smoke", action="store_true", help="shorter stages (a quick check)")
    chain.add_argument("--arch", choices=("cpu", "gpu", "auto"), help="compute backend")

    val = sub.add_parser("validate", help="check a case file without running it")
    case_args(val)

    sub.add_parser("bench", help="engine benchmark (see 'tidem bench --help')", add_help=False)
    sub.add_parser("info", help="versions and compute backend, as JSON")
    sub.add_parser("cases", help="list the built-in cases")
    return ap


def _kpa(values) -> str:
    return ", ".join(f"{v / 1e3:g}" for v in values) + " kPa"


def _describe_crushing(case: dict) -> str:
    t, cl = case["test"], case["test"]["cluster"]
    sizes = ", ".join(f"{1e2 * d:g}" for d in t["sizes"])
    m = t["marsal"]
    law = f", calibrated on P = {m['eta']:g} d^{m['exponent']:g}" if m["eta"] is not None else ""
    return (f"{case['name']} ({case['dim']}D crushing test, {cl['kind']} clusters"
            f"{'' if cl['kind'].startswith('compact') else ' of ' + str(cl['elements'])}, "
            f"{t['per_size']} per size at d = {sizes} cm{law})")


def _describe_particle_crushing(case: dict) -> str:
    t, b = case["test"], case["breakage"]
    sizes = ", ".join(f"{1e3 * d:g}" for d in t["sizes"])
    return (f"{case['name']} ({case['dim']}D particle_crushing test, {t['per_size']} spheres per size "
            f"at d = {sizes} mm, Weibull m = {b['m']:g}, sigma0 = {b['sigma0']:g} Pa at "
            f"d0 = {b['d0']:g} m, n_d = {b['n_d']:g})")


def _describe_lab(case: dict) -> str:
    if case["test"]["type"] == "crushing":
        return _describe_crushing(case)
    if case["test"]["type"] == "particle_crushing":
        return _describe_particle_crushing(case)
    sp, t = case["specimen"], case["test"]
    size = " x ".join(f"{v:g}" for v in sp["size"])
    dense = f"porosity {sp['porosity']:g}" if sp["porosity"] is not None else f"{sp['count']} particles"
    load = {"oedometer": lambda: f"stages {_kpa(t['stages'])}",
            "cyclic_triaxial": lambda: f"P {_kpa([t['pressure']])}, {t['cycles']} cycles"}.get(
        t["type"], lambda: f"sigma3 {_kpa(t['sigma3'])}")()
    g = sp.get("grains")
    grains = ("" if g is None else f"{g['aspect_ratio']:g}:1 elongated clumps of {g['pebbles']} pebbles, "
              if g["type"] == "elongated" else
              f"bonded {g['kind']} clusters of {g['elements']} elements, " if g["type"] == "cluster"
              else f"angular clumps ({g['shape'] or 'default shape'}), ")
    return (f"{case['name']} ({case['dim']}D {t['type']} test, {sp['shape']} {size} m, {grains}"
            f"{sp['psd']['type']} PSD, {dense}, {load})")


def _describe_stability(case: dict) -> str:
    f = case["fill"]
    material = (f"material file {case['material_file']}" if case["material_file"]
                else f"friction {case['material']['friction']:g}")
    if "shaking" in case:
        d, sh = case["dyke"], case["shaking"]
        freqs = ", ".join(f"{v:g}" for v in sh["frequencies"])
        what = (f"{d['length']:g} m x {d['height']:g} m dyke at {d['angle']:g} deg, "
                f"{sh['signal']['type']} base signal at {freqs} Hz")
    else:
        s = case["slope"]
        what = ("a polyline slope" if s["profile"] is not None
                else f"{s['height']:g} m slope at {s['angle']:g} deg")
    return f"{case['name']} (2D {what}, fill {f['width']:g} m x {f['height']:g} m, {material})"


def _describe(case: dict) -> str:
    if "test" in case:
        return _describe_lab(case)
    if "slope" in case or "shaking" in case:
        return _describe_stability(case)
    g = case["particles"]["generator"]
    size = f"{g['count']} particles" if g.get("count") else (
        f"porosity {g['porosity']}" if g.get("porosity") else g["type"])
    length = f"{case['run']['steps']} steps" if case["run"]["steps"] else f"{case['run']['time']} s"
    return (f"{case['name']} ({case['dim']}D, {g['type']} with {size}, {len(case['materials'])} "
            f"material(s), {len(case['walls'])} wall(s), {length})")


def _cmd_validate(a) -> int:
    from .cases import load_case

    case = load_case(a.case, a.overrides, smoke=a.smoke)
    print(f"ok: {_describe(case)}")
    return 0


def _cmd_run(a) -> int:
    from .cases import run_case

    s = run_case(a.case, a.out, steps=a.steps, resume=a.resume, smoke=a.smoke,
                 overrides=a.overrides, arch=a.arch)
    if "test" in s:
        print(_lab_done(s, a.out))
        return 0
    if s.get("kind") in ("slope", "dyke"):
        print(_stability_done(s, a.out))
        return 0
    extra = []
    if s["base_force_to_weight"] is not None:
        extra.append(f"base force / weight {s['base_force_to_weight']:.3f}")
    if s["porosity"] is not None:
        extra.append(f"porosity {s['porosity']:.3f}")
    elif s["bulk_porosity"] is not None:
        extra.append(f"bulk porosity {s['bulk_porosity']:.3f}")
    if s["energy_balance_error"] is not None:
        extra.append(f"energy balance error {s['energy_balance_error']:.2e}")
    print(f"done: {s['case']}: {s['n_particles']} particles, {s['steps']} steps "
          f"({s['simulated_time']:.4g} s simulated) in {s['wall_seconds']:.1f} s; "
          f"coordination {s['coordination_number']:.2f}"
          + "".join(f", {e}" for e in extra) + f"; outputs in {a.out}")
    return 0


def _lab_result(row: dict) -> str:
    parts = [f"{key} {fmt(row[key])}" for key, fmt in (
        ("q_peak", lambda v: f"{v / 1e3:.4g} kPa"), ("phi_peak_deg", lambda v: f"{v:.3g} deg"),
        ("E50", lambda v: f"{v / 1e6:.4g} MPa"), ("Es", lambda v: f"{v / 1e6:.4g} MPa"),
        ("E_ur", lambda v: f"{v / 1e6:.4g} MPa"), ("crushing_load", lambda v: f"{v / 1e3:.4g} kN"),
        ("m", lambda v: f"{v:.3g}"), ("sigma0", lambda v: f"{v / 1e6:.4g} MPa"),
        ("B_g", lambda v: f"{v:.3g}"))
        if row.get(key) is not None]
    return f"{row['run']}: " + ", ".join(parts) if parts else row["run"]


def _lab_done(s: dict, out) -> str:
    runs = "; ".join(_lab_result(row) for row in s["results"])
    env = s.get("envelope") or {}
    if env.get("points", 0) > 1:
        runs += f"; envelope c = {env['c'] / 1e3:.3g} kPa, phi = {env['phi_deg']:.3g} deg"
    if s.get("size_exponent") is not None:
        runs += f"; size exponent n_d / m = {s['size_exponent']:.3g}"
    if s.get("fit"):
        runs += f"; P = {s['fit']['eta']:.4g} d^{s['fit']['exponent']:.3g}"
    clumps = f" ({s['n_clumps']} clumps)" if s.get("n_clumps") else ""
    return (f"done: {s['case']}: {s['test']} test, {s['n_particles']} particles{clumps}, {s['steps']} steps "
            f"in {s['wall_seconds']:.1f} s; {runs}; outputs in {out}")


def _cmd_calibrate(a) -> int:
    from .calibrate.calibration import resolve_calibrate_case, run_calibration
    from .io.calibrate_schema import load_calibrate_case

    overrides = list(a.overrides)
    for key, value in (("executor.type", a.executor), ("executor.workers", a.workers),
                       ("executor.address", a.address)):
        if value is not None:
            overrides.append(f"{key}={value}")
    case = load_calibrate_case(resolve_calibrate_case(a.case), overrides, smoke=a.smoke)
    s = run_calibration(case, a.out, log=lambda m: print(f"tidem: {m}", file=sys.stderr, flush=True),
                        progress=a.progress)
    parts = []
    for c in s["calibrations"]:
        values = ", ".join(f"{n} = {p['value']:.4g} +- {p['std']:.2g}" for n, p in c["parameters"].items())
        worst = max(r["rms_q_over_peak"] for r in c["per_curve"])
        parts.append(f"{values} (RMS of q <= {100 * worst:.2f} % of peak)")
    print(f"done: {s['case']}: {s['method']}, {s['simulations']} simulations in {s['wall_seconds']:.0f} s; "
          + "; ".join(parts) + f"; {s['material']} and {s['report']}")
    return 0


def _stability_done(s: dict, out) -> str:
    crit = s.get("criteria") or {}
    parts = [f"{k} {crit[k]:.3g}" for k in ("number_ratio", "mass_ratio", "shallow_ratio",
                                              "unbalance_ratio", "momentum_ratio", "energy_ratio")
             if crit.get(k) is not None]
    if s.get("momentum_variation") is not None:
        parts.append(f"momentum variation {s['momentum_variation']:.3g}")
    text = (f"done: {s['case']}: verdict {s['verdict'].upper()} after {s['steps']} steps "
            f"({s['n_particles']} particles; " + ", ".join(parts) + ")")
    fos = s.get("strength_reduction") or {}
    if fos.get("fos") is not None:
        text += (f"; FoS ({fos.get('mode', 'contact')}) {fos['fos']:.3g} in "
                 f"[{fos['bracket'][0]:.3g}, {fos['bracket'][1]:.3g}]")
        other = fos.get("contact" if fos.get("mode") == "bulk" else "bulk") or {}
        if other.get("fos") is not None:
            text += f" ({'contact' if fos.get('mode') == 'bulk' else 'bulk'} {other['fos']:.3g})"
    for run in s.get("runs", []):
        crest = run["peaks"].get("crest", {})
        text += (f"; {run['frequency']:g} Hz: crest a_max {crest.get('a_max', float('nan')):.3g} "
                 f"m/s2, permanent {crest.get('u_permanent', float('nan')):.3g} m, Newmark "
                 f"{run['newmark_permanent']:.3g} m" if run.get("newmark_permanent") is not None
                 else f"; {run['frequency']:g} Hz: crest a_max {crest.get('a_max', float('nan')):.3g} m/s2")
    return text + f" in {s['wall_seconds']:.1f} s; outputs in {out}"


def _cmd_gap(a) -> int:
    from .gap.case import load_gap_case, resolve_gap_case, run_gap

    case = load_gap_case(resolve_gap_case(a.case), a.overrides, smoke=a.smoke)
    s = run_gap(case, a.out, log=lambda m: print(f"tidem: {m}", file=sys.stderr, flush=True))
    effect = f" ({s['effect']})" if s["effect"] else ""
    print(f"done: {s['case']}: {s['verdict']}{effect}; base held-out RMS {s['base']['held_out']['rms']:.4g}, "
          f"threshold {s['threshold']:.3g}; {s['simulations']} simulations in {s['wall_seconds']:.1f} s; {s['report']}")
    return 0


def _cmd_chain(a) -> int:
    from .chain import run_chain

    s = run_chain(a.out, smoke=a.smoke, arch=a.arch,
                  log=lambda m: print(f"tidem: {m}", file=sys.stderr, flush=True))
    st = s["stages"]
    par = ", ".join(f"{n} = {v:.4g}" for n, v in st["calibration"]["parameters"].items())
    print(f"done: chain in {s['wall_seconds']:.0f} s: biaxial peak q "
          f"{', '.join(f'{v:.4g}' for v in st['biaxial']['peak_q_kpa'])} kPa; calibrated {par}; "
          f"slope {st['slope']['verdict'].upper()}; dyke {st['dyke']['verdict'].upper()}; "
          f"{Path(a.out) / 'chain.md'}")
    return 0


def _cmd_info(a) -> int:
    from .backend import info

    print(json.dumps(info(), indent=2))
    return 0


def _cmd_cases(a) -> int:
    from .cases import builtin_cases, load_case

    for name in builtin_cases():
        print(f"{name}: {_describe(load_case(name))}")
    from .calibrate.calibration import builtin_calibrate_cases, resolve_calibrate_case
    from .io.calibrate_schema import load_calibrate_case

    for name in builtin_calibrate_cases():
        c = load_calibrate_case(resolve_calibrate_case(name))
        print(f"{name}: tidem calibrate: {', '.join(c['parameters'])} of {_describe_lab(c['lab'])} "
              f"by the {c['method']['type']} method")
    from .gap.case import builtin_gap_cases, load_gap_case, resolve_gap_case

    for name in builtin_gap_cases():
        c = load_gap_case(resolve_gap_case(name))
        print(f"{name}: tidem gap: {', '.join(c['parameters'])} calibrated, effects {', '.join(c['effects'])} "
              f"scored on held-out data ({c['simulator']} simulator)")
    return 0


def _error(message: str, code: int) -> int:
    print(f"tidem: error: {message}", file=sys.stderr, flush=True)
    return code


def main(argv=None) -> int:
    """Entry point of the ``tidem`` command; returns the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] == "bench":   # its own parser and help
        from .bench import main as bench_main

        return int(bench_main(argv[1:]) or 0)
    from .io import CaseError

    try:
        a = _parser().parse_args(argv)
        if a.command is None:
            _parser().print_help()
            return EXIT_INPUT
        return {"run": _cmd_run, "validate": _cmd_validate, "calibrate": _cmd_calibrate, "gap": _cmd_gap,
                "chain": _cmd_chain, "info": _cmd_info,
                "cases": _cmd_cases}[a.command](a)
    except _UsageError as exc:
        return _error(str(exc), EXIT_INPUT)
    except CaseError as exc:
        return _error(str(exc), EXIT_INPUT)
    except ValueError as exc:
        from .calibrate.data import DataError
        from .calibrate.material import MaterialFileError

        if isinstance(exc, (DataError, MaterialFileError)):
            return _error(str(exc), EXIT_INPUT)
        raise
    except KeyboardInterrupt:
        return _error("interrupted", 130)
    except Exception as exc:
        from .backend import BackendError

        if isinstance(exc, BackendError):
            return _error(str(exc), EXIT_INPUT)
        executors = sys.modules.get("tidem.calibrate.executors")   # tidem calibrate's batches
        if executors is not None and isinstance(exc, executors.ExecutorUnavailable):
            return _error(str(exc), EXIT_INPUT)
        if executors is not None and isinstance(exc, executors.BatchError):
            return _error(str(exc), EXIT_SIMULATION)
        core = sys.modules.get("tidem.core")   # not loaded: no simulation ran
        if core is not None and isinstance(exc, core.SimulationError):
            path = getattr(exc, "checkpoint", None)
            where = f" (state written to {path})" if path else ""
            return _error(f"{exc}{where}", EXIT_SIMULATION)
        raise


if __name__ == "__main__":
    sys.exit(main())
