"""Run the DEM gap diagnosis (gap_biaxial_2d_dem) on every DEM withheld-effect dataset.

    python scripts/gap_dem_suite.py --out DIR [--only withheld_a,withheld_c] [--set KEY=VALUE] [--cache C] [--data D]
    python scripts/gap_dem_suite.py --sizes      # the planted effects' sizes (no simulation)
    python scripts/gap_dem_suite.py --scatter '{"breakage": 0.1}' [--cache C]   # sample scatter with an effect
    python scripts/gap_dem_suite.py --mean-effect '{"size_factor": 2}' --seeds 2,3,4,5,6   # its part beyond the scatter

Each dataset of tidem/data/gap/dem/ is diagnosed blind (the case reads only its CSV), in
DIR/<dataset>/ (report.md, gap.json, PNGs), all with one point cache DIR/cache, so the
screen's shared points are simulated once.  Then the sidecar truth.json is read and
DIR/suite.md and DIR/suite.json say, per dataset, the planted effect, the ranking, the
held-out RMS before and after the best effect and the verdict, and whether the outcome is
the one the issue asks for (true effect first and the held-out RMS at least halved; none
needed without an effect; an unexplained remainder for the uncatalogued effect).
"""

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tidem.gap.withheld import diagnose_dem_suite  # noqa: E402


def table(rows) -> str:
    lines = ["| dataset | planted | ranking (held-out RMS, fitted strength) | base held-out RMS (calibration) "
             "| noise floor | verdict | as issue 7 asks |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        t = r["truth"]
        planted = "none" if t["effect"] is None else f"{t['effect']} {t['strength']:.3g}"
        rank = ", ".join(f"{e} {g:.3f} ({s:.3g})" for e, g, s in r["ranking"])
        lines.append(f"| {r['dataset']} | {planted} | {rank} | {r['base_held_out']:.3f} "
                     f"({r.get('base_calibration', float('nan')):.3f}) | {r['noise_floor']:.3f} | {r['verdict']}"
                     f"{' (' + r['effect'] + ')' if r['effect'] else ''} | {'yes' if r['as_issue_asks'] else 'no'} |")
    return "\n".join(lines) + "\n"


def effect_sizes(data=None) -> str:
    """Per dataset and pressure, the RMS of the scaled difference (10 load steps of q and
    eps_v, each curve's own scales) between its curve and that of the dataset without an
    effect (same sample, seed 7): the planted effect's size, to set against the noise
    floor.  Reads the shipped CSVs only; nothing is simulated."""
    import numpy as np

    from tidem.calibrate.data import read_curves
    from tidem.calibrate.objective import LoadSteps
    from tidem.gap.withheld import dem_suite_files

    files, truth = dem_suite_files(data)
    units = {"stress": "kPa", "strain": "percent"}
    none = next(p for p in files if truth[p.name]["effect"] is None)
    base = {c.sigma3: c for c in read_curves(none, units)}
    pressures = sorted(base)
    lines = ["| dataset | planted | " + " | ".join(f"{p / 1e3:g} kPa" for p in pressures) + " |",
             "|---|---|" + "---|" * len(pressures)]
    for path in files:
        t = truth[path.name]
        sizes = []
        for c in sorted(read_curves(path, units), key=lambda c: c.sigma3):
            steps = LoadSteps([c], 10, ("q", "eps_v"))
            r = lambda x: steps.response({"curves": [{"sigma3": x.sigma3, "eps1": x.eps1, "q": x.q, "eps_v": x.eps_v}]})
            sizes.append(float(np.sqrt(np.mean(((r(c) - r(base[c.sigma3])) / steps.scales) ** 2))))
        planted = "none" if t["effect"] is None else f"{t['effect']} {t['strength']:.3g}"
        lines.append(f"| {path.name[:-4]} | {planted} | " + " | ".join(f"{v:.3f}" for v in sizes) + " |")
    return "\n".join(lines) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path)
    ap.add_argument("--only", default="")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a setting of the gap_biaxial_2d_dem case, e.g. diagnosis.search=1 (repeatable)")
    ap.add_argument("--cache", type=Path, help="the point cache (default DIR/cache)")
    ap.add_argument("--data", type=Path, help="the datasets' folder (default: the shipped tidem/data/gap/dem; "
                                              "scripts/make_withheld_data.py --simulator dem makes others)")
    ap.add_argument("--sizes", action="store_true", help="print the planted effects' sizes per pressure and stop")
    ap.add_argument("--scatter", metavar="JSON",
                    help="print as JSON the sample-to-sample scatter per pressure (lab seed 1 and --seeds) at the case's start "
                         "with these effect parameters set (an effect's dose, e.g. '{\"breakage\": 0.1}') and stop")
    ap.add_argument("--mean-effect", metavar="JSON",
                    help="print as JSON per pressure the effect of these parameters on the mean of the samples "
                         "against the mean without them, the part of it the samples' scatter accounts for and "
                         "the systematic rest (tidem.gap.withheld.dem_mean_effect), and stop")
    ap.add_argument("--seeds", help="--scatter, --mean-effect: the repeat samples' lab seeds, e.g. 2,3,4,5,6 "
                                    "(default: the case's diagnosis.seeds)")
    a = ap.parse_args(argv)
    if a.sizes:
        return print(effect_sizes(a.data))
    seeds = None if a.seeds is None else [int(s) for s in a.seeds.split(",")]
    if a.scatter:
        from tidem.gap.withheld import dem_sample_scatter

        doses = json.loads(a.scatter)
        scatter = dem_sample_scatter(doses, seeds, cache=a.cache, overrides=a.set, data=a.data)
        return print(json.dumps({"doses": doses, "scatter": {f"{p / 1e3:g} kPa": round(v, 4)
                                                              for p, v in scatter.items()}}))
    if a.mean_effect:
        from tidem.gap.withheld import dem_mean_effect

        doses = json.loads(a.mean_effect)
        effect = dem_mean_effect(doses, seeds, cache=a.cache, overrides=a.set, data=a.data)
        return print(json.dumps({"doses": doses, "mean_effect": {
            f"{p / 1e3:g} kPa": {k: (round(v, 4) if isinstance(v, float) else v) for k, v in e.items()}
            for p, e in effect.items()}}))
    if a.out is None:
        ap.error("--out is required")
    a.out.mkdir(parents=True, exist_ok=True)
    rows = diagnose_dem_suite(a.out, set(a.only.split(",")) - {""}, overrides=a.set, cache=a.cache, data=a.data)
    (a.out / "suite.json").write_text(json.dumps(rows, indent=2, default=float) + "\n")
    (a.out / "suite.md").write_text(table(rows))
    print(table(rows))


if __name__ == "__main__":
    main()
