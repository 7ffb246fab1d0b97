"""Make the figures of docs/breakage/clusters.md and frm.md from the built-in cases
and copy them into docs/breakage/img/:

* ``marsal`` (default): crushing_cluster_2d calibrated on Marsal's law at both ends of
  his range (lambda = 1.3 and 1.7); numbers in img/results.json;
* ``weibull``: crushing_frm_3d (survival curves, Weibull fits, size effect): img/weibull_*;
* ``biaxial``: biaxial_clusters_2d (crushable clusters in a biaxial test: curves, B_g
  against axial strain, the fragments' grading, snapshots by broken state):
  img/biaxial_clusters_*.

    python scripts/make_crushing_docs.py                    # the case as shipped
    python scripts/make_crushing_docs.py --smoke            # the smoke versions
    python scripts/make_crushing_docs.py weibull biaxial    # the other cases

The page quotes the numbers of each *_results.json.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
from pathlib import Path

import numpy as np

from tidem import io as tio
from tidem.cases import run_case

DOCS = Path(__file__).resolve().parent.parent / "docs" / "breakage"
CASE = "crushing_cluster_2d"
# label -> overrides: Marsal's range, P(5 cm) = 10 kN at both ends
RUNS = {"lambda_1.3": [], "lambda_1.7": ["test.marsal.exponent=1.7", "test.marsal.eta=1.6e6"]}
FIGURES = ("marsal.png", "force_displacement.png", "fragments.png")


def marsal(img: Path, smoke: bool, tmp: Path):
    record = {}
    for label, overrides in RUNS.items():
        print(f"{CASE} {label} ...", flush=True)
        out = tmp / label
        s = run_case(CASE, out, smoke=smoke, overrides=overrides)
        for name in FIGURES:
            if (out / name).is_file():
                shutil.copyfile(out / name, img / f"{label}_{name}")
        shutil.copyfile(out / "calibrated_material.yaml", img / f"{label}_material.yaml")
        record[label] = {"overrides": overrides, "smoke": smoke, "marsal": s["marsal"],
                         "fit": s["fit"], "bond": s["bond"], "results": s["results"],
                         "n_particles": s["n_particles"], "steps": s["steps"],
                         "rounds": s["rounds"], "wall_seconds": s["wall_seconds"]}
        print(f"  fit P = {s['fit']['eta']:.4g} d^{s['fit']['exponent']:.3f}, "
              f"{s['wall_seconds']:.0f} s", flush=True)
    (img / "results.json").write_text(json.dumps(record, indent=2) + "\n")


def weibull(img: Path, smoke: bool, tmp: Path, overrides=()):
    name = "crushing_frm_3d"
    print(f"{name} ...", flush=True)
    out = tmp / name
    s = run_case(name, out, smoke=smoke, overrides=overrides)
    for fig in ("survival.png", "force_displacement.png"):
        shutil.copyfile(out / fig, img / f"weibull_{fig}")
    record = {"case": name, "smoke": smoke, "overrides": list(overrides), "results": s["results"],
              "size_exponent": s["size_exponent"], "weibull_input": s["weibull_input"],
              "load_step": s["load_step"], "n_particles": s["n_particles"], "steps": s["steps"],
              "wall_seconds": s["wall_seconds"]}
    (img / "weibull_results.json").write_text(json.dumps(record, indent=2) + "\n")
    for r in s["results"]:
        print(f"  {r['run']}: m = {r['m']:.3f}, sigma0 = {r['sigma0']:.4g}", flush=True)
    print(f"  size exponent {s['size_exponent']:.3f}, {s['wall_seconds']:.0f} s", flush=True)


def biaxial(img: Path, smoke: bool, tmp: Path, overrides=()):
    name = "biaxial_clusters_2d"
    print(f"{name} ...", flush=True)
    out = tmp / name
    s = run_case(name, out, smoke=smoke, overrides=overrides)
    shutil.copyfile(out / "q_eps1.png", img / "biaxial_clusters_q_eps1.png")
    curves, grading = {}, {}
    for run in s["runs"]:
        h = tio.read_history(out / run["folder"] / "history.csv")
        on = h["phase"] == h["phase"].max()          # the shear
        label = f"sigma3 = {run['pressure'] / 1e3:g} kPa"
        curves[label] = (h["eps1"][on], h["B_g"][on])
        psd = run["summary"]["breakage"]["psd"]
        grading[label] = psd
        snap = sorted((out / run["folder"] / "snapshots").glob("snap_*_shear.png"))[-1]
        shutil.copyfile(snap, img / f"biaxial_clusters_{run['folder']}.png")
    # every run's B_g on one axial-strain grid (the runs sample it at their own steps)
    grid = np.linspace(0.0, min(float(x.max()) for x, _ in curves.values()), 200)
    tio.plot_xy(img / "biaxial_clusters_bg.png", 100 * grid,
                {k: np.interp(grid, x, y) for k, (x, y) in curves.items()},
                xlabel="axial strain eps1 [%]", ylabel="B_g (mass fraction of broken clusters)",
                title=f"{name}: clusters broken through the shear")
    first = next(iter(grading.values()))
    tio.plot_xy(img / "biaxial_clusters_psd.png", 1e3 * np.asarray(first["sieves"]),
                {"intact (the start of the test)": first["before"],
                 **{f"after, {k}": v["after"] for k, v in grading.items()}},
                xlabel="fragment size [mm]", ylabel="mass fraction passing", logx=True,
                title=f"{name}: grading of the fragments")
    record = {"case": name, "smoke": smoke, "overrides": list(overrides), "results": s["results"],
              "breakage": {r["label"]: {k: v for k, v in r["summary"]["breakage"].items() if k != "psd"}
                           for r in s["runs"]},
              "n_particles": s["n_particles"], "steps": s["steps"], "wall_seconds": s["wall_seconds"]}
    (img / "biaxial_clusters_results.json").write_text(json.dumps(record, indent=2) + "\n")
    for r in s["results"]:
        print(f"  {r['run']}: B_g {r['B_g']:.3f}, phi_peak {r['phi_peak_deg']:.1f} deg", flush=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("what", nargs="*", choices=("marsal", "weibull", "biaxial"), default=["marsal"],
                    help="which case's figures (default: marsal)")
    ap.add_argument("--smoke", action="store_true", help="the smoke versions")
    ap.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                    help="case overrides of the weibull and biaxial runs, as for tidem run")
    a = ap.parse_args(argv)
    img = DOCS / "img"
    img.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        for what in a.what or ["marsal"]:
            if what == "marsal":
                marsal(img, a.smoke, Path(tmp))
            else:
                {"weibull": weibull, "biaxial": biaxial}[what](img, a.smoke, Path(tmp), a.overrides)
    return 0


if __name__ == "__main__":
    sys.exit(main())
