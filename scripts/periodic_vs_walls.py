"""The same disk sample sheared between walls and in a periodic cell, at a size
where the walls' boundary layer matters less than in the test.

    python scripts/periodic_vs_walls.py --out OUT                  # 1600 disks
    python scripts/periodic_vs_walls.py --out OUT --n 400          # the size of the test

tests/physics/test_lab_periodic_vs_walls.py runs 400 disks (slow-marked) and says
why the two should agree; this script runs the same set-up (r = 0.8-1.2 mm,
kn = ks = 5e7 N/m per metre, mu = 0.5, dense recipe to porosity 0.2, sigma3 =
100 kPa, I = 2.5e-4, a box twice as high as wide, the cell's shear stress held at
zero; ``--fixed-shear``: the cell keeps its shape) with ``--n`` disks, and writes
OUT/periodic_vs_walls.json (porosity, CN, peak friction angle, strain at the
peak, steps, servo deviation of each) and OUT/periodic_vs_walls.png (the
mobilised friction angle against the axial strain, the peaks marked).
"""
import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", required=True, type=Path)
    ap.add_argument("--n", type=int, default=1600, help="disks (default 1600)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--sigma3", type=float, default=100e3, help="confining stress [Pa]")
    ap.add_argument("--inertial-number", type=float, default=2.5e-4)
    ap.add_argument("--fixed-shear", action="store_true",
                    help="the cell keeps its rectangular shape (no shear-stress servo)")
    ap.add_argument("--porosity", type=float, default=0.2, help="densification target")
    ap.add_argument("--max-strain", type=float, default=0.1)
    ap.add_argument("--post-peak-strain", type=float, default=0.02)
    ap.add_argument("--arch", default=None)
    args = ap.parse_args(argv)

    from tidem.generate import Uniform, expected_count
    from tidem.io import atomic_write_text, plot_stress_ratio
    from tidem.lab.periodic import compare_with_walls

    psd = Uniform(0.8e-3, 1.2e-3)
    width = (args.n / expected_count(psd, 1.0, args.porosity, dim=2) / 2.0) ** 0.5
    material = {"name": "sand", "density": 2650.0, "kn": 5e7, "ks": 5e7, "friction": 0.5}
    start = time.time()
    out = compare_with_walls(psd, (width, 2.0 * width), args.porosity, args.seed, material,
                             args.sigma3, inertial_number=args.inertial_number,
                             max_strain=args.max_strain, post_peak_strain=args.post_peak_strain,
                             free_shear=not args.fixed_shear, arch=args.arch)
    seconds = time.time() - start
    args.out.mkdir(parents=True, exist_ok=True)
    curves = {f"{tag} ({out[tag]['n']} disks)": {"eps1": out[tag]["curve"]["eps1"],
                                                  "ratio": out[tag]["curve"]["phi_deg"]}
              for tag in ("walls", "periodic")}
    plot_stress_ratio(args.out / "periodic_vs_walls.png", curves,
                      ylabel="mobilised friction angle [deg]",
                      title=f"walls - periodic: {out['difference_deg']:+.2f} deg at peak")
    summary = {tag: {k: v for k, v in out[tag].items() if k != "curve"} for tag in ("walls", "periodic")}
    summary.update(difference_deg=out["difference_deg"], seconds=seconds,
                   width=width, height=2.0 * width, **{k: v for k, v in vars(args).items() if k != "out"})
    atomic_write_text(args.out / "periodic_vs_walls.json",
                      json.dumps(summary, indent=2, default=_plain) + "\n")
    for tag in ("walls", "periodic"):
        r = out[tag]
        print(f"{tag:9s} n={r['n']} porosity={r['porosity']:.4f} CN={r['CN']:.3f} "
              f"phi_peak={r['phi_peak_deg']:.2f} deg at eps1={r['eps1_at_peak']:.4f}")
    print(f"difference {out['difference_deg']:+.2f} deg ({seconds:.0f} s)")
    return 0


def _plain(value):
    return value.item() if isinstance(value, np.generic) else str(value)


if __name__ == "__main__":
    sys.exit(main())
