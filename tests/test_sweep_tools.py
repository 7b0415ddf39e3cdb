"""Unit tests of the sweep tools' pieces (tools/upm_analysis.py, speed_accuracy.py,
stability_map.py): the measures against cases with known answers, and the thread-scaling tool end
to end on a tiny scene (it runs build/tools/upm-bench)."""
import csv
import math
import os
import subprocess
import sys
import tempfile
import unittest

import numpy as np

TOOLS = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tools")
sys.path.insert(0, TOOLS)
import speed_accuracy as sa  # noqa: E402
import stability_map as sm  # noqa: E402
import upm_analysis as ua  # noqa: E402


class Measures(unittest.TestCase):
    def test_pareto_front(self):
        # (wall, error): the second is beaten by the first in both; the last is fastest.
        pts = [(10, 0.1), (20, 0.2), (30, 0.05), (5, 0.3)]
        self.assertEqual(sorted(sa.pareto(pts)), [0, 2, 3])

    def test_nearest_neighbour_on_a_lattice_and_pairs(self):
        g = np.array([(i * 0.01, j * 0.01) for i in range(10) for j in range(10)])
        self.assertTrue(np.allclose(ua.nearest_neighbour_distances(g), 0.01))
        paired = np.vstack([g, g + [0.003, 0.0]])
        self.assertTrue(np.allclose(ua.nearest_neighbour_distances(paired), 0.003))

    def test_pressure_noise_zero_for_a_linear_field_positive_for_noise(self):
        g = np.array([(i * 0.01, j * 0.01) for i in range(30) for j in range(30)])
        linear = 1000 * 9.81 * (0.3 - g[:, 1])
        self.assertLess(ua.pressure_noise(g, linear, 0.026, 1000 * 9.81 * 0.3), 1e-9)
        rng = np.random.default_rng(1)
        noisy = linear + rng.normal(0, 0.01 * 1000 * 9.81 * 0.3, len(g))
        self.assertGreater(ua.pressure_noise(g, noisy, 0.026, 1000 * 9.81 * 0.3), 0.005)

    def test_non_finite_search(self):
        self.assertFalse(ua.non_finite_in({"a": [1.0, {"b": 2}]}))
        self.assertTrue(ua.non_finite_in({"a": [1.0, {"b": math.nan}]}))

    def test_outcomes(self):
        self.assertEqual(sm.classify(0, {"x": 1.0}, "")[0], "stable")
        self.assertEqual(sm.classify(0, {"x": math.inf}, "")[0], "defect")
        failed = {"status": "failed", "step": 3, "time": 0.1, "module": "sph/wcsph", "error": "e"}
        self.assertEqual(sm.classify(1, failed, "")[0], "detected")
        self.assertEqual(sm.classify(2, {}, "error: /time/dt: ...")[0], "refused")
        self.assertEqual(sm.classify(-11, {}, "")[0], "defect")  # a crash

    def test_measured_amplitudes_read_from_the_reference(self):
        m = sa.measured_amplitudes()
        self.assertEqual(sorted(m), ["0.116", "0.21", "0.288"])
        self.assertAlmostEqual(m["0.21"], 0.092)


class ThreadScaling(unittest.TestCase):
    def test_tiny_run_writes_csv_and_png(self):
        with tempfile.TemporaryDirectory() as d:
            out = os.path.join(d, "ts")
            subprocess.run([sys.executable, os.path.join(TOOLS, "thread_scaling.py"), "--config",
                            os.path.join(TOOLS, "..", "configs", "dam_break.json"), "--set",
                            "/spacing=0.0028575", "--steps", "5", "--repeat", "1",
                            "--max-threads", "2", "--out", out], check=True,
                           capture_output=True)
            with open(out + ".csv") as f:
                rows = list(csv.DictReader(f))
            self.assertEqual([(r["threads"], r["nodes"]) for r in rows],
                             [("1", "concurrent"), ("1", "sequential"), ("2", "concurrent"),
                              ("2", "sequential")])
            self.assertEqual(float(rows[0]["speedup"]), 1.0)
            self.assertTrue(all(int(r["steps"]) == 5 for r in rows))
            self.assertTrue(any(c.startswith("node_s:sph/wcsph") for c in rows[0]))
            self.assertGreater(os.path.getsize(out + ".png"), 10000)


if __name__ == "__main__":
    unittest.main()
