#!/usr/bin/python3
"""Stability map: where each method fails, measured. Sweeps one parameter across the failure per
method and records each run as

  stable     ran to the end, finite, its quality measure within bounds;
  degraded   ran to the end, finite, but the quality measure is out of bounds (pressure noise,
             paired particles): the method failed without blowing up;
  detected   the engine stopped the run itself with a message naming step, time, module, particle;
  refused    the scene check refused the configuration before the first step (exit 2, a message);
  defect     non-finite numbers in the output, a crash, or a blow-up the engine did not report.

    tools/stability_map.py --out docs/stability_map            # all sweeps, about 15 min on 2 cores
    tools/stability_map.py --out /tmp/map --only acoustic,darcy

Writes OUT.csv (one row per run: sweep, method, parameter, value, outcome, measure, message) and
OUT.png (one panel per sweep, outcome against the parameter). The sweeps (scenes reduced so that the
whole map stays short; each names its scene in the CSV):

  acoustic  fixed /time/dt = r h / c0 on the dam break at a/40, /time/dt_guard off (1e6), to
            T = 2.8: where the weakly-compressible step blows up. r is the acoustic CFL number.
  darcy     explicit against implicit drag, beta dt from 0.1 to 100, on Scott Russell's generator
            (d = 0.21 m) at dx = 0.01 m with a fixed dt = 1e-4 s and K = g eta dt / (beta dt).
  dem       fixed dt = r t_Rayleigh on the dry granular collapse, dt_guard off: the DEM step
            against the contact (Rayleigh) time.
  viscosity artificial viscosity and density diffusion on and off, dam break a/40 to T = 4.2:
            pressure noise (RMS of p_i minus its neighbours' mean, in rho0 g 2a) at the end.
  pairing   cubic spline against Wendland C2 for h/dx from 1.0 to 2.6 on the hydrostatic tank:
            the fraction of particles closer than 0.5 dx to another (pairs) after 1.5 s.
  mach      c0 against the flow speed on the Huangping slide entry at 4 m spacing: the Mach
            number max|v| / c0 reached, and the wave amplitude against the shipped c0.
"""
import argparse
import math
import os
import shutil
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import numpy as np  # noqa: E402

import upm_analysis as ua  # noqa: E402

ROOT = ua.ROOT
CFG = os.path.join(ROOT, "configs")
A = 0.05715  # dam-break column width


def classify(rc, summary, err):
    """(outcome, message) from how the run ended."""
    if rc == 0:
        if ua.non_finite_in(summary):
            return "defect", "non-finite numbers in summary.json"
        return "stable", ""
    if rc == 2 and "error:" in err:  # the scene check refused it before the first step
        return "refused", err.strip().splitlines()[-1]
    if rc == 1 and summary.get("status") == "failed":
        msg = f"step {summary.get('step')}, t = {summary.get('time'):.4g} s, " \
              f"{summary.get('module')}: {summary.get('error', '')}"
        return "detected", msg
    return "defect", f"exit {rc}: {err.strip().splitlines()[-1] if err.strip() else ''}"


def last_frame_finite(out, set_name):
    rows = ua.series(out, set_name)
    pts, d = ua.read_vtu(rows[-1][1], ["velocity", "pressure"])
    return all(np.all(np.isfinite(v)) for v in [pts] + [x for x in d.values() if x is not None])


