"""The whole job at small size: a biaxial test, its calibration, a slope verdict
and a short shake of a dyke, each stage feeding the next.

1. ``biaxial/``: the lab test of the built-in calibrate case
   (``calibrate_biaxial_2d``, its reduced sample) run at the "true" material,
   kn = 5e7 N/m, ks/kn = 0.5, mu = 0.5; its q-eps1 and eps_v-eps1 curves are
   written in the measured-data layout (``curves.csv``) and plotted.
2. ``calibration/``: ``tidem calibrate`` on those curves from a start 30 % off
   (seed 000's method, one pass): ``material.yaml`` and ``report.md``.
3. ``slope/``: the built-in slope case (reduced) built from that material file:
   the verdict with every criterion of seed 004.
4. ``dyke/``: the built-in dyke case (reduced) from the same file, shaken at one
   frequency.

Writes ``chain.json`` (what each stage found and where its outputs are) and
``chain.md``.  ``smoke`` shortens every stage further (for the test suite).
"""

from __future__ import annotations

import json
import time
from pathlib import Path

__all__ = ["run_chain", "TRUE_MATERIAL"]

CALIBRATE_CASE = "calibrate_biaxial_2d"
TRUE_MATERIAL = {"kn": 5.0e7, "ks_kn": 0.5, "mu": 0.5}   # as the built-in calibration data

# each stage's reduction: the calibrate case's own smoke section, then these
_CALIBRATE = {"normal": [], "smoke": ["data.max_strain=0.003", "data.load_steps=4"]}
_SLOPE = {"normal": [], "smoke": ["judge.max_steps=3000", "criteria.window_steps=1000",
                                  "fill.settle_steps=1000"]}
_DYKE = {"normal": ["shaking.frequencies=[3.0]"],
         "smoke": ["shaking.frequencies=[3.0]", "judge.max_steps=1500", "fill.settle_steps=1000",
                   "criteria.window_steps=1000"]}


def _biaxial(case: dict, out: Path, log) -> dict:
    """Stage 1: the calibrate case's lab test at the true material; its curves
    become the measured data of stage 2."""
    import numpy as np

    from .calibrate.data import Curve, write_curves
    from .calibrate.simulator import LabSimulator
    from .io.plots import plot_triaxial

    out.mkdir(parents=True, exist_ok=True)
    lab = dict(case["lab"], test=dict(case["lab"]["test"], max_strain=case["data"]["max_strain"]))
    log(f"biaxial test at kn {TRUE_MATERIAL['kn']:g}, ks/kn {TRUE_MATERIAL['ks_kn']:g}, "
        f"mu {TRUE_MATERIAL['mu']:g}")
    result = LabSimulator(lab, replicates=case["replicates"],         # as stage 2 simulates
                          preparation=case["preparation"])(TRUE_MATERIAL)
    curves = [Curve(c["sigma3"], np.asarray(c["eps1"]), np.asarray(c["q"]), np.asarray(c["eps_v"]))
              for c in result["curves"]]
    data = out / "curves.csv"
    write_curves(data, curves,
                        comment=f"biaxial test of {case['name']} at "
                                + ", ".join(f"{k} = {v:g}" for k, v in TRUE_MATERIAL.items()))
    png = plot_triaxial(out / "q_eps1.png", {c.label(): {"eps1": c.eps1, "q": c.q, "eps_v": c.eps_v}
                                             for c in curves},
                        title=f"biaxial test, {result['n_particles']} disks")
    return {"curves": str(data), "plot": str(png), "n_particles": int(result["n_particles"]),
            "peak_q_kpa": [round(float(np.max(c.q)) / 1e3, 3) for c in curves],
            "sigma3_kpa": [round(c.sigma3 / 1e3, 3) for c in curves], "material": TRUE_MATERIAL}


