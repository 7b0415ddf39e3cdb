#!/usr/bin/python3
"""The 2013 Huangping landslide (Jinsha River): scene generator, sensitivity runs and charts.

The 2D cross-section of Jiang, Chen & Qiu Sec. 4 (docs/paper_notes.md): a river 745 m wide
at the surface and 130 m deep, a 600 m^2 slide (120 000 m^3 over 200 m of river) lying on the
left bank from the water line to 110 m above it. Thickness t and slope angle alpha are tied by the
volume: the slide spans the slope length L = 110 / sin(alpha) and holds t L = 600 m^2, so
t = 3, 4, 5 m give alpha = 33.4, 47.2, 66.4 degrees (and exactly 600 particles at 1 m spacing).

  tools/huangping.py config [--thickness 4] [--spacing 1] [--friction 0.38] [--end 48]
                            [--far-slope 35] [--release 2] > configs/huangping.json
  tools/huangping.py config --spacing 0.25 --end 17 --river-end 400     the near field only
  tools/huangping.py run [--thickness 4] [--friction 0.38] [--spacing 1] [--end 48] [--name N]
                         [--out DIR] [--csv docs/huangping_sensitivity.csv]   one case, one row
  tools/huangping.py window RUN_DIR [--x0 600 --x1 740 --until 42]   maxima of a window of
                         the gauges (area B's incoming wave by default)
  tools/huangping.py plot RUN_DIR [--png docs/huangping_waves.png]
  tools/huangping.py near RUN_DIR [RUN_DIR ...] [--labels ...] [--png docs/huangping_near_field.png]
                         area A of several runs side by side (spacings, the near-field scene)

Assumptions (also in the config's notes): both banks straight slopes (the slide side at alpha
above and below the water, the far bank at --far-slope up to 80 m above the water), a flat bed
between them; the slide rests on its slope until --release seconds, held by a friction of 3
(above tan alpha) and a settling damping of 1000 /s (it settles under gravity, the river settles
from its hydrostatic start), then the friction drops to the residual --friction and it slides;
river-bed sediment counts as water, air is neglected (the paper's choices).
"""
import argparse
import csv
import json
import math
import os
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
WIDTH, DEPTH, RISE, AREA = 745.0, 130.0, 110.0, 600.0
FAR_TOP = 80.0  # far bank top above the water [m]
# E = 5.5e7 Pa is soft: a Hertz collision at 4.6 m/s already overlaps 0.125 r, at 30 m/s (the
# slide ramming its own front, held by the water) 0.56 r; the guard stops the run beyond 1 r.
MAX_OVERLAP = 1.0
LONG_WAVE = math.sqrt(9.81 * (DEPTH + 10.0))  # long-wave speed under a 10 m crest [m/s]
NEAR_WALL_TOP = 40.0  # the near-field scene's end wall, above the water [m]
HELD = 3.0  # friction holding the slide before the release (> tan 66.4 deg = 2.29)
# Before the release the slide's velocities and spins are also damped at this rate [1/s]: a
# square-packed layer of round grains is not statically stable on a slope (an upper grain rolls
# off the one below), so friction alone lets it creep; with the damping it creeps < 1 cm/s while
# its contacts load to their gravity equilibrium.
SETTLING = 1000.0
# c0 = 10 max(v, sqrt(g h)) = 357 m/s: the slide's impact speed from Heller & Hager's energy
# balance (26 m/s at 47 deg) and the 36 m/s shallow-water speed bound the flow; the engine's default
# v = sqrt(2 g 130 m) = 50 m/s (water falling the whole depth) would cost 1.4x more steps.
V_EXPECTED = 30.0


def geometry(thickness, far_slope):
    length = AREA / thickness  # slide length along the slope
    if length < RISE:
        raise SystemExit("thickness %g m: a 600 m^2 slide would be shorter than the 110 m rise"
                         % thickness)
    alpha = math.asin(RISE / length)
    beta = math.radians(far_slope)
    return length, alpha, beta


