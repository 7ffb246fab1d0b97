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
beside the DEM's permanent displacement, wall time of each run).  Restart files
go to ``checkpoints/`` (:func:`run_dyke_case`, ``resume``).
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
from ..stability.slope import dyke_profile, load_fill, save_fill
from .newmark import newmark_estimate
from .shaking import Monitor, default_monitors, pseudo_static_yield, shake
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


CHECKPOINTS_KEPT = 2


def _comparable(case: dict) -> str:
    """The case as a checkpoint must match it to be resumed (how often it
    checkpoints may change)."""
    sh = {k: v for k, v in case["shaking"].items() if k != "checkpoint_every"}
    return json.dumps(tio.jsonable({**case, "shaking": sh}), sort_keys=True)


def _clear_checkpoints(folder: Path):
    """A fresh start: no earlier run's checkpoint (which a resumption would pick)."""
    for path in [*folder.glob("checkpoint_*.npz"), folder / "settled.npz"]:
        path.unlink(missing_ok=True)


def _prepared(case, arch, say, travel, profile, out, th, folder):
    """Build, carve, release and judge the dyke, measure its yield acceleration
    and write the settled state to ``folder/settled.npz``; returns the fill, the
    material record and the settled state's meta."""
    t0 = _time.perf_counter()
    fill, record = build_case_fill(case, arch, say, side_margin=travel)
    try:
        t_built = _time.perf_counter()
        static, x_ref = carve_and_judge(case, fill, profile, out, th, prefix="static_")
        t_static = _time.perf_counter()
        rate = (static.steps + case["fill"]["settle_steps"]) / max(t_static - t_built, 1e-9)
        pictures = (write_pictures(out, fill, static.evaluation, x_ref, static.history,
                                   case["name"], prefix="static_") if case["output"]["plots"]
                    else [])
        sh = case["shaking"]
        if sh["a_yield_g"] == "measured":
            py = pseudo_static_yield(fill, th, step=sh["yield_step"],
                                     trial_steps=sh["yield_trial_steps"],
                                     check_every=case["judge"]["check_every"], log=say)
            a_yield = py["a_yield"]
        else:
            py = {"given_g": sh["a_yield_g"]}
            a_yield = sh["a_yield_g"] * G
        monitors = default_monitors(fill)
        meta = tio.jsonable({
            "case_name": case["name"], "case": _comparable(case), "static": static.summary(),
            "static_steps": static.steps, "yield": py, "a_yield": a_yield, "record": record,
            "report": fill.report, "pictures": pictures, "skin": fill.skin(),
            "monitors": [{"name": m.name, "point": m.point, "ids": m.ids} for m in monitors],
            "timings": {"build_s": round(t_built - t0, 3), "static_s": round(t_static - t_built, 3),
                        "steps_per_s": round(rate, 1),
                        "yield_s": round(_time.perf_counter() - t_static, 3)}})
        folder.mkdir(parents=True, exist_ok=True)
        save_fill(folder / "settled.npz", fill.save(), meta)
        return fill, record, meta
    except BaseException:
        fill.world.destroy()
        raise


def _resumed(case, arch, say, travel, profile, folder):
    """The fill, material record and settled meta of an earlier run's
    ``folder/settled.npz``: the World built (not run), carved alike so that it
    has the same walls, its state loaded."""
    path = folder / "settled.npz"
    if not path.is_file():
        raise CaseError("--resume", f"no checkpoint in {folder} to resume from")
    saved, meta = load_fill(path)
    if meta.get("case") != _comparable(case):
        raise CaseError("--resume", f"{path} was written by another case than "
                                    f"{case['name']!r} (or other settings)")
    fill, record = build_case_fill(case, arch, say, side_margin=travel, prepare=False)
    try:
        fill.carve(profile, settle_steps=0)      # the retaining lines the saved fill had
        fill.world.skin_user = meta["skin"]
        fill.restore(saved)
        fill.report = dict(meta["report"])
    except BaseException:
        fill.world.destroy()
        raise
    return fill, record, meta


