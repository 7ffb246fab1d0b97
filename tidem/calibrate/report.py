"""The calibration report: overlay plots, residuals and a Markdown summary.

:func:`write_report` writes, in the output folder, ``fit.png`` (measured
markers and calibrated lines, q-eps1 and eps_v-eps1, every pressure),
``residuals.png`` (calibrated minus measured deviator at each load step, as a
fraction of the curve's peak) and ``report.md`` with the parameter table (value,
standard error, start, change), per-curve RMS, the passes and the simulations
used.  Without matplotlib the plots are left out and the report says so.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["write_report"]


def _plots(out: Path, curves, results) -> list[str]:
    from ..io import plot_calibration_fit, plot_xy

    pairs, residuals = [], {}
    for steps, cal in results:
        simulated = steps.match(cal.final_result)
        for c, sim in zip(steps.curves, simulated):
            pairs.append({"label": c.label(), "measured": {"eps1": c.eps1, "q": c.q, "eps_v": c.eps_v},
                          "simulated": sim})
        r = steps.residuals(steps.response(cal.final_result))
        n = steps.n
        k = 0
        for c in steps.curves:
            for t in steps.targets:
                residuals[f"{t}, {c.label()}"] = r[k:k + n]
                k += n
    made = [plot_calibration_fit(out / "fit.png", pairs, title="measured (markers) and calibrated (lines)").name]
    x = np.arange(1, results[0][0].n + 1, dtype=float)
    made.append(plot_xy(out / "residuals.png", x, residuals, xlabel="load step k",
                        ylabel="(calibrated - measured) / scale", title="residuals at the load steps").name)
    return made


def _fmt(v) -> str:
    return f"{v:.4g}" if np.isfinite(v) else "inf"


def write_report(out_dir, case: dict, curves, results, summary: dict) -> Path:
    """``report.md`` (and the plots) for a finished calibration; returns its path."""
    from ..io import atomic_write_text

    out = Path(out_dir)
    try:
        plots = _plots(out, curves, results)
        plot_note = ""
    except ImportError:
        plots, plot_note = [], "\n(matplotlib is not installed: no plots; `pip install 'tidem[plot]'`)\n"
    lines = [f"# Calibration: {case['name']}", "",
             f"Method **{summary['method']}** ({summary['design']} design), pressure dependence "
             f"{summary['pressure_dependence']}; {summary['simulations']} simulations on the "
             f"{summary['executor']} executor in {summary['wall_seconds']:.0f} s"
             + (f", each the mean of {summary['replicates']} packings (seeds {case['lab']['seed']} to "
                f"{case['lab']['seed'] + summary['replicates'] - 1}; {summary['lab_runs']} lab runs)"
                if summary.get("replicates", 1) > 1 else "") + ".", "",
             f"Data: `{Path(case['data']['file']).name}`, "
             + ", ".join(c.label() for c in curves)
             + f"; {case['data']['load_steps']} load steps per curve, targets {', '.join(case['data']['targets'])}.",
             ""]
    for steps, cal in results:
        where = ", ".join(f"{p / 1e3:g} kPa" for p in steps.pressures)
        lines += [f"## Parameters ({where})", "",
                  "| parameter | value | std. error | start | change |", "|---|---|---|---|---|"]
        for name, v, s in zip(cal.names, cal.values, cal.std):
            start = case["parameters"][name]["initial"]
            lines.append(f"| {name} | {_fmt(v)} | {_fmt(s)} | {_fmt(start)} | {100 * (v / start - 1):+.1f} % |")
        lines += ["", f"Objective J (seed 000 eq. 13, scaled residuals): {cal.objective:.4g}", "",
                  "| curve | RMS of q | q peak | RMS / peak |", "|---|---|---|---|"]
        for row in cal.per_curve:
            lines.append(f"| sigma3 = {row['sigma3'] / 1e3:g} kPa | {row['rms_q'] / 1e3:.4g} kPa | "
                         f"{row['q_peak'] / 1e3:.4g} kPa | {100 * row['rms_q_over_peak']:.2f} % |")
        lines += ["", "| pass | design points | J at centre | J surface optimum | simulations so far |",
                  "|---|---|---|---|---|"]
        for i, p in enumerate(x for x in cal.passes if "refinement" not in x):
            lines.append(f"| {i + 1} | {p['design_points']} | {p['J_centre']:.4g} | "
                         f"{p['J_surface_optimum']:.4g} | {p['simulations_so_far']} |")
        refine = [x["refinement"] for x in cal.passes if "refinement" in x]
        if refine:
            lines += ["", "Refinement on the simulator (Levenberg-Marquardt): J = "
                      + " -> ".join(f"{r['J']:.4g}{'' if r['accepted'] else ' (rejected)'}" for r in refine[0])]
        lines.append("")
    laws = summary.get("pressure_laws")
    if laws:
        lines += ["## Pressure laws (seed 000 eq. 14-16)", "", "| parameter | coefficient | exponent | r2 |",
                  "|---|---|---|---|"]
        for n, law in laws.items():
            lines.append(f"| {n} | {law['coefficient']:.4g} | {law['exponent']:.4g} | {law['r2']:.4f} |")
        lines.append("")
    lines += ["## Plots", plot_note] + [f"![{p}]({p})" for p in plots]
    lines += ["", "The calibrated material is in `material.yaml`; every simulated point is in `cache/`."]
    path = out / "report.md"
    atomic_write_text(path, "\n".join(lines) + "\n")
    return path
