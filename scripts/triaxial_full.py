"""The full-size triaxial specimen of seed 003 at the paper's confining pressures.

    python scripts/triaxial_full.py --out OUT                      # the whole series (long)
    python scripts/triaxial_full.py --out OUT --time-steps 400     # starts it; times the shear

Seed 003 §2.3 and Table 1: a 300 mm x 600 mm cylinder of 12,596 spheres (fractal
grading eq. 7, D = 2.6, d = 8-60 mm, porosity 0.3), generated in a cuboid of the
same height and volume and contracted into the cylinder, lateral wall stiffness
5 % of the particles' (a flexible membrane), pre-compressed to 100 kPa, then
consolidated to sigma3 = 0.5, 1.0, 1.5, 2.0 MPa (Table 2) within 0.5 %, sheared by
both plates at 0.05 m/s each.  Rolling-resistance linear contacts: kn = pi R^2 E*
/ (R1 + R2) (eq. 1), k* = kn / ks = 1, mu = 0.352, mu_r = 0.9 (eq. 2; zero while the
specimen is prepared, as in the paper), density 2220 kg/m3.  Table 1 prints
E* = 3.85 MPa, which would give overlaps of a third of a 28 mm grain at 1 MPa;
read as 3.85 GPa (overlaps ~3e-4 d at 1 MPa), the default here.  Not in this run:
particle breakage (eq. 3-6).

Cost, measured with --time-steps 400 (the shear phase with its servo, checks and
history rows) on 2 CPU cores shared with other work (load average about 14), for
13,681 spheres (the paper keeps 12,596 after removing those outside the cylinder;
here the cuboid-to-cylinder map keeps every one), at 0.167 /s:

* with mu_r = 0.9 (the default): dt = 2.2e-8 s, 2.8 million steps per 1 % axial
  strain, 0.043 s per step: about 33 h per 1 % strain;
* linear law (--rolling-friction 0): dt = 1.6e-7 s, 370,000 steps per 1 %,
  0.032 s per step: about 3.3 h per 1 % strain.

The time step is the engine's critical step, which is conservative for this wide
grading: it takes the smallest sphere against the stiffest contact of its material
(a 60 mm sphere on a wall, kn = pi r E*), and with rolling resistance against the
rolling spring ks r^2 of that 60 mm sphere (a factor 7.5 in dt).  Steps scale as
sqrt(E*): E* = 385 MPa takes a third of the figures above.  Preparation comes on
top: after contraction to porosity 0.3 (2-3 min here) the walls carry about 130
times 0.5 MPa, and consolidation first has to relax that.

Writes OUT/prep.json, OUT/sigma3_<kPa>/ (history.csv, summary.json, plots) per
pressure, and OUT/triaxial.png, OUT/mohr.png, OUT/summary.json for the series.
"""
import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

SEED003 = {"radius": 0.15, "height": 0.60, "porosity": 0.30, "dmin": 0.008, "dmax": 0.060, "D": 2.6,
           "density": 2220.0, "friction": 0.352, "stiffness_ratio": 1.0, "membrane": 0.05,
           "plate_velocity": 0.05, "precompression": 100e3, "sigma3": (0.5e6, 1.0e6, 1.5e6, 2.0e6)}


def build_sample(args):
    from tidem.generate import Fractal, expected_count, prep
    from tidem.lab import use_membrane

    p = SEED003
    psd = Fractal(p["dmin"], p["dmax"], p["D"])
    volume = math.pi * p["radius"] ** 2 * p["height"]
    print(f"expected particles: {expected_count(psd, volume, p['porosity']):.0f}", flush=True)
    material = {"name": "rockfill", "density": p["density"], "stiffness": "modulus",
                "modulus": args.modulus, "stiffness_ratio": p["stiffness_ratio"],
                "friction": p["friction"]}
    rolling = args.rolling_friction > 0
    if rolling:
        material["rolling_friction"] = 0.0       # off while preparing (seed 003 §2.3)
    t0 = time.time()
    sample = prep.random_cylinder_sample(psd, (0.0, 0.0, 0.0), p["radius"], p["height"],
                                         p["porosity"], np.random.default_rng(args.seed), material,
                                         method="contraction",
                                         contact="rolling" if rolling else "linear")
    use_membrane(sample, args.membrane)      # before the first run: compiled once
    print(f"placed {sample.world.n} particles in {time.time() - t0:.0f} s", flush=True)
    return sample


def rolling_on(sample, args):
    """Seed 003's rolling resistance for shearing (no recompile: a table change)."""
    if args.rolling_friction > 0:
        sample.world.set_material(sample.material, rolling_friction=args.rolling_friction)


def strain_rate(args) -> float:
    """Both plates at the plate velocity: d eps1 / dt = 2 v / H0."""
    return 2.0 * args.plate_velocity / SEED003["height"]


