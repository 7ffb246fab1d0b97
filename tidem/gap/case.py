"""The gap case file and its driver (``tidem gap CASE.yaml --out DIR``).

Layout (every key but ``data`` has a default)::

    name: gap_biaxial_2d
    data:                       # measured curves: a file in the calibration layout ...
      file: curves.csv
      units: {stress: kPa, strain: percent}
      pressures: [...]          # which curves (default: all)
      max_strain: 0.05          # cut there (default: the data's)
      # ... or withheld-effect data made by tidem (tidem.gap.withheld):
      withheld: {effect: rolling_resistance, strength: 0.3, noise: 0.01, seed: 1}
    holdout: {pressures: [400.0e3]}          # default: the highest pressure; "each": every
                                             # pressure held out in turn (leave-one-pressure-out)
    simulator: closed_form                   # closed_form | dem (with a lab: section)
    lab: {...}                               # simulator: dem: a calibrate-style lab case
    parameters: {kn: {initial: .., lower: .., upper: ..}, ks_kn: .., mu: ..}
    effects: [rolling_resistance, breakage, upscaling]    # default: the catalogue
    diagnosis: {load_steps: 20, targets: [q, eps_v], threshold_factor: 3.0, tolerance: 0.0,
                min_reduction: 0.25, fitter: least_squares}
                                # DEM: fitter: screen (tidem.gap.screen), search: 3 (doses per
                                # effect simulated), seeds: [2, 3] (repeat samples: the noise
                                # floor from their scatter at the held-out pressures),
                                # scan: {upscaling: [1.5, 2.5, 3.5]} (the screen's doses per effect)
    smoke: {key.path: value, ...}            # applied with --smoke
"""

from __future__ import annotations

import copy
from pathlib import Path

from ..io import CaseError
from ..io.case_schema import resolve_case_path
from ..io.packaged import builtin_names, resolve_builtin

__all__ = ["load_gap_case", "resolve_gap_case", "run_gap", "builtin_gap_cases"]

_TOP = ("name", "data", "holdout", "simulator", "parameters", "effects", "diagnosis", "lab", "executor", "smoke")
_DEFAULT_PARAMETERS = {"kn": {"initial": 3.5e7, "lower": 1e7, "upper": 2e8},
                       "ks_kn": {"initial": 0.65, "lower": 0.05, "upper": 1.0},
                       "mu": {"initial": 0.35, "lower": 0.05, "upper": 1.5}}


def builtin_gap_cases() -> list[str]:
    return builtin_names("gap")


def resolve_gap_case(name_or_path) -> Path:
    return resolve_builtin(name_or_path, "gap", "gap case")


def load_gap_case(path_or_dict, overrides=(), smoke: bool = False) -> dict:
    """Read a gap case, apply ``smoke:`` and ``key.path=value`` overrides, check it."""
    from ..io.schema import apply_overrides, load_yaml, set_by_path

    base = None
    if isinstance(path_or_dict, dict):
        data = copy.deepcopy(path_or_dict)
    else:
        path = Path(path_or_dict)
        try:
            data = load_yaml(path.read_text(encoding="utf-8"), str(path))
        except OSError as exc:
            raise CaseError("", f"cannot read {path}: {exc.strerror or exc}") from None
        base = path.parent
    if not isinstance(data, dict):
        raise CaseError("", "expected a mapping at the top level")
    if smoke:
        for key, value in (data.get("smoke") or {}).items():
            set_by_path(data, key, value, origin="smoke")
    data = apply_overrides(data, overrides)
    for key in data:
        if key not in _TOP:
            raise CaseError(key, f"unknown key; allowed: {', '.join(_TOP)}")
    d = data.get("data")
    if not isinstance(d, dict) or ("file" in d) == ("withheld" in d):
        raise CaseError("data", "give exactly one of data.file (measured curves) and data.withheld")
    if "file" in d:
        d["file"] = resolve_case_path(d["file"], base)
    data.setdefault("name", "gap")
    data.setdefault("simulator", "closed_form")
    if data["simulator"] not in ("closed_form", "dem"):
        raise CaseError("simulator", f"must be closed_form or dem, got {data['simulator']!r}")
    if data["simulator"] == "dem" and "lab" not in data:
        raise CaseError("lab", "simulator: dem needs a lab: section (a biaxial or triaxial lab case)")
    data["parameters"] = data.get("parameters") or copy.deepcopy(_DEFAULT_PARAMETERS)
    for name, spec in data["parameters"].items():
        if not isinstance(spec, dict) or "initial" not in spec:
            raise CaseError(f"parameters.{name}", "needs initial (and optionally lower, upper)")
    from .diagnosis import EACH, Options
    from .effects import EFFECTS

    held = (data.get("holdout") or {}).get("pressures")
    if isinstance(held, str) and held != EACH:
        raise CaseError("holdout.pressures", f"a list of pressures or {EACH!r}, got {held!r}")

    data["effects"] = list(data.get("effects") or EFFECTS)
    for k, name in enumerate(data["effects"]):
        if name not in EFFECTS:
            raise CaseError(f"effects[{k}]", f"{name!r} is not in the catalogue ({', '.join(EFFECTS)})")
    scan = (data.get("diagnosis") or {}).get("scan")
    for name in (scan if isinstance(scan, dict) else {}):
        if name not in EFFECTS:
            raise CaseError(f"diagnosis.scan.{name}", f"{name!r} is not in the catalogue ({', '.join(EFFECTS)})")
    try:
        Options(**(data.get("diagnosis") or {}))
    except TypeError as exc:
        raise CaseError("diagnosis", str(exc).replace("__init__() ", "")) from None
    except ValueError as exc:
        raise CaseError("diagnosis", str(exc)) from None
    return data