class Runner:
    def __init__(self, workdir, threads):
        self.workdir = workdir
        self.threads = threads
        self.rows = []
        self.n = 0

    def run(self, sweep, scene, method, param, value, overrides, measure=None, bound=None,
            set_name="fluid"):
        """Runs one case; measure(out, summary) -> float or (float, note), degraded when the float
        is above bound; the note goes to the row's message."""
        self.n += 1
        out = os.path.join(self.workdir, f"run{self.n:03d}")
        rc, summary, err, wall = ua.run_engine(os.path.join(CFG, scene), overrides, out,
                                               self.threads)
        outcome, msg = classify(rc, summary, err)
        m = ""
        if outcome == "stable":
            if not last_frame_finite(out, set_name):
                outcome, msg = "defect", "non-finite values in the last frame"
            elif measure:
                m = measure(out, summary)
                m, msg = m if isinstance(m, tuple) else (m, "")
                if bound is not None and not (m <= bound):
                    outcome = "degraded"
                    msg = f"measure {m:.3g} above {bound:.3g}" + (f"; {msg}" if msg else "")
        row = {"sweep": sweep, "scene": scene, "method": method, "parameter": param,
               "value": f"{value:.6g}", "outcome": outcome,
               "measure": f"{m:.6g}" if m != "" else "", "wall_time_s": f"{wall:.3g}",
               "overrides": " ".join(overrides), "message": msg}
        self.rows.append(row)
        print(f"{sweep:<9} {method:<28} {param} = {value:<8.4g} {outcome:<9} {row['measure']:<10}"
              f" {wall:6.1f} s  {msg[:110]}", flush=True)
        shutil.rmtree(out, ignore_errors=True)
        return row


def probe(scene, overrides, key):
    """A module's info from a zero-length run (c0, h, the Rayleigh time)."""
    out = tempfile.mkdtemp(prefix="upm-probe-")
    rc, summary, err, _ = ua.run_engine(os.path.join(CFG, scene),
                                        overrides + ["/time/end=0"], out)
    shutil.rmtree(out, ignore_errors=True)
    if rc != 0:
        sys.exit(f"error: probing {scene}: {err}")
    return summary["modules"][key]


def sweep_acoustic(R):
    base = [f"/spacing={A / 40!r}", "/time/end=0.15", "/output/interval=0.01",
            "/time/dt_guard=1e6"]
    info = probe("dam_break.json", base, "sph/wcsph")
    h, c0 = info["h_m"], info["c0_m_per_s"]
    for r in [0.2, 0.4, 0.5, 0.6, 0.65, 0.7, 0.75, 0.8, 1.0, 1.4, 2.0]:
        R.run("acoustic", "dam_break.json", "WCSPH symplectic, fixed dt", "dt c0 / h", r,
              base + [f"/time/dt={r * h / c0!r}"])
    # The guard at its default (1): a fixed dt just above the limit stops at once, with a hint.
    R.run("acoustic", "dam_break.json", "same, dt_guard at its default", "dt c0 / h", 1.2,
          base[:-1] + [f"/time/dt={1.2 * h / c0!r}"])


def sweep_darcy(R):
    dt = 1e-4
    base = ["/spacing=0.01", "/time/end=0.3", "/output/interval=0.05", f"/time/dt={dt!r}"]
    for scheme in ["explicit", "implicit"]:
        for bdt in [0.1, 0.3, 1, 2, 3, 10, 30, 100]:
            K = 9.81 * dt / bdt  # eta = 1 in the shipped scene
            R.run("darcy", "scott_russell_d0210.json", f"Darcy drag {scheme}", "beta dt", bdt,
                  base + [f"/modules/coupling/darcy/permeability={K!r}",
                          f'/modules/coupling/darcy/scheme="{scheme}"'])


def sweep_dem(R):
    base = ["/time/end=0.3", "/output/interval=0.05", "/time/dt_guard=1e6"]
    tr = probe("granular_collapse.json", base, "dem/hertz_mindlin")["rayleigh_time_s"]

    def energy_growth(out, s):  # final total energy over initial: > 1 means energy was created
        b = s["budget"]
        return b["end"]["total"] / b["start"]["total"] if b["start"]["total"] else math.nan

    for r in [0.1, 0.2, 0.3, 0.5, 0.7, 1.0, 1.4, 2.0]:
        R.run("dem", "granular_collapse.json", "Hertz-Mindlin, fixed dt", "dt / t_Rayleigh", r,
              base + [f"/time/dt={r * tr!r}"], energy_growth, 1.0, set_name="grains")
    R.run("dem", "granular_collapse.json", "same, dt_guard at its default", "dt / t_Rayleigh", 1.4,
          base[:-1] + [f"/time/dt={1.4 * tr!r}"], energy_growth, 1.0, set_name="grains")


