#!/usr/bin/python3
"""NTHMP benchmark 5 (configs/nthmp_bp5_d10mm.json) against Viroulet et al. (2014), measured with
tools/granular_slide.py's rule (one implementation for the tool and the test).

  test_granular_slide.py --spacing DX --crest C --arrival A --trough T

runs the shipped scene at spacing DX (UPM_ENGINE_EXE, 2 threads) and asserts at each of the four
gauges: |crest / measured - 1| <= C, |arrival - measured| <= A [s], |trough / measured - 1| <= T.
ctest runs it twice (tests/CMakeLists.txt): at the shipped 2.5 mm with the issue's bands (label
validation) and at 10 mm in the default suite with the bands that spacing is known to meet
(docs/granular_slides.md, resolution), so that a change of the drag, the DEM or the gauges that moves
the wave shows there.
"""
import argparse
import os
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "tools"))
import granular_slide as gs  # noqa: E402

CONFIG = os.path.join(HERE, "..", "configs", "nthmp_bp5_d10mm.json")


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--spacing", type=float, required=True)
    p.add_argument("--crest", type=float, required=True)
    p.add_argument("--arrival", type=float, required=True)
    p.add_argument("--trough", type=float, required=True)
    a = p.parse_args()
    engine = os.environ.get("UPM_ENGINE_EXE", os.path.join(HERE, "..", "build", "apps",
                                                           "upm-engine"))
    ref = {x: gs.measures(s) for x, s in gs.measured().items()}
    failures = []
    with tempfile.TemporaryDirectory() as out:
        # The shipped scene as a user runs it (its frame interval too: the steps are shortened to
        # land on the frames, and the collapse is sensitive to such changes, docs/granular_slides.md).
        subprocess.run([engine, "--config", CONFIG, "--set", "/spacing=%g" % a.spacing,
                        "--threads", "2", "--out", out],
                       check=True, stdout=subprocess.DEVNULL)
        sim = gs.simulated(out)
        for x in gs.GAUGES:
            c, t, tr = gs.measures(sim[x])
            mc, mt, mtr = ref[x]
            errors = (c / mc - 1, t - mt, tr / mtr - 1)
            print("x = %.2f m: crest %.2f / %.2f cm (%+.0f %%), arrival %.3f / %.3f s (%+.3f s), "
                  "trough %.2f / %.2f cm (%+.0f %%)" % (x, 100 * c, 100 * mc, 100 * errors[0], t,
                                                       mt, errors[1], 100 * tr, 100 * mtr,
                                                       100 * errors[2]))
            for name, err, tol in zip(("crest", "arrival", "trough"), errors,
                                      (a.crest, a.arrival, a.trough)):
                if not abs(err) <= tol:
                    failures.append("x = %.2f m: %s off by %+.3f (allowed %.3f)" % (x, name, err,
                                                                                   tol))
    for f in failures:
        print("FAIL", f)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
