"""Make the measured curves of the built-in calibrate case from tidem itself.

Runs the lab case of ``calibrate_biaxial_2d`` (or ``--case FILE``) at known
micro-parameters and writes the curves in the measured-data layout
(tidem.calibrate.data), so that a calibration from another start must find
those parameters again.

    python scripts/make_calibration_data.py --out tidem/data/calibrate/biaxial_2d_synthetic.csv

With the case's ``replicates: K`` the curves are the mean over its K packings.
"""

import argparse
import json

import numpy as np

from tidem.calibrate.data import Curve, write_curves
from tidem.calibrate.simulator import LabSimulator
from tidem.io.calibrate_schema import load_calibrate_case
from tidem.calibrate.calibration import resolve_calibrate_case

TRUTH = {"kn": 5.0e7, "ks_kn": 0.5, "mu": 0.5}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default="calibrate_biaxial_2d")
    ap.add_argument("--out", required=True)
    ap.add_argument("--set", dest="values", default=json.dumps(TRUTH), help="parameters as JSON")
    a = ap.parse_args()
    case = load_calibrate_case(resolve_calibrate_case(a.case))
    values = json.loads(a.values)
    k = case["replicates"]     # the mean over the case's packings, as the calibration simulates
    result = LabSimulator(case["lab"], replicates=k, preparation=case["preparation"])(values)
    curves = [Curve(c["sigma3"], np.asarray(c["eps1"]), np.asarray(c["q"]), np.asarray(c["eps_v"]))
              for c in result["curves"]]
    comment = (f"made by scripts/make_calibration_data.py from the lab case of {case['name']} at "
               + ", ".join(f"{k} = {v:g}" for k, v in values.items())
               + f"; {result['n_particles']} disks"
               + (f"; mean of {k} packings, seeds {case['lab']['seed']} to {case['lab']['seed'] + k - 1}"
                  if k > 1 else ""))
    write_curves(a.out, curves, comment=comment)
    print(f"wrote {a.out}: {len(curves)} curves, {result['seconds']:.0f} s")


if __name__ == "__main__":
    main()
