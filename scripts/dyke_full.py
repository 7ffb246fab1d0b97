"""The full-size dyke of seed 004 §4, shaken at 3, 1 and 0.3 Hz, with the wall time.

    python scripts/dyke_full.py --out OUT                   # five cycles at each frequency
    python scripts/dyke_full.py --out OUT --cycles 1        # one cycle each (shorter)
    python scripts/dyke_full.py --out OUT --resume          # go on after an interruption

Runs the built-in case dyke_shaking_2d at its full size (an 18 m long, 5 m high
embankment with 50 deg faces on a row of fixed base disks; PGA 0.2 g; five cycles
per frequency) through the same runner as `tidem run dyke_shaking_2d`, and writes,
besides the case's outputs (OUT/summary.json, OUT/<f>Hz/monitors.csv,
OUT/max_acceleration.png, OUT/max_displacement.png, ...), OUT/wall_times.json:
the wall time of the build, of the static judgement and of each frequency, with
the number of particles, steps and the machine's core count, and the rate of the
static phase (steps/s) with the wall time it projected for each frequency (the log
prints the projection before the shaking starts).  Seed 004's PFC2D
needed 15 days for one cycle at 0.3 Hz.  ``--set KEY=VALUE`` passes overrides as
the CLI does (e.g. --set fill.psd.rmin=0.08).  Checkpoints go to OUT/checkpoints/
(the settled dyke, every shaking.checkpoint_every steps, each finished frequency);
``--resume`` continues from the newest with the same arguments, to the same result
(the wall times then count this process's work, the finished frequencies' from the
checkpoint).
"""
import argparse
import json
import os
import time
from pathlib import Path

from tidem.cases import load_case
from tidem.io import atomic_write_text
from tidem.seismic.cases import run_dyke_case


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", required=True, type=Path)
    ap.add_argument("--cycles", type=float, default=5.0)
    ap.add_argument("--frequencies", type=float, nargs="+", default=[3.0, 1.0, 0.3])
    ap.add_argument("--arch", default=None, choices=("cpu", "gpu", "auto"))
    ap.add_argument("--set", dest="overrides", action="append", default=[])
    ap.add_argument("--resume", action="store_true", help="continue from OUT/checkpoints")
    a = ap.parse_args()
    overrides = [f"shaking.signal.cycles={a.cycles}",
                 f"shaking.frequencies=[{', '.join(str(f) for f in a.frequencies)}]", *a.overrides]
    case = load_case("dyke_shaking_2d", overrides)
    t0 = time.perf_counter()
    s = run_dyke_case(case, a.out, arch=a.arch, log=print, resume=a.resume)
    total = time.perf_counter() - t0
    times = {"particles": s["n_particles"], "dt": s["dt"], "arch": s["arch"],
             "cpu_cores": os.cpu_count(), "cycles": a.cycles, "total_s": round(total, 1),
             "resumed_from": s["resumed_from"],
             "build_s": s["timings"]["build_s"], "static_s": s["timings"]["static_s"],
             "static_verdict": s["verdict"], "yield_s": s["timings"]["yield_s"],
             "steps_per_s_at_rest": s["timings"]["steps_per_s"],
             "runs": [{"frequency": r["frequency"], "steps": r["steps"],
                       "simulated_s": r["signal"]["duration"], "wall_s": round(r["wall_seconds"], 1),
                       "projected_wall_s": round(r["steps"] / s["timings"]["steps_per_s"], 1)}
                      for r in s["runs"]]}
    atomic_write_text(a.out / "wall_times.json", json.dumps(times, indent=2) + "\n")
    print(json.dumps(times, indent=2))


if __name__ == "__main__":
    main()