def r(v):
    return round(v, 6)


def config(thickness=4.0, spacing=1.0, friction=0.38, end=48.0, far_slope=35.0, release=2.0,
           interval=0.25, river_end=None):
    length, alpha, beta = geometry(thickness, far_slope)
    ta, tb = math.tan(alpha), math.tan(beta)
    n = (math.sin(alpha), math.cos(alpha))  # slope normal, into the air
    top = (-length * math.cos(alpha), length * math.sin(alpha))
    bank = [[r(-(RISE + 10) / ta), RISE + 10], [r(DEPTH / ta), -DEPTH],
            [r(WIDTH - DEPTH / tb), -DEPTH], [r(WIDTH + FAR_TOP / tb), FAR_TOP]]
    surface = WIDTH  # where the river's surface ends
    if river_end is not None:
        # The near-field scene: the river cut at x = river_end by a vertical wall. A disturbance
        # starting at the entry (x = 0) at the release and running at the long-wave speed
        # sqrt(g (h + a)) (37 m/s with a 10 m crest) comes back from the wall to area A's last
        # gauge (150 m) at release + (2 river_end - 150) / 37 s; the caller chooses river_end so
        # that this is after --end (check_river_end).
        lo = max(DEPTH / ta + 10 * spacing, 160.0)  # beyond area A and the mid area's first gauge
        if not lo < river_end < WIDTH - DEPTH / tb:
            raise SystemExit("--river-end %g m: must lie on the flat bed beyond area A (%.0f to "
                             "%.0f m)" % (river_end, lo, WIDTH - DEPTH / tb))
        bank[2:] = [[r(river_end), -DEPTH], [r(river_end), NEAR_WALL_TOP]]
        surface = river_end
    slide = [[0.0, 0.0], [r(top[0]), r(top[1])],
             [r(top[0] + thickness * n[0]), r(top[1] + thickness * n[1])],
             [r(thickness * n[0]), r(thickness * n[1])]]
    pad = 2 + 3 * spacing  # room for the walls' 3 layers
    x_lo = math.floor(bank[0][0] - pad)
    x_hi = math.ceil(bank[-1][0] + pad)
    echo = release + (2 * surface - 150.0) / LONG_WAVE
    if river_end is not None and echo < end:
        raise SystemExit("--river-end %g m: the wall's reflection would reach area A (x <= 150 m) "
                         "at %.1f s, before --end %g s: move the wall out to at least %.0f m"
                         % (river_end, echo, end, (LONG_WAVE * (end - release) + 150.0) / 2))
    notes = (
        "The 2013 Huangping landslide and its wave (Jinsha River, Xiluodu reservoir), 2D cross-"
        "section after Jiang, Chen & Qiu Sec. 4; generated by tools/huangping.py. River 745 m wide "
        "at the surface (x = 0 to 745 m, still water at z = 0), 130 m deep, flat bed. Slide-side "
        "(left) bank one straight slope at alpha = %.1f deg from the bed to 120 m above the water; "
        "far bank a straight %.0f deg slope up to 80 m (both assumed: the profile is not published). "
        "Slide: a %.0f m thick layer on the slope from the water line to 110 m above it (length "
        "%.1f m, %.0f m^2 = 120 000 m^3 over 200 m of river; thickness and slope tied by the "
        "volume), density 2100 kg/m^3, E = 5.5e7 Pa, nu = 0.3 (G derived, not the paper's E = G), "
        "restitution 0.25, friction %.2f with itself and the bank, K = 1e-4 m/s read as a "
        "hydraulic conductivity, eta = 1 (beta = 98 100 /s, implicit drag), no buoyancy term. The "
        "slide rests on its slope until t = %.1f s, held by a friction of 3 (its peak strength, above "
        "tan alpha) and a settling damping of 1000 /s on its velocities (dynamic relaxation: its "
        "contacts load to equilibrium, it creeps < 1 cm/s), while the river settles from its "
        "hydrostatic start; then the friction drops to the residual value, the damping ends and it "
        "slides; times in summary.json count "
        "from t = 0, the release is at %.1f s. River-bed sediment is water, air is neglected. Wave "
        "gauges every 5 m across the river (areas A: slide entry, mid, B: opposite bank); run-up "
        "on the far bank from x = 700 m (the highest surface particle, same rule as the gauges). "
        "Kernel Wendland C2, not the paper's cubic spline (Eq. 4): with the cubic spline 43 %% of "
        "the water's particles had paired by t = 6 s and 80 %% by 48 s (docs/stability.md)."
        % (math.degrees(alpha), far_slope, thickness, length, AREA, friction, release, release))
    if river_end is not None:
        notes += (
            " Near-field scene: the river is cut at x = %g m by a vertical wall (no far bank, no "
            "area B, no run-up); a wave from the entry at the release, at the long-wave speed "
            "sqrt(g (h + 10 m)) = %.0f m/s, returns from the wall to x = 150 m at %.1f s, after "
            "the end (%g s), so area A sees the full river's wave until then. The weakly "
            "compressible water's sound waves (c0 = 357 m/s) come back from the wall sooner, as "
            "they come back from the far bank in the full river: they are the model's, not the "
            "river's, and their reflections differ in round-off-sized ways (docs/huangping.md)."
            % (river_end, LONG_WAVE, echo, end))
    areas = [{"name": "A", "from": 5.0, "to": 150.0, "step": 5.0},
             {"name": "mid", "from": 155.0, "to": 595.0, "step": 5.0},
             {"name": "B", "from": 600.0, "to": 740.0, "step": 5.0}]
    if river_end is not None:
        areas = [areas[0], {"name": "mid", "from": 155.0,
                            "to": 5.0 * math.floor((river_end - 5.0) / 5.0), "step": 5.0}]
    gauges = {"areas": areas, "interval": 0.05, "every_step": False, "window": end,
              "still_water_level": 0.0}
    if river_end is None:
        gauges["runup"] = {"from": 700.0, "to": r(bank[-1][0])}
    gauges["slide"] = "slide"
    return {
        "notes": notes,
        "dimension": 2,
        "spacing": spacing,
        "kernel": "wendland_c2",
        "h_over_dx": 1.3,
        "gravity": [0.0, -9.81],
        "domain": {"min": [x_lo, -DEPTH - pad], "max": [x_hi, RISE + 10 + pad]},
        "time": {"end": end},
        "output": {"interval": interval, "checkpoint_interval": 5.0},
        "sets": {
            "fluid": {"density": 1000.0,
                      "blocks": [{"min": [-1.0, -DEPTH], "max": [surface + 1.0, 0.0]}]},
            "walls": {"density": 1000.0,
                      "polylines": [{"points": bank, "solid_side": "right"}]},
            "slide": {"density": 2100.0, "polygons": [{"points": slide}]},
        },
        "modules": {
            "sph": {"wcsph": {"expected_max_velocity": V_EXPECTED}},
            "dem": {"hertz_mindlin": {
                "materials": {"slide": {"youngs_modulus": 5.5e7, "poisson": 0.3},
                              "walls": {"rigid": True}},
                "release_time": release,
                "settling_damping": SETTLING,
                "max_overlap": MAX_OVERLAP,
                "interactions": [
                    {"sets": ["slide", "slide"], "friction": friction, "restitution": 0.25,
                     "held_friction": HELD},
                    {"sets": ["slide", "walls"], "friction": friction, "restitution": 0.25,
                     "held_friction": HELD}]}},
            "coupling": {"darcy": {"permeability": 1e-4, "eta": 1.0}},
            "probes": {"wave_gauges": gauges},
        },
    }


