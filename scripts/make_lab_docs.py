"""Make the figures of docs/lab/: run each built-in lab case at a reduced size and
copy its plots and a snapshot into docs/lab/img/.

    python scripts/make_lab_docs.py                  # every lab case, reduced size
    python scripts/make_lab_docs.py triaxial_3d      # one case
    python scripts/make_lab_docs.py --smoke          # the smoke versions (seconds each)
    python scripts/make_lab_docs.py --full           # the cases as shipped (minutes each)

The reduced size is the case's smoke specimen run through the full test (the
strain, the rate, the programme and the material of the shipped case), so the
curves have their real shape on a few hundred particles.  The numbers of each run (the ``results``
of its summary.json, the particle count, steps and seconds) are written to
docs/lab/img/results.json; the pages quote them.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
from pathlib import Path

from tidem.cases import builtin_cases, load_case, run_case

DOCS = Path(__file__).resolve().parent.parent / "docs" / "lab"

# the reduced size: --smoke, then these overrides (the shipped test on the smoke specimen)
REDUCED = {
    "biaxial_2d": ["test.inertial_number=1e-3", "test.max_strain=0.1", "output.history_every=200",
                   "test.sigma3=[100e3,200e3,400e3]"],
    "biaxial_clumps_2d": ["test.inertial_number=5e-4", "test.max_strain=0.1", "test.ramp_steps=500",
                          "output.history_every=200"],
    "triaxial_3d": ["test.inertial_number=1e-3", "test.max_strain=0.1", "output.history_every=200",
                    "test.ramp_steps=500", "test.sigma3=[100e3,200e3]"],
    "triaxial_cube_3d": ["test.inertial_number=1e-3", "test.max_strain=0.1", "output.history_every=200",
                         "test.ramp_steps=500", "test.sigma3=[100e3,300e3]"],
    "oedometer_3d": ["materials[0].kn=1e6",
                     "test.stages=[100e3,250e3,500e3,1000e3,500e3,250e3,500e3,1000e3,2000e3]",
                     "test.es_range=[500e3,1000e3]", "test.settle_I=1e-5", "output.history_every=200"],
    "cyclic_triaxial_3d": ["test.inertial_number=1e-3", "test.reference_max_strain=0.06",
                           "test.cycles=10", "output.history_every=100"],
}


def lab_cases() -> list[str]:
    # the crushing test's figures are made by scripts/make_crushing_docs.py
    return [name for name in builtin_cases()
            if "test" in load_case(name) and load_case(name)["test"]["type"] != "crushing"]


def run_one(name: str, size: str, work: Path) -> dict:
    overrides = REDUCED.get(name, []) if size == "reduced" else []
    out = work / name
    summary = run_case(name, out, smoke=size != "full", overrides=overrides)
    img = DOCS / "img"
    img.mkdir(parents=True, exist_ok=True)
    copied = []
    for plot in summary["plots"]:
        target = img / f"{name}_{plot}"
        shutil.copyfile(out / plot, target)
        copied.append(target.name)
    # the last snapshot of the last run: the sample at the end of its test
    last = summary["runs"][-1]["folder"]
    snaps = sorted((out / last / "snapshots").glob("snap_*.png"))
    if snaps:
        shutil.copyfile(snaps[-1], img / f"{name}_snapshot.png")
        copied.append(f"{name}_snapshot.png")
    return {"size": size, "overrides": overrides, "n_particles": summary["n_particles"],
            "steps": summary["steps"], "wall_seconds": summary["wall_seconds"],
            "results": summary["results"], "envelope": summary["envelope"], "images": copied}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("cases", nargs="*", help="lab cases to run (default: all)")
    group = ap.add_mutually_exclusive_group()
    group.add_argument("--smoke", action="store_true", help="the smoke versions")
    group.add_argument("--full", action="store_true", help="the cases as shipped")
    a = ap.parse_args(argv)
    size = "smoke" if a.smoke else "full" if a.full else "reduced"
    names = a.cases or lab_cases()
    record_path = DOCS / "img" / "results.json"
    record = json.loads(record_path.read_text()) if record_path.is_file() else {}
    with tempfile.TemporaryDirectory() as tmp:
        for name in names:
            print(f"{name} ({size}) ...", flush=True)
            record[name] = run_one(name, size, Path(tmp))
            print(f"  {record[name]['n_particles']} particles, {record[name]['wall_seconds']:.0f} s, "
                  f"images: {', '.join(record[name]['images'])}", flush=True)
            record_path.write_text(json.dumps(record, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