def sweep_viscosity(R):
    base = [f"/spacing={A / 40!r}", "/output/interval=0.02"]
    rho_g_H = 1000 * 9.81 * 2 * A
    dx = A / 40

    def noise(out, s):
        pts, d = ua.read_vtu(ua.series(out, "fluid")[-1][1], ["pressure"])
        nn = ua.nearest_neighbour_distances(pts[:, :2])
        disorder = float(np.std(nn) / np.mean(nn))  # 0 on a lattice
        return (ua.pressure_noise(pts[:, :2], d["pressure"], 2 * 1.3 * dx, rho_g_H),
                f"disorder (std/mean of the nearest-neighbour distance) {disorder:.3g}")

    results = {}
    for av in [0.01, 0.0]:
        for dd in ["fourtakas", "none"]:
            label = f"alpha {av}, diffusion {dd}"
            row = R.run("viscosity", "dam_break.json", label, "alpha", av,
                        base + [f"/modules/sph/wcsph/artificial_viscosity={av}",
                                f'/modules/sph/wcsph/density_diffusion="{dd}"'], noise)
            results[label] = row
    # Degraded: pressure noise more than twice the shipped settings' (alpha 0.01, Fourtakas).
    ref = float(results["alpha 0.01, diffusion fourtakas"]["measure"] or "nan")
    for row in results.values():
        if row["outcome"] == "stable" and float(row["measure"]) > 2 * ref:
            row["outcome"] = "degraded"
            row["message"] = f"pressure noise {float(row['measure']):.3g} > 2 x {ref:.3g} " \
                             f"(shipped); " + row["message"]


def sweep_pairing(R):
    # Room for walls as thick as the support (2h) at the largest h/dx.
    base = ["/time/end=1.5", "/output/interval=0.5", "/domain/min=[-0.08,-0.08]",
            "/domain/max=[0.58,0.65]"]
    dx = 0.01

    def paired(out, s):
        pts, _ = ua.read_vtu(ua.series(out, "fluid")[-1][1])
        return float(np.mean(ua.nearest_neighbour_distances(pts[:, :2]) < 0.5 * dx))

    for kernel in ["cubic_spline", "wendland_c2"]:
        for hdx in [1.0, 1.3, 1.6, 2.0, 2.3, 2.6]:
            R.run("pairing", "hydrostatic.json", kernel, "h / dx", hdx,
                  base + [f"/h_over_dx={hdx}", f'/kernel="{kernel}"',
                          f"/sets/walls/layers={math.ceil(2 * hdx - 1e-9)}",
                          "/modules/sph/wcsph/max_paired_fraction=1"], paired, 0.01)
    # The run-time pairing guard at its default (10 % of the particles paired).
    R.run("pairing", "hydrostatic.json", "cubic_spline, pairing guard on", "h / dx", 1.3,
          base + ['/kernel="cubic_spline"'], paired, 0.01)


def sweep_mach(R):
    base = ["/spacing=4", "/time/end=10", "/output/interval=0.25",
            "/modules/dem/hertz_mindlin/release_time=0.5", "/domain/min=[-135,-150]",
            "/domain/max=[880,125]"]

    def mach(out, s):
        vmax = 0.0
        for _, path in ua.series(out, "fluid"):
            _, d = ua.read_vtu(path, ["velocity"])
            vmax = max(vmax, float(np.max(np.linalg.norm(d["velocity"], axis=1))))
        return (vmax / s["modules"]["sph/wcsph"]["c0_m_per_s"],
                f"max wave amplitude {s.get('max_wave_amplitude_m', math.nan):.3g} m")

    for c0 in [40, 50, 60, 80, 120, 200, 357]:
        R.run("mach", "huangping.json", "WCSPH, c0 set", "c0 [m/s]", c0,
              base + [f"/modules/sph/wcsph/c0={c0}"], mach)