# The columns of docs/huangping_sensitivity.csv: one row per run, as the docs' table shows it.
FIELDS = ["case", "kernel", "spacing_m", "thickness_m", "slope_deg", "friction", "simulated_to_s",
          "status", "slide_entry_velocity_m_s", "A_max_wave_amplitude_m", "A_max_wave_height_m",
          "B_max_wave_amplitude_m", "B_max_wave_height_m", "max_runup_m", "max_runup_time_s",
          "wall_time_s", "threads"]


def engine_run(args, name, sets):
    """Runs one case; returns its row (FIELDS) and prints the engine's last error if it failed."""
    out = os.path.join(args.out, name)
    cmd = [args.engine, "--out", out, "--overwrite", "--threads", str(args.threads)]
    cfg = os.path.join(args.out, name + ".json")
    os.makedirs(args.out, exist_ok=True)
    with open(cfg, "w") as f:
        json.dump(config(**sets), f, indent=1)
    cmd += ["--config", cfg]
    t0 = time.time()
    res = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.time() - t0
    row = dict(case=name, spacing_m=sets["spacing"], thickness_m=sets["thickness"],
               friction=sets["friction"], wall_time_s=round(wall, 1), threads=args.threads,
               slope_deg=round(math.degrees(geometry(sets["thickness"], 35.0)[1]), 1))
    try:
        with open(os.path.join(out, "summary.json")) as f:
            s = json.load(f)
    except (OSError, ValueError):
        s = {}
    row["status"] = s.get("status", "failed (exit %d)" % res.returncode)
    row["kernel"] = s.get("modules", {}).get("sph/wcsph", {}).get("kernel", "")
    row["simulated_to_s"] = s.get("simulated_time", "")
    for k in ("slide_entry_velocity_m_s", "max_runup_m", "max_runup_time_s"):
        row[k] = s.get(k, "")
    for a in ("A", "B"):
        area = s.get("areas", {}).get(a, {})
        for k in ("max_wave_amplitude_m", "max_wave_height_m"):
            row["%s_%s" % (a, k)] = area.get(k, "")
    if res.returncode != 0 and res.stderr.strip():
        print(res.stderr.strip().splitlines()[-1], file=sys.stderr)
    print(json.dumps(row), flush=True)
    return row