def run_chain(out_dir, smoke: bool = False, arch: str | None = None, log=None) -> dict:
    """Run the four stages into ``out_dir``; returns the chain summary."""
    from .calibrate.calibration import resolve_calibrate_case, run_calibration
    from .cases import run_case
    from .io import atomic_write_text
    from .io.calibrate_schema import load_calibrate_case

    log = log or (lambda message: None)
    size = "smoke" if smoke else "normal"
    out = Path(out_dir).resolve()   # later stages resolve paths against their case files
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    stages = {}

    path = resolve_calibrate_case(CALIBRATE_CASE)
    case = load_calibrate_case(path, _CALIBRATE[size], smoke=True)
    t = time.perf_counter()
    stages["biaxial"] = _biaxial(case, out / "biaxial", log)
    stages["biaxial"]["seconds"] = round(time.perf_counter() - t, 1)

    log("calibration of kn, ks/kn, mu from 30 % off")
    t = time.perf_counter()
    case = load_calibrate_case(path, _CALIBRATE[size] + [f"data.file={stages['biaxial']['curves']}"],
                               smoke=True)
    cal = run_calibration(case, out / "calibration", log=log, progress=False)
    c = cal["calibrations"][0]
    stages["calibration"] = {
        "material": cal["material"], "report": cal["report"], "simulations": cal["simulations"],
        "parameters": {n: p["value"] for n, p in c["parameters"].items()},
        "true": TRUE_MATERIAL,
        "rms_q_over_peak": max(r["rms_q_over_peak"] for r in c["per_curve"]),
        "seconds": round(time.perf_counter() - t, 1)}
    material = ["material=null", f"material_file={cal['material']}"]

    for name, builtin, extra in (("slope", "slope_2d", _SLOPE), ("dyke", "dyke_shaking_2d", _DYKE)):
        log(f"{name}: {builtin} from the calibrated material")
        t = time.perf_counter()
        s = run_case(builtin, out / name, smoke=True, overrides=material + extra[size], arch=arch,
                     log=log)
        stage = {"verdict": s["verdict"], "criteria": s.get("criteria"), "summary": str(out / name /
                 "summary.json"), "pictures": s.get("pictures"), "n_particles": s.get("n_particles"),
                 "seconds": round(time.perf_counter() - t, 1)}
        if name == "dyke":
            stage["runs"] = [{"frequency": r["frequency"], "crest": r["peaks"].get("crest")}
                             for r in s.get("runs", [])]
        stages[name] = stage

    summary = {"stages": stages, "smoke": smoke, "wall_seconds": round(time.perf_counter() - t0, 1)}
    atomic_write_text(out / "chain.json", json.dumps(summary, indent=2, default=float) + "\n")
    atomic_write_text(out / "chain.md", _markdown(summary))
    return summary


def _markdown(s: dict) -> str:
    b, c, sl, d = (s["stages"][k] for k in ("biaxial", "calibration", "slope", "dyke"))
    par = ", ".join(f"{n} {v:.4g} (true {c['true'].get(n, float('nan')):.4g})"
                    for n, v in c["parameters"].items())
    lines = [
        "# tidem: biaxial test, calibration, slope, dyke", "",
        f"1. **Biaxial test** ({b['n_particles']} disks, sigma3 "
        f"{', '.join(f'{v:g}' for v in b['sigma3_kpa'])} kPa): peak q "
        f"{', '.join(f'{v:.4g}' for v in b['peak_q_kpa'])} kPa — `biaxial/q_eps1.png`, "
        "`biaxial/curves.csv`.",
        f"2. **Calibration** ({c['simulations']} simulations): {par}; RMS of q "
        f"{100 * c['rms_q_over_peak']:.2f} % of peak — `calibration/report.md`, "
        "`calibration/material.yaml`.",
        f"3. **Slope** from that material ({sl['n_particles']} disks): verdict "
        f"**{sl['verdict']}** — `slope/summary.json` and its pictures.",
        f"4. **Dyke** from that material ({d['n_particles']} disks): verdict after building "
        f"**{d['verdict']}**; "
        + "; ".join(f"{r['frequency']:g} Hz: crest a_max "
                    f"{(r['crest'] or {}).get('a_max', float('nan')):.3g} m/s2"
                    for r in d.get("runs", [])) + " — `dyke/summary.json`.",
        "", f"Wall time {s['wall_seconds']:.0f} s" + (" (smoke size)." if s["smoke"] else "."), ""]
    return "\n".join(lines)
