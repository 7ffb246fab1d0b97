"""Write the withheld-effect datasets as measured-curve CSVs (calibration layout, kPa, percent).

    python scripts/make_withheld_data.py --out DIR [--noise 0.01] [--seed 1]
    python scripts/make_withheld_data.py --simulator dem --out DIR [--only a,b] [--set KEY=VALUE]

closed_form (tidem.gap.withheld.suite): one file per dataset, DIR/withheld_<label>.csv:
each catalogued effect at its two strengths, no effect (withheld_none.csv) and one effect
not in the catalogue (withheld_uncatalogued_0.333.csv: a pressure-dependent contact
stiffness); the labels name the planted effect, so hand the files to a diagnosis under
other names when the test is meant to be blind.

dem (tidem.gap.withheld.dem_suite): the same kinds of datasets made by DEM biaxial tests,
the lab: section of the gap_biaxial_2d_dem case on a sample of its own (lab seed 7), at
100, 200 and 400 kPa, resampled to 41 points from 0 to 2 % axial strain.  Blind names
DIR/withheld_a.csv, withheld_b.csv, ...: which effect each holds (and its strength) is
written only to the sidecar DIR/truth.json.  About a minute per dataset on one core.
``--set lab.specimen.size=[0.072,0.144]``: another setting of that case (repeatable), for
data to diagnose with the same setting (``scripts/gap_dem_suite.py --data DIR --set ...``).
"""

import argparse
import json
import string
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tidem.calibrate.data import Curve, write_curves  # noqa: E402
from tidem.gap.withheld import dem_suite, dem_withheld_curves, suite, withheld_curves  # noqa: E402

DEM_STRAIN = np.linspace(0.0, 0.02, 41)


def _resampled(curves):
    return [Curve(c.sigma3, DEM_STRAIN, np.interp(DEM_STRAIN, c.eps1, c.q), np.interp(DEM_STRAIN, c.eps1, c.eps_v),
                  source=c.source) for c in curves]


def dem(out: Path, only=None, overrides=()):
    from tidem.gap.case import load_gap_case, resolve_gap_case

    lab = load_gap_case(resolve_gap_case("gap_biaxial_2d_dem"), overrides)["lab"]
    truth = json.loads((out / "truth.json").read_text()) if (out / "truth.json").is_file() else {}
    for letter, data in zip(string.ascii_lowercase, dem_suite()):
        if only and letter not in only:
            continue
        path = out / f"withheld_{letter}.csv"
        write_curves(path, _resampled(dem_withheld_curves(data, lab)),
                     comment="tidem-made DEM biaxial curves (scripts/make_withheld_data.py --simulator dem)")
        truth[path.name] = {"effect": data.effect, "strength": data.strength, "lab_seed": data.seed}
        (out / "truth.json").write_text(json.dumps(dict(sorted(truth.items())), indent=2) + "\n")
        print(path, flush=True)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--simulator", choices=("closed_form", "dem"), default="closed_form")
    ap.add_argument("--noise", type=float, default=0.01)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--only", default="", help="dem: the letters of the datasets to make (default: all)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="dem: a setting of the gap_biaxial_2d_dem case, e.g. lab.specimen.size=[0.072,0.144]")
    a = ap.parse_args(argv)
    a.out.mkdir(parents=True, exist_ok=True)
    if a.simulator == "dem":
        return dem(a.out, set(a.only.split(",")) - {""}, a.set)
    for data in suite(a.noise, a.seed):
        path = a.out / f"withheld_{data.label}.csv"
        write_curves(path, withheld_curves(data), comment=f"tidem.gap.withheld: {data} (closed-form effect model)")
        print(path)


if __name__ == "__main__":
    main()
