"""Make the figures of docs/breakage/clusters.md: run the built-in case
crushing_cluster_2d calibrated on Marsal's law at both ends of his range
(lambda = 1.3 and 1.7) and copy its figures into docs/breakage/img/.

    python scripts/make_crushing_docs.py            # the case as shipped (a minute or two each)
    python scripts/make_crushing_docs.py --smoke    # the smoke versions

The numbers of each run (target, fit, calibrated bond law, loads, rounds, steps and
seconds) are written to docs/breakage/img/results.json; the page quotes them.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
from pathlib import Path

from tidem.cases import run_case

DOCS = Path(__file__).resolve().parent.parent / "docs" / "breakage"
CASE = "crushing_cluster_2d"
# label -> overrides: Marsal's range, P(5 cm) = 10 kN at both ends
RUNS = {"lambda_1.3": [], "lambda_1.7": ["test.marsal.exponent=1.7", "test.marsal.eta=1.6e6"]}
FIGURES = ("marsal.png", "force_displacement.png", "fragments.png")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--smoke", action="store_true", help="the smoke versions")
    a = ap.parse_args(argv)
    img = DOCS / "img"
    img.mkdir(parents=True, exist_ok=True)
    record = {}
    with tempfile.TemporaryDirectory() as tmp:
        for label, overrides in RUNS.items():
            print(f"{CASE} {label} ...", flush=True)
            out = Path(tmp) / label
            s = run_case(CASE, out, smoke=a.smoke, overrides=overrides)
            for name in FIGURES:
                if (out / name).is_file():
                    shutil.copyfile(out / name, img / f"{label}_{name}")
            shutil.copyfile(out / "calibrated_material.yaml", img / f"{label}_material.yaml")
            record[label] = {"overrides": overrides, "smoke": a.smoke, "marsal": s["marsal"],
                             "fit": s["fit"], "bond": s["bond"], "results": s["results"],
                             "n_particles": s["n_particles"], "steps": s["steps"],
                             "rounds": s["rounds"], "wall_seconds": s["wall_seconds"]}
            print(f"  fit P = {s['fit']['eta']:.4g} d^{s['fit']['exponent']:.3f}, "
                  f"{s['wall_seconds']:.0f} s", flush=True)
    (img / "results.json").write_text(json.dumps(record, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
