"""How much one simulation's curves scatter about their trend, from the points a
calibration has cached (docs/calibration.md, "Two methods" and "One specimen").

Reads every point of the cache folders given (``DIR/cache`` of ``tidem calibrate``
runs of the same case and settings), turns each into the scaled residuals of
the case's objective and prints

* the scatter: the median RMS difference of q (over peak) and eps_v (over its
  largest value) between pairs of points closer than ``--close`` (normalised,
  max-norm) — what a finite difference between two such points would see;
* the trend: a linear least-squares fit of the residuals to every point within
  ``--radius`` of ``--about`` (the truth of a synthetic case), the change of q
  and eps_v that a 10 % step of each parameter makes, and the fit's RMS misfit.

    python scripts/calibration_scatter.py --set data.max_strain=0.01 out/improved/cache out/seed000/cache
"""

import argparse
import json
from pathlib import Path

import numpy as np

from tidem.calibrate.calibration import resolve_calibrate_case, select_curves
from tidem.calibrate.data import read_curves
from tidem.calibrate.objective import LoadSteps
from tidem.io.calibrate_schema import load_calibrate_case


def rms(a, axis=None):
    return np.sqrt(np.mean(np.asarray(a) ** 2, axis=axis))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("caches", nargs="+", help="cache folders (one JSON file per point)")
    ap.add_argument("--case", default="calibrate_biaxial_2d")
    ap.add_argument("--set", action="append", default=[], help="case override KEY=VALUE")
    ap.add_argument("--about", default='{"kn": 5e7, "ks_kn": 0.5, "mu": 0.5}', help="JSON parameter set")
    ap.add_argument("--close", type=float, default=0.002)
    ap.add_argument("--radius", type=float, default=0.15)
    a = ap.parse_args(argv)
    case = load_calibrate_case(resolve_calibrate_case(a.case), a.set)
    d = case["data"]
    curves = select_curves(read_curves(d["file"], d["units"]), d["pressures"], d["max_strain"], d["file"])
    steps = LoadSteps(curves, d["load_steps"], tuple(d["targets"]))
    about = json.loads(a.about)
    names = list(about)
    points, residuals = {}, {}
    for folder in a.caches:
        for f in sorted(Path(folder).glob("*.json")):
            entry = json.loads(f.read_text())
            x = tuple(entry["parameters"][k] / about[k] for k in names)
            try:
                residuals[x] = steps.residuals(steps.response(entry["result"]))
            except ValueError:          # another case's point (curves too short, other pressures)
                continue
    X = np.array(list(residuals))
    R = np.array(list(residuals.values()))
    n, targets = steps.n, list(steps.targets)

    def split(r):                       # (..., curves * targets * n) -> RMS per target
        r = r.reshape(*r.shape[:-1], -1, n)
        return {t: float(rms(r[..., i::len(targets), :])) for i, t in enumerate(targets)}

    pairs = [split(R[i] - R[j]) for i in range(len(X)) for j in range(i + 1, len(X))
             if np.max(np.abs(X[i] / X[j] - 1.0)) < a.close]
    print(f"{len(X)} points; {len(pairs)} pairs closer than {a.close:g}: median scatter " +
          ", ".join(f"{t} {100 * np.median([p[t] for p in pairs]):.2f} %" for t in targets))
    near = np.max(np.abs(X - 1.0), axis=1) <= a.radius
    F = np.column_stack([np.ones(near.sum()), X[near] - 1.0])
    coef = np.linalg.lstsq(F, R[near], rcond=None)[0]
    print(f"linear fit to the {near.sum()} points within {a.radius:g} of {a.about}:")
    for k, name in enumerate(names):
        print(f"  a 10 % step of {name} moves " + ", ".join(f"{t} by {100 * v:.2f} %"
                                                         for t, v in split(0.1 * coef[1 + k]).items()))
    print("  RMS misfit " + ", ".join(f"{t} {100 * v:.2f} %" for t, v in split(R[near] - F @ coef).items()))


if __name__ == "__main__":
    main()
