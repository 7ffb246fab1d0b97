"""Time tidem against a peer code on the standard benchmark, alternating runs.

    python scripts/compare_peers.py --bench-dir PATH/TO/bench --sizes 10000 50000 --rounds 2

``--bench-dir`` is the shared benchmark folder (settled packings, ``peers/run_all.sh``).
Each round runs the peer (LIGGGHTS by default, through the peers' own driver and
inputs, 2 MPI ranks), then ``tidem bench`` on the same settled packing, so that
both see the same machine state.  Prints one JSON object per run and a summary
line per size with the ratio tidem / peer (median over rounds).
"""
import argparse
import csv
import json
import os
import statistics
import subprocess
import sys
import tempfile


def run_peer(bench_dir, code, n, start, state_dir):
    env = dict(os.environ, CODES=code, SIZES=str(n), CORES="2", IDLE_WAIT="0", START=start,
               PEERS_STATE=state_dir)
    if start == "lattice" and n == 10000:
        env.setdefault("STEPS_10000", "1000 39000")
    subprocess.run(["bash", os.path.join(bench_dir, "peers", "run_all.sh")], env=env, check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    with open(os.path.join(state_dir, "out", "results.tsv")) as f:
        row = list(csv.DictReader(f, delimiter="\t"))[-1]
    return {"code": code, "n": n, "start": start, "particle_steps_per_s": float(row["psteps_per_s"]),
            "Z_pp": float(row["Z_pp"]), "h99_mm": float(row["h99_mm"]),
            "peak_rss_mb": float(row["peak_rss_MB"]), "foreign_cpu_pct": row["foreign_cpu_pct"]}


def run_tidem(bench_dir, n, start, steps=None):
    cmd = [sys.executable, "-m", "tidem", "bench", "--dim", "3", "--n", str(n)]
    if start == "settled":
        cmd += ["--packing", os.path.join(bench_dir, f"settled_{n}.xyzr.gz")]
    if steps:
        cmd += ["--steps", *map(str, steps)]
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    res = json.loads([ln for ln in out.splitlines() if ln.startswith("{")][-1])
    res["code"] = "tidem"
    return res


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--bench-dir", required=True)
    ap.add_argument("--sizes", type=int, nargs="+", default=[10000, 50000])
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--peer", default="liggghts")
    ap.add_argument("--start", default="settled", choices=("settled", "lattice"))
    a = ap.parse_args()
    state = tempfile.mkdtemp(prefix="tidem-peers-")
    for n in a.sizes:
        ratios = []
        for _ in range(a.rounds):
            peer = run_peer(a.bench_dir, a.peer, n, a.start, state)
            print(json.dumps(peer), flush=True)
            steps = (1000, 39000) if (a.start == "lattice" and n == 10000) else None
            ours = run_tidem(a.bench_dir, n, a.start, steps)
            print(json.dumps(ours), flush=True)
            ratios.append(ours["particle_steps_per_s"] / peer["particle_steps_per_s"])
        print(json.dumps({"n": n, "start": a.start, "peer": a.peer, "rounds": a.rounds,
                          "ratio_median": round(statistics.median(ratios), 3),
                          "ratios": [round(r, 3) for r in ratios]}), flush=True)


if __name__ == "__main__":
    main()
