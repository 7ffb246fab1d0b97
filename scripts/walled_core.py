"""The inside of the walled sample of the periodic comparison: its porosity and
coordination number away from the walls, and the stress its inner particles
carry while it is sheared, against the walls' stress.

    python scripts/walled_core.py --seed 1                      # 400 disks, I = 1e-3
    python scripts/walled_core.py --seed 1 --inertial-number 2.5e-4

The sample is the walled one of tidem.lab.periodic.compare_with_walls (the same
cloud, preparation and shear; docs/lab/periodic.md "Walls against a periodic
cell").  Core porosity: the fraction of a grid of points inside the region
(``--band`` mean diameters from the walls) that no disk covers; the porosity
from the summed disk areas counts the overlaps twice, so the script prints the
grid value for the whole box beside it.  Inner stress: the particles' stress
sum_c (x_c - x_p) (x) f_c summed over the particles whose centre lies in the
region (a PFC measurement circle), of which only the mobilised friction
(s1 - s3) / (s1 + s3) is used, so the region's volume does not enter.
"""
import argparse
import math
import sys

import numpy as np


def grid_porosity(x, r, lo, hi, points=250):
    """1 - the fraction of points of a grid over [lo, hi] that a disk covers."""
    from scipy.spatial import cKDTree

    axes = [np.linspace(lo[0], hi[0], points),
            np.linspace(lo[1], hi[1], int(points * (hi[1] - lo[1]) / (hi[0] - lo[0])))]
    grid = np.stack(np.meshgrid(*axes), -1).reshape(-1, 2)
    d, i = cKDTree(x).query(grid, k=6)
    return 1.0 - float((d < r[i]).any(axis=1).mean())


def inner_mobilised(world, lo, hi):
    """(s1 - s3) / (s1 + s3) of the particles' stress of those centred in [lo, hi]
    (y the axial axis)."""
    x = world.positions
    c = world.contact_forces(walls=True)
    inside = np.all((x > lo) & (x < hi), axis=1)
    s = np.zeros((2, 2))
    # force by i on j: -force acts on i, +force on j; a wall's on its particle: -wall_force
    for ids, f, point in ((c["i"], -c["force"], c["point"]), (c["j"], c["force"], c["point"]),
                          (c["wall_particle"], -c["wall_force"], c["wall_point"])):
        m = inside[ids]
        s -= np.einsum("ca,cb->ab", f[m], point[m] - x[ids[m]])   # compression positive
    return (s[1, 1] - s[0, 0]) / (s[1, 1] + s[0, 0])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=400, help="disks (default 400)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--inertial-number", type=float, default=1e-3)
    ap.add_argument("--bands", type=float, nargs="+", default=[1, 2, 3, 4],
                    help="distances from the walls, in mean diameters, of the cores measured")
    args = ap.parse_args(argv)

    from tidem.generate import Uniform, expected_count, prep
    from tidem.lab.biaxial import Biaxial
    from tidem.lab.cases import rate_for_inertial_number

    psd = Uniform(0.8e-3, 1.2e-3)
    porosity = 0.2
    width = (args.n / expected_count(psd, 1.0, porosity, dim=2) / 2.0) ** 0.5
    material = {"name": "sand", "density": 2650.0, "kn": 5e7, "ks": 5e7, "friction": 0.5}
    sample = prep.random_box_sample(psd, np.zeros(2), (width, 2.0 * width), porosity,
                                    np.random.default_rng(args.seed), material)
    report = prep.prepare(sample, 100e3, recipe="dense", unbalanced=0.01)
    w = sample.world
    d = 2.0 * w.radii.mean()
    lo, hi = sample.specimen.bounds()
    print(f"box: porosity {report['porosity']:.4f} (grid {grid_porosity(w.positions, w.radii, lo, hi):.4f}) "
          f"CN {report['CN']:.3f}")
    c = w.contact_forces(walls=False)
    counts = np.bincount(np.r_[c["i"], c["j"]], minlength=w.n)
    for band in args.bands:
        a, b = lo + band * d, hi - band * d
        m = np.all((w.positions > a) & (w.positions < b), axis=1)
        print(f"core beyond {band:g} d: porosity {grid_porosity(w.positions, w.radii, a, b):.4f} "
              f"CN {counts[m].mean():.3f} ({m.sum()} disks)")

    class Inner(Biaxial):
        def measure(self):
            row = super().measure()
            lo, hi = self.specimen.bounds()
            for band in args.bands:
                row[f"inner_{band:g}"] = inner_mobilised(self.world, lo + band * d, hi - band * d)
            return row

    rate = rate_for_inertial_number(w, 100e3, args.inertial_number)
    test = Inner(sample, sigma3=100e3, strain_rate=rate, max_strain=0.1, post_peak_strain=0.02,
                 consolidate=False, ramp_steps=500, history_every=250)
    test.run(None)
    rows = [row for row in test.rows if f"inner_{args.bands[0]:g}" in row]   # the shear's
    eps1 = np.array([row["eps1"] for row in rows])
    deg = lambda m: math.degrees(math.asin(m))
    walls = np.array([(row["sigma1"] - row["sigma3"]) / (row["sigma1"] + row["sigma3"]) for row in rows])
    print(f"walls: peak {deg(walls.max()):.2f} deg at eps1 {eps1[walls.argmax()]:.4f} (history rows)")
    for band in args.bands:
        inner = np.array([row[f"inner_{band:g}"] for row in rows])
        print(f"inside beyond {band:g} d: peak {deg(inner.max()):.2f} deg at eps1 {eps1[inner.argmax()]:.4f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
