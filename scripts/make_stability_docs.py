"""Make the figures of docs/slope.md and docs/seismic.md: run the slope and dyke
cases at their smoke size and copy the pictures into docs/img/stability/.

    python scripts/make_stability_docs.py            # both pages
    python scripts/make_stability_docs.py slope      # one
    python scripts/make_stability_docs.py fos        # the factor of safety of docs/slope.md
    python scripts/make_stability_docs.py dyke --from DIR  # a finished full-size run of
                                                    # scripts/dyke_full.py (kept as dyke_full)

The slope page shows three smoke slopes (20 and 62 deg of the case's material, 66
deg of a weak one) and the bulk strength-reduction FoS of two slopes (``fos``: 15 and
20 deg, against tan(phi)/tan(beta)); the seismic page the dyke's three frequencies.  The numbers
of each run (verdict, criteria, peaks) are written to docs/img/stability/results.json;
the pages quote them.
"""

from __future__ import annotations

import argparse
import json
import shutil
import tempfile
from pathlib import Path

from tidem.cases import run_case
from tidem.seismic.cases import frequency_plots

DOCS = Path(__file__).resolve().parent.parent / "docs" / "img" / "stability"

SLOPES = {
    "slope_20deg": ["slope.angle=20", "slope.height=0.25"],
    "slope_62deg": [],
    "slope_66deg_weak": ["slope.angle=66", "contact=linear", "material.contact=linear",
                         "material.rolling_friction=0.0", "material.friction=0.3"],
}
# the factor of safety: the fill of tests/physics/test_slope_stability.py (disks of
# 10-15 mm, contact friction 0.8, 1.0 m x 0.3 m) whose table phi(mu) is shipped
# (tidem/data/stability/phi_of_mu_disks.json, scripts/measure_phi_table.py); a 0.25 m
# slope at 15 and 20 deg, the bulk strength reduction
FOS_FILL = ["contact=linear", "material.contact=linear", "material.rolling_friction=0.0",
            "material.friction=0.8", "material.kn=1.0e6", "material.damping_ratio=0.3",
            "fill.width=1.0", "fill.height=0.3", "fill.psd.rmin=0.010", "fill.psd.rmax=0.015",
            "fill.runout=0.3", "fill.settle_steps=3000", "slope.height=0.25",
            "criteria.window_steps=3000", "judge.max_steps=30000",
            "strength_reduction.enabled=true", "strength_reduction.mode=bulk",
            "strength_reduction.phi_table=phi_of_mu_disks", "strength_reduction.step=0.1",
            "strength_reduction.refine=1", "strength_reduction.trial_steps=16000",
            "strength_reduction.restart=true"]
FOS_ANGLES = (15.0, 20.0)
SLOPE_PICTURES = ("fill_unbalanced.png", "momentum_ratio.png", "displacement.png")
DYKE_PICTURES = ("max_acceleration.png", "max_displacement.png", "acceleration_profile.png",
                 "static_fill_unbalanced.png")


def _keep(summary: dict) -> dict:
    keys = ("verdict", "checks", "steps", "criteria", "momentum_variation", "displaced_ratio",
            "n_particles", "wall_seconds", "strength_reduction", "yield_acceleration", "fill",
            "monitors", "timings")
    out = {k: summary.get(k) for k in keys}
    if "runs" in summary:
        out["runs"] = [{k: r[k] for k in ("frequency", "peaks", "base_check", "newmark_permanent",
                                          "steps", "wall_seconds", "amplification_crest",
                                          "profile", "max_permanent_displacement")}
                       for r in summary["runs"]]
    return out


def slope(tmp: Path, results: dict):
    for name, sets in SLOPES.items():
        out = tmp / name
        s = run_case("slope_2d", out, smoke=True, overrides=sets)
        results[name] = _keep(s)
        for p in SLOPE_PICTURES:
            if (out / p).is_file():
                shutil.copy(out / p, DOCS / f"{name}_{p}")


def fos(tmp: Path, results: dict):
    """The bulk strength-reduction FoS of two slopes against tan(phi) / tan(beta)."""
    import math

    from tidem.stability.cases import table_path

    table = json.loads(table_path("phi_of_mu_disks").read_text())
    results["phi_of_mu_disks"] = {
        "rows": [{k: r[k] for k in ("friction", "phi_peak_deg", "phi_critical_deg", "porosity")}
                 for r in table["rows"]],
        **{k: table["conditions"][k] for k in ("porosity_inner", "porosity_prepared", "sigma3")}}
    for beta in FOS_ANGLES:
        name = f"fos_{beta:g}deg"
        s = run_case("slope_2d", tmp / name, smoke=True,
                     overrides=FOS_FILL + [f"slope.angle={beta:g}"])
        sr = s["strength_reduction"] or {}
        row = {"verdict": s["verdict"], "n_particles": s["n_particles"],
               "wall_seconds": s["wall_seconds"], "strength_reduction": sr}
        if sr.get("fos") is not None:
            phi = sr["bulk"]["phi_deg"]
            row["infinite_slope_fos"] = math.tan(math.radians(phi)) / math.tan(math.radians(beta))
            row["error"] = sr["fos"] / row["infinite_slope_fos"] - 1.0
        results[name] = row


def dyke(tmp: Path, results: dict, source: Path | None = None):
    """The smoke run, or (``source``) a finished full-size run of
    scripts/dyke_full.py, kept as ``dyke_full`` beside the smoke's ``dyke``."""
    out = source or tmp / "dyke"
    key = "dyke" if source is None else "dyke_full"
    if source is None:
        run_case("dyke_shaking_2d", out, smoke=True)
    s = json.loads((out / "summary.json").read_text())
    results[key] = _keep(s)
    frequency_plots(out, s["runs"], s["case"])   # the figures by this version's plotting
    for p in DYKE_PICTURES + ("static_displacement.png",):
        if (out / p).is_file():
            shutil.copy(out / p, DOCS / f"{key}_{p}")
    for r in s["runs"]:
        src = out / r["label"] / "displacement.png"
        if src.is_file():
            shutil.copy(src, DOCS / f"{key}_{r['label']}_displacement.png")
    if (out / "wall_times.json").is_file():
        shutil.copy(out / "wall_times.json", DOCS / f"{key}_wall_times.json")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("pages", nargs="*", default=["slope", "dyke"], choices=("slope", "fos", "dyke"))
    ap.add_argument("--from", dest="source", type=Path, help="a finished dyke run to copy from")
    a = ap.parse_args()
    DOCS.mkdir(parents=True, exist_ok=True)
    path = DOCS / "results.json"
    results = json.loads(path.read_text()) if path.is_file() else {}
    with tempfile.TemporaryDirectory() as tmp:
        if "slope" in a.pages:
            slope(Path(tmp), results)
        if "fos" in a.pages:
            fos(Path(tmp), results)
        if "dyke" in a.pages:
            dyke(Path(tmp), results, a.source)
    path.write_text(json.dumps(results, indent=2) + "\n")
    print(json.dumps(results, indent=2)[:4000])


if __name__ == "__main__":
    main()
