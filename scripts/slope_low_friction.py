"""Does a carved slope of the FoS test's fill stand at a contact friction whose
bulk angle (the table phi(mu)) lies below the slope's angle?

    python scripts/slope_low_friction.py --out OUT [--angle 20] [--frictions 0 0.027 0.15]
                                        [--steps 48000] [--scale 1]

Builds the fill of tests/physics/test_slope_stability.py's FoS tests (disks of 10-15
mm, kn 1e6, contact friction 0.8, porosity 0.18; ``--scale`` multiplies its width,
height and slope height: a larger slope in grain diameters), carves the slope,
releases and judges it, then, each trial from the released slope, sets the contact
friction (fill and base) to each of ``--frictions`` and judges for ``--steps``
steps or until it fails (the criteria and thresholds of the FoS test; no trial
is called stable before its end), writing OUT/low_friction.json: per friction the
verdict, the steps it ran (to failure), the displaced ratio, the largest
displacement in largest diameters, the mean horizontal and vertical displacement
of the disks that moved more than one (sliding outwards, or settling), and the
table's bulk angle phi(mu).
"""
import argparse
import json
import math
import time
from importlib.resources import files
from pathlib import Path

import numpy as np

from tidem.generate import psd_from_spec
from tidem.io import atomic_write_text
from tidem.stability import criteria as C
from tidem.stability.bulk import PhiTable
from tidem.stability.slope import FillSpec, build_fill, judge, slope_profile

PSD = {"type": "uniform", "rmin": 0.010, "rmax": 0.015}
MATERIAL = {"name": "rock", "density": 2650.0, "kn": 1e6, "friction": 0.8, "damping_ratio": 0.3}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", required=True, type=Path)
    ap.add_argument("--angle", type=float, default=20.0)
    ap.add_argument("--frictions", type=float, nargs="+", default=[0.0, 0.027, 0.15])
    ap.add_argument("--steps", type=int, default=48_000)
    ap.add_argument("--scale", type=float, default=1.0)
    ap.add_argument("--local-damping", type=float, default=0.7)
    ap.add_argument("--arch", default="cpu")
    a = ap.parse_args()
    a.out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    width, height, h = 1.0 * a.scale, 0.3 * a.scale, 0.25 * a.scale
    spec = FillSpec(width=width, height=height, psd=psd_from_spec(PSD), material=dict(MATERIAL),
                    porosity=0.18, settle_steps=3000, relax_steps=100, arch=a.arch,
                    runout=0.3 * a.scale, local_damping=a.local_damping)
    fill = build_fill(spec, log=print)
    th = C.Thresholds(window_steps=3000)
    table = PhiTable.read(files("tidem") / "data" / "stability" / "phi_of_mu_disks.json")
    w = fill.world
    fill.carve(slope_profile(h, a.angle, crest_x=width - h / math.tan(math.radians(a.angle))),
               settle_steps=1000)
    res = judge(fill, th, max_steps=30000, check_every=500, release=fill.release())
    print(f"released: {res.verdict} after {res.steps} steps")
    released = fill.save()
    dmax = 2 * float(w.radii[fill.active_fill()].max())
    rows = []
    for mu in a.frictions:
        fill.restore(released)
        for name in ("rock", "base"):
            w.set_material(name, friction=mu)
        fill.x_ref = w.positions.copy()
        # the whole trial unless it fails (no early "stable": a slow failure starts late)
        r = judge(fill, th, max_steps=a.steps, check_every=500, min_steps=a.steps)
        ids = fill.active_fill()
        du = w.positions[ids] - fill.x_ref[ids]
        moved = np.linalg.norm(du, axis=1)
        far = moved > dmax
        row = {"friction": mu, "verdict": r.verdict, "displaced_ratio": r.displaced_ratio,
               "largest_displacement_d": float(moved.max() / dmax),
               # how the disks moved more than a diameter went: outwards (x) or down (y)
               "moved_over_d": int(far.sum()),
               "moved_mean_dx_d": float(du[far, 0].mean() / dmax) if far.any() else 0.0,
               "moved_mean_dy_d": float(du[far, 1].mean() / dmax) if far.any() else 0.0,
               "mean_dy_all_d": float(du[:, 1].mean() / dmax),
               "momentum_ratio": r.last.get("momentum_ratio"),
               "phi_table_deg": float(table.phi_deg(mu)), "steps": r.steps,
               "time_s": r.steps * w.dt}
        print(json.dumps(row))
        rows.append(row)
    out = {"angle": a.angle, "scale": a.scale, "slope_height": h,
           "slope_height_in_d": h / (2 * 0.0125), "released": res.verdict,
           "n_particles": int(len(fill.active_fill())), "porosity": fill.report["porosity_settled"],
           "local_damping": a.local_damping, "trials": rows,
           "wall_s": round(time.perf_counter() - t0, 1)}
    atomic_write_text(a.out / "low_friction.json", json.dumps(out, indent=2) + "\n")
    w.destroy()


if __name__ == "__main__":
    main()
