#!/usr/bin/python3
"""Speed against accuracy: sweeps the spacing and the options that matter over the validation cases
with published data, records each run's wall time and error in a CSV and draws error against wall
time (log-log, one series per option set, the Pareto front marked).

    tools/speed_accuracy.py --out docs/speed_accuracy             # about 30 min on 2 cores
    tools/speed_accuracy.py --out /tmp/sa --cases dam_break --quick
    tools/speed_accuracy.py --out docs/speed_accuracy --plot-only   # redraw from the CSV

Cases and their error (the measures of the validation tests, docs/sph.md and docs/scott_russell.md):
  dam_break      Martin & Moyce (1952): RMS relative error of the surge front over 0.8 <= T <= 3.4
                 after one fitted time shift |dT| <= 0.3 (column `error`); the residual height's RMS
                 error is in `residual_error`. Spacings a/20, a/40, a/80 (shipped).
  scott_russell  Monaghan & Kos (2000): RMS over the three depths (0.116, 0.21, 0.288 m) of the
                 relative error of the first-crest amplitude against the measured mean; the wall
                 time is the three runs' sum. Spacings 0.01, 0.0075 m and, for the shipped
                 settings, 0.005 m (shipped). The box height was calibrated at 0.21 m with the
                 shipped settings (docs/scott_russell.md), which favours that series at 0.005 m.
Option sets: shipped (Fourtakas diffusion delta 0.1, alpha 0.01, cfl 0.2, implicit drag; the
kernel is Wendland C2 for the dam break, the cubic spline for Scott Russell, whose box height was
calibrated with it), the other kernel, no density diffusion, alpha 0.05, cfl 0.1, cfl 0.4, and
(Scott Russell) explicit drag. The engine has one integrator (symplectic kick-drift-kick), so the integrator is not
swept. A run the engine stops is recorded with its message and left off the chart.
Wall time is the whole process (setup, steps, output) on the threads given (default: all cores).
"""
import argparse
import csv
import math
import os
import shutil
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import upm_analysis as ua  # noqa: E402

CFG = os.path.join(ua.ROOT, "configs")
A = 0.05715
SPH = "/modules/sph/wcsph"
OPTIONS = {
    "shipped": [],
    "Wendland C2": ['/kernel="wendland_c2"'],  # the default, named for scenes that set another
    "cubic spline": ['/kernel="cubic_spline"', f"{SPH}/max_paired_fraction=1"],
    "no density diffusion": [f'{SPH}/density_diffusion="none"'],
    "alpha 0.05": [f"{SPH}/artificial_viscosity=0.05"],
    "cfl 0.1": ["/time/cfl=0.1"],
    "cfl 0.4": ["/time/cfl=0.4"],
    "explicit drag": ['/modules/coupling/darcy/scheme="explicit"'],
}
DEPTHS = {"0.116": "scott_russell_d0116.json", "0.21": "scott_russell_d0210.json",
          "0.288": "scott_russell_d0288.json"}


def measured_amplitudes():
    """Depth -> measured mean first-crest amplitude (m), from the reference CSV."""
    with open(os.path.join(ua.REFERENCE, "monaghan_kos_2000_amplitudes.csv")) as f:
        lines = [ln for ln in f if ln.strip() and not ln.startswith("#")]
    rows = list(csv.DictReader(lines))
    out = {}
    for r in rows:
        depth = next(v for k, v in r.items() if k.startswith("depth"))
        amp = next(v for k, v in r.items() if k.startswith("amplitude") and "err" not in k)
        out[f"{float(depth):g}"] = float(amp)
    return out


def run_dam_break(work, option, n, threads):
    dx = A / n
    out = os.path.join(work, "db")
    rc, s, err, wall = ua.run_engine(os.path.join(CFG, "dam_break.json"),
                                     OPTIONS[option] + [f"/spacing={dx!r}",
                                                        "/output/interval=0.002"], out, threads)
    row = {"case": "dam_break", "options": option, "spacing_m": f"{dx:.6g}",
           "resolution": f"a/{n}", "particles": s.get("fluid_particles", ""),
           "wall_time_s": f"{wall:.4g}", "steps": s.get("steps", "")}
    if rc != 0:
        row.update(error="", residual_error="", status=s.get("error", err.strip()[-200:]))
    else:
        front, shift, res = ua.dam_break_errors(out, A, dx)
        row.update(error=f"{front:.5g}", residual_error=f"{res:.5g}",
                   status=f"completed (front shift dT = {shift:.3f})")
    shutil.rmtree(out, ignore_errors=True)
    return row


def run_scott_russell(work, option, dx, threads, measured):
    wall, sq, parts, steps, status = 0.0, [], 0, 0, "completed"
    per_depth = []
    for depth, cfg in DEPTHS.items():
        out = os.path.join(work, "sr")
        rc, s, err, w = ua.run_engine(os.path.join(CFG, cfg),
                                      OPTIONS[option] + [f"/spacing={dx!r}",
                                                         "/output/interval=0.1"], out, threads)
        shutil.rmtree(out, ignore_errors=True)
        wall += w
        if rc != 0:
            status = f"d = {depth} m: " + s.get("error", err.strip()[-200:])
            break
        amp = s["first_crest_amplitude_m"]
        ref = measured[depth]
        sq.append(((amp - ref) / ref) ** 2)
        per_depth.append(f"{depth}:{amp:.4f}")
        parts += s.get("particles", 0)
        steps += s.get("steps", 0)
    ok = status == "completed"
    return {"case": "scott_russell", "options": option, "spacing_m": f"{dx:.6g}",
            "resolution": f"dx {dx:g} m", "particles": parts if ok else "",
            "wall_time_s": f"{wall:.4g}", "steps": steps if ok else "",
            "error": f"{math.sqrt(sum(sq) / len(sq)):.5g}" if ok else "", "residual_error": "",
            "status": status + (" amplitudes " + " ".join(per_depth) if ok else "")}