def run_dyke_case(case: dict, out_dir, arch: str | None = None, log=None,
                  resume: bool = False) -> dict:
    """Run a resolved dyke case; returns (and writes) its summary.  Checkpoints
    (``checkpoints/``): the settled dyke before the shaking (``settled.npz``),
    every ``shaking.checkpoint_every`` steps of a shaking and after each
    frequency; ``resume`` continues from the newest (the finished frequencies
    kept, the one under way from its last checkpoint), to the same result as
    an uninterrupted run."""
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
    folder = out / "checkpoints"
    if resume:
        fill, record, meta = _resumed(case, arch, say, travel, profile, folder)
    else:
        _clear_checkpoints(folder)
        fill, record, meta = _prepared(case, arch, say, travel, profile, out, th, folder)
    w = fill.world
    plots = case["output"]["plots"]
    try:
        static, timings, a_yield = meta["static"], meta["timings"], meta["a_yield"]
        rate = timings["steps_per_s"]
        say(f"{case['name']}: dyke {static['verdict']} after {meta['static_steps']} steps "
            f"({rate:.0f} steps/s: the shaking of each frequency needs about "
            + ", ".join(f"{_label(f)} {sig.duration / fill.report['dt'] / rate / 60:.0f} min" for f, sig in signals)
            + ")")
        settled, _ = load_fill(folder / "settled.npz")
        by_name = {m["name"]: m for m in meta["monitors"]}
        monitors = [Monitor(n, np.asarray(m["point"], float), np.asarray(m["ids"], np.int64),
                            w.masses[np.asarray(m["ids"], np.int64)]) for n, m in by_name.items()]
        runs, first, progress, resumed_from = [], 0, None, None
        latest = tio.latest_checkpoint(folder) if resume else None
        if latest is not None:
            state, cm = tio.load_checkpoint(latest)
            runs, first = list(cm["runs"]), int(cm["index"])
            if cm.get("chunk"):
                progress = {**{k[4:]: v for k, v in state.items() if k.startswith("rec_")},
                            **cm["progress"]}
                progress["world"] = {k[6:]: np.asarray(v) for k, v in state.items()
                                     if k.startswith("world_")}
            resumed_from = {"frequency": first, "chunk": cm.get("chunk", 0)}
            say(f"{case['name']}: resuming at {_label(signals[first][0]) if first < len(signals) else 'the end'}"
                f", chunk {cm.get('chunk', 0)} ({len(runs)} frequencies done)")

        def write_summary(runs, complete):
            """summary.json of the runs so far (written after each: a long run's
            finished frequencies survive an interruption)."""
            # the plots against frequency once all are done (matplotlib is slow)
            freq_plots = frequency_plots(out, runs, case["name"]) if plots and complete else []
            summary = {"case": case["name"], "kind": "dyke", "dyke": d, **static,
                       "complete": complete, "resumed_from": resumed_from,
                       "lateral_boundaries": LATERAL_BOUNDARIES, "thresholds": th.as_dict(),
                       "fill": fill.report,
                       "yield_acceleration": {"a_yield": a_yield, **meta["yield"]},
                       "material": {"file": record, "used": fill.spec.material,
                                    "contact": fill.spec.contact},
                       "monitors": {m.name: {"point": m.point, "particles": len(m.ids)}
                                    for m in monitors},
                       "runs": runs, "pictures": meta["pictures"] + freq_plots,
                       "n_particles": int(len(fill.active_fill())), "dt": w.dt, "arch": w.arch,
                       "tidem_version": __version__,
                       "wall_seconds": round(_time.perf_counter() - t0, 3),
                       "timings": {**timings,
                                   **{f"shake_{r['label']}_s": round(r["wall_seconds"], 3)
                                      for r in runs}}}
            summary = tio.jsonable(summary)
            tio.atomic_write_text(out / "summary.json", json.dumps(summary, indent=2) + "\n")
            return summary

        def steps_done(runs, extra=0):
            """A checkpoint's number: shaking steps over all frequencies so far."""
            return sum(int(r["steps"]) for r in runs) + extra

        for k in range(first, len(signals)):
            f, sig = signals[k]
            label = _label(f)
            fill.restore(settled)     # every frequency from the same settled dyke
            if progress is not None:
                w.load_state(progress.pop("world"))

            def on_checkpoint(prog, state, k=k, label=label):
                arrays = {kk: v for kk, v in prog.items() if isinstance(v, np.ndarray)}
                scalars = {kk: v for kk, v in prog.items() if kk not in arrays}
                tio.write_checkpoint(
                    folder, steps_done(runs, w.step_count - prog["step0"]),
                    {**{f"world_{kk}": v for kk, v in state.items()},
                     **{f"rec_{kk}": v for kk, v in arrays.items()}},
                    {"case_name": case["name"], "index": k, "label": label,
                     "chunk": prog["chunk"], "progress": scalars, "runs": runs},
                    keep=CHECKPOINTS_KEPT)
                say(f"{case['name']}: checkpoint at {label}, chunk {prog['chunk']} of "
                    f"{prog['n_chunks']}")

            say(f"{case['name']}: shaking {label}, {sig.duration:g} s")
            res = shake(fill, sig, chunk_steps=sh["chunk_steps"], damping=sh["damping"],
                        monitors=monitors, layers=sh["layers"], after_steps=sh["after_steps"],
                        log=say, checkpoint_every=sh["checkpoint_every"],
                        on_checkpoint=on_checkpoint, resume=progress)
            progress = None
            run_folder = out / label
            run_folder.mkdir(exist_ok=True)
            _monitor_csv(run_folder / "monitors.csv", res)
            run_pics = []
            if plots:
                x0 = w.positions.copy()
                x0[res.ids] = res.x_start
                run_pics = [f"{label}/{p}" for p in write_pictures(
                    run_folder, fill, None, x0, {}, f"{case['name']} {label}")]
            nm = newmark_estimate(sig, a_yield) if a_yield else None
            s = res.summary()
            runs.append(tio.jsonable(
                {"frequency": f, "label": label, **s, "pictures": run_pics,
                 "newmark_permanent": None if nm is None else nm["permanent"],
                 "dem_crest_permanent": res.peaks.get("crest", {}).get("u_permanent"),
                 "amplification_crest": res.peaks.get("crest", {}).get("a_max", 0.0)
                 / sig.pga}))
            # this frequency done: a resumption starts at the next
            tio.write_checkpoint(folder, steps_done(runs), {},
                                 {"case_name": case["name"], "index": k + 1, "chunk": 0,
                                  "runs": runs}, keep=CHECKPOINTS_KEPT)
            if k + 1 < len(signals):
                write_summary(runs, complete=False)
        return write_summary(runs, complete=True)
    finally:
        w.destroy()
