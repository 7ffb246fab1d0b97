"""Figures and reports of docs/gap.md: the worked example and the real-data runs.

    python scripts/make_gap_docs.py --shared ../shared

1. ``gap_biaxial_2d`` (withheld rolling resistance) -> docs/gap/example/;
2. Karlsruhe fine sand: with ``--shared``, its drained triaxial tests (Wichtmann &
   Triantafyllidis 2016; density group 4, e0 = 0.73-0.76, sigma3 = 50-400 kPa) resampled
   to 81 points up to 10 % axial strain and written to
   tidem/data/gap/karlsruhe_fine_sand_dense.csv; diagnosed with 400 kPa held out
   -> docs/gap/kfs/;
3. Toyoura sand: with ``--shared``, the density-matched pair TMD1 (500 kPa, e0 0.810) and
   TMD4 (100 kPa, e0 0.831) of Verdugo & Ishihara (1996, via the Wang database),
   q = (sr - 1) sigma3, resampled to 81 points up to 20 % axial strain and written to
   tidem/data/gap/toyoura_sand_medium_dense.csv; diagnosed with 500 kPa held out (calibrated
   on 100 kPa alone) -> docs/gap/toyoura/, and the other way round (100 kPa held out)
   -> docs/gap/toyoura_reversed/;
4. seed 000 rockfill: the deviators of ``tidem.calibrate.seed000.table_deviators`` at 400,
   600, 1200 kPa (no --shared needed) with the load steps ASSUMED evenly spaced to 15 %
   axial strain (the paper prints no strains), written to
   tidem/data/gap/seed000_rockfill.csv; diagnosed on q alone with 1200 kPa held out
   -> docs/gap/seed000/.

Without ``--shared`` the shipped CSVs are diagnosed as they are.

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
from tidem.gap import EFFECTS, Effect, register_effect  # noqa: E402
from tidem.gap.case import load_gap_case, resolve_gap_case, run_gap  # noqa: E402
from tidem.gap.withheld import UNCATALOGUED  # noqa: E402

KFS_TESTS = ("TMD16", "TMD17", "TMD18", "TMD19", "TMD20")     # density group 4
KFS_CSV = ROOT / "tidem" / "data" / "gap" / "karlsruhe_fine_sand_dense.csv"
TOYOURA_TESTS = ("TMD1", "TMD4")   # 500 kPa e0 0.810, 100 kPa e0 0.831: the closest void ratios
TOYOURA_CSV = ROOT / "tidem" / "data" / "gap" / "toyoura_sand_medium_dense.csv"
SEED000_CSV = ROOT / "tidem" / "data" / "gap" / "seed000_rockfill.csv"
SEED000_STEP_STRAIN = 0.015        # ASSUMED: load step k at k * 1.5 % axial strain (not in seed 000)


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
        curves.append(_resampled(index[name], eps1, q - q[0], eps_v, max_strain, points))
    return curves


def _resampled(sigma3, eps1, q, eps_v, max_strain, points) -> Curve:
    """A record linearly resampled to ``points`` axial strains from 0 to ``max_strain``."""
    grid = np.linspace(0.0, max_strain, points)
    return Curve(sigma3, grid, np.interp(grid, eps1, q), np.interp(grid, eps1, eps_v))


def read_toyoura(folder: Path, tests=TOYOURA_TESTS, max_strain: float = 0.20, points: int = 81) -> list[Curve]:
    """The Wang-database records of ``tests``: q = (sr - 1) sigma3 and eps_v (compression
    positive) shifted to start at 0, linearly resampled to ``points`` up to ``max_strain``."""
    curves = []
    for name in tests:
        path = folder / f"wang34_Tokyo_{name}.csv"
        sigma3 = next(float(line.split(":", 1)[1]) for line in path.read_text().splitlines()
                      if line.startswith("# sigma3_kPa:")) * 1e3
        table = _read_table(path)
        eps1, q, eps_v = table[:, 0] / 100, (table[:, 1] - 1.0) * sigma3, table[:, 2] / 100
        if eps1[-1] < max_strain:
            raise SystemExit(f"{path}: ends at {100 * eps1[-1]:g} % axial strain, below {100 * max_strain:g} %")
        curves.append(_resampled(sigma3, eps1, q - q[0], eps_v - eps_v[0], max_strain, points))
    return curves


def _read_table(path: Path) -> np.ndarray:
    rows = [line.split(",") for line in path.read_text().splitlines()
            if line and not line.startswith("#") and not line.startswith("eps_a_pct")]
    return np.array(rows, float)


def seed000_curves(step_strain: float = SEED000_STEP_STRAIN) -> list[Curve]:
    """Seed 000's Table 5 deviators at the 10 load steps (``table_deviators``), load step k at
    ``k * step_strain`` axial strain (an assumption), with q = 0 at zero strain; no eps_v."""
    from tidem.calibrate import seed000

    curves = []
    for p in seed000.PRESSURES_KPA:
        q = np.concatenate([[0.0], seed000.table_deviators(p)]) * 1e3
        curves.append(Curve(p * 1e3, step_strain * np.arange(q.size), q))
    return curves


def real_cases() -> list[tuple[str, dict, bool]]:
    """(docs folder, gap case, with pictures) of each real-data run on a shipped CSV; the
    runs without pictures are checks of a main run (report.md only)."""
    import copy

    wide = {"kn": {"initial": 5e7, "lower": 1e6, "upper": 1e9},
            "ks_kn": {"initial": 0.5, "lower": 0.05, "upper": 1.0},
            "mu": {"initial": 0.5, "lower": 0.05, "upper": 1.5}}
    # seed 000's peak angle at 400 kPa (46 deg) is above what the stand-in reaches at
    # mu = 1.5 (40 deg): its mu may go to 3 (51 deg); the run at 1.5 is kept as a check
    rockfill = copy.deepcopy(wide)
    rockfill["mu"]["upper"] = 3.0
    triaxial = {"load_steps": 20, "targets": ["q", "eps_v"], "dim": 3}
    # 10 load steps: the objective is at the 10 published deviators exactly; q only; PFC2D
    steps = {"load_steps": 10, "targets": ["q"], "dim": 2}
    toyoura = {"data": {"file": str(TOYOURA_CSV)}, "parameters": wide, "diagnosis": triaxial}
    seed = {"data": {"file": str(SEED000_CSV)}, "holdout": {"pressures": [1200e3]}, "diagnosis": steps}
    return [
        ("kfs", {"name": "karlsruhe_fine_sand_dense", "data": {"file": str(KFS_CSV)},
                 "holdout": {"pressures": [400e3]}, "parameters": wide, "diagnosis": triaxial}, True),
        ("toyoura", {"name": "toyoura_sand_medium_dense", "holdout": {"pressures": [500e3]}, **toyoura}, True),
        ("toyoura_reversed", {"name": "toyoura_sand_medium_dense_reversed", "holdout": {"pressures": [100e3]},
                              **toyoura}, False),
        ("seed000", {"name": "seed000_rockfill", "parameters": rockfill, **seed}, True),
        ("seed000_mu15", {"name": "seed000_rockfill_mu_upto_1.5", "parameters": wide, **seed}, False),
        ("seed000_stiffness", {"name": "seed000_rockfill_with_pressure_stiffness", "parameters": rockfill,
                               "effects": list(CATALOGUE) + ["pressure_stiffness"], **seed}, False),
    ]


CATALOGUE = ("rolling_resistance", "breakage", "upscaling")
# Not in the catalogue: the closed-form model's pressure-dependent contact stiffness (moduli
# as (sigma3 / 100 kPa)^n, the withheld suite's uncatalogued effect), registered only for
# the seed000_stiffness check: seed 000's own Table 5 has kn rising as sigma3^0.44 (eq. 14).
PRESSURE_STIFFNESS = Effect("pressure_stiffness", UNCATALOGUED[0], 0.0, 0.2, 0.0, 1.0, (1 / 3, 1 / 3),
                            "contact stiffness growing with pressure, moduli as (sigma3 / 100 kPa)^n (check only)")


def toyoura_density_checks(real: Path, folder: Path) -> list[tuple[str, dict, bool]]:
    """The two looser Toyoura pairs (TMD2/TMD5 e0 0.886/0.917, TMD3/TMD6 0.960/0.996), as
    the main pair, from CSVs written to ``folder`` (not shipped): does the ranking hold?"""
    out = []
    for tests in (("TMD2", "TMD5"), ("TMD3", "TMD6")):
        name = "toyoura_" + "_".join(t.lower() for t in tests)
        csv = folder / f"{name}.csv"
        write_curves(csv, read_toyoura(real / "toyoura_verdugo_ishihara_1996", tests))
        case = next(c for f, c, _ in real_cases() if f == "toyoura")
        out.append((name, {**case, "name": name, "data": {"file": str(csv)}}, False))
    return out


def publish(case: dict, folder: Path, pictures: bool = True) -> dict:
    folder.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        s = run_gap(case, tmp, log=print)
        for f in ["report.md"] + (s["pictures"] if pictures else []):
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
        real = a.shared / "data" / "real"
        curves = read_kfs(real / "karlsruhe_fine_sand_kfsdb")
        write_curves(KFS_CSV, curves, comment="Karlsruhe fine sand, drained triaxial compression, density group 4 "
                     "(TMD16-TMD20), resampled; see SOURCE.md")
        write_curves(TOYOURA_CSV, read_toyoura(real / "toyoura_verdugo_ishihara_1996"),
                     comment="Toyoura sand, drained triaxial compression (Verdugo & Ishihara 1996, via the Wang "
                     "database, CC-BY-4.0), TMD1 (500 kPa, e0 0.810) and TMD4 (100 kPa, e0 0.831), digitised, "
                     "resampled; see SOURCE.md")
    write_curves(SEED000_CSV, seed000_curves(),
                 comment="Seed 000 rockfill: deviators its Table 5 parameters predict at the 10 load steps "
                 "(Tables 2-4); the strains are ASSUMED (load step k at k * 1.5 %); see SOURCE.md")
    with tempfile.TemporaryDirectory() as checks:
        runs = real_cases() + (toyoura_density_checks(a.shared / "data" / "real", Path(checks)) if a.shared else [])
        for folder, case, pictures in runs:
            if PRESSURE_STIFFNESS.name in case.get("effects", ()):
                register_effect(PRESSURE_STIFFNESS, replace=True)
            try:
                s = publish(load_gap_case(case), docs / folder, pictures)
            finally:
                EFFECTS.pop(PRESSURE_STIFFNESS.name, None)
            print(f"{folder}: {s['verdict']} {s['effect']} base {s['base']['held_out']['rms']:.4g} "
                  f"(calibration {s['base']['calibration']['rms']:.4g}) noise {s['noise_floor']:.3g} "
                  f"threshold {s['threshold']:.3g}; "
                  + ", ".join(f"{r['effect']} {r['held_out_rms']:.4g} ({r['strength']:.3g})" for r in s["ranking"]))


if __name__ == "__main__":
    main()
