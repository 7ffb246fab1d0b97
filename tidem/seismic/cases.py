"""The dyke case (seed 004 §4): a trapezoidal embankment on a row of base
particles, shaken from its base at several frequencies.

:func:`run_dyke_case` takes a resolved case
(:data:`tidem.io.stability_schema.DYKE_CASE_SCHEMA`): builds the fill, carves
the dyke, removes the retaining lines and judges it (``static_history.csv``,
``static_*.png``, as the slope case), measures its yield acceleration
(pseudo-static, unless given), then, from the same settled dyke, runs one
shaking per frequency (a record: one run) and writes per run
``<f>Hz/monitors.csv`` (time, the imposed base displacement signal_u, each monitor's horizontal
displacement, velocity, acceleration), ``<f>Hz/displacement.png`` (the
permanent displacement field: the failure mechanism) and, over all runs,
``max_acceleration.png`` and ``max_displacement.png`` against frequency (seed
004 Fig. 11-12), ``acceleration_profile.png`` (peak acceleration of each layer
over the PGA) and ``summary.json`` (peaks, amplification, the Newmark estimate
beside the DEM's permanent displacement, wall time of each run).
"""

from __future__ import annotations

import json
import time as _time
from pathlib import Path

import numpy as np

from .. import __version__
from .. import io as tio
from ..io import CaseError
from ..stability.cases import build_case_fill, carve_and_judge, start_case, write_pictures
from ..stability.slope import dyke_profile
from .newmark import newmark_estimate
from .shaking import default_monitors, pseudo_static_yield, shake
from .signals import G, signal_from_spec

__all__ = ["run_dyke_case", "frequency_plots", "LATERAL_BOUNDARIES"]

LATERAL_BOUNDARIES = "free field: the dyke stands free on its base row, which runs beyond both toes"


def _signals(case: dict) -> list:
    spec = dict(case["shaking"]["signal"])
    try:
        if spec["type"] == "record":
            return [(None, signal_from_spec(spec))]
        return [(f, signal_from_spec(spec, frequency=f)) for f in case["shaking"]["frequencies"]]
    except (ValueError, OSError) as exc:
        raise CaseError("shaking.signal", str(exc)) from None


def _travel(signal, samples: int = 20001) -> float:
    """The range of the signal's base displacement."""
    u = signal.displacement(np.linspace(0.0, signal.duration, samples))
    return float(u.max() - u.min())


def _label(f) -> str:
    return "record" if f is None else f"{f:g}Hz"


def _monitor_csv(path: Path, res):
    cols = ["t", "signal_u"]   # the imposed base displacement
    for name in res.monitors:
        cols += [f"{name}_u", f"{name}_u_rel", f"{name}_v", f"{name}_a"]
    data = [res.t, res.base_displacement]
    for h in res.monitors.values():
        data += [h["u"], h["u_rel"], h["v"], h["a"]]
    w = tio.HistoryWriter(path, cols, step_column="t")
    try:
        for row in np.column_stack(data):
            w.append(dict(zip(cols, row)))
    finally:
        w.close()


def frequency_plots(out: Path, runs: list, title: str) -> list[str]:
    """max_acceleration.png, max_displacement.png (against frequency: seed 004
    Fig. 11-12) and acceleration_profile.png from the runs of a summary.  The
    accelerations: each monitor's, and the top layer's of the profile (the
    centre of mass of the dyke's top eighth: many more particles than a
    monitor group, the steadiest measure of the crest)."""
    harmonic = [r for r in runs if r["frequency"] is not None]
    if len(harmonic) < 1:
        return []
    f = np.array([r["frequency"] for r in harmonic])
    order = np.argsort(f)
    names = list(harmonic[0]["peaks"])
    made = []
    for key, fname, ylabel in (("a_max", "max_acceleration.png", "max acceleration [m/s^2]"),
                               ("u_rel_max", "max_displacement.png",
                                "max displacement relative to the base [m]")):
        ys = {n: np.array([r["peaks"][n][key] for r in harmonic])[order] for n in names
              if not (key == "u_rel_max" and n.startswith("base"))}
        if key == "a_max" and all("profile" in r for r in harmonic):
            ys["top layer"] = np.array([r["profile"]["a_max"][-1] for r in harmonic])[order]
        tio.plot_xy(out / fname, f[order], ys, xlabel="frequency [Hz]", ylabel=ylabel, logx=True,
                    title=f"{title} (as seed 004 Fig. {11 if key == 'a_max' else 12})")
        made.append(fname)
    if "profile" not in runs[0]:
        return made
    first = runs[0]["profile"]
    ys = {_label(r["frequency"]): np.asarray(r["profile"]["amplification"]) for r in runs}
    tio.plot_xy(out / "acceleration_profile.png", np.asarray(first["height"]), ys,
                xlabel="height of the layer [m]", ylabel="peak acceleration / PGA",
                title=f"{title}: amplification")
    made.append("acceleration_profile.png")
    return made