def time_shear(sample, args):
    """Contract to the porosity, servo the walls briefly towards the first
    confining pressure, then time ``--time-steps`` steps of shearing."""
    from tidem.generate import prep
    from tidem.lab import ProtocolError, Triaxial

    w = sample.world
    t0 = time.time()
    reached = prep.densify(sample, SEED003["porosity"], method="contraction")
    print(f"contracted to porosity {reached:.4f} in {time.time() - t0:.0f} s", flush=True)
    try:
        prep.consolidate(sample, args.sigma3[0], max_steps=args.time_steps)
    except ProtocolError as err:
        print(f"(consolidation not finished, as expected in a timing run: {err})", flush=True)
    rolling_on(sample, args)
    rate = strain_rate(args)
    w.run(steps=1)                           # the time step of the shearing law
    dt = w.dt
    strain = args.time_steps * dt * rate
    test = Triaxial(sample, sigma3=args.sigma3[0], strain_rate=rate, max_strain=strain,
                    consolidate=False, history_every=100, check_every=50, plot=False)
    t0, n0 = time.time(), w.step_count
    test.run(Path(args.out) / "timing")
    seconds = time.time() - t0
    steps = w.step_count - n0
    per_step = seconds / max(steps, 1)
    steps_per_percent = 0.01 / (rate * dt)
    info = {"particles": w.n, "dt": dt, "strain_rate": rate, "steps_timed": steps,
            "seconds_per_step": per_step, "steps_per_percent_strain": steps_per_percent,
            "hours_per_percent_strain": per_step * steps_per_percent / 3600.0}
    print(json.dumps(info, indent=2), flush=True)
    return info


def run_series(sample, args):
    from tidem import io as tio
    from tidem.generate import prep
    from tidem.lab import Triaxial, failure_envelope

    out = Path(args.out)
    # seed 003 §2.3 step (i): pre-compress to 100 kPa; rolling resistance (here: none) off
    report = prep.prepare(sample, SEED003["precompression"], porosity=SEED003["porosity"],
                          method="contraction", recipe="loose")
    tio.atomic_write_text(out / "prep.json", json.dumps(report, indent=2, default=float) + "\n")
    print(f"prepared: {json.dumps(report, default=float)}", flush=True)
    rolling_on(sample, args)
    saved = sample.save()
    tests, curves = [], {}
    for sigma3 in args.sigma3:
        sample.restore(saved)
        # step (ii): consolidation to sigma3 (the test's first phase), then shearing
        test = Triaxial(sample, sigma3=sigma3, strain_rate=strain_rate(args),
                        max_strain=args.max_strain, membrane_stiffness=args.membrane,
                        history_every=args.history_every, snapshot_every=args.snapshot_every)
        t0 = time.time()
        h = test.run(out / f"sigma3_{sigma3 / 1e3:.0f}kPa")
        s = test.summary()
        print(f"sigma3 = {sigma3 / 1e3:.0f} kPa: q_peak = {s['q_peak'] / 1e3:.1f} kPa, "
              f"phi = {s['phi_peak_deg']:.1f} deg, {time.time() - t0:.0f} s", flush=True)
        shear = np.isin(h["phase"], sorted(test._shearing_phases()))
        curves[f"sigma3 = {sigma3 / 1e6:.1f} MPa"] = {k: h[k][shear] for k in ("eps1", "q", "eps_v")}
        tests.append(test)
    tio.plot_triaxial(out / "triaxial.png", curves, title="seed 003 specimen")
    series = {"tests": [t.summary() for t in tests],
              "envelope": failure_envelope(tests, out / "mohr.png", cohesion=len(tests) > 1)}
    tio.atomic_write_text(out / "summary.json", json.dumps(series, indent=2, default=float) + "\n")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", required=True, help="output folder")
    ap.add_argument("--sigma3", type=float, nargs="+", default=[s / 1e6 for s in SEED003["sigma3"]],
                    help="confining pressures [MPa] (seed 003 Table 2)")
    ap.add_argument("--modulus", type=float, default=3.85e9, help="effective modulus E* [Pa]")
    ap.add_argument("--rolling-friction", type=float, default=0.9,
                    help="mu_r while shearing (seed 003 Table 1); 0: the linear law")
    ap.add_argument("--membrane", type=float, default=SEED003["membrane"],
                    help="lateral wall stiffness / the platens' (seed 003: 0.05)")
    ap.add_argument("--plate-velocity", type=float, default=SEED003["plate_velocity"],
                    help="speed of each plate [m/s] (seed 003 Table 1)")
    ap.add_argument("--max-strain", type=float, default=0.15, help="axial strain at the end")
    ap.add_argument("--history-every", type=int, default=2000)
    ap.add_argument("--snapshot-every", type=int, default=None)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--time-steps", type=int, default=None,
                    help="only start: contract, then time this many shear steps and exit")
    args = ap.parse_args(argv)
    args.sigma3 = [s * 1e6 for s in args.sigma3]
    Path(args.out).mkdir(parents=True, exist_ok=True)
    sample = build_sample(args)
    if args.time_steps:
        time_shear(sample, args)
    else:
        run_series(sample, args)
    sample.world.destroy()
    return 0


if __name__ == "__main__":
    sys.exit(main())
