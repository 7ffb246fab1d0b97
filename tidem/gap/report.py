"""The diagnosis written out: gap.json, report.md and the PNGs.

overlays.png (measured, base, base + best effect: q and eps_v against eps1),
features.png (feature x condition heat map of the base model's normalised gaps),
location.png (share of the base residual per strain range and condition),
ranking.png (held-out RMS of the base and of each effect, with the threshold).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .features import FEATURES, RANGES

__all__ = ["write_outputs", "summary_of"]


def _kpa(p) -> str:
    return f"{p / 1e3:g} kPa"


def summary_of(result: dict) -> dict:
    """The JSON-able part of a diagnosis."""
    def judged(entry):
        # cross-validated: the calibration part is a pooled RMS (each fold has its own)
        return {part: {k: entry[part][k] for k in ("rms", "location", "features") if k in entry[part]}
                for part in ("calibration", "held_out")}

    return {"verdict": result["verdict"], "effect": result["effect"], "best_partial": result["best_partial"],
            "noise_floor": result["noise_floor"], "sample_scatter": result.get("sample_scatter"),
            "threshold": result["threshold"],
            "calibration_pressures": result["calibration_pressures"],
            "held_out_pressures": result["held_out_pressures"],
            "base": {"parameters": result["base"]["parameters"], **judged(result["base"])},
            "ranking": [{k: r[k] for k in ("effect", "parameter", "strength", "fold_strengths", "parameters",
                                           "held_out_rms", "calibration_rms", "reduction", "helps") if k in r}
                        | judged(r) for r in result["ranking"]],
            **({"folds": result["folds"]} if "folds" in result else {}),
            "simulations": result["simulations"], "cache_hits": result["cache_hits"],
            "wall_seconds": result["wall_seconds"]}


def _all_curves(result, entry):
    """(measured curve, simulated curve, held out?) for every curve of both parts."""
    steps = result["_steps"]
    out = []
    for part in steps:       # cross-validated: the held-out part alone, every curve out of fold
        for c, s in zip(steps[part].curves, steps[part].match(entry[part]["result"])):
            out.append((c, s, part == "held_out"))
    return out


def _plot_overlays(path, result):
    from ..io.plots import _figure, _save

    fig, (aq, av) = _figure((10, 4.2), 110, ncols=2)
    best = result["ranking"][0] if result["ranking"] else None
    base = _all_curves(result, result["base"])
    better = _all_curves(result, best) if best else [None] * len(base)
    for k, ((c, s, held), b) in enumerate(zip(base, better)):
        colour = f"C{k}"
        tag = _kpa(c.sigma3) + (" (held out)" if held else "")
        aq.plot(100 * c.eps1, c.q / 1e3, "o", ms=2.5, color=colour, alpha=0.6, label=f"measured {tag}")
        aq.plot(100 * np.asarray(s["eps1"]), np.asarray(s["q"]) / 1e3, "--", color=colour, lw=1)
        if b is not None:
            aq.plot(100 * np.asarray(b[1]["eps1"]), np.asarray(b[1]["q"]) / 1e3, "-", color=colour, lw=1.4)
        if c.eps_v is not None:
            av.plot(100 * c.eps1, 100 * c.eps_v, "o", ms=2.5, color=colour, alpha=0.6)
            av.plot(100 * np.asarray(s["eps1"]), 100 * np.asarray(s["eps_v"]), "--", color=colour, lw=1)
            if b is not None:
                av.plot(100 * np.asarray(b[1]["eps1"]), 100 * np.asarray(b[1]["eps_v"]), "-", color=colour, lw=1.4)
    name = best["effect"] if best else "none"
    aq.set_title(f"markers: measured; dashed: base; solid: base + {name}", fontsize=9)
    aq.set_xlabel("axial strain eps1 [%]")
    aq.set_ylabel("deviator q [kPa]")
    aq.legend(fontsize=7)
    av.set_xlabel("axial strain eps1 [%]")
    av.set_ylabel("volumetric strain eps_v [%] (contraction +)")
    av.invert_yaxis()
    return _save(fig, path)


def _heat(path, matrix, rows, cols, title, label, symmetric):
    from ..io.plots import _figure, _save

    fig, (ax,) = _figure((1.6 + 1.3 * len(cols), 1.2 + 0.45 * len(rows)), 110)
    m = np.ma.masked_invalid(np.asarray(matrix, float))
    vmax = float(np.nanmax(np.abs(m))) if m.count() else 1.0
    image = ax.imshow(m, cmap="RdBu_r" if symmetric else "viridis", aspect="auto",
                      vmin=-vmax if symmetric else 0.0, vmax=vmax or 1.0)
    ax.set_xticks(range(len(cols)), cols, fontsize=8)
    ax.set_yticks(range(len(rows)), rows, fontsize=8)
    for i in range(len(rows)):
        for j in range(len(cols)):
            if np.isfinite(matrix[i][j]):
                ax.text(j, i, f"{matrix[i][j]:+.2f}" if symmetric else f"{matrix[i][j]:.2f}", ha="center",
                        va="center", fontsize=7, color="k")
    fig.colorbar(image, ax=ax, label=label)
    ax.set_title(title, fontsize=9)
    return _save(fig, path)


def _conditions(result, entry):
    rows = []
    for part in result["_steps"]:
        for f, loc in zip(entry[part]["features"], entry[part]["location"]):
            rows.append((_kpa(f["sigma3"]) + ("*" if part == "held_out" else ""), f, loc))
    return rows


def _plot_ranking(path, result):
    from ..io.plots import _figure, _save

    fig, (ax,) = _figure((6, 3.2), 110)
    names = ["base"] + [r["effect"] for r in result["ranking"]]
    values = [result["base"]["held_out"]["rms"]] + [r["held_out_rms"] for r in result["ranking"]]
    ax.barh(range(len(names)), values, color=["0.6"] + ["C0" if r["helps"] else "C7" for r in result["ranking"]])
    ax.axvline(result["threshold"], color="C3", ls="--", label=f"threshold {result['threshold']:.3g}")
    ax.axvline(result["noise_floor"], color="k", ls=":", label=f"noise floor {result['noise_floor']:.3g}")
    ax.set_yticks(range(len(names)), names)
    ax.invert_yaxis()
    ax.set_xlabel("held-out RMS of the scaled residual")
    ax.set_title(f"verdict: {result['verdict']}" + (f" ({result['effect']})" if result["effect"] else ""), fontsize=9)
    ax.legend(fontsize=7)
    return _save(fig, path)


def _verdict_text(s: dict) -> str:
    G0 = s["base"]["held_out"]["rms"]
    if s["verdict"] == "none needed":
        return (f"**No effect is needed**: the base model's held-out RMS {G0:.4g} is below the threshold "
                f"{s['threshold']:.3g} (noise floor {s['noise_floor']:.3g}).")
    if s["verdict"] == "explained":
        best = s["ranking"][0]
        return (f"**Explained by {best['effect']}** ({best['parameter']} = {best['strength']:.4g}): the held-out RMS "
                f"falls from {G0:.4g} to {best['held_out_rms']:.4g} ({100 * best['reduction']:.0f} % less), below "
                f"the threshold {s['threshold']:.3g}.")
    text = (f"**Unexplained remainder**: the base model's held-out RMS is {G0:.4g} against a threshold of "
            f"{s['threshold']:.3g}, and no catalogued effect closes it")
    if s["best_partial"]:
        best = s["ranking"][0]
        text += (f"; {best['effect']} helps most ({100 * best['reduction']:.0f} % less, to "
                 f"{best['held_out_rms']:.4g}) but leaves a remainder")
    return text + "."


def write_outputs(out: Path, case: dict, source: str, curves, result: dict) -> dict:
    from ..io import atomic_write_text

    s = summary_of(result)
    s.update(case=case.get("name"), data=source, effects=case["effects"], simulator=case["simulator"])
    conditions = _conditions(result, result["base"])
    features = [[c[1]["gap"][f] for c in conditions] for f in FEATURES]
    location = [[c[2]["share"].get(r, np.nan) for c in conditions] for r in RANGES]
    cols = [c[0] for c in conditions]
    pictures = [_plot_overlays(out / "overlays.png", result).name,
                _heat(out / "features.png", features, list(FEATURES), cols,
                      "base model: (simulated - measured) / measured (* held out)", "normalised gap", True).name,
                _heat(out / "location.png", location, list(RANGES), cols,
                      "base model: share of the squared residual (* held out)", "share", False).name,
                _plot_ranking(out / "ranking.png", result).name]
    s["pictures"] = pictures
    atomic_write_text(out / "gap.json", json.dumps(s, indent=2, default=float) + "\n")
    folds = s.get("folds")
    split = (("Each of " + ", ".join(_kpa(p) for p in s["held_out_pressures"]) + " held out in turn, calibrated "
              "on the others (leave-one-pressure-out); held-out figures are pooled over the folds, each curve "
              "as simulated by the fit that did not see it") if folds else
             ("Calibrated on " + ", ".join(_kpa(p) for p in s["calibration_pressures"]) + "; held out: "
              + ", ".join(_kpa(p) for p in s["held_out_pressures"])))
    lines = [f"# Gap diagnosis: {s['case']}", "", f"Data: {Path(source).name if Path(source).is_file() else source}. "
             f"Simulator: {s['simulator']}. {split}.", "", _verdict_text(s), "", "## Base model", ""]
    if folds:
        names = list(folds[0]["base"]["parameters"])
        lines += ["| held out | " + " | ".join(names) + " | calibration RMS | held-out RMS | noise floor |",
                  "|---|" + "---|" * (len(names) + 3)]
        lines += [f"| {', '.join(_kpa(p) for p in f['held_out_pressures'])} | "
                  + " | ".join(f"{f['base']['parameters'][n]:.4g}" for n in names)
                  + f" | {f['base']['calibration_rms']:.4g} | {f['base']['held_out_rms']:.4g} | {f['noise_floor']:.3g} |"
                  for f in folds]
    else:
        lines += ["| parameter | value |", "|---|---|"]
        lines += [f"| {n} | {v:.4g} |" for n, v in s["base"]["parameters"].items()]
    lines += ["", f"RMS of the scaled residual: calibration {s['base']['calibration']['rms']:.4g}, held out "
              f"{s['base']['held_out']['rms']:.4g}; noise floor {s['noise_floor']:.3g}, threshold {s['threshold']:.3g}.",
              "", "Where the residual lies (share of the total squared residual, base model):", "",
              "| condition | " + " | ".join(RANGES) + " |", "|---|" + "---|" * len(RANGES)]
    for c in conditions:
        lines.append(f"| {c[0]} | " + " | ".join(f"{c[2]['share'].get(r, 0.0):.2f}" for r in RANGES) + " |")
    lines += ["", "## Effects, ranked by the held-out RMS they leave", "",
              "| effect | strength | held-out RMS | reduction | calibration RMS | helps |", "|---|---|---|---|---|---|"]
    for r in s["ranking"]:
        strength = (", ".join(f"{v:.3g}" for v in r["fold_strengths"]) + " (by fold)" if "fold_strengths" in r
                    else f"{r['strength']:.4g}")
        lines.append(f"| {r['effect']} | {r['parameter']} = {strength} | {r['held_out_rms']:.4g} | "
                     f"{100 * r['reduction']:.0f} % | {r['calibration_rms']:.4g} | {'yes' if r['helps'] else 'no'} |")
    if s["ranking"]:
        best = s["ranking"][0]
        lines += ["", f"Features before and after adding {best['effect']} (normalised gaps, held out):", "",
                  "| feature | " + " | ".join(_kpa(f["sigma3"]) + " base | after" for f in best["held_out"]["features"])
                  + " |", "|---|" + "---|---|" * len(best["held_out"]["features"])]
        for name in FEATURES:
            cells = []
            for fb, fa in zip(s["base"]["held_out"]["features"], best["held_out"]["features"]):
                cells += [f"{fb['gap'][name]:+.3f}", f"{fa['gap'][name]:+.3f}"]
            lines.append(f"| {name} | " + " | ".join(cells) + " |")
    lines += ["", f"{s['simulations']} simulations ({s['cache_hits']} from the cache) in {s['wall_seconds']:.1f} s.", ""]
    lines += [f"![{p[:-4]}]({p})" for p in pictures] + [""]
    atomic_write_text(out / "report.md", "\n".join(lines))
    s["report"] = str(out / "report.md")
    return s
