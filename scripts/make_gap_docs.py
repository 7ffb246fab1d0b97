"""Figures and reports of docs/gap.md: the worked example and the Karlsruhe fine sand run.

    python scripts/make_gap_docs.py --shared ../shared

1. ``gap_biaxial_2d`` (withheld rolling resistance) -> docs/gap/example/;
2. with ``--shared``: the drained triaxial tests of Karlsruhe fine sand (Wichtmann &
   Triantafyllidis 2016; density group 4, e0 = 0.73-0.76, sigma3 = 50-400 kPa) resampled
   to 81 points up to 10 % axial strain and written to
   tidem/data/gap/karlsruhe_fine_sand_dense.csv, then diagnosed with 400 kPa held out
   -> docs/gap/kfs/.

    python scripts/make_gap_docs.py --dem DIR [--dem-reports withheld_c,withheld_d]

copies a finished DEM withheld-effect suite (``python scripts/gap_dem_suite.py --out
DIR``: tens of minutes) into docs/gap/dem/: suite.md, suite.json and, per dataset named,
its report.md, gap.json and PNGs; nothing is run.
"""

import argparse
import json
import shutil
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tidem.calibrate.data import Curve, write_curves  # noqa: E402
from tidem.gap.case import load_gap_case, resolve_gap_case, run_gap  # noqa: E402

KFS_TESTS = ("TMD16", "TMD17", "TMD18", "TMD19", "TMD20")     # density group 4
KFS_CSV = ROOT / "tidem" / "data" / "gap" / "karlsruhe_fine_sand_dense.csv"


def read_kfs(folder: Path, max_strain: float = 0.10, points: int = 81) -> list[Curve]:
    index = {}
    for line in (folder / "tests_index.csv").read_text().splitlines():
        if line and not line.startswith(("#", "test_id")):
            cells = line.split(",")
            index[cells[0]] = float(cells[2]) * 1e3
    curves = []
    for name in KFS_TESTS:
        table = np.loadtxt(folder / "TMD" / f"{name}.dat", skiprows=3)
        eps1, eps_v, q = table[:, 0] / 100, table[:, 1] / 100, table[:, 5] * 1e3
        grid = np.linspace(0.0, max_strain, points)
        curves.append(Curve(index[name], grid, np.interp(grid, eps1, q - q[0]), np.interp(grid, eps1, eps_v)))
    return curves


def publish(case: dict, folder: Path) -> dict:
    folder.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        s = run_gap(case, tmp, log=print)
        for f in ["report.md"] + s["pictures"]:
            shutil.copy(Path(tmp) / f, folder / f)
    return s


def copy_dem_suite(suite: Path, folder: Path, reports) -> None:
    """The DEM suite's table and the named datasets' reports, into ``folder`` (replaced)."""
    if folder.is_dir():
        shutil.rmtree(folder)
    folder.mkdir(parents=True)
    for name in ("suite.md", "suite.json"):
        shutil.copy(suite / name, folder / name)
    for stem in reports:
        (folder / stem).mkdir()
        for f in sorted((suite / stem).iterdir()):
            if f.suffix in (".md", ".png"):
                shutil.copy(f, folder / stem / f.name)
            elif f.suffix == ".json":     # the data file named relative to the checkout
                g = json.loads(f.read_text())
                data = Path(g.get("data", ""))
                if data.is_absolute() and data.is_relative_to(ROOT):
                    g["data"] = data.relative_to(ROOT).as_posix()
                (folder / stem / f.name).write_text(json.dumps(g, indent=2) + "\n")
    print(f"{folder}: suite.md, suite.json, " + ", ".join(reports))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--shared", type=Path, help="the shared folder with data/real/")
    ap.add_argument("--dem", type=Path, help="a finished DEM suite's folder (scripts/gap_dem_suite.py --out)")
    ap.add_argument("--dem-reports", default="withheld_c,withheld_d",
                    help="with --dem: the datasets whose reports and pictures are copied")
    a = ap.parse_args(argv)
    docs = ROOT / "docs" / "gap"
    if a.dem:
        return copy_dem_suite(a.dem, docs / "dem", [n for n in a.dem_reports.split(",") if n])
    s = publish(load_gap_case(resolve_gap_case("gap_biaxial_2d")), docs / "example")
    print(f"example: {s['verdict']} {s['effect']}")
    if a.shared:
        curves = read_kfs(a.shared / "data" / "real" / "karlsruhe_fine_sand_kfsdb")
        write_curves(KFS_CSV, curves, comment="Karlsruhe fine sand, drained triaxial compression, density group 4 "
                     "(TMD16-TMD20), resampled; see SOURCE.md")
    case = load_gap_case({"name": "karlsruhe_fine_sand_dense",
                          "data": {"file": str(KFS_CSV)}, "holdout": {"pressures": [400e3]},
                          "parameters": {"kn": {"initial": 5e7, "lower": 1e6, "upper": 1e9},
                                         "ks_kn": {"initial": 0.5, "lower": 0.05, "upper": 1.0},
                                         "mu": {"initial": 0.5, "lower": 0.05, "upper": 1.5}},
                          "diagnosis": {"load_steps": 20, "targets": ["q", "eps_v"], "dim": 3}})
    s = publish(case, docs / "kfs")
    print(f"kfs: {s['verdict']} {s['effect']} base {s['base']['held_out']['rms']:.4g} "
          + ", ".join(f"{r['effect']} {r['held_out_rms']:.4g}" for r in s["ranking"]))


if __name__ == "__main__":
    main()