def run_dyke_case(case: dict, out_dir, arch: str | None = None, log=None) -> dict:
    """Run a resolved dyke case; returns (and writes) its summary."""
    say, t0, out, th = start_case(case, out_dir, log)
    signals = _signals(case)
    d, sh = case["dyke"], case["shaking"]
    if d["height"] > case["fill"]["height"]:
        raise CaseError("dyke.height", f"{d['height']:g} m exceeds the fill's height "
                                       f"{case['fill']['height']:g} m")
    if abs(d["length"] - case["fill"]["width"]) > 1e-9:
        raise CaseError("dyke.length", f"{d['length']:g} m must equal fill.width "
                                       f"{case['fill']['width']:g} m (the dyke is cut from the fill)")
    try:
        profile = dyke_profile(d["length"], d["height"], d["angle"])
    except ValueError as exc:
        raise CaseError("dyke", str(exc)) from None
    # the base row moves with the signal: the domain holds its whole range of travel
    travel = max(_travel(sig) for _, sig in signals)
    fill, record = build_case_fill(case, arch, say, side_margin=travel)
    w = fill.world
    plots = case["output"]["plots"]
    try:
        t_built = _time.perf_counter()
        static, x_ref = carve_and_judge(case, fill, profile, out, th, prefix="static_")
        t_static = _time.perf_counter()
        rate = (static.steps + case["fill"]["settle_steps"]) / max(t_static - t_built, 1e-9)
        say(f"{case['name']}: dyke {static.verdict} after {static.steps} steps "
            f"({rate:.0f} steps/s: the shaking of each frequency needs about "
            + ", ".join(f"{_label(f)} {sig.duration / w.dt / rate / 60:.0f} min" for f, sig in signals)
            + ")")
        pictures = (write_pictures(out, fill, static.evaluation, x_ref, static.history,
                                   case["name"], prefix="static_") if plots else [])
        if sh["a_yield_g"] == "measured":
            py = pseudo_static_yield(fill, th, step=sh["yield_step"],
                                     trial_steps=sh["yield_trial_steps"],
                                     check_every=case["judge"]["check_every"], log=say)
            a_yield = py["a_yield"]
        else:
            py = {"given_g": sh["a_yield_g"]}
            a_yield = sh["a_yield_g"] * G
        t_yield = _time.perf_counter()
        settled = fill.save()
        monitors = default_monitors(fill)
        runs = []

        def write_summary(runs, complete):
            """summary.json of the runs so far (written after each: a long run's
            finished frequencies survive an interruption)."""
            freq_plots = frequency_plots(out, runs, case["name"]) if plots else []
            summary = {"case": case["name"], "kind": "dyke", "dyke": d, **static.summary(),
                       "complete": complete,
                       "lateral_boundaries": LATERAL_BOUNDARIES, "thresholds": th.as_dict(),
                       "fill": fill.report, "yield_acceleration": {"a_yield": a_yield, **py},
                       "material": {"file": record, "used": fill.spec.material,
                                    "contact": fill.spec.contact},
                       "monitors": {m.name: {"point": m.point, "particles": len(m.ids)}
                                    for m in monitors},
                       "runs": runs, "pictures": pictures + freq_plots,
                       "n_particles": int(len(fill.active_fill())), "dt": w.dt, "arch": w.arch,
                       "tidem_version": __version__,
                       "wall_seconds": round(_time.perf_counter() - t0, 3),
                       "timings": {"build_s": round(t_built - t0, 3),
                                   "static_s": round(t_static - t_built, 3),
                                   "steps_per_s": round(rate, 1),
                                   "yield_s": round(t_yield - t_static, 3),
                                   **{f"shake_{r['label']}_s": round(r["wall_seconds"], 3)
                                      for r in runs}}}
            summary = tio.jsonable(summary)
            tio.atomic_write_text(out / "summary.json", json.dumps(summary, indent=2) + "\n")
            return summary

        for k, (f, sig) in enumerate(signals):
            if k:
                fill.restore(settled)
            label = _label(f)
            say(f"{case['name']}: shaking {label}, {sig.duration:g} s")
            res = shake(fill, sig, chunk_steps=sh["chunk_steps"], damping=sh["damping"],
                        monitors=monitors, layers=sh["layers"], after_steps=sh["after_steps"],
                        log=say)
            folder = out / label
            folder.mkdir(exist_ok=True)
            _monitor_csv(folder / "monitors.csv", res)
            run_pics = []
            if plots:
                x0 = w.positions.copy()
                x0[res.ids] = res.x_start
                run_pics = [f"{label}/{p}" for p in write_pictures(
                    folder, fill, None, x0, {}, f"{case['name']} {label}")]
            nm = newmark_estimate(sig, a_yield) if a_yield else None
            s = res.summary()
            runs.append({"frequency": f, "label": label, **s, "pictures": run_pics,
                         "newmark_permanent": None if nm is None else nm["permanent"],
                         "dem_crest_permanent": res.peaks.get("crest", {}).get("u_permanent"),
                         "amplification_crest": res.peaks.get("crest", {}).get("a_max", 0.0)
                         / sig.pga})
            if k + 1 < len(signals):
                write_summary(runs, complete=False)
        return write_summary(runs, complete=True)
    finally:
        w.destroy()
