"""The calibration objective of a calibrate case at given parameter sets, on the DEM.

Prints J (seed 000 eq. 13 on the scaled residuals) and the RMS of q / peak per
curve for each set, e.g. at the values the built-in case's curves were made with
and 1 % away from them (docs/calibration.md, "On the DEM"):

    python scripts/calibration_objective_at.py \\
        '{"kn": 5e7, "ks_kn": 0.5, "mu": 0.5}' '{"kn": 5.05e7, "ks_kn": 0.5, "mu": 0.5}'

With ``--axes``, the objective along each parameter axis through the first set
(relative changes ``--steps``), written to ``DIR/landscape.json`` and drawn in
``DIR/landscape.png``: is the minimum where the curves were made, and how rough
is J around it?

    python scripts/calibration_objective_at.py --axes --out docs/calibration \\
        '{"kn": 5e7, "ks_kn": 0.5, "mu": 0.5}'

With ``--set replicates=K`` every set is the mean over K packings (the case's
``replicates``); ``--cache DIR`` keeps each simulation, so that a scan with
K = 4 and then one with K = 1 (``--against-first``: the first set's own curves
stand for data made with that K) simulate each packing once.  ``--packings``
prints each packing alone; ``--fit-to STRAIN`` puts the load steps on the
first part of the curves only.
"""

import argparse
import json
from pathlib import Path

import numpy as np

from tidem.calibrate.cache import PointCache
from tidem.calibrate.calibration import prepare_lab_case, resolve_calibrate_case, select_curves, simulate_points
from tidem.calibrate.data import Curve, read_curves
from tidem.calibrate.objective import LoadSteps
from tidem.calibrate.executors import SerialExecutor
from tidem.calibrate.simulator import LabSimulator
from tidem.io.calibrate_schema import load_calibrate_case

STEPS = (-0.10, -0.05, -0.02, -0.01, 0.0, 0.01, 0.02, 0.05, 0.10)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("values", nargs="+", help="parameter sets as JSON objects")
    ap.add_argument("--case", default="calibrate_biaxial_2d")
    ap.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY.PATH=VALUE")
    ap.add_argument("--axes", action="store_true", help="scan each parameter of the first set")
    ap.add_argument("--steps", default=",".join(f"{s:g}" for s in STEPS),
                    help="relative changes of the scan, comma-separated")
    ap.add_argument("--out", default=".", help="folder of landscape.json / .png (--axes)")
    ap.add_argument("--against-first", action="store_true",
                    help="measure against the first set's own curves instead of the data file (the "
                         "scatter of another sample size or rate, whose curves the data file does not hold)")
    ap.add_argument("--cache", default=None, help="folder keeping every simulation (reused by later runs)")
    ap.add_argument("--fit-to", type=float, default=None, metavar="STRAIN",
                    help="load steps on the curves up to this axial strain only (the runs go to the data's)")
    ap.add_argument("--packings", action="store_true",
                    help="also each packing alone: the packings' scatter at the first set, and how far "
                         "each packing's q moves from its own curve at the first set")
    a = ap.parse_args()
    case = load_calibrate_case(resolve_calibrate_case(a.case), a.overrides)
    d = case["data"]
    curves = select_curves(read_curves(d["file"], d["units"]), d["pressures"], d["max_strain"], d["file"])
    sim = LabSimulator(prepare_lab_case(case["lab"], curves), replicates=case["replicates"],
                       preparation=case["preparation"])
    cache, executor = PointCache(a.cache), SerialExecutor()
    run = lambda values: simulate_points(sim, [values], executor, cache, progress=False)[0]
    sets = [json.loads(text) for text in a.values]
    seen = {}
    if a.against_first:
        key = json.dumps(sets[0], sort_keys=True)
        seen[key] = run(sets[0])
        curves = select_curves([Curve(c["sigma3"], np.asarray(c["eps1"]), np.asarray(c["q"]),
                                      np.asarray(c["eps_v"])) for c in seen[key]["curves"]],
                               (), d["max_strain"], "the first set's curves")
    if a.fit_to is not None:
        curves = select_curves(curves, (), a.fit_to, "the fitted part")
    # J of q alone and of q with eps_v: which targets see a parameter (ks/kn mostly shows in eps_v)
    both = LoadSteps(curves, d["load_steps"], ("q", "eps_v"))
    q_only = LoadSteps(curves, d["load_steps"], ("q",))
    steps = [float(s) for s in a.steps.split(",")]
    if a.axes:
        centre = sets[0]
        sets = [dict(centre, **{name: centre[name] * (1.0 + s)}) for name in centre for s in steps]
    rows = []
    for values in sets:
        key = json.dumps(values, sort_keys=True)
        if key not in seen:              # the centre appears once per axis: simulate it once
            seen[key] = run(values)
        result = seen[key]
        row = {"values": values, "J_q": q_only.objective(q_only.response(result)),
               "J_q_eps_v": both.objective(both.response(result)),
               "rms_q_over_peak": [r["rms_q_over_peak"] for r in q_only.per_curve(q_only.response(result))]}
        rows.append(row)
        rms = ", ".join(f"{100 * r:.2f} %" for r in row["rms_q_over_peak"])
        print(f"{json.dumps(values)}: J(q) = {row['J_q']:.3g}, J(q, eps_v) = {row['J_q_eps_v']:.3g}; "
              f"RMS of q / peak {rms}", flush=True)
    if a.axes:
        write_landscape(Path(a.out), json.loads(a.values[0]), steps, rows, case["replicates"])
    if a.packings:
        print_packings(sim, sets if not a.axes else [sets[0]] + [v for v in sets if v != sets[0]],
                       q_only, executor, cache)


