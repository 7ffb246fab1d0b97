"""Write the withheld-effect datasets (tidem.gap.withheld.suite) as measured-curve CSVs.

    python scripts/make_withheld_data.py --out DIR [--noise 0.01] [--seed 1]

One file per dataset, DIR/withheld_<label>.csv, in the calibration layout (kPa, percent):
each catalogued effect at its two strengths, no effect (withheld_none.csv) and one effect
not in the catalogue (withheld_uncatalogued_0.333.csv: a pressure-dependent contact
stiffness).  Seeded and reproducible; the labels name the planted effect, so hand the
files to a diagnosis under other names when the test is meant to be blind.
"""

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tidem.calibrate.data import write_curves  # noqa: E402
from tidem.gap.withheld import suite, withheld_curves  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--noise", type=float, default=0.01)
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args(argv)
    a.out.mkdir(parents=True, exist_ok=True)
    for data in suite(a.noise, a.seed):
        path = a.out / f"withheld_{data.label}.csv"
        write_curves(path, withheld_curves(data), comment=f"tidem.gap.withheld: {data} (closed-form effect model)")
        print(path)


if __name__ == "__main__":
    main()
