#!/usr/bin/python3
"""The angle at which a scene's grains come to rest: a dry column of them collapsing in a box, the
flank of its deposit measured. It calibrates a 2D scene's rolling resistance against the beads'
angle of repose (2D discs roll where 3D beads interlock: docs/granular_slides.md).

  tools/repose_angle.py scene CONFIG --rolling MU_R --out SCENE.json   # the collapse of CONFIG's grains
  tools/repose_angle.py measure RUN [RUN ...]                          # its deposit's flank angle
  tools/repose_angle.py calibrate CONFIG --rolling 0.1 0.2 0.3 --target 24 --out DIR

The collapse: a column W x W (--width, 0.2 m) of CONFIG's grains set (its spacing, density and
DEM material, and the interactions of the grains with each other and with the walls, the rolling
friction replaced by MU_R) against the left wall of a box 5 W long, held and released as CONFIG's
hold and release, to --end s (2.5). No water, no side walls (their friction alone holds such a
column up). The flank: the top of the deposit in columns one grain wide (a column counts where it
holds at least two grains, so one that rolled away does not), its heights between 0.15 and 0.85 of
the deposit's, right of its summit, fitted by a line; the angle is that line's slope.
A collapse is chaotic: runs that differ only in their time steps come to rest 3-6 deg apart, so
calibrate runs each rolling friction at /time/cfl 0.19, 0.20 and 0.21 and takes the mean.
"""
import argparse
import json
import math
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import upm_analysis as ua  # noqa: E402

CFLS = (0.19, 0.20, 0.21)  # the repeats of calibrate: runs that differ in their time steps alone


def collapse_scene(cfg, rolling, width=0.2, end=2.5, set_name="grains"):
    """The collapse scene (a dict) of cfg's grains, rolling friction `rolling` on every pair."""
    g = cfg["sets"][set_name]
    d = g.get("spacing", cfg["spacing"])
    dem = cfg["modules"]["dem"]["hertz_mindlin"]
    pairs = []
    for i in dem["interactions"]:
        if set_name in i["sets"] and all(s in (set_name, "walls") for s in i["sets"]):
            p = dict(i)
            p["rolling_friction"] = rolling
            pairs.append(p)
    hold = {k: dem[k] for k in ("release_time", "settling_damping") if k in dem}
    length = 5 * width
    return {
        "notes": "tools/repose_angle.py: a dry column of the grains of a scene collapsing in a box",
        "dimension": 2,
        "spacing": d,
        "gravity": cfg["gravity"],
        "domain": {"min": [-0.25 * width, -0.25 * width], "max": [length + 0.25 * width, 1.75 * width]},
        "time": {"end": end},
        "output": {"interval": end / 10},
        "sets": {
            set_name: {"density": g["density"], "blocks": [{"min": [0.0, 0.0], "max": [width, width]}]},
            "walls": {"density": 1000.0, "tanks": [{"min": [0.0, 0.0], "max": [length, 1.5 * width]}]},
        },
        "modules": {"dem": {"hertz_mindlin": dict(
            {"materials": {set_name: dem["materials"][set_name], "walls": {"rigid": True}},
             "interactions": pairs}, **hold)}},
    }


def flank_angle(x, z, d):
    """(angle in degrees, deposit height, columns fitted) of grains at (x, z), diameter d."""
    x, z = np.asarray(x), np.asarray(z)
    edges = np.arange(x.min() - 0.5 * d, x.max() + d, d)
    tops = []
    for a in edges:
        m = (x >= a) & (x < a + d)
        tops.append(z[m].max() + 0.5 * d if m.sum() >= 2 else 0.0)
    tops = np.array(tops)
    height = tops.max()
    right = np.arange(len(tops)) > np.argmax(tops)
    sel = right & (tops > 0.15 * height) & (tops < 0.85 * height)
    if sel.sum() < 2:
        return math.nan, height, int(sel.sum())
    slope = np.polyfit(edges[sel] + 0.5 * d, tops[sel], 1)[0]
    return math.degrees(math.atan(-slope)), height, int(sel.sum())


def measure(run):
    """(angle, height, columns, kinetic measure sum v^2) of a collapse run's last frame."""
    with open(os.path.join(run, "resolved_config.json")) as f:
        cfg = json.load(f)
    name = next(n for n in cfg["sets"] if n != "walls")
    d = cfg["sets"][name].get("spacing", cfg["spacing"])
    pts, data = ua.read_vtu(ua.series(run, name)[-1][1], ("velocity",))
    angle, height, cols = flank_angle(pts[:, 0], pts[:, 1], d)
    return angle, height, cols, float((data["velocity"] ** 2).sum())


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    s = sub.add_parser("scene")
    s.add_argument("config")
    s.add_argument("--rolling", type=float, required=True)
    s.add_argument("--width", type=float, default=0.2)
    s.add_argument("--end", type=float, default=2.5)
    s.add_argument("--out", required=True)
    m = sub.add_parser("measure")
    m.add_argument("runs", nargs="+")
    c = sub.add_parser("calibrate")
    c.add_argument("config")
    c.add_argument("--rolling", type=float, nargs="+", required=True)
    c.add_argument("--target", type=float, required=True, help="the beads' angle of repose [deg]")
    c.add_argument("--width", type=float, default=0.2)
    c.add_argument("--end", type=float, default=2.5)
    c.add_argument("--out", required=True)
    a = ap.parse_args()
    if a.cmd == "scene":
        with open(a.config) as f:
            cfg = json.load(f)
        with open(a.out, "w") as f:
            json.dump(collapse_scene(cfg, a.rolling, a.width, a.end), f, indent=2)
        return
    if a.cmd == "measure":
        for run in a.runs:
            angle, height, cols, ke = measure(run)
            print("%s: flank %.1f deg over %d columns, deposit %.3f m high, sum v^2 %.2g m^2/s^2"
                  % (run, angle, cols, height, ke))
        return
    ua.require_engine()
    with open(a.config) as f:
        cfg = json.load(f)
    os.makedirs(a.out, exist_ok=True)
    rows = []
    for mu in a.rolling:
        scene = os.path.join(a.out, "collapse_rolling%g.json" % mu)
        with open(scene, "w") as f:
            json.dump(collapse_scene(cfg, mu, a.width, a.end), f, indent=2)
        angles = []
        for cfl in CFLS:
            run = os.path.join(a.out, "rolling%g_cfl%g" % (mu, cfl))
            rc, _, err, _ = ua.run_engine(scene, ["/time/cfl=%g" % cfl], run)
            if rc != 0:
                raise SystemExit("error: the collapse at rolling friction %g failed:\n%s" % (mu, err))
            angles.append(measure(run)[0])
        rows.append((mu, float(np.mean(angles))))
        print("rolling friction %g: flank %.1f deg (cfl %s: %s deg)"
              % (mu, rows[-1][1], " / ".join("%g" % c for c in CFLS),
                 " / ".join("%.1f" % x for x in angles)))
    for (m0, a0), (m1, a1) in zip(rows, rows[1:]):
        if (a0 - a.target) * (a1 - a.target) <= 0 and a1 != a0:
            mu = m0 + (a.target - a0) * (m1 - m0) / (a1 - a0)
            print("the beads' %g deg between %g and %g: rolling friction %.3f (linear)" % (a.target, m0, m1, mu))
            return
    print("the beads' %g deg is not between the angles measured" % a.target)


if __name__ == "__main__":
    main()
