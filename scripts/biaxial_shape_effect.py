"""Grain shape in biaxial compression: the built-in case biaxial_clumps_2d (rigid
clumps of two disks, length / width 1.8) and the same case with disks
(``specimen.grains`` unset: the same PSD of equivalent radii, contact law,
placement seed, contraction to the same porosity, pressures and rate), plotted
together for docs/lab/biaxial.md.

    python scripts/biaxial_shape_effect.py                 # reduced size (minutes)
    python scripts/biaxial_shape_effect.py --full          # the case as shipped
    python scripts/biaxial_shape_effect.py --smoke         # its smoke version (1 % strain)
    python scripts/biaxial_shape_effect.py --set "test.sigma3=[100e3]"

The reduced size is the case's smoke specimen (about 150 grains) through the
shipped test (10 % strain at the rate of I = 5e-4), as scripts/make_lab_docs.py
does for the other lab pages.

Writes docs/lab/img/biaxial_shape_q_eps1.png (q and eps_v against eps1),
biaxial_shape_stress_ratio.png (q / p), biaxial_clumps_2d_snapshot.png (the
clumps at the end of the last test) and biaxial_shape_results.json (each run's
results from summary.json, particle and clump counts, steps, seconds).
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
from pathlib import Path

import numpy as np

from tidem.cases import run_case
from make_lab_docs import REDUCED as LAB_DOCS_REDUCED   # scripts/: the lab pages' reduced size
from tidem.io import atomic_write_text, plot_stress_ratio, plot_triaxial, read_history

CASE = "biaxial_clumps_2d"
IMG = Path(__file__).resolve().parent.parent / "docs" / "lab" / "img"
SHAPES = {"clumps 1.8:1": [], "disks": ["specimen.grains=null"]}
REDUCED = LAB_DOCS_REDUCED[CASE]    # the smoke specimen through the shipped test


def shear_curve(folder: Path) -> dict:
    """eps1, q, eps_v and q / p of the shear phase (the history's last phase)."""
    h = read_history(folder / "history.csv")
    on = h["phase"] == h["phase"].max()
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(h["p"][on] > 0, h["q"][on] / h["p"][on], np.nan)
    return {"eps1": h["eps1"][on], "q": h["q"][on], "eps_v": h["eps_v"][on], "ratio": ratio}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    size = ap.add_mutually_exclusive_group()
    size.add_argument("--smoke", action="store_true", help="the smoke version of the case")
    size.add_argument("--full", action="store_true", help="the case as shipped")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="an override for both runs (as tidem run --set)")
    ap.add_argument("--img", type=Path, default=IMG, help="folder of the figures (docs/lab/img)")
    a = ap.parse_args(argv)
    curves, ratios, record = {}, {}, {}
    with tempfile.TemporaryDirectory() as tmp:
        for shape, extra in SHAPES.items():
            out = Path(tmp) / shape.split()[0]
            base = [] if a.smoke or a.full else REDUCED
            s = run_case(CASE, out, smoke=not a.full, overrides=base + extra + a.set)
            record[shape] = {"n_particles": s["n_particles"], "n_clumps": s["n_clumps"],
                             "steps": s["steps"], "wall_seconds": s["wall_seconds"],
                             "results": s["results"], "envelope": s["envelope"]}
            for run in s["runs"]:
                c = shear_curve(out / run["folder"])
                label = f"{shape}, sigma3 = {run['pressure'] / 1e3:g} kPa"
                curves[label] = {k: c[k] for k in ("eps1", "q", "eps_v")}
                ratios[label] = {"eps1": c["eps1"], "ratio": c["ratio"]}
                print(f"{label}: phi_peak {run['summary'].get('phi_peak_deg', float('nan')):.1f} deg")
            if s["n_clumps"]:
                last = s["runs"][-1]["folder"]
                snaps = sorted((out / last / "snapshots").glob("snap_*.png"))
                if snaps:
                    a.img.mkdir(parents=True, exist_ok=True)
                    shutil.copyfile(snaps[-1], a.img / f"{CASE}_snapshot.png")
    a.img.mkdir(parents=True, exist_ok=True)
    plot_triaxial(a.img / "biaxial_shape_q_eps1.png", curves, title="biaxial: clumps and disks")
    plot_stress_ratio(a.img / "biaxial_shape_stress_ratio.png", ratios,
                      title="biaxial: clumps and disks")
    record["size"] = "smoke" if a.smoke else "full" if a.full else "reduced"
    record["overrides"] = ([] if a.smoke or a.full else REDUCED) + a.set
    atomic_write_text(a.img / "biaxial_shape_results.json", json.dumps(record, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