def run_case(args):
    """One run with the given settings; appends its row to --csv (a header first if new)."""
    if os.path.exists(args.csv):
        with open(args.csv, newline="") as f:
            head = next(csv.reader(f), [])
        if head != FIELDS:
            sys.exit("%s: its columns are not this tool's (%s): give another --csv"
                     % (args.csv, ",".join(FIELDS)))
    sets = dict(thickness=args.thickness, spacing=args.spacing, friction=args.friction,
                end=args.end)
    name = args.name or "t%g_mu%g_dx%g" % (args.thickness, args.friction, args.spacing)
    row = engine_run(args, name, sets)
    new = not os.path.exists(args.csv)
    with open(args.csv, "a", newline="") as f:
        w = csv.DictWriter(f, fieldnames=FIELDS)
        if new:
            w.writeheader()
        w.writerow(row)


def window_maxima(run, x0, x1, until):
    """Amplitude (highest elevation) and height (at one gauge, its highest elevation minus its
    lowest, the engine's crest-to-trough range) over the gauges x0 <= x <= x1 and t <= until, from
    RUN/wave_gauges.csv; returns dict(amplitude_m, time_s, x_m, height_m)."""
    with open(os.path.join(run, "wave_gauges.csv")) as f:
        rows = list(csv.reader(f))
    head, data = rows[0], [r for r in rows[1:] if float(r[0]) <= until]
    best = dict(amplitude_m=-math.inf, time_s=math.nan, x_m=math.nan, height_m=0.0)
    for k, name in enumerate(head[1:], start=1):
        x = float(name[len("eta_x"):-len("_m")])
        if not x0 <= x <= x1:
            continue
        series = [(float(r[0]), float(r[k])) for r in data if r[k] != ""]
        if not series:
            continue
        c = max(range(len(series)), key=lambda i: series[i][1])
        t, crest = series[c]
        if crest > best["amplitude_m"]:
            best.update(amplitude_m=crest, time_s=t, x_m=x)
        best["height_m"] = max(best["height_m"], crest - min(e for _, e in series))
    return best