def pareto(points):
    """Indices of the points no other point beats in both wall time and error."""
    idx = sorted(range(len(points)), key=lambda i: (points[i][0], points[i][1]))
    front, best = [], math.inf
    for i in idx:
        if points[i][1] < best:
            front.append(i)
            best = points[i][1]
    return front


def plot(rows, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cases = list(dict.fromkeys(r["case"] for r in rows))
    fig, axes = plt.subplots(1, len(cases), figsize=(7 * len(cases), 5.2), squeeze=False)
    titles = {"dam_break": "dam break vs Martin & Moyce: front RMS error",
              "scott_russell": "Scott Russell vs Monaghan & Kos: amplitude RMS error, 3 depths"}
    for ax, case in zip(axes[0], cases):
        ok = [r for r in rows if r["case"] == case and r["error"]]
        for opt in dict.fromkeys(r["options"] for r in ok):
            rs = sorted((r for r in ok if r["options"] == opt), key=lambda r: float(r["wall_time_s"]))
            ax.plot([float(r["wall_time_s"]) for r in rs], [float(r["error"]) for r in rs],
                    "o-" if opt == "shipped" else "o--", lw=2.5 if opt == "shipped" else 1,
                    label=opt, alpha=0.85)
            for r in rs:
                if opt == "shipped":
                    ax.annotate(r["resolution"], (float(r["wall_time_s"]), float(r["error"])),
                                textcoords="offset points", xytext=(5, 5), fontsize=8)
        pts = [(float(r["wall_time_s"]), float(r["error"])) for r in ok]
        fr = [pts[i] for i in pareto(pts)]
        ax.step([p[0] for p in fr], [p[1] for p in fr], where="post", color="k", lw=1, ls=":",
                label="Pareto front")
        ax.scatter([p[0] for p in fr], [p[1] for p in fr], s=140, facecolors="none",
                   edgecolors="k", zorder=3)
        failed = [r for r in rows if r["case"] == case and not r["error"]]
        if failed:
            ax.text(0.02, 0.02, "stopped by the engine (not drawn): " +
                    "; ".join(f"{r['options']} {r['resolution']}" for r in failed),
                    transform=ax.transAxes, fontsize=7, va="bottom", wrap=True)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set(xlabel="wall time [s] (2 cores)", ylabel="relative error (RMS)",
               title=titles.get(case, case))
        ax.grid(which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--out", required=True, help="output path without extension (.csv, .png)")
    ap.add_argument("--cases", default="dam_break,scott_russell")
    ap.add_argument("--options", default=",".join(OPTIONS), help="comma-separated option sets")
    ap.add_argument("--quick", action="store_true", help="coarse spacings only (a/20, a/40; 0.01 m)")
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--plot-only", action="store_true")
    args = ap.parse_args()
    if args.plot_only:
        plot(ua.read_rows(args.out + ".csv"), args.out + ".png")
        return
    ua.require_engine()
    options = args.options.split(",")
    for o in options:
        if o not in OPTIONS:
            sys.exit(f"error: unknown option set '{o}' (known: {', '.join(OPTIONS)})")
    work = tempfile.mkdtemp(prefix="upm-speed-accuracy-")
    rows = []
    fields = ["case", "options", "resolution", "spacing_m", "particles", "steps", "wall_time_s",
              "error", "residual_error", "status"]

    def record(row):
        rows.append(row)
        print(f"{row['case']:<14} {row['options']:<21} {row['resolution']:<12} "
              f"{row['wall_time_s']:>8} s  error {row['error'] or '-':<9} {row['status'][:90]}",
              flush=True)
        ua.write_rows(args.out + ".csv", rows, fields)  # rewritten after every run

    cases = args.cases.split(",")
    if "dam_break" in cases:
        for opt in options:
            if opt in ("explicit drag", "Wendland C2"):
                continue  # no solids in the dam break; it ships Wendland C2
            for n in [20, 40] + ([] if args.quick else [80]):
                record(run_dam_break(work, opt, n, args.threads))
    if "scott_russell" in cases:
        measured = measured_amplitudes()
        for opt in options:
            if opt == "cubic spline":
                continue  # shipped: the kernel its box height was calibrated with
            spacings = [0.01] + ([] if args.quick else [0.0075])
            if opt == "shipped" and not args.quick:
                spacings.append(0.005)
            for dx in spacings:
                record(run_scott_russell(work, opt, dx, args.threads, measured))
    shutil.rmtree(work, ignore_errors=True)
    plot(rows, args.out + ".png")
    print(f"wrote {args.out}.csv and {args.out}.png")


if __name__ == "__main__":
    main()