def _curves(case: dict):
    from ..calibrate.calibration import select_curves
    from ..calibrate.data import read_curves
    from .withheld import Withheld, withheld_curves

    d = case["data"]
    if "withheld" in d:
        w = d["withheld"]
        try:
            data = Withheld(w.get("effect"), float(w.get("strength", 0.0)), float(w.get("noise", 0.01)),
                            int(w.get("seed", 1)))
        except TypeError as exc:
            raise CaseError("data.withheld", str(exc)) from None
        kwargs = {"max_strain": float(d["max_strain"])} if "max_strain" in d else {}
        curves = withheld_curves(data, **({"pressures": d["pressures"]} if d.get("pressures") else {}), **kwargs)
        return curves, f"withheld-effect data ({data.label}, made by tidem.gap.withheld)"
    curves = read_curves(d["file"], d.get("units"))
    return select_curves(curves, d.get("pressures") or (), d.get("max_strain"), d["file"]), d["file"]


def _make_sim(case: dict, curves, seed: int | None = None):
    """``make(pressures)``: the case's simulator; ``seed``: on the DEM sample of that lab seed."""
    import numpy as np

    if case["simulator"] == "closed_form":
        from .model import EffectModel

        top = 1.001 * max(float(np.max(c.eps1)) for c in curves)
        return lambda pressures: EffectModel(tuple(pressures), max_strain=top, points=101)
    from ..calibrate.calibration import prepare_lab_case
    from .dem import CrushableLabSimulator
    from .effects import DemEffects

    lab = prepare_lab_case(case["lab"] if seed is None else {**case["lab"], "seed": int(seed)}, curves)
    effects = tuple(case["effects"])
    return lambda pressures: DemEffects(CrushableLabSimulator(lab, pressures=tuple(pressures)), effects)


def run_gap(case: dict, out_dir, log=None, cache=None) -> dict:
    """Run the diagnosis of a loaded gap case; writes report.md, gap.json and PNGs
    (``cache``: the point cache's folder, default DIR/cache; diagnoses of other data
    with the same lab case share the screen's points there)."""
    from ..calibrate.cache import PointCache
    from ..calibrate.calibration import Parameter
    from .diagnosis import Options, diagnose
    from .effects import catalogue
    from .report import write_outputs

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    curves, source = _curves(case)
    holdout = (case.get("holdout") or {}).get("pressures") or [max(c.sigma3 for c in curves)]
    params = [Parameter(n, float(s["initial"]), s.get("lower"), s.get("upper")) for n, s in case["parameters"].items()]
    options = Options(**(case.get("diagnosis") or {}))
    if options.seeds and case["simulator"] != "dem":
        raise CaseError("diagnosis.seeds", "repeat samples need simulator: dem")
    replicates = [_make_sim(case, curves, seed) for seed in options.seeds]
    held_out = holdout if isinstance(holdout, str) else [float(p) for p in holdout]     # or "each"
    result = diagnose(curves, _make_sim(case, curves), params, catalogue(case["effects"]), held_out, options,
                      PointCache(cache or out / "cache"), log, replicates)
    return write_outputs(out, case, source, curves, result)