def window(args):
    w = window_maxima(args.run, args.x0, args.x1, args.until)
    print("gauges %g-%g m, t <= %g s: amplitude %.2f m (x = %g m, t = %.2f s), height %.2f m"
          % (args.x0, args.x1, args.until, w["amplitude_m"], w["x_m"], w["time_s"], w["height_m"]))


def plot(args):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    with open(os.path.join(args.run, "summary.json")) as f:
        s = json.load(f)
    with open(os.path.join(args.run, "wave_gauges.csv")) as f:
        rows = list(csv.reader(f))
    head, data = rows[0], rows[1:]
    t = [float(d[0]) for d in data]
    fig, ax = plt.subplots(3, 1, figsize=(9, 10))
    for x in (20.0, 100.0, 370.0, 600.0, 740.0):
        col = head.index("eta_x%.3f_m" % x)
        pts = [(ti, float(d[col])) for ti, d in zip(t, data) if d[col] != ""]
        ax[0].plot([p[0] for p in pts], [p[1] for p in pts], label="x = %g m" % x)
    ax[0].set_xlabel("t [s]")
    ax[0].set_ylabel("elevation [m]")
    ax[0].legend(fontsize=8)
    ax[0].set_title("wave gauges (still water at 0; the slide is released at t = 2 s)")
    xs = [float(h[5:-2]) for h in head[1:]]
    hi = [max((float(d[k + 1]) for d in data if d[k + 1] != ""), default=float("nan"))
          for k in range(len(xs))]
    lo = [min((float(d[k + 1]) for d in data if d[k + 1] != ""), default=float("nan"))
          for k in range(len(xs))]
    ax[1].plot(xs, hi, label="highest crest")
    ax[1].plot(xs, lo, label="deepest trough")
    ax[1].plot(xs, [a - b for a, b in zip(hi, lo)], label="crest to trough")
    ax[1].set_xlabel("x [m] (slide entry at 0, far bank water line at 745)")
    ax[1].set_ylabel("[m]")
    ax[1].legend(fontsize=8)
    with open(os.path.join(args.run, "runup.csv")) as f:
        ru = [row for row in csv.reader(f)][1:]
    ax[2].plot([float(q[0]) for q in ru if q[1]], [float(q[1]) for q in ru if q[1]])
    ax[2].set_xlabel("t [s]")
    ax[2].set_ylabel("water level on the far bank [m]")
    ax[2].set_title("run-up: max %.1f m at %.1f s" % (s.get("max_runup_m", float("nan")),
                                                      s.get("max_runup_time_s", float("nan"))))
    fig.tight_layout()
    fig.savefig(args.png, dpi=110)
    print("wrote", args.png)


