"""The same disk samples sheared between walls and in a periodic cell, over
several seeds and sizes: the peak friction angle of each, their difference and
its scatter.

    python scripts/periodic_vs_walls.py --out OUT --n 400 --seeds 1-8     # the test's size
    python scripts/periodic_vs_walls.py --out OUT --n 1600 --seeds 1-2    # 4 x the disks
    python scripts/periodic_vs_walls.py --out OUT --plot-only             # the figure again

tests/physics/test_lab_periodic_vs_walls.py runs 400 disks (slow-marked) and says
why the two should agree; this script runs the same set-up (r = 0.8-1.2 mm,
kn = ks = 5e7 N/m per metre, mu = 0.5, dense recipe to porosity 0.2, sigma3 =
100 kPa, I = 2.5e-4, a box twice as high as wide, the cell's shear stress held at
zero; ``--fixed-shear``: the cell keeps its shape) with ``--n`` disks, one
comparison (tidem.lab.periodic.compare_with_walls) per seed.

Each comparison is appended to OUT/runs.jsonl (one line: settings, both tests'
porosity, CN, peak friction angle, strain at the peak, steps, servo deviation,
and their curves); a seed already there with the same settings is not run again,
so a long series can be stopped and resumed.  From all the lines of OUT/runs.jsonl
the script writes OUT/periodic_vs_walls.json (per size: each seed's peak angles
and difference, their mean, standard deviation and the standard error of the
mean) and OUT/periodic_vs_walls.png (the mobilised friction angle against the
axial strain of every seed of the largest size, and the peak angles against the
seed for each size).  docs/lab/img/periodic_vs_walls.png is that figure.
"""
import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

# the settings that make two runs of one seed the same comparison
SETTINGS = ("n", "sigma3", "inertial_number", "fixed_shear", "porosity", "max_strain",
            "post_peak_strain")


def seed_list(text: str) -> list[int]:
    """'1-4,7' -> [1, 2, 3, 4, 7]."""
    out = []
    for part in text.split(","):
        lo, _, hi = part.partition("-")
        out.extend(range(int(lo), int(hi or lo) + 1))
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", required=True, type=Path)
    ap.add_argument("--n", type=int, default=400, help="disks (default 400)")
    ap.add_argument("--seeds", type=seed_list, default=[1], help="e.g. 1-8 or 1,3 (default 1)")
    ap.add_argument("--sigma3", type=float, default=100e3, help="confining stress [Pa]")
    ap.add_argument("--inertial-number", type=float, default=2.5e-4)
    ap.add_argument("--fixed-shear", action="store_true",
                    help="the cell keeps its rectangular shape (no shear-stress servo)")
    ap.add_argument("--porosity", type=float, default=0.2, help="densification target")
    ap.add_argument("--max-strain", type=float, default=0.1)
    ap.add_argument("--post-peak-strain", type=float, default=0.02)
    ap.add_argument("--plot-only", action="store_true", help="no runs: summary and figure only")
    ap.add_argument("--arch", default=None)
    args = ap.parse_args(argv)

    args.out.mkdir(parents=True, exist_ok=True)
    runs_file = args.out / "runs.jsonl"
    settings = {k: getattr(args, k) for k in SETTINGS}
    if not args.plot_only:
        done = {row["seed"] for row in read_runs(runs_file) if _same(row["settings"], settings)}
        for seed in args.seeds:
            if seed in done:
                print(f"seed {seed}: in {runs_file.name} already")
                continue
            row = run_one(seed, settings, args.arch)
            with open(runs_file, "a") as f:
                f.write(json.dumps(row, default=_plain) + "\n")
            print(f"n={args.n} seed {seed}: walls {row['walls']['phi_peak_deg']:.2f}, "
                  f"cell {row['periodic']['phi_peak_deg']:.2f}, difference "
                  f"{row['difference_deg']:+.2f} deg ({row['seconds']:.0f} s)", flush=True)
    rows = [row for row in read_runs(runs_file)
            if _same({k: v for k, v in row["settings"].items() if k != "n"},
                     {k: v for k, v in settings.items() if k != "n"})]
    if not rows:
        print(f"no runs with these settings in {runs_file}")
        return 1
    summary = summarise(rows)
    from tidem.io import atomic_write_text

    atomic_write_text(args.out / "periodic_vs_walls.json",
                      json.dumps(summary, indent=2, default=_plain) + "\n")
    plot(args.out / "periodic_vs_walls.png", rows, summary)
    for n, s in summary["sizes"].items():
        print(f"n={n} ({len(s['seeds'])} seeds): walls {s['walls']['mean']:.2f} +- "
              f"{s['walls']['sd']:.2f}, cell {s['periodic']['mean']:.2f} +- {s['periodic']['sd']:.2f}, "
              f"difference {s['difference']['mean']:+.2f} (sd {s['difference']['sd']:.2f}, "
              f"standard error {s['difference']['se']:.2f}) deg")
    return 0


