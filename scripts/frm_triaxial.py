"""Crushable triaxial with fragment replacement, with and without breakage: the
figures and numbers of docs/breakage/frm.md.

    python scripts/frm_triaxial.py                   # the built-in case triaxial_frm_3d
    python scripts/frm_triaxial.py --smoke           # its smoke size (one pressure, 1 %)
    python scripts/frm_triaxial.py --set test.max_strain=0.04 --out out/frm

Runs the case twice on the same sample (same seed): ``breakage.model: frm`` and
``none``; draws q and eps_v against eps1 for every pressure, both ways
(``frm_q_eps1.png``), sigma3 over its target through the shear (``frm_sigma3.png``),
B_m against the confining pressure (``frm_breakage.png``)
and the size distributions by mass before and after (``frm_psd.png``); writes the
peak friction angles, B_m, B_r, B_r* and the breakages to ``frm_results.json``.
"""

from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path

import numpy as np

from tidem.cases import run_case

DOCS = Path(__file__).resolve().parent.parent / "docs" / "breakage" / "img"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--smoke", action="store_true", help="the case's smoke size")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="case overrides, as for tidem run")
    ap.add_argument("--out", default="out/frm_triaxial", help="folder of the runs")
    ap.add_argument("--docs", action="store_true", help="also copy the figures into docs/breakage/img")
    a = ap.parse_args(argv)
    out = Path(a.out)
    summaries = {}
    for model in ("frm", "none"):
        summaries[model] = run_case("triaxial_frm_3d", out / model, smoke=a.smoke,
                                    overrides=[*a.set, f"breakage.model={model}"])
    rows = []
    for on, off in zip(summaries["frm"]["results"], summaries["none"]["results"]):
        rows.append({"sigma3": on["sigma3"], "phi_peak_deg": on.get("phi_peak_deg"),
                     "phi_peak_deg_unbreakable": off.get("phi_peak_deg"),
                     "q_peak": on.get("q_peak"), "q_peak_unbreakable": off.get("q_peak"),
                     "B_m": on.get("B_m"), "B_r": on.get("B_r"), "breakages": on.get("breakages")})
    for k, (row, run) in enumerate(zip(rows, summaries["frm"]["runs"])):
        b = run["summary"].get("breakage", {})
        row.update(B_r_einav=b.get("B_r_einav"), B_g=b.get("B_g"), n_particles=b.get("n_particles"),
                   fragment_volume_filled=b.get("fragment_volume_filled"))
        for model, tag in (("frm", ""), ("none", "_unbreakable")):
            r = summaries[model]["runs"][k]
            n = _porosities(out / model / r["folder"] / "history.csv")
            row.update({f"sigma3_deviation_max{tag}": r["summary"].get("sigma3_deviation_max"),
                        f"sigma3_deviation_mean{tag}": r["summary"].get("sigma3_deviation_mean"),
                        f"porosity_shear{tag}": n[0], f"porosity_end{tag}": n[1]})
    record = {"smoke": a.smoke, "overrides": a.set, "rows": rows,
              "n_particles": summaries["none"]["n_particles"],
              "seconds": {m: s["wall_seconds"] for m, s in summaries.items()}}
    (out / "frm_results.json").write_text(json.dumps(record, indent=2) + "\n")
    _plots(out, summaries, rows)
    print(json.dumps(record, indent=2))
    if a.docs:
        DOCS.mkdir(parents=True, exist_ok=True)
        for name in ("frm_q_eps1.png", "frm_sigma3.png", "frm_breakage.png", "frm_psd.png",
                     "frm_results.json"):
            shutil.copyfile(out / name, DOCS / name)
        snaps = sorted((out / "frm" / summaries["frm"]["runs"][-1]["folder"] / "snapshots")
                       .glob("snap_*.png"))
        if snaps:
            shutil.copyfile(snaps[-1], DOCS / "frm_snapshot.png")
    return 0


