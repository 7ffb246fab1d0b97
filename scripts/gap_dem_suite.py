"""Run the DEM gap diagnosis (gap_biaxial_2d_dem) on every DEM withheld-effect dataset.

    python scripts/gap_dem_suite.py --out DIR [--only withheld_a,withheld_c]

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
    lines = ["| dataset | planted | ranking (held-out RMS) | base held-out RMS | verdict | as issue 7 asks |",
             "|---|---|---|---|---|---|"]
    for r in rows:
        t = r["truth"]
        planted = "none" if t["effect"] is None else f"{t['effect']} {t['strength']:.3g}"
        rank = ", ".join(f"{e} {g:.3f}" for e, g, _ in r["ranking"])
        lines.append(f"| {r['dataset']} | {planted} | {rank} | {r['base_held_out']:.3f} | {r['verdict']}"
                     f"{' (' + r['effect'] + ')' if r['effect'] else ''} | {'yes' if r['as_issue_asks'] else 'no'} |")
    return "\n".join(lines) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--only", default="")
    a = ap.parse_args(argv)
    a.out.mkdir(parents=True, exist_ok=True)
    rows = diagnose_dem_suite(a.out, set(a.only.split(",")) - {""})
    (a.out / "suite.json").write_text(json.dumps(rows, indent=2, default=float) + "\n")
    (a.out / "suite.md").write_text(table(rows))
    print(table(rows))


if __name__ == "__main__":
    main()
