"""Withheld-effect data: synthetic "measured" curves made with an effect the diagnosis is not told.

Each dataset is the closed-form :class:`.model.EffectModel` at a base parameter set with
one effect at a strength (or none, or one outside the catalogue: a pressure-dependent
contact stiffness, moduli as (sigma3 / 100 kPa)^(1/3), the Hertz-Mindlin exponent), with a
seeded 1 % scatter.  :func:`suite` lists the datasets the tests and
``scripts/make_withheld_data.py`` use: each catalogued effect at its two strengths, the
no-missing-effect dataset and the uncatalogued one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..calibrate.data import Curve
from .effects import EFFECTS, catalogue
from .model import EffectModel

__all__ = ["Withheld", "suite", "withheld_curves", "BASE_TRUTH", "PRESSURES", "UNCATALOGUED", "dem_suite",
           "dem_withheld_curves", "DEM_SEED", "DEM_PRESSURES", "DEM_STRENGTHS", "dem_suite_files",
           "as_issue_asks", "diagnose_dem_suite", "dem_sample_scatter", "dem_mean_effect",
           "mean_effect"]

BASE_TRUTH = {"kn": 5e7, "ks_kn": 0.5, "mu": 0.5}
PRESSURES = (50e3, 100e3, 200e3, 400e3)
UNCATALOGUED = ("stiffness_exponent", 1.0 / 3.0)


@dataclass(frozen=True)
class Withheld:
    """One dataset: ``effect`` (a catalogue name, ``None`` for none, or ``uncatalogued``)."""

    effect: str | None
    strength: float = 0.0
    noise: float = 0.01
    seed: int = 1

    @property
    def label(self) -> str:
        return "none" if self.effect is None else f"{self.effect}_{self.strength:.3g}"

    def values(self) -> dict:
        values = dict(BASE_TRUTH)
        if self.effect == "uncatalogued":
            values[UNCATALOGUED[0]] = self.strength or UNCATALOGUED[1]
        elif self.effect is not None:
            values[EFFECTS[self.effect].parameter] = self.strength
        return values


def withheld_curves(data: Withheld, pressures=PRESSURES, max_strain: float = 0.05, points: int = 61) -> list[Curve]:
    model = EffectModel(tuple(pressures), max_strain, points, data.noise, data.seed)
    return [Curve(c["sigma3"], np.asarray(c["eps1"]), np.asarray(c["q"]), np.asarray(c["eps_v"]),
                  source=f"withheld {data.label}") for c in model.curves(data.values())]


def suite(noise: float = 0.01, seed: int = 1) -> list[Withheld]:
    out = [Withheld(None, 0.0, noise, seed)]
    for effect in catalogue(["rolling_resistance", "breakage", "upscaling"]):
        out += [Withheld(effect.name, s, noise, seed) for s in effect.strengths]
    out.append(Withheld("uncatalogued", UNCATALOGUED[1], noise, seed))
    return out


# ---------------------------------------------------------------------- DEM-made data
# The DEM withheld-effect suite: the same kinds of datasets made by DEM biaxial tests
# (the lab: section of the gap_biaxial_2d_dem case) on a sample of its own (DEM_SEED; the
# diagnosis shears the lab case's sample), with no added scatter: a repeat sample's
# curves differ by more than any scatter a test adds (docs/calibration.md, "On the DEM").
# The strengths are the catalogue's effects in DEM units: mu_r; the breakage dose
# 0.05 MPa / sigma0 (tidem.gap.effects: 0.08 and 0.12 take two thirds and more off
# the 400 kPa peak of the 650-disk sample); grain sizes times 2 and 3 (about 160 and
# 72 disks in the same box).  Not catalogued: a pressure-dependent contact stiffness
# (each pressure's curve made with kn times (sigma3 / 200 kPa)^(1/3), the Hertz exponent).
DEM_SEED = 7
DEM_PRESSURES = (100e3, 200e3, 400e3)
DEM_STRENGTHS = {"rolling_resistance": (0.15, 0.3), "breakage": (0.08, 0.12), "upscaling": (2.0, 3.0)}
DEM_UNCATALOGUED = ("stiffness_exponent", 1.0 / 3.0, 200e3)


def dem_suite() -> list[Withheld]:
    out = [Withheld(None, 0.0, 0.0, DEM_SEED)]
    for name, strengths in DEM_STRENGTHS.items():
        out += [Withheld(name, s, 0.0, DEM_SEED) for s in strengths]
    out.append(Withheld("uncatalogued", DEM_UNCATALOGUED[1], 0.0, DEM_SEED))
    return out


def dem_withheld_curves(data: Withheld, lab: dict, pressures=None) -> list[Curve]:
    """``data`` made by DEM: the resolved ``lab`` case on the sample of seed ``data.seed``,
    at ``pressures`` (default: the lab case's ``test.sigma3``, DEM_PRESSURES in the
    shipped case)."""
    import copy

    from ..io import load_case
    from .dem import CrushableLabSimulator
    from .effects import DemEffects

    case = copy.deepcopy(lab)
    case["seed"] = data.seed
    case = load_case(case)
    pressures = tuple(case["test"]["sigma3"]) if pressures is None else tuple(pressures)
    sim = lambda p: DemEffects(CrushableLabSimulator(case, pressures=tuple(p)), tuple(DEM_STRENGTHS))
    values = dict(BASE_TRUTH)
    if data.effect == "uncatalogued":
        runs = []
        for p in pressures:
            factor = (p / DEM_UNCATALOGUED[2]) ** data.strength
            runs += sim([p])({**values, "kn": values["kn"] * factor})["curves"]
    else:
        if data.effect is not None:
            values[EFFECTS[data.effect].parameter] = data.strength
        runs = sim(pressures)(values)["curves"]
    return [Curve(c["sigma3"], np.asarray(c["eps1"]), np.asarray(c["q"]), np.asarray(c["eps_v"]),
                  source=f"DEM withheld {data.label}") for c in runs]


def dem_suite_files(folder=None):
    """The DEM datasets of ``folder`` (default: the shipped ones, tidem/data/gap/dem/),
    withheld_*.csv, and their sidecar truth."""
    import json
    from importlib import resources
    from pathlib import Path

    folder = resources.files("tidem") / "data" / "gap" / "dem" if folder is None else Path(folder)
    truth = json.loads((folder / "truth.json").read_text(encoding="utf-8"))
    return sorted(p for p in folder.iterdir() if p.name.startswith("withheld_") and p.name.endswith(".csv")), truth


def as_issue_asks(truth: dict, s: dict) -> bool:
    """The outcome issue 7 asks for on a dataset of planted ``truth``: the true effect
    ranked first with the held-out RMS at least halved; none needed without an effect; an
    unexplained remainder, no effect named, for the uncatalogued one."""
    if truth["effect"] is None:
        return s["verdict"] == "none needed"
    if truth["effect"] == "uncatalogued":
        return s["verdict"] == "unexplained remainder" and s["effect"] is None
    best = s["ranking"][0]
    return best["effect"] == truth["effect"] and best["held_out_rms"] <= 0.5 * s["base"]["held_out"]["rms"]


def diagnose_dem_suite(out, only=(), log=print, overrides=(), cache=None, data=None) -> list[dict]:
    """The gap_biaxial_2d_dem diagnosis of every DEM dataset (``only``: those stems;
    ``data``: their folder, default the shipped one), blind
    (the case reads the CSV only), each in out/<stem>/, all on one point cache out/cache
    (the screen's points are shared; ``cache``: another folder); ``overrides``: more
    ``key.path=value`` settings of the case; per dataset a row of the outcome against the truth."""
    import time
    from pathlib import Path

    from .case import load_gap_case, resolve_gap_case, run_gap

    out = Path(out)
    files, truth = dem_suite_files(data)
    rows = []
    for path in files:
        stem = path.name[:-4]
        if only and stem not in only:
            continue
        t0 = time.perf_counter()
        case = load_gap_case(resolve_gap_case("gap_biaxial_2d_dem"), [f"data.file={path}", *overrides])
        s = run_gap(case, out / stem, log=lambda m: log(f"  {stem}: {m}"), cache=Path(cache or out / "cache"))
        t = truth[path.name]
        rows.append({"dataset": stem, "truth": t, "verdict": s["verdict"], "effect": s["effect"],
                     "ranking": [[r["effect"], r["held_out_rms"], r["strength"]] for r in s["ranking"]],
                     "base_held_out": s["base"]["held_out"]["rms"], "base_calibration": s["base"]["calibration"]["rms"],
                     "noise_floor": s["noise_floor"],
                     "threshold": s["threshold"], "simulations": s["simulations"],
                     "seconds": round(time.perf_counter() - t0, 1), "as_issue_asks": as_issue_asks(t, s)})
        log(f"{stem}: {rows[-1]}")
    return rows


def _dem_samples(seeds, cache, overrides, data):
    """gap_biaxial_2d_dem on the no-effect dataset's curves: its options, its start
    values, and per pressure the load steps and the evaluators of its own sample (lab
    seed 1) and of the repeat samples ``seeds`` (default: the case's
    ``diagnosis.seeds``), all behind one point cache."""
    from pathlib import Path

    from ..calibrate.cache import PointCache
    from ..calibrate.objective import LoadSteps
    from .case import _curves, _make_sim, load_gap_case, resolve_gap_case
    from .diagnosis import Options, _Evaluator

    files, truth = dem_suite_files(data)
    none = next(p for p in files if truth[p.name]["effect"] is None)
    case = load_gap_case(resolve_gap_case("gap_biaxial_2d_dem"), [f"data.file={none}", *overrides])
    curves, _ = _curves(case)
    cache = PointCache(None if cache is None else Path(cache))
    options = Options(**case["diagnosis"])
    seeds = options.seeds if seeds is None else seeds
    makers = [_make_sim(case, curves)] + [_make_sim(case, curves, s) for s in seeds]
    start = {n: float(spec["initial"]) for n, spec in case["parameters"].items()}
    per_pressure = {}
    for c in sorted(curves, key=lambda c: c.sigma3):
        steps = {"held_out": LoadSteps([c], options.load_steps, tuple(options.targets))}
        per_pressure[c.sigma3] = (steps, [{"held_out": _Evaluator(m, (c.sigma3,), cache)} for m in makers])
    return start, per_pressure


def dem_sample_scatter(doses: dict, seeds=None, cache=None, overrides=(), data=None) -> dict:
    """Per confining pressure, the scatter between samples of gap_biaxial_2d_dem's DEM
    response at its start (the case's initial parameters) with ``doses`` set (effect
    parameters, ``{}`` for none): the RMS over every pair of its
    own sample (lab seed 1) and the repeat samples ``seeds`` (default: the case's
    ``diagnosis.seeds``) of the scaled load-step difference (:func:`tidem.gap.diagnosis.seed_noise`, on the no-effect dataset's curves
    and scales).  With an effect's dose it says how far the effect's
    response is the sample's rather than the effect's: an effect whose scatter is as
    large as its size (``scripts/gap_dem_suite.py --sizes``) at a pressure cannot be
    told from noise there (docs/gap.md, "The DEM withheld-effect suite").  ``overrides``:
    settings of the case; ``data``: the datasets' folder (:func:`dem_suite_files`)."""
    from .diagnosis import seed_noise

    start, per_pressure = _dem_samples(seeds, cache, overrides, data)
    values = {**start, **doses}
    return {p: seed_noise(steps, own, reps, values) for p, (steps, (own, *reps)) in per_pressure.items()}


def mean_effect(on, off) -> dict:
    """How much of an effect is the effect's and not the sample's, from the scaled
    load-step responses ``on`` and ``off`` (samples x load steps) of the same samples
    with the effect and without: ``effect``, the RMS over the load steps of the
    difference of the two means; ``noise``, what the samples' scatter alone gives it (the
    standard error of that difference: each load step's variances over the samples /
    their number); ``systematic`` = sqrt(effect^2 - noise^2) (0 below), the effect on a
    sample without scatter; ``samples``, their number."""
    on, off = np.atleast_2d(np.asarray(on, float)), np.atleast_2d(np.asarray(off, float))
    n = len(on)
    effect = float(np.sqrt(np.mean((on.mean(0) - off.mean(0)) ** 2)))
    noise = float(np.sqrt(np.mean((on.var(0, ddof=1) + off.var(0, ddof=1)) / n))) if n > 1 else float("nan")
    return {"effect": effect, "noise": noise, "systematic": float(np.sqrt(max(effect ** 2 - noise ** 2, 0.0))),
            "samples": n}


def dem_mean_effect(doses: dict, seeds=None, cache=None, overrides=(), data=None) -> dict:
    """Per confining pressure, :func:`mean_effect` of ``doses`` on the samples of
    :func:`dem_sample_scatter` (lab seed 1 and ``seeds``) at the case's start, with
    ``scatter``, their pairwise scatter with the doses set.  The single-sample sizes of
    ``scripts/gap_dem_suite.py --sizes`` hold the scatter; this separates it out
    (docs/gap.md: of grain-size up-scaling almost nothing is left)."""
    from .diagnosis import seed_noise

    start, per_pressure = _dem_samples(seeds, cache, overrides, data)
    out = {}
    for p, (steps, evaluators) in per_pressure.items():
        part = steps["held_out"]
        scaled = lambda values: [part.response(e["held_out"](values)) / part.scales for e in evaluators]
        own, *reps = evaluators
        out[p] = {**mean_effect(scaled({**start, **doses}), scaled(start)),
                  "scatter": seed_noise(steps, own, reps, {**start, **doses})}      # the same points, cached
    return out
