"""The calibration objective of a calibrate case at given parameter sets, on the DEM.

Prints J (seed 000 eq. 13 on the scaled residuals) and the RMS of q / peak per
curve for each set, e.g. at the values the built-in case's curves were made with
and 1 % away from them (docs/calibration.md, "On the DEM"):

    python scripts/calibration_objective_at.py --set data.max_strain=0.01 \\
        '{"kn": 5e7, "ks_kn": 0.5, "mu": 0.5}' '{"kn": 5.05e7, "ks_kn": 0.5, "mu": 0.5}'
"""

import argparse
import json

from tidem.calibrate.calibration import prepare_lab_case, resolve_calibrate_case, select_curves
from tidem.calibrate.data import read_curves
from tidem.calibrate.objective import LoadSteps
from tidem.calibrate.simulator import LabSimulator
from tidem.io.calibrate_schema import load_calibrate_case


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("values", nargs="+", help="parameter sets as JSON objects")
    ap.add_argument("--case", default="calibrate_biaxial_2d")
    ap.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY.PATH=VALUE")
    a = ap.parse_args()
    case = load_calibrate_case(resolve_calibrate_case(a.case), a.overrides)
    d = case["data"]
    curves = select_curves(read_curves(d["file"], d["units"]), d["pressures"], d["max_strain"], d["file"])
    steps = LoadSteps(curves, d["load_steps"], tuple(d["targets"]))
    sim = LabSimulator(prepare_lab_case(case["lab"], curves))
    for text in a.values:
        response = steps.response(sim(json.loads(text)))
        rms = ", ".join(f"{100 * r['rms_q_over_peak']:.2f} %" for r in steps.per_curve(response))
        print(f"{text}: J = {steps.objective(response):.3g}; RMS of q / peak {rms}", flush=True)


if __name__ == "__main__":
    main()
