#!/usr/bin/python3
"""Thread scaling of a scene: wall time, particle-steps/s, speed-up and efficiency for 1, 2, ... N
threads (N = all cores by default), per graph node as well, and the gain from running the physics
nodes (SPH, DEM, Darcy, probes) concurrently against one after another.

    tools/thread_scaling.py --config configs/huangping.json --set /spacing=2 --steps 300 \
        --out docs/thread_scaling

runs build/tools/upm-bench (--sequential --csv) --repeat times and keeps, per thread count and
mode, the fastest repetition (the least disturbed by other work on the machine). Writes OUT.csv
(one row per thread count and mode, with seconds per node) and OUT.png:
  left:   speed-up of the whole step against threads, concurrent and sequential, with the ideal line;
  middle: speed-up of each graph node (its seconds at 1 thread over its seconds at t threads):
          the node whose curve flattens is the one that stops scaling;
  right:  the gain of concurrent nodes, sequential wall time over concurrent wall time.
Figures are ratios within one run: compare nothing across runs on a noisy machine.
"""
import argparse
import csv
import os
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def run_bench(bench, config, sets, steps, threads):
    with tempfile.NamedTemporaryFile(suffix=".csv", delete=False) as f:
        path = f.name
    cmd = [bench, "--config", config, "--steps", str(steps), "--sequential", "--csv", path,
           "--threads", ",".join(str(t) for t in threads)]
    for s in sets:
        cmd += ["--set", s]
    print("+", " ".join(cmd), flush=True)
    subprocess.run(cmd, check=True)
    with open(path) as f:
        rows = list(csv.DictReader(f))
    os.unlink(path)
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--config", required=True)
    ap.add_argument("--set", action="append", default=[], help="override /json/pointer=VALUE")
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--repeat", type=int, default=3, help="repetitions; the fastest is kept")
    ap.add_argument("--max-threads", type=int, default=os.cpu_count(),
                    help="largest thread count (default: all cores, %(default)s here)")
    ap.add_argument("--bench", default=os.path.join(ROOT, "build", "tools", "upm-bench"))
    ap.add_argument("--out", required=True, help="output path without extension (.csv, .png)")
    args = ap.parse_args()
    if not os.access(args.bench, os.X_OK):
        sys.exit(f"error: {args.bench} not found: build first (cmake --build build)")
    threads = list(range(1, args.max_threads + 1))

    best = {}
    for _ in range(args.repeat):
        for r in run_bench(args.bench, args.config, args.set, args.steps, threads):
            key = (int(r["threads"]), r["nodes"])
            if key not in best or float(r["wall_s"]) < float(best[key]["wall_s"]):
                best[key] = r
    rows = [best[k] for k in sorted(best)]
    node_cols = [c for c in rows[0] if c.startswith("node_s:")]
    base = float(best[(1, "concurrent")]["wall_s"])
    out_rows = []
    for r in rows:
        t, mode = int(r["threads"]), r["nodes"]
        wall = float(r["wall_s"])
        seq = float(best[(t, "sequential")]["wall_s"])
        conc = float(best[(t, "concurrent")]["wall_s"])
        row = {"config": os.path.relpath(args.config, ROOT), "overrides": " ".join(args.set),
               "threads": t, "nodes": mode, "particles": r["particles"], "steps": r["steps"],
               "wall_time_s": f"{wall:.6g}",
               "particle_steps_per_s": f"{float(r['particle_steps_per_s']):.6g}",
               "speedup": f"{base / wall:.4g}", "efficiency": f"{base / wall / t:.4g}",
               "concurrency_gain": f"{seq / conc:.4g}" if mode == "concurrent" else ""}
        for c in node_cols:
            row[c] = f"{float(r[c]):.6g}"
        out_rows.append(row)
    with open(args.out + ".csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(out_rows[0]))
        w.writeheader()
        w.writerows(out_rows)
    for r in out_rows:
        print(f"{r['threads']:>3} {r['nodes']:<11} {r['wall_time_s']:>9} s  "
              f"{float(r['particle_steps_per_s']):.3e} p-steps/s  speed-up {r['speedup']}  "
              f"efficiency {r['efficiency']}  concurrency gain {r['concurrency_gain']}")

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 3, figsize=(15, 4.5))
    for mode, style in (("concurrent", "o-"), ("sequential", "s--")):
        ts = [r["threads"] for r in out_rows if r["nodes"] == mode]
        sp = [float(r["speedup"]) for r in out_rows if r["nodes"] == mode]
        ax[0].plot(ts, sp, style, label=f"physics nodes {mode}")
    ax[0].plot(threads, threads, ":", color="grey", label="ideal")
    ax[0].set(xlabel="threads", ylabel="speed-up over 1 thread (concurrent)",
              title=f"whole step, {out_rows[0]['particles']} particles")
    ax[0].legend()
    conc = [r for r in out_rows if r["nodes"] == "concurrent"]
    for c in node_cols:
        t1 = float(conc[0][c])
        if t1 < 0.01 * base:  # nodes under 1 % of the step: noise
            continue
        ax[1].plot([r["threads"] for r in conc], [t1 / max(float(r[c]), 1e-12) for r in conc],
                   "o-", label=f"{c[7:]} ({100 * t1 / base:.0f} % at 1 thread)")
    ax[1].plot(threads, threads, ":", color="grey")
    ax[1].set(xlabel="threads", ylabel="node speed-up (its seconds at 1 thread / at t)",
              title="per graph node (concurrent mode)")
    ax[1].legend(fontsize=8)
    ax[2].bar([r["threads"] for r in conc], [float(r["concurrency_gain"]) for r in conc])
    ax[2].axhline(1.0, color="grey", ls=":")
    ax[2].set(xlabel="threads", ylabel="sequential wall / concurrent wall",
              title="gain of running the physics nodes concurrently")
    for a in ax:
        a.set_xticks(threads)
    fig.suptitle(f"{os.path.relpath(args.config, ROOT)} {' '.join(args.set)}, {args.steps} steps, "
                 f"best of {args.repeat}", fontsize=10)
    fig.tight_layout()
    fig.savefig(args.out + ".png", dpi=110)
    print(f"wrote {args.out}.csv and {args.out}.png")


if __name__ == "__main__":
    main()