def _porosities(path: Path) -> tuple[float, float]:
    """Porosity at the start of the shear (after the test's consolidation, where
    breakages may already have happened) and at the end."""
    from tidem.io import read_history

    h = read_history(path)
    n = np.asarray(h["porosity"], float)[np.asarray(h["phase"]) >= 1]
    return float(n[0]), float(n[-1])


def _shear_curves(out: Path, summaries: dict):
    """(run index, line style, label, sigma3, shear-phase history) of every run,
    crushable (solid) and unbreakable (dashed)."""
    from tidem.io import read_history

    for k in range(len(summaries["frm"]["runs"])):
        for model, style in (("frm", "-"), ("none", "--")):
            r = summaries[model]["runs"][k]
            h = read_history(out / model / r["folder"] / "history.csv")
            shear = np.asarray(h["phase"]) >= 1
            label = f"{r['pressure'] / 1e3:g} kPa, {'crushable' if model == 'frm' else 'unbreakable'}"
            yield k, style, label, r["pressure"], {key: np.asarray(h[key], float)[shear]
                                                   for key in ("eps1", "q", "eps_v", "sigma3")}


def _plots(out: Path, summaries: dict, rows: list[dict]):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    fig, (ax, bx) = plt.subplots(2, 1, figsize=(6, 7), sharex=True)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for k, style, label, pressure, h in _shear_curves(out, summaries):
        e1 = 100 * (h["eps1"] - h["eps1"][0])
        ax.plot(e1, h["q"] / 1e3, style, color=colours[k], label=label)
        bx.plot(e1, 100 * (h["eps_v"] - h["eps_v"][0]), style, color=colours[k])
    ax.set_ylabel("q [kPa]")
    ax.legend(fontsize=8)
    bx.set_xlabel("eps1 [%]")
    bx.set_ylabel("eps_v [%] (contraction > 0)")
    fig.tight_layout()
    fig.savefig(out / "frm_q_eps1.png", dpi=120)
    plt.close(fig)

    # the lateral servo through the breakage events: sigma3 over its target
    fig, ax = plt.subplots(figsize=(6, 3.6))
    for k, style, label, pressure, h in _shear_curves(out, summaries):
        ax.plot(100 * (h["eps1"] - h["eps1"][0]), h["sigma3"] / pressure, style, color=colours[k],
                label=label)
    _finish(fig, ax, out / "frm_sigma3.png", "eps1 [%]", "sigma3 / target")

    fig, ax = plt.subplots(figsize=(5, 3.6))
    s3 = [r["sigma3"] / 1e3 for r in rows]
    ax.plot(s3, [100 * (r["B_m"] or 0) for r in rows], "o-", label="B_m (Marsal, seed 003 eq. 11)")
    ax.plot(s3, [100 * (r["B_r"] or 0) for r in rows], "s-", label="B_r (Hardin)")
    ax.plot(s3, [100 * (r["B_r_einav"] or 0) for r in rows], "^-", label="B_r* (Einav)")
    _finish(fig, ax, out / "frm_breakage.png", "sigma3 [kPa]", "breakage index [%]")

    fig, ax = plt.subplots(figsize=(5, 3.6))
    for k, run in enumerate(summaries["frm"]["runs"]):
        psd = run["summary"]["breakage"].get("psd")
        if psd:
            if k == 0:
                ax.semilogx(np.asarray(psd["sieves"]) * 1e3, 100 * np.asarray(psd["before"]),
                            "k--", label="before")
            ax.semilogx(np.asarray(psd["sieves"]) * 1e3, 100 * np.asarray(psd["after"]),
                        color=colours[k], label=f"after, {run['pressure'] / 1e3:g} kPa")
    ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    _finish(fig, ax, out / "frm_psd.png", "sieve size [mm]", "passing by mass [%]")


def _finish(fig, ax, path: Path, xlabel: str, ylabel: str):
    import matplotlib.pyplot as plt

    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    raise SystemExit(main())
