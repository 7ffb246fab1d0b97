"""Measure phi(mu), the bulk friction angle of a fill's material against its
contact friction, with biaxial tests, and write the table the bulk strength
reduction interpolates (tidem.stability.bulk).

    python scripts/measure_phi_table.py                       # the table tests/physics uses
    python scripts/measure_phi_table.py --frictions 0.5 0.25 --out table.json

The default material, size distribution and porosity are those of the fill of
tests/physics/test_slope_stability.py (disks of 10-15 mm radius, contact
friction 0.8, kn 1e6 N/m, compacted to a porosity of 0.18 frictionless, 0.3 m
high); the confining stress is the fill's vertical stress at mid-height
(tidem.stability.bulk.fill_stress).  About 20 minutes on one core.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from tidem.stability.bulk import DEFAULT_FRICTIONS, biaxial_case, fill_stress, measure_phi_table

TABLE = Path(__file__).resolve().parent.parent / "tidem" / "data" / "stability" / "phi_of_mu_disks.json"
MATERIAL = {"name": "rock", "density": 2650.0, "kn": 1e6, "friction": 0.8, "damping_ratio": 0.3}
PSD = {"type": "uniform", "rmin": 0.010, "rmax": 0.015}
POROSITY = 0.18
FILL_HEIGHT = 0.3


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--frictions", type=float, nargs="+", default=list(DEFAULT_FRICTIONS))
    ap.add_argument("--size", type=float, nargs=2, default=[0.3, 0.6], help="sample width, height [m]")
    ap.add_argument("--sigma3", type=float, default=None, help="[Pa]; default: the fill's stress")
    ap.add_argument("--max-strain", type=float, default=0.25)
    ap.add_argument("--inertial-number", type=float, default=1e-3)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--arch", default="cpu")
    ap.add_argument("--out", type=Path, default=TABLE)
    a = ap.parse_args()
    sigma3 = a.sigma3 or fill_stress(FILL_HEIGHT, MATERIAL["density"], POROSITY)
    case = biaxial_case(MATERIAL, PSD, POROSITY, sigma3, size=a.size, seed=a.seed,
                        max_strain=a.max_strain, inertial_number=a.inertial_number, arch=a.arch)
    table = measure_phi_table(case, a.frictions, arch=a.arch, log=lambda m: print(m, flush=True))
    table.conditions["fill_height"] = FILL_HEIGHT
    table.write(a.out)
    print(json.dumps(table.as_dict()["rows"], indent=1))


if __name__ == "__main__":
    main()