def print_packings(sim, sets, steps: LoadSteps, executor, cache) -> None:
    """Each packing alone (from the cache where it is there): RMS over the load steps of
    the packings' standard deviation at the first set, and of each packing's change
    from its own curve at the first set, per pressure, as a percentage of the peak q."""
    import dataclasses

    one = dataclasses.replace(sim, replicates=1)
    n = steps.n

    def per_curve(r):
        return [float(np.sqrt(np.mean(r[k * n:(k + 1) * n] ** 2))) for k in range(len(steps.curves))]

    def packings(values):
        runs = simulate_points(one, sim.replicate_points(values), executor, cache, progress=False)
        return np.array([steps.response(r) for r in runs])

    first = packings(sets[0])
    spread = per_curve(first.std(axis=0, ddof=1) / steps.scales) if len(first) > 1 else []
    print(f"packings at {json.dumps(sets[0])}: standard deviation "
          + ", ".join(f"{100 * v:.1f} %" for v in spread) + " of peak q (RMS over the load steps)")
    for values in sets[1:]:
        moved = [per_curve((q - q0) / steps.scales) for q, q0 in zip(packings(values), first)]
        print(f"  {json.dumps(values)}: each packing's q moved by "
              + "; ".join(", ".join(f"{100 * v:.1f}" for v in m) for m in moved) + " % of peak")


def write_landscape(out: Path, centre: dict, steps: list, rows: list, replicates: int = 1) -> None:
    from tidem.io import jsonable, plot_xy

    out.mkdir(parents=True, exist_ok=True)
    n = len(steps)
    axes = {name: rows[i * n:(i + 1) * n] for i, name in enumerate(centre)}
    doc = {"centre": centre, "steps": steps, "replicates": replicates,
           "axes": {name: {key: [r[key] for r in part] for key in ("J_q", "J_q_eps_v", "rms_q_over_peak")}
                    for name, part in axes.items()}}
    stem = "landscape" if replicates == 1 else f"landscape_k{replicates}"
    (out / f"{stem}.json").write_text(json.dumps(jsonable(doc), indent=2) + "\n")
    x = [100.0 * s for s in steps]
    series = {}
    for name, part in axes.items():
        series[f"{name}: J(q)"] = [r["J_q"] for r in part]
        series[f"{name}: J(q, eps_v)"] = [r["J_q_eps_v"] for r in part]
    plot_xy(out / f"{stem}.png", x, series, xlabel="change of one parameter from the truth [%]",
            ylabel="objective J (eq. 13, scaled)",
            title=f"objective along each axis through the truth, mean of {replicates} packing(s)")
    print(f"wrote {out / stem}.json and .png")


if __name__ == "__main__":
    main()