def run_one(seed: int, settings: dict, arch) -> dict:
    from tidem.generate import Uniform, expected_count
    from tidem.lab.periodic import compare_with_walls

    psd = Uniform(0.8e-3, 1.2e-3)
    n, porosity = settings["n"], settings["porosity"]
    width = (n / expected_count(psd, 1.0, porosity, dim=2) / 2.0) ** 0.5
    material = {"name": "sand", "density": 2650.0, "kn": 5e7, "ks": 5e7, "friction": 0.5}
    start = time.time()
    out = compare_with_walls(psd, (width, 2.0 * width), porosity, seed, material,
                             settings["sigma3"], inertial_number=settings["inertial_number"],
                             max_strain=settings["max_strain"],
                             post_peak_strain=settings["post_peak_strain"],
                             free_shear=not settings["fixed_shear"], arch=arch)
    row = {"seed": seed, "settings": settings, "seconds": time.time() - start,
           "width": width, "height": 2.0 * width,
           "difference_deg": out["difference_deg"],
           "difference_window_deg": out["difference_window_deg"]}
    for tag in ("walls", "periodic"):
        row[tag] = {k: v for k, v in out[tag].items() if k != "curve"}
        row[tag]["curve"] = {k: np.asarray(v).tolist() for k, v in out[tag]["curve"].items()}
    return row


def read_runs(path: Path) -> list[dict]:
    if not path.exists():
        return []
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def _same(a: dict, b: dict) -> bool:
    return all(a.get(k) == v for k, v in b.items())


def _stats(values) -> dict:
    v = np.asarray(values, float)
    sd = float(v.std(ddof=1)) if len(v) > 1 else float("nan")
    return {"mean": float(v.mean()), "sd": sd, "se": sd / np.sqrt(len(v)),
            "min": float(v.min()), "max": float(v.max())}


def summarise(rows: list[dict]) -> dict:
    """Per size: the seeds, each test's peak angle and the difference, with
    mean, sample standard deviation and standard error of the mean."""
    sizes = {}
    for n in sorted({row["settings"]["n"] for row in rows}):
        rs = sorted((row for row in rows if row["settings"]["n"] == n), key=lambda r: r["seed"])
        sizes[n] = {
            "seeds": [r["seed"] for r in rs],
            "n_particles": [r["walls"]["n"] for r in rs],
            "per_seed": [{"seed": r["seed"], "walls_deg": r["walls"]["phi_peak_deg"],
                          "periodic_deg": r["periodic"]["phi_peak_deg"],
                          "difference_deg": r["difference_deg"],
                          "difference_window_deg": r["difference_window_deg"],
                          "walls_eps1_at_peak": r["walls"]["eps1_at_peak"],
                          "periodic_eps1_at_peak": r["periodic"]["eps1_at_peak"],
                          "walls_porosity": r["walls"]["porosity"], "walls_CN": r["walls"]["CN"],
                          "periodic_porosity": r["periodic"]["porosity"],
                          "periodic_CN": r["periodic"]["CN"], "seconds": r["seconds"]}
                         for r in rs],
            "walls": _stats([r["walls"]["phi_peak_deg"] for r in rs]),
            "periodic": _stats([r["periodic"]["phi_peak_deg"] for r in rs]),
            "difference": _stats([r["difference_deg"] for r in rs]),
            "difference_window": _stats([r["difference_window_deg"] for r in rs])}
    settings = {k: v for k, v in rows[0]["settings"].items() if k != "n"}
    return {"settings": settings, "sizes": sizes}


def plot(path: Path, rows: list[dict], summary: dict):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sizes = summary["sizes"]
    largest = max(sizes)
    figure, (left, right) = plt.subplots(1, 2, figsize=(12.0, 4.8), dpi=100)
    for row in rows:           # the largest size bold, the others faint
        bold = row["settings"]["n"] == largest
        for tag, colour in (("walls", "C0"), ("periodic", "C1")):
            c = row[tag]["curve"]
            left.plot(100 * np.asarray(c["eps1"]), c["phi_deg"], color=colour,
                      lw=1.2 if bold else 0.6, alpha=0.9 if bold else 0.3)
    left.plot([], [], color="C0", label="walls")
    left.plot([], [], color="C1", label="periodic cell")
    left.set_xlabel("axial strain eps1 [%]")
    left.set_ylabel("mobilised friction angle [deg]")
    left.set_title(", ".join(f"{n} disks: {len(s['seeds'])} seeds" for n, s in sizes.items())
                   + (f" ({largest} bold)" if len(sizes) > 1 else ""))
    left.legend()
    left.grid(alpha=0.3)
    for k, (n, s) in enumerate(sizes.items()):
        marker = "os^"[k % 3]
        seeds = np.array(s["seeds"], float) + 0.12 * (k - 0.5 * (len(sizes) - 1))
        for tag, colour in (("walls", "C0"), ("periodic", "C1")):
            values = [p[f"{tag}_deg"] for p in s["per_seed"]]
            right.plot(seeds, values, marker, color=colour, markerfacecolor="none" if k else colour)
            m = s[tag]
            if k == 0:         # the smallest size's mean +- its standard error
                right.axhspan(m["mean"] - m["se"], m["mean"] + m["se"], color=colour, alpha=0.12)
        d = s["difference"]
        right.plot([], [], marker, color="grey",
                   label=f"{n} disks: walls - cell {d['mean']:+.2f} +- {d['se']:.2f} deg (mean, s.e.)")
    right.plot([], [], "s", color="C0", label="walls")
    right.plot([], [], "s", color="C1", label="periodic cell")
    right.set_xlabel("seed")
    right.set_ylabel("peak friction angle [deg]")
    right.set_title(f"peak per seed; bands: {min(sizes)}-disk mean +- standard error")
    right.legend(fontsize=8)
    right.grid(alpha=0.3)
    figure.tight_layout()
    figure.savefig(path)
    plt.close(figure)


def _plain(value):
    if isinstance(value, np.ndarray):
        return value.tolist()
    return value.item() if isinstance(value, np.generic) else str(value)


if __name__ == "__main__":
    sys.exit(main())
