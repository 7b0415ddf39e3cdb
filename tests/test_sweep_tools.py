"""Unit tests of the sweep tools' pieces (tools/upm_analysis.py with packing.py's measure, speed_accuracy.py,
stability_map.py, scott_russell.py, granular_slide.py): the measures against cases with known answers, and the thread-scaling tool end
to end on a tiny scene (it runs build/tools/upm-bench)."""
import csv
import json
import math
import os
import subprocess
import sys
import tempfile
import unittest

import numpy as np
from vtkmodules.vtkCommonCore import vtkPoints
from vtkmodules.vtkCommonDataModel import vtkUnstructuredGrid
from vtkmodules.vtkIOXML import vtkXMLUnstructuredGridWriter

TOOLS = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tools")
# The benchmark of the build tree that runs this test (ctest sets it); build/ otherwise.
BENCH = os.environ.get("UPM_BENCH_EXE", os.path.join(TOOLS, "..", "build", "tools", "upm-bench"))
sys.path.insert(0, TOOLS)
import granular_slide as gs  # noqa: E402
import scott_russell as sr  # noqa: E402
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

    def test_packing_of_a_lattice_and_of_swollen_water(self):
        # A square lattice of water at its density: number density 1, summation density 1.0105
        # times it with Wendland C2 at h = 1.3 dx (1.000 with the cubic spline); the same particles
        # 5 % further apart in x and z, with their densities unchanged (what the density floor
        # lets happen): both fall by 1 / 1.05^2.
        dx, h, rho = 0.01, 0.013, 1000.0
        g = np.array([(i * dx, j * dx) for i in range(40) for j in range(40)])
        m = np.full(len(g), rho * dx * dx)
        r = np.full(len(g), rho)
        region = (0.095, 0.295, 0.095, 0.295)  # 20 x 20 sites
        nd, ratio, sel = ua.packing(g, m, r, dx, h, region)
        self.assertAlmostEqual(nd, 1.0, delta=1e-9)
        self.assertAlmostEqual(ratio, 1.0105, delta=1e-3)
        self.assertEqual(len(sel), 400)
        nd2, ratio2, _ = ua.packing(1.05 * g, m, r, dx, h, region)
        self.assertAlmostEqual(ratio2 / ratio, 1 / 1.05 ** 2, delta=0.01)
        self.assertAlmostEqual(nd2 / nd, 1 / 1.05 ** 2, delta=0.01)
        _, ratio_cs, _ = ua.packing(g, m, r, dx, h, region, "cubic_spline")
        self.assertAlmostEqual(ratio_cs, 1.0, delta=1e-3)

    def test_packing_refuses_a_directory_that_is_not_a_run(self):
        with tempfile.TemporaryDirectory() as d:
            r = subprocess.run([sys.executable, os.path.join(TOOLS, "packing.py"), d,
                                "--region", "0", "1", "0", "1"], capture_output=True, text=True)
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("resolved_config.json: not found", r.stderr)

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


def write_frames(out, name, frames):
    """A .pvd series of point-only VTU frames: frames = [(time, n x 2 array)]."""
    os.makedirs(os.path.join(out, name), exist_ok=True)
    entries = []
    for k, (t, xy) in enumerate(frames):
        pts = vtkPoints()
        for x, y in xy:
            pts.InsertNextPoint(x, y, 0.0)
        grid = vtkUnstructuredGrid()
        grid.SetPoints(pts)
        w = vtkXMLUnstructuredGridWriter()
        w.SetFileName(os.path.join(out, name, "%s_%06d.vtu" % (name, k)))
        w.SetInputData(grid)
        w.Write()
        entries.append('<DataSet timestep="%g" file="%s/%s_%06d.vtu"/>' % (t, name, name, k))
    with open(os.path.join(out, name + ".pvd"), "w") as f:
        f.write('<VTKFile type="Collection"><Collection>%s</Collection></VTKFile>' % "".join(entries))


