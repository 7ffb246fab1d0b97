"""The figures of docs/calibration.md: seed 000's Tables 2-4 at Table 5, and seed
000's method against the improved one on the closed-form stand-in simulator.

Curves are made at kn = 5e7 N/m, ks/kn = 0.5, mu = 0.5 (100 and 200 kPa, q and
eps_v); both methods start 30 % off.  The simulator's curves carry a relative
scatter ``noise`` that changes from one parameter set to the next, as a DEM
packing's does.  For each noise level and method the script prints the
simulations used, the largest parameter error and the worst RMS of q / peak,
writes them as JSON and draws docs/calibration/methods.png.

    python scripts/make_calibration_docs.py --out docs/calibration
"""

import argparse
import json
from pathlib import Path

import numpy as np

from tidem.calibrate.calibration import Method, Parameter, calibrate_curves
from tidem.calibrate.data import Curve
from tidem.calibrate.objective import LoadSteps
from tidem.calibrate.synthetic import ClosedFormBiaxial

TRUTH = {"kn": 5e7, "ks_kn": 0.5, "mu": 0.5}
START = [Parameter("kn", 3.5e7, 1e7, 2e8), Parameter("ks_kn", 0.65, 0.1, 1.0),
         Parameter("mu", 0.35, 0.05, 1.5)]
NOISES = (0.0, 0.005, 0.01, 0.02)


def run(noise: float, kind: str) -> dict:
    clean = ClosedFormBiaxial()
    curves = [Curve(c["sigma3"], np.array(c["eps1"]), np.array(c["q"]), np.array(c["eps_v"]))
              for c in clean(TRUTH)["curves"]]
    steps = LoadSteps(curves, 10, ("q", "eps_v"))
    cal = calibrate_curves(steps, ClosedFormBiaxial(noise=noise), START, Method(type=kind), progress=False)
    errors = {n: float(v / TRUTH[n] - 1.0) for n, v in zip(cal.names, cal.values)}
    return {"noise": noise, "method": kind, "simulations": cal.simulations, "errors": errors,
            "max_error": max(abs(e) for e in errors.values()),
            "rms_over_peak": max(r["rms_q_over_peak"] for r in cal.per_curve),
            "std": dict(zip(cal.names, map(float, cal.std)))}


def plot_tables(path):
    from tidem.calibrate import seed000
    from tidem.io.plots import _figure, _save

    figure, (ax,) = _figure((6.0, 4.2), 110)
    for p in seed000.PRESSURES_KPA:
        ax.plot(range(1, 11), seed000.table_deviators(p), marker="o", label=f"sigma3 = {p:g} kPa")
    ax.set_xlabel("load step k")
    ax.set_ylabel("q [kPa] from Tables 2-4 at Table 5")
    ax.grid(True, alpha=0.3)
    ax.legend()
    _save(figure, path)


def closed_form_report(out: Path):
    """tidem calibrate's report on the built-in case with closed-form curves and simulator;
    its fit.png becomes closed_form_fit.png."""
    import shutil
    import tempfile

    from tidem.calibrate.calibration import resolve_calibrate_case, run_calibration
    from tidem.calibrate.data import write_curves
    from tidem.io.calibrate_schema import load_calibrate_case
    from tidem.io.schema import load_yaml

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        curves = [Curve(c["sigma3"], np.array(c["eps1"]), np.array(c["q"]), np.array(c["eps_v"]))
                  for c in ClosedFormBiaxial()(TRUTH)["curves"]]
        write_curves(tmp / "curves.csv", curves)
        data = load_yaml(resolve_calibrate_case("calibrate_biaxial_2d").read_text())
        data.update(simulator="closed_form", executor={"type": "serial"})
        data["data"]["file"] = str(tmp / "curves.csv")
        run_calibration(load_calibrate_case(data), tmp / "out", progress=False)
        shutil.copyfile(tmp / "out" / "fit.png", out / "closed_form_fit.png")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="docs/calibration")
    a = ap.parse_args()
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    plot_tables(out / "seed000_tables.png")
    closed_form_report(out)
    rows = [run(noise, kind) for noise in NOISES for kind in ("seed000", "improved")]
    for r in rows:
        print(f"noise {100 * r['noise']:.1f} %  {r['method']:8s}  {r['simulations']:3d} simulations  "
              f"max parameter error {100 * r['max_error']:.2f} %  RMS q / peak {100 * r['rms_over_peak']:.2f} %")
    (out / "methods.json").write_text(json.dumps(rows, indent=2) + "\n")

    from tidem.io.plots import _figure, _save

    figure, (left, right) = _figure((10.0, 4.0), 110, ncols=2)
    for kind, marker in (("seed000", "o"), ("improved", "s")):
        sel = [r for r in rows if r["method"] == kind]
        x = [100 * r["noise"] for r in sel]
        left.plot(x, [100 * r["max_error"] for r in sel], marker=marker, label=kind)
        right.plot(x, [r["simulations"] for r in sel], marker=marker, label=kind)
    left.axhline(5.0, color="grey", ls="--", lw=1)
    left.set_xlabel("scatter of the simulated curves [%]")
    left.set_ylabel("largest parameter error [%]")
    right.set_xlabel("scatter of the simulated curves [%]")
    right.set_ylabel("simulations")
    for ax in (left, right):
        ax.grid(True, alpha=0.3)
        ax.legend()
    _save(figure, out / "methods.png")


if __name__ == "__main__":
    main()