SWEEPS = {"acoustic": sweep_acoustic, "darcy": sweep_darcy, "dem": sweep_dem,
          "viscosity": sweep_viscosity, "pairing": sweep_pairing, "mach": sweep_mach}
COLOURS = {"stable": "tab:green", "degraded": "tab:orange", "detected": "tab:red",
           "refused": "tab:purple", "defect": "black"}


def plot(rows, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sweeps = list(dict.fromkeys(r["sweep"] for r in rows))
    fig, axes = plt.subplots(len(sweeps), 1, figsize=(10, 1.9 * len(sweeps) + 0.6))
    axes = np.atleast_1d(axes)
    for ax, sw in zip(axes, sweeps):
        rs = [r for r in rows if r["sweep"] == sw]
        methods = list(dict.fromkeys(r["method"] for r in rs))
        for r in rs:
            y = methods.index(r["method"])
            ax.scatter(float(r["value"]), y, s=90, color=COLOURS[r["outcome"]], edgecolor="k",
                       zorder=3)
            if r["measure"]:
                ax.annotate(f"{float(r['measure']):.2g}", (float(r["value"]), y),
                            textcoords="offset points", xytext=(0, 8), ha="center", fontsize=7)
        ax.set_yticks(range(len(methods)), methods, fontsize=8)
        ax.set_ylim(-0.7, len(methods) - 0.3)
        vals = [float(r["value"]) for r in rs]
        if min(vals) > 0 and max(vals) / min(vals) > 30:
            ax.set_xscale("log")
        ax.set_xlabel(f"{rs[0]['parameter']}   ({sw}: {rs[0]['scene']})", fontsize=9)
        ax.grid(axis="x", alpha=0.3)
    handles = [plt.Line2D([], [], marker="o", ls="", color=c, markeredgecolor="k", label=k)
               for k, c in COLOURS.items()]
    fig.legend(handles=handles, loc="upper center", ncol=5, fontsize=9)
    fig.tight_layout(rect=(0, 0, 1, 1 - 0.35 / (1.9 * len(sweeps) + 0.6)))
    fig.savefig(path, dpi=110)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--out", required=True, help="output path without extension (.csv, .png)")
    ap.add_argument("--only", default=",".join(SWEEPS), help="comma-separated sweeps")
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--plot-only", action="store_true", help="redraw OUT.png from OUT.csv")
    ap.add_argument("--merge", action="store_true",
                    help="replace only the --only sweeps' rows of an existing OUT.csv")
    args = ap.parse_args()
    if args.plot_only:
        plot(ua.read_rows(args.out + ".csv"), args.out + ".png")
        return
    ua.require_engine()
    work = tempfile.mkdtemp(prefix="upm-stability-")
    R = Runner(work, args.threads)
    for name in args.only.split(","):
        if name not in SWEEPS:
            sys.exit(f"error: unknown sweep '{name}' (known: {', '.join(SWEEPS)})")
        SWEEPS[name](R)
    shutil.rmtree(work, ignore_errors=True)
    rows = R.rows
    if args.merge and os.path.exists(args.out + ".csv"):
        old = [r for r in ua.read_rows(args.out + ".csv") if r["sweep"] not in args.only.split(",")]
        order = list(SWEEPS)
        rows = sorted(old + rows, key=lambda r: order.index(r["sweep"]))  # stable: runs in order
    ua.write_rows(args.out + ".csv", rows)
    plot(rows, args.out + ".png")
    print(f"wrote {args.out}.csv and {args.out}.png")


if __name__ == "__main__":
    main()
