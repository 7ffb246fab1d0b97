"""Command line: ``tidem run | validate | bench | info``.

Errors are one line on stderr, ``tidem: error: ...``; exit status 2 for problems
in the input (case file, arguments), 3 when a simulation fails.
"""

from __future__ import annotations

import argparse
import json
import sys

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

    val = sub.add_parser("validate", help="check a case file without running it")
    case_args(val)

    sub.add_parser("bench", help="engine benchmark (see 'tidem bench --help')", add_help=False)
    sub.add_parser("info", help="versions and compute backend, as JSON")
    sub.add_parser("cases", help="list the built-in cases")
    return ap


def _kpa(values) -> str:
    return ", ".join(f"{v / 1e3:g}" for v in values) + " kPa"


def _describe_lab(case: dict) -> str:
    sp, t = case["specimen"], case["test"]
    size = " x ".join(f"{v:g}" for v in sp["size"])
    dense = f"porosity {sp['porosity']:g}" if sp["porosity"] is not None else f"{sp['count']} particles"
    load = {"oedometer": lambda: f"stages {_kpa(t['stages'])}",
            "cyclic_triaxial": lambda: f"P {_kpa([t['pressure']])}, {t['cycles']} cycles"}.get(
        t["type"], lambda: f"sigma3 {_kpa(t['sigma3'])}")()
    g = sp.get("grains")
    grains = ("" if g is None else f"{g['aspect_ratio']:g}:1 elongated clumps of {g['pebbles']} pebbles, "
              if g["type"] == "elongated" else f"angular clumps ({g['shape'] or 'default shape'}), ")
    return (f"{case['name']} ({case['dim']}D {t['type']} test, {sp['shape']} {size} m, {grains}"
            f"{sp['psd']['type']} PSD, {dense}, {load})")


def _describe(case: dict) -> str:
    if "test" in case:
        return _describe_lab(case)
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
        ("E_ur", lambda v: f"{v / 1e6:.4g} MPa"))
        if row.get(key) is not None]
    return f"{row['run']}: " + ", ".join(parts) if parts else row["run"]


def _lab_done(s: dict, out) -> str:
    runs = "; ".join(_lab_result(row) for row in s["results"])
    env = s.get("envelope") or {}
    if env.get("points", 0) > 1:
        runs += f"; envelope c = {env['c'] / 1e3:.3g} kPa, phi = {env['phi_deg']:.3g} deg"
    clumps = f" ({s['n_clumps']} clumps)" if s.get("n_clumps") else ""
    return (f"done: {s['case']}: {s['test']} test, {s['n_particles']} particles{clumps}, {s['steps']} steps "
            f"in {s['wall_seconds']:.1f} s; {runs}; outputs in {out}")


def _cmd_info(a) -> int:
    from .backend import info

    print(json.dumps(info(), indent=2))
    return 0


def _cmd_cases(a) -> int:
    from .cases import builtin_cases, load_case

    for name in builtin_cases():
        print(f"{name}: {_describe(load_case(name))}")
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
        return {"run": _cmd_run, "validate": _cmd_validate, "info": _cmd_info,
                "cases": _cmd_cases}[a.command](a)
    except _UsageError as exc:
        return _error(str(exc), EXIT_INPUT)
    except CaseError as exc:
        return _error(str(exc), EXIT_INPUT)
    except KeyboardInterrupt:
        return _error("interrupted", 130)
    except Exception as exc:
        from .backend import BackendError

        if isinstance(exc, BackendError):
            return _error(str(exc), EXIT_INPUT)
        core = sys.modules.get("tidem.core")   # not loaded: no simulation ran
        if core is not None and isinstance(exc, core.SimulationError):
            path = getattr(exc, "checkpoint", None)
            where = f" (state written to {path})" if path else ""
            return _error(f"{exc}{where}", EXIT_SIMULATION)
        raise


if __name__ == "__main__":
    sys.exit(main())
