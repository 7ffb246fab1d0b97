"""The standard engine benchmark, run exactly as the established codes run it.

Problem (the shared benchmark's ``params.py``): monodisperse spheres R = 1 mm,
rho = 2650 kg/m^3, gravity 9.81 m/s^2 along -z, box walls x = 0, Lx, y = 0, Ly,
z = 0 (open top), linear spring-dashpot kn = kt = 1e5 N/m, mu = 0.5, normal
restitution 0.5 for a particle pair, no rolling resistance, no global or local
damping, dt = 1e-6 s.  Start from a settled packing (zero velocities, no history)
or from the 2.2 mm jittered lattice; warm-up steps (untimed), then timed steps.
Prints one JSON object per line.  The 2D variant is the same problem in a vertical
slice: disks R = 1 mm on a floor between two side walls, 20 layers deep.
"""
import gzip
import json
import math
import os
import resource
import sys
import time

import numpy as np

R = 1.0e-3
RHO = 2650.0
G = 9.81
KN = 1.0e5
MU = 0.5
E_REST = 0.5
SPACING = 2.2e-3
JITTER = 0.05e-3
DT = 1.0e-6
NZ = 20
SKIN = 0.4e-3           # LIGGGHTS/LAMMPS `neighbor 0.4e-3 bin` of the peer inputs
SIZES = {10000: (25, 20), 50000: (50, 50), 200000: (100, 100)}
STEPS = {10000: (2000, 10000), 50000: (1000, 4000), 200000: (500, 1000)}


def footprint(n: int) -> tuple:
    if n in SIZES:
        return SIZES[n]
    side = int(round(math.sqrt(n / NZ)))
    return side, int(math.ceil(n / NZ / side))


def lattice(n: int, dim: int = 3, seed: int = 12345):
    """The peers' start lattice: spacing 2.2 mm, +-0.05 mm horizontal jitter,
    lowest centres at z = spacing / 2, ordered bottom up."""
    rng = np.random.default_rng(seed)
    if dim == 3:
        nx, ny = footprint(n)
        i, j, k = np.meshgrid(np.arange(nx), np.arange(ny), np.arange(NZ), indexing="ij")
        pos = np.stack([(i.ravel() + 0.5), (j.ravel() + 0.5), (k.ravel() + 0.5)], 1) * SPACING
        pos[:, :2] += rng.uniform(-JITTER, JITTER, size=(len(pos), 2))
        order = np.lexsort((pos[:, 0], pos[:, 1], pos[:, 2]))
        return pos[order][:n], (nx * SPACING, ny * SPACING)
    # 2D: no shared settled packing exists, so the comparable dense state is a
    # square lattice of touching disks, 20 layers deep, loaded by gravity (Z ~ 4)
    nx = int(math.ceil(n / NZ))
    pitch = 2.0 * R * (1.0 - 1e-6)   # a 2 nm overlap: every lattice neighbour in contact
    i, k = np.meshgrid(np.arange(nx), np.arange(NZ), indexing="ij")
    pos = np.stack([(i.ravel() + 0.5), (k.ravel() + 0.5)], 1) * pitch
    order = np.lexsort((pos[:, 0], pos[:, 1]))
    return pos[order][:n], (nx * pitch,)


def read_packing(path: str):
    """``x y z r`` per line (gzip by suffix); the header gives box_x, box_y."""
    opener = gzip.open if path.endswith(".gz") else open
    header = {}
    with opener(path, "rt") as f:
        for line in f:
            if not line.startswith("#"):
                break
            for tok in line[1:].split():
                if "=" in tok:
                    k, v = tok.split("=", 1)
                    try:
                        header[k] = float(v)
                    except ValueError:
                        header[k] = v
    a = np.loadtxt(path, comments="#")
    return a[:, :-1], a[:, -1], header


def build_world(pos, box, dim, arch=None, precision="f64", track_energy=False):
    from .core import World

    top = max(float(pos[:, -1].max()) * 1.5, 0.06)
    lo = np.zeros(dim)
    hi = np.array(list(box) + [top])
    g = np.zeros(dim)
    g[-1] = -G
    w = World(dim=dim, domain=(lo, hi), gravity=g, dt=DT, skin=SKIN, arch=arch,
              precision=precision, track_energy=track_energy, capacity=len(pos))
    w.add_material("bench", density=RHO, kn=KN, ks=KN, friction=MU, restitution=E_REST)
    w.add_particles(pos, R)
    w.add_box(lo, hi, open_sides=("top",))
    return w


def peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def run_bench(dim=3, n=10000, packing=None, steps=None, arch=None, final=None, start="settled",
              precision="f64") -> dict:
    if packing:
        pos, rad, header = read_packing(packing)
        n = len(pos)
        box = (header.get("box_x", pos[:, 0].max() + R), header.get("box_y", pos[:, 1].max() + R))
        box = box[: dim - 1]
        start = "file"
    else:
        pos, box = lattice(n, dim)
        start = "lattice" if dim == 3 else "square_lattice_2d"
    warm, timed = steps or STEPS.get(n, (1000, 4000))
    t0 = time.perf_counter()
    w = build_world(pos, box, dim, arch=arch, precision=precision)
    w.run(steps=warm)
    import taichi as ti

    ti.sync()
    setup_s = time.perf_counter() - t0
    builds0 = w.N.builds
    t1 = time.perf_counter()
    w.run(steps=timed)
    ti.sync()
    wall = time.perf_counter() - t1
    out = {"dim": dim, "n": int(n), "start": start, "warm_steps": int(warm), "steps": int(timed),
           "wall_s": round(wall, 4), "particle_steps_per_s": float(f"{n * timed / wall:.4g}"),
           "contacts_per_particle": round(w.coordination_number(), 4),
           "neighbor_builds": int(w.N.builds - builds0), "neighbor_slots": int(w.N.slots),
           "peak_rss_mb": round(peak_rss_mb(), 1), "arch": w.arch, "precision": precision,
           "setup_and_warmup_s": round(setup_s, 2),
           "threads": int(os.environ.get("TIDEM_THREADS", os.cpu_count() or 1))}
    if final:
        x, v, r = w.positions, w.velocities, w.radii
        cols = np.column_stack([x, r, v])
        np.savetxt(final, cols, fmt="%.12e",
                   header=("x y z r vx vy vz" if dim == 3 else "x z r vx vz"))
        out["final"] = final
    w.destroy()
    return out


def main(argv=None):
    import argparse

    ap = argparse.ArgumentParser(prog="tidem bench", description=__doc__.split("\n")[0])
    ap.add_argument("--dim", type=int, default=3, choices=(2, 3))
    ap.add_argument("--n", type=int, default=10000)
    ap.add_argument("--packing", help="settled packing file (x y z r, gzip ok)")
    ap.add_argument("--steps", type=int, nargs=2, metavar=("WARM", "TIMED"))
    ap.add_argument("--arch", default=None, choices=("cpu", "gpu", "auto"))
    ap.add_argument("--precision", default="f64", choices=("f64", "f32"))
    ap.add_argument("--final", help="write the final state (x y z r vx vy vz) here")
    a = ap.parse_args(argv)
    res = run_bench(dim=a.dim, n=a.n, packing=a.packing, steps=a.steps, arch=a.arch,
                    final=a.final, precision=a.precision)
    print(json.dumps(res), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