def near_field(args):
    """Area A of several runs side by side: each gauge's highest crest, deepest trough and their
    difference along x = 5-150 m to --until, and the elevation at --x against time."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(2, 1, figsize=(9, 8))
    labels = args.labels or [os.path.basename(os.path.normpath(r)) for r in args.runs]
    if len(labels) != len(args.runs):
        sys.exit("--labels: one per run (%d runs, %d labels)" % (len(args.runs), len(labels)))
    for run, label in zip(args.runs, labels):
        with open(os.path.join(run, "wave_gauges.csv")) as f:
            rows = list(csv.reader(f))
        head, data = rows[0], [d for d in rows[1:] if float(d[0]) <= args.until]
        xs, hi, lo = [], [], []
        for k, name in enumerate(head[1:], start=1):
            x = float(name[len("eta_x"):-len("_m")])
            vals = [float(d[k]) for d in data if d[k] != ""]
            if 5.0 <= x <= 150.0 and vals:
                xs.append(x), hi.append(max(vals)), lo.append(min(vals))
        line, = ax[0].plot(xs, [a - b for a, b in zip(hi, lo)], label=label + ": crest to trough")
        ax[0].plot(xs, hi, "--", color=line.get_color(), lw=0.8)
        ax[0].plot(xs, lo, ":", color=line.get_color(), lw=0.8)
        col = head.index("eta_x%.3f_m" % args.x)
        pts = [(float(d[0]), float(d[col])) for d in data if d[col] != ""]
        ax[1].plot([p[0] for p in pts], [p[1] for p in pts], color=line.get_color(), label=label)
    ax[0].axhline(20.0, color="k", lw=0.6)
    ax[0].text(6, 20.4, "observed: more than 20 m", fontsize=8)
    ax[0].set_ylim(top=24.0)
    ax[0].set_xlabel("x [m] (area A, the slide's entry at 0)")
    ax[0].set_ylabel("[m]")
    ax[0].set_title("area A to t = %g s: crest to trough (solid), highest crest (dashed), deepest "
                    "trough (dotted)" % args.until, fontsize=9)
    ax[0].legend(fontsize=7, loc="lower right")
    ax[1].set_xlabel("t [s] (the slide is released at t = 2 s)")
    ax[1].set_ylabel("elevation at x = %g m [m]" % args.x)
    ax[1].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(args.png, dpi=110)
    print("wrote", args.png)


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    sub = p.add_subparsers(dest="cmd", required=True)
    c = sub.add_parser("config")
    c.add_argument("--thickness", type=float, default=4.0)
    c.add_argument("--spacing", type=float, default=1.0)
    c.add_argument("--friction", type=float, default=0.38)
    c.add_argument("--end", type=float, default=48.0)
    c.add_argument("--far-slope", type=float, default=35.0)
    c.add_argument("--release", type=float, default=2.0)
    c.add_argument("--interval", type=float, default=0.25)
    c.add_argument("--river-end", type=float, default=None,
                   help="the near-field scene: the river cut at this x [m] by a vertical wall")
    s = sub.add_parser("run")
    s.add_argument("--name")
    s.add_argument("--thickness", type=float, default=4.0)
    s.add_argument("--friction", type=float, default=0.38)
    s.add_argument("--spacing", type=float, default=1.0)
    s.add_argument("--end", type=float, default=48.0)
    s.add_argument("--out", default="/tmp/huangping_sensitivity")
    s.add_argument("--csv", default=os.path.join(ROOT, "docs", "huangping_sensitivity.csv"))
    s.add_argument("--engine", default=os.path.join(ROOT, "build", "apps", "upm-engine"))
    s.add_argument("--threads", type=int, default=os.cpu_count())
    w = sub.add_parser("window")
    w.add_argument("run")
    w.add_argument("--x0", type=float, default=600.0)
    w.add_argument("--x1", type=float, default=740.0)
    w.add_argument("--until", type=float, default=42.0)
    g = sub.add_parser("plot")
    g.add_argument("run")
    g.add_argument("--png", default=os.path.join(ROOT, "docs", "huangping_waves.png"))
    n = sub.add_parser("near")
    n.add_argument("runs", nargs="+")
    n.add_argument("--labels", nargs="+")
    n.add_argument("--x", type=float, default=50.0)
    n.add_argument("--until", type=float, default=17.0)
    n.add_argument("--png", default=os.path.join(ROOT, "docs", "huangping_near_field.png"))
    a = p.parse_args()
    if a.cmd == "config":
        json.dump(config(a.thickness, a.spacing, a.friction, a.end, a.far_slope, a.release,
                         a.interval, a.river_end), sys.stdout, indent=2)
        sys.stdout.write("\n")
    elif a.cmd == "run":
        run_case(a)
    elif a.cmd == "window":
        window(a)
    elif a.cmd == "near":
        near_field(a)
    else:
        plot(a)


if __name__ == "__main__":
    main()
