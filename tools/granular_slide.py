#!/usr/bin/python3
"""NTHMP landslide benchmark 5 (configs/nthmp_bp5_d10mm.json): each run's four wave gauges against
Viroulet et al. (2014), tests/reference/nthmp_bp5_viroulet_2014_d10mm.csv.

  tools/granular_slide.py compare RUN_DIR [RUN_DIR ...] [--csv OUT.csv]   one row per run and gauge
  tools/granular_slide.py plot RUN_DIR [RUN_DIR ...] --png OUT.png [--labels L ...]
                                                      the four gauges, measured and simulated (one line per run)
  tools/granular_slide.py rough-config CONFIG OUT.json [--bead D]
                                                      the scene with a rough slope (docs/granular_slides.md)

Times count from the release (/modules/dem/hertz_mindlin/release_time of the run's resolved
config). At each gauge, over 0 <= t <= 2 s after the release: the first crest is the largest
elevation and its time the arrival (in these records the first wave is the highest); the first
trough is the smallest elevation after that crest. The same rule is applied to the measurement
(sampled every 0.01 s) and to the run (`wave_gauges.csv`, every step of the probe's interval),
each record first taken through a running median over +-MEDIAN_HALF_WIDTH s (3 samples of the
measurement, 3-5 of a run's record, whose rows are about 0.005 s apart). The highest-particle
gauge reads a single fluid particle thrown above the surface as a one-sample spike of up to 25 %
of a crest, which a laboratory wave gauge does not see; on the smooth measured records the median
moves the WG1 crest from 2.27 to 2.26 cm and no other crest, arrival or trough. (A time window,
not a sample count as in scipy's medfilt: a run's rows are not evenly spaced.) The charts show
the records as read, spikes and all.

More columns, not in the benchmark's bands: the wave height (crest minus trough), which does not
depend on where the still surface is; the first crest's volume per unit width (sqrt(g h) times
the time integral of its elevation over its positive phase, above the still level: the run's
level at the release, the measurement's zero), how much water the wave carries; and the run's
still level at the release (its mean elevation over the last LEVEL_WINDOW s before it), where the
water settled during the hold. The
elevations are measured from z = 0 on both sides (the experiment's gauges were zeroed in still
water before the gate opened), so a level off zero adds to the run's crests and troughs alike.
"""
import argparse
import csv
import json
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import upm_analysis as ua  # noqa: E402

REFERENCE = "nthmp_bp5_viroulet_2014_d10mm.csv"
GAUGES = [0.45, 0.75, 1.05, 1.35]
WINDOW = 2.0
DEPTH = 0.150  # the still water's depth [m]: the long-wave speed sqrt(g DEPTH) of crest_volume
LEVEL_WINDOW = 0.05
MEDIAN_HALF_WIDTH = 0.01  # [s]: the running median's reach either side of a sample


def measured():
    """Gauge -> [(t, eta_m)] of the measurement."""
    rows = ua.reference_rows(REFERENCE)
    return {x: [(r[0], r[k + 1] / 100.0) for r in rows] for k, x in enumerate(GAUGES)}


def simulated(run):
    """Gauge -> [(t after the release, eta_m)] of a run."""
    with open(os.path.join(run, "resolved_config.json")) as f:
        release = json.load(f)["modules"]["dem"]["hertz_mindlin"]["release_time"]
    with open(os.path.join(run, "wave_gauges.csv")) as f:
        rows = list(csv.DictReader(f))
    # A run still going (or stopped early) has gauges that end before the window does: its
    # crest and trough would be read from a part of the record, so it is refused.
    last = float(rows[-1]["time_s"]) - release if rows else -math.inf
    if last < WINDOW - 1e-9:
        sys.exit("%s: the gauges end %.3f s after the release, before the %.1f s compared: the run "
                 "is still going or stopped early (its log says which)" % (run, last, WINDOW))
    out = {}
    for x in GAUGES:
        col = "eta_x%.3f_m" % x
        out[x] = [(float(r["time_s"]) - release, float(r[col])) for r in rows
                  if r[col] not in ("", "nan")]
    return out