class GaugeMeasures(unittest.TestCase):
    def test_crest_its_time_and_the_trough_after_it_within_the_window(self):
        # A trough before the crest and one after the window do not count.
        series = [(-0.1, 5.0), (0.0, 0.0), (0.2, -0.5), (0.5, 2.0), (1.0, -1.0), (1.5, 0.5),
                  (2.5, -3.0)]
        self.assertEqual(gs.measures(series), (2.0, 0.5, -1.0))

    def test_a_one_sample_spike_is_not_a_crest(self):
        # A crest 2 cm above a level of -0.5 cm sampled every 0.005 s, and one sample at 3 cm
        # (a particle thrown up): the running median reads the crest and its time, not the spike.
        series = [(k * 0.005, 0.02 * math.exp(-((k * 0.005 - 0.5) / 0.1) ** 2) - 0.005)
                  for k in range(301)]
        spiked = list(series)
        spiked[90] = (spiked[90][0], 0.03)
        # rows about 0.005 s apart, as a run writes them: 3-5 samples in reach
        jittered = [(t + (0.0007 if k % 3 == 1 else 0.0), e) for k, (t, e) in enumerate(spiked)]
        self.assertAlmostEqual(gs.measures(jittered)[0], 0.015, delta=1e-4)
        crest, t, trough = gs.measures(spiked)
        self.assertAlmostEqual(crest, 0.015, delta=1e-4)  # the median of 5 about a crest: 0.3 % low
        # to a sample: the median flattens the top
        self.assertAlmostEqual(t, 0.5, delta=0.005 + 1e-9)
        self.assertAlmostEqual(trough, -0.005, delta=1e-6)
        # Where a record rises or falls steadily the median is the sample itself (away from its
        # ends, where the reach is one-sided).
        filtered = gs.median_filtered(series)
        self.assertEqual([e for _, e in filtered[2:95]], [e for _, e in series[2:95]])

    def test_crest_volume_is_the_long_wave_speed_times_the_positive_phase_integral(self):
        # A triangle 2 cm high and 0.4 s long on a level of 1 cm; the crest after it does not count.
        series = [(0.0, 0.01), (0.2, 0.01), (0.4, 0.03), (0.6, 0.01), (0.8, 0.005), (1.0, 0.02),
                  (1.2, 0.005)]
        c = math.sqrt(9.81 * gs.DEPTH)
        self.assertAlmostEqual(gs.crest_volume(series, 0.01), c * 0.5 * 0.4 * 0.02)
        # Above zero the whole record is one positive phase.
        self.assertAlmostEqual(gs.crest_volume(series),
                               c * sum(0.5 * (series[i][1] + series[i + 1][1]) * 0.2
                                       for i in range(6)))

    def test_level_at_the_release_is_the_mean_of_the_last_samples_before_it(self):
        series = [(-0.2, 9.0), (-0.05, 1.0), (-0.02, 3.0), (0.0, 7.0), (0.1, 8.0)]
        self.assertAlmostEqual(gs.level_at_release(series), 2.0)
        self.assertTrue(math.isnan(gs.level_at_release([(0.0, 1.0)])))

    def test_a_run_whose_gauges_end_before_the_window_is_refused(self):
        with tempfile.TemporaryDirectory() as run:
            with open(os.path.join(run, "resolved_config.json"), "w") as f:
                f.write('{"modules": {"dem": {"hertz_mindlin": {"release_time": 0.3}}}}')
            cols = ["eta_x%.3f_m" % x for x in gs.GAUGES]

            def write(t_end):
                with open(os.path.join(run, "wave_gauges.csv"), "w") as f:
                    f.write(",".join(["time_s"] + cols) + "\n")
                    for k in range(int(round(t_end / 0.1)) + 1):
                        f.write(",".join(["%.1f" % (0.1 * k)] + ["0.001"] * 4) + "\n")

            write(2.0)  # 1.7 s after the release: a run still going
            with self.assertRaises(SystemExit) as e:
                gs.simulated(run)
            self.assertIn("1.700 s after the release", str(e.exception))
            write(2.3)  # the whole window
            self.assertEqual(sorted(gs.simulated(run)), gs.GAUGES)

    def test_the_chart_takes_several_runs_and_refuses_labels_that_do_not_match(self):
        with tempfile.TemporaryDirectory() as top:
            runs = []
            for name in ("a", "b"):
                run = os.path.join(top, name)
                os.mkdir(run)
                with open(os.path.join(run, "resolved_config.json"), "w") as f:
                    f.write('{"modules": {"dem": {"hertz_mindlin": {"release_time": 0.3}}}}')
                with open(os.path.join(run, "wave_gauges.csv"), "w") as f:
                    f.write(",".join(["time_s"] + ["eta_x%.3f_m" % x for x in gs.GAUGES]) + "\n")
                    for k in range(24):
                        f.write(",".join(["%.1f" % (0.1 * k)] + ["0.001"] * 4) + "\n")
                runs.append(run)
            png = os.path.join(top, "chart.png")
            tool = os.path.join(TOOLS, "granular_slide.py")
            subprocess.run([sys.executable, tool, "plot"] + runs + ["--png", png], check=True,
                           stdout=subprocess.DEVNULL)
            self.assertGreater(os.path.getsize(png), 10000)
            bad = subprocess.run([sys.executable, tool, "plot"] + runs +
                                 ["--png", png, "--labels", "one"], capture_output=True, text=True)
            self.assertNotEqual(bad.returncode, 0)
            self.assertIn("--labels: 1 given for 2 runs", bad.stderr)

    def test_rough_config_puts_a_row_of_beads_under_the_old_plane_on_the_moved_wall(self):
        config = os.path.join(TOOLS, "..", "configs", "nthmp_bp5_d10mm.json")
        engine = os.environ.get("UPM_ENGINE_EXE",
                                os.path.join(TOOLS, "..", "build", "apps", "upm-engine"))
        with tempfile.TemporaryDirectory() as top:
            out = os.path.join(top, "rough.json")
            subprocess.run([sys.executable, os.path.join(TOOLS, "granular_slide.py"),
                            "rough-config", config, out], check=True, stdout=subprocess.DEVNULL)
            with open(out) as f:
                cfg = json.load(f)
            beads = [b["position"] for b in cfg["sets"]["slide"]["points"]]
            # The 0.636 m slope holds 64, one per 10 mm; the first touches the left wall and the
            # last two the bed, as the engine would see them (it drops such particles).
            self.assertEqual(len(beads), 61)
            wall = cfg["sets"]["walls"]["polylines"][0]["points"]
            for x, z in beads:  # the old plane z = -x; the moved one 10 mm below it
                self.assertAlmostEqual((x + z) / math.sqrt(2), -0.005, places=12)
            (x1, z1), (x2, z2) = wall[1], wall[2]
            self.assertAlmostEqual(x1 + z1, -0.01 * math.sqrt(2), places=12)
            self.assertAlmostEqual(x2 + z2, -0.01 * math.sqrt(2), places=12)
            self.assertAlmostEqual(x1, -0.3)  # still on the left wall
            self.assertAlmostEqual(z2, -0.15)  # still on the bed
            pairs = [sorted(i["sets"]) for i in
                     cfg["modules"]["dem"]["hertz_mindlin"]["interactions"]]
            for pair in (["grains", "slide"], ["slide", "slide"], ["slide", "walls"]):
                self.assertIn(pair, pairs)
            if os.path.exists(engine):  # one step: the engine keeps every bead the tool wrote
                run = os.path.join(top, "run")
                subprocess.run([engine, "--config", out, "--set", "/time/end=1e-5", "--set",
                                "/output/interval=1", "--threads", "1", "--out", run],
                               check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
                with open(os.path.join(run, "summary.json")) as f:
                    self.assertEqual(json.load(f)["sets"]["slide"], len(beads))

    def test_the_measurement_reads_in_metres(self):
        m = gs.measured()
        self.assertEqual(sorted(m), gs.GAUGES)
        crest, t, trough = gs.measures(m[0.45])
        self.assertAlmostEqual(crest, 0.0226)  # the running median's (the record's largest: 0.0227)
        self.assertAlmostEqual(t, 0.60)
        self.assertLess(trough, 0.0)


class SeepedFraction(unittest.TestCase):
    def test_counts_the_water_inside_the_box_at_the_first_gauges_crest(self):
        dx, depth = 0.005, 0.116
        box = np.array([(dx / 2 + i * dx, 0.05 + dx / 2 + j * dx) for i in range(60)
                        for j in range(10)])  # 0.3 m long, its bottom 0.066 m below the surface
        outside = np.array([(0.5 + i * dx, dx / 2) for i in range(50)])
        inside = np.array([(0.1 + i * dx, 0.06) for i in range(12)])
        with tempfile.TemporaryDirectory() as out:
            # Frame 1 is the crest's at x = 0.60 m; frame 0 has less water inside, frame 2 none.
            write_frames(out, "fluid", [(0.0, np.vstack([outside, inside[:3]])),
                                        (0.05, np.vstack([outside, inside])), (0.1, outside)])
            write_frames(out, "box", [(0.0, box), (0.05, box), (0.1, box)])
            with open(os.path.join(out, "wave_gauges.csv"), "w") as f:
                f.write("time_s,eta_x0.600_m,eta_x0.650_m\n0,0,0\n0.05,0.02,0.01\n"
                        "0.1,0.01,0.03\n1.3,0.5,0.5\n")  # the last is after t = 1.2 s
            expected = 12 * dx * dx / (0.3 * (depth - 0.05))
            self.assertAlmostEqual(sr.seeped_fraction(out, depth, dx), round(expected, 3))


class ChartSeries(unittest.TestCase):
    def test_other_spacings_keep_the_height_and_drop_the_papers_spacing(self):
        head = "name,depth_m,box_height_m,spacing_m,status,first_crest_amplitude_m\n"
        rows = ["a,0.116,0.33000000000000007,0.01,completed,0.07\n",
                "b,0.116,0.33,0.005,completed,0.08\n",      # the validation's spacing: left out
                "c,0.116,0.33,0.0025,completed,0.09\n",
                "d,0.21,0.32,0.0025,completed,0.092\n",     # another box height: left out
                "e,0.288,0.33,0.0025,failed,nan\n"]         # not completed: left out
        with tempfile.TemporaryDirectory() as out:
            path = os.path.join(out, "r.csv")
            with open(path, "w") as f:
                f.write(head + "".join(rows))
            got = sr.other_spacings([path], 0.33, [{"spacing_m": "0.005"}])
        self.assertEqual(sorted(got), [0.0025, 0.01])
        self.assertEqual([r["name"] for r in got[0.0025]], ["c"])
        self.assertEqual([r["name"] for r in got[0.01]], ["a"])


class ThreadScaling(unittest.TestCase):
    def test_tiny_run_writes_csv_and_png(self):
        with tempfile.TemporaryDirectory() as d:
            out = os.path.join(d, "ts")
            subprocess.run([sys.executable, os.path.join(TOOLS, "thread_scaling.py"), "--config",
                            os.path.join(TOOLS, "..", "configs", "dam_break.json"), "--set",
                            "/spacing=0.0028575", "--steps", "5", "--repeat", "1",
                            "--max-threads", "2", "--out", out, "--bench", BENCH], check=True,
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