def median_filtered(series, half_width=MEDIAN_HALF_WIDTH):
    """One gauge's [(t, eta)] with each eta replaced by the median of the samples within
    +-half_width of its time (a sample alone in its reach keeps its value)."""
    out, a, b = [], 0, 0
    for t, _ in series:
        while series[a][0] < t - half_width - 1e-12:
            a += 1
        while b < len(series) and series[b][0] <= t + half_width + 1e-12:
            b += 1
        reach = sorted(e for _, e in series[a:b])
        n = len(reach)
        out.append((t, reach[n // 2] if n % 2 else 0.5 * (reach[n // 2 - 1] + reach[n // 2])))
    return out


def measures(series):
    """(crest, its time, trough) of one gauge's [(t, eta)] over the window, the record taken
    through the running median first."""
    w = [(t, e) for t, e in median_filtered(series) if 0.0 <= t <= WINDOW]
    t_crest, crest = max(w, key=lambda p: p[1])
    trough = min(e for t, e in w if t > t_crest)
    return crest, t_crest, trough


def level_at_release(series):
    """Mean elevation of one gauge's [(t after the release, eta)] over -LEVEL_WINDOW <= t < 0."""
    w = [e for t, e in series if -LEVEL_WINDOW - 1e-12 <= t < 0.0]
    return sum(w) / len(w) if w else math.nan


def crest_volume(series, level=0.0):
    """Volume of one gauge's first crest per unit width [m^2]: sqrt(g DEPTH) times the time
    integral of its elevation above `level` over its positive phase (the samples around the crest
    that stay above the level, within the window, as trapezoids, and the triangles out to where the
    record crosses the level on either side), the record taken through the running median first."""
    w = [(t, e - level) for t, e in median_filtered(series) if 0.0 <= t <= WINDOW]
    k = max(range(len(w)), key=lambda i: w[i][1])
    a, b = k, k
    while a > 0 and w[a - 1][1] > 0:
        a -= 1
    while b < len(w) - 1 and w[b + 1][1] > 0:
        b += 1
    area = sum(0.5 * (w[i][1] + w[i + 1][1]) * (w[i + 1][0] - w[i][0]) for i in range(a, b))
    for inner, outer in ((a, a - 1), (b, b + 1)):  # out to the crossing
        if 0 <= outer < len(w):
            (ti, ei), (to, eo) = w[inner], w[outer]
            area += 0.5 * ei * abs(to - ti) * ei / (ei - eo)
    return math.sqrt(9.81 * DEPTH) * area


def compare(runs, csv_path):
    meas = measured()
    ref = {x: measures(s) for x, s in meas.items()}
    ref_volume = {x: crest_volume(s) for x, s in meas.items()}
    rows = []
    for run in runs:
        sim = simulated(run)
        for x in GAUGES:
            c, t, tr = measures(sim[x])
            mc, mt, mtr = ref[x]
            rows.append({"run": os.path.basename(os.path.normpath(run)), "gauge_x_m": x,
                         "crest_cm": round(100 * c, 3), "measured_crest_cm": round(100 * mc, 3),
                         "crest_error": round(c / mc - 1, 4),
                         "arrival_s": round(t, 3), "measured_arrival_s": round(mt, 3),
                         "arrival_error_s": round(t - mt, 3),
                         "trough_cm": round(100 * tr, 3), "measured_trough_cm": round(100 * mtr, 3),
                         "trough_error": round(tr / mtr - 1, 4),
                         "height_cm": round(100 * (c - tr), 3),
                         "measured_height_cm": round(100 * (mc - mtr), 3),
                         "height_error": round((c - tr) / (mc - mtr) - 1, 4),
                         "level_at_release_mm": round(1000 * level_at_release(sim[x]), 2)})
            volume = crest_volume(sim[x], level_at_release(sim[x]))
            rows[-1].update({"crest_volume_cm2": round(1e4 * volume, 2),
                             "measured_crest_volume_cm2": round(1e4 * ref_volume[x], 2),
                             "crest_volume_error": round(volume / ref_volume[x] - 1, 4)})
            r = rows[-1]
            print("%-22s x = %.2f m: crest %+.0f %%, arrival %+.3f s, trough %+.0f %%; height %+.0f %%, "
                  "crest volume %+.0f %%, level at the release %+.2f mm" % (
                      r["run"], x, 100 * r["crest_error"], r["arrival_error_s"],
                      100 * r["trough_error"], 100 * r["height_error"],
                      100 * r["crest_volume_error"], r["level_at_release_mm"]))
    if csv_path:
        ua.write_rows(csv_path, rows, list(rows[0].keys()))


def plot(runs, png, labels=None):
    """The four gauges, measured against each run (one line per run, labelled by its directory
    name or `labels`)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    ref = measured()
    labels = labels or [os.path.basename(os.path.normpath(r)) for r in runs]
    fig, axes = plt.subplots(len(GAUGES), 1, figsize=(8, 9), sharex=True)
    for ax, x in zip(axes, GAUGES):
        ax.plot([t for t, _ in ref[x]], [100 * e for _, e in ref[x]], "k-", lw=1.6,
                label="Viroulet et al. (2014)")
        ax.set_ylabel("WG at %.2f m\nelevation [cm]" % x)
        ax.axhline(0, color="0.7", lw=0.5)
        ax.grid(alpha=0.3)
    for k, (run, label) in enumerate(zip(runs, labels)):
        sim = simulated(run)
        for ax, x in zip(axes, GAUGES):
            s = [(t, 100 * e) for t, e in sim[x] if 0 <= t <= WINDOW]
            ax.plot([t for t, _ in s], [e for _, e in s], "C%d-" % k, lw=1.0,
                    label="UPM, " + label if len(runs) > 1 else "UPM")
    axes[0].legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("time after the release [s]")
    axes[-1].set_xlim(0, WINDOW)
    # Several runs: their labels are the legend's.
    fig.suptitle("NTHMP benchmark 5, 10 mm beads" + (": " + labels[0] if len(runs) == 1 else ""))
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    print("wrote", png)


def rough_config(config, out, bead=0.01):
    """Write CONFIG with a rough slope: a row of fixed beads of diameter `bead` along the scene's
    one sloping wall segment, the segment moved `bead` into the solid so that the beads' tops are
    the old plane, and the new set's interactions those of the grains."""
    with open(config) as f:
        cfg = json.load(f)
    walls = cfg["sets"]["walls"]["polylines"]
    slopes = [(k, i) for k, pl in enumerate(walls) for i in range(len(pl["points"]) - 1)
              if all(abs(pl["points"][i + 1][d] - pl["points"][i][d]) > 1e-12 for d in (0, 1))]
    if len(slopes) != 1:
        sys.exit("rough-config: %s has %d sloping wall segments, not one" % (config, len(slopes)))
    k, i = slopes[0]
    pts = [list(map(float, q)) for q in walls[k]["points"]]
    a, b = pts[i], pts[i + 1]
    length = math.hypot(b[0] - a[0], b[1] - a[1])
    t = [(b[0] - a[0]) / length, (b[1] - a[1]) / length]
    side = walls[k].get("solid_side", "right")
    # The normal into the solid: right of the direction of travel for "right", else left.
    n = [t[1], -t[0]] if side == "right" else [-t[1], t[0]]

    def moved(p, q, r):
        """Where the line through p and q, shifted by `bead` along n, meets the segment q-r's line."""
        p2 = [p[0] + bead * n[0], p[1] + bead * n[1]]
        d1 = [q[0] - p[0], q[1] - p[1]]
        d2 = [r[0] - q[0], r[1] - q[1]]
        den = d1[0] * d2[1] - d1[1] * d2[0]
        s_ = ((q[0] - p2[0]) * d2[1] - (q[1] - p2[1]) * d2[0]) / den
        return [p2[0] + s_ * d1[0], p2[1] + s_ * d1[1]]

    if i == 0 or i + 2 >= len(pts):
        sys.exit("rough-config: the sloping segment must have a wall segment at each end")
    a2 = moved(b, a, pts[i - 1])
    b2 = moved(a, b, pts[i + 2])
    pts[i], pts[i + 1] = a2, b2
    walls[k]["points"] = pts
    # One row of beads along the old plane, a diameter apart, their centres half one below it,
    # less those that the engine would drop for touching the polyline's other segments (closer
    # than half their spacing: at the ends, the left wall and the bed).
    def distance(p, q, r):
        d = [r[0] - q[0], r[1] - q[1]]
        u = max(0.0, min(1.0, ((p[0] - q[0]) * d[0] + (p[1] - q[1]) * d[1]) /
                         (d[0] ** 2 + d[1] ** 2)))
        return math.hypot(p[0] - q[0] - u * d[0], p[1] - q[1] - u * d[1])

    others = [(pts[m], pts[m + 1]) for m in range(len(pts) - 1) if m != i]
    beads = []
    for j in range(int(round(length / bead))):
        c = [a[0] + (j + 0.5) * bead * t[0] + 0.5 * bead * n[0],
             a[1] + (j + 0.5) * bead * t[1] + 0.5 * bead * n[1]]
        if all(distance(c, q, r) >= 0.5 * bead * (1 - 1e-9) for q, r in others):
            beads.append({"position": c})
    count = len(beads)
    cfg["sets"]["slide"] = {
        "notes": "the rough slope: %d fixed beads of %g m in a row along the slope, their tops on "
                 "the old plane (tools/granular_slide.py rough-config)" % (count, bead),
        "density": cfg["sets"]["grains"]["density"], "spacing": bead,
        "rigid": {"translation": "none", "rotation": False}, "points": beads}
    hm = cfg["modules"]["dem"]["hertz_mindlin"]
    hm["materials"]["slide"] = dict(hm["materials"]["grains"])
    added = []
    for it in hm["interactions"]:
        pair = sorted(it["sets"])
        if pair == ["grains", "grains"]:
            added.append(dict(it, sets=["grains", "slide"]))
            added.append(dict(it, sets=["slide", "slide"]))
        elif pair == ["grains", "walls"]:
            added.append(dict(it, sets=["slide", "walls"]))
    hm["interactions"] += added
    with open(out, "w") as f:
        json.dump(cfg, f, indent=2)
        f.write("\n")
    print("wrote %s: %d beads of %g m along the slope %s-%s, the wall moved %g m into the solid" %
          (out, count, bead, a, b, bead))


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    sub = p.add_subparsers(dest="cmd", required=True)
    c = sub.add_parser("compare")
    c.add_argument("runs", nargs="+")
    c.add_argument("--csv", default=None)
    g = sub.add_parser("plot", help="the four gauges, measured against one run or several")
    g.add_argument("runs", nargs="+")
    g.add_argument("--png", required=True)
    g.add_argument("--labels", nargs="+", default=None,
                   help="one per run (default: the runs' directory names)")
    r = sub.add_parser("rough-config", help="write the scene with a rough slope of fixed beads")
    r.add_argument("config")
    r.add_argument("out")
    r.add_argument("--bead", type=float, default=0.01, help="the beads' diameter [m]")
    a = p.parse_args()
    if a.cmd == "compare":
        compare(a.runs, a.csv)
    elif a.cmd == "rough-config":
        rough_config(a.config, a.out, a.bead)
    else:
        if a.labels and len(a.labels) != len(a.runs):
            p.error("--labels: %d given for %d runs" % (len(a.labels), len(a.runs)))
        plot(a.runs, a.png, a.labels)


if __name__ == "__main__":
    main()
