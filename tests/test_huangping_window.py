"""tools/huangping.py: window_maxima on a hand-made gauge file (amplitude, crest-to-trough height, the x and time windows, gaps in a gauge), and the near-field scene (--river-end) against the full river."""
import os
import sys
import tempfile
import unittest

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tools"))
import huangping as hp  # noqa: E402

ROWS = [
    # t, x = 600, x = 700, x = 800 (outside the default window)
    ("0.0", "0.0", "0.0", "0.0"),
    ("1.0", "-3.0", "1.0", "9.0"),  # a trough before the crest counts (max - min, as the engine)
    ("2.0", "2.0", "", "9.0"),  # no surface found at x = 700
    ("3.0", "-1.0", "4.0", "0.0"),
    ("4.0", "0.5", "-2.5", "0.0"),
    ("5.0", "7.0", "-6.0", "0.0"),  # after the window's end
]


class Window(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.TemporaryDirectory()
        with open(os.path.join(self.dir.name, "wave_gauges.csv"), "w") as f:
            f.write("time_s,eta_x600.000_m,eta_x700.000_m,eta_x800.000_m\n")
            for r in ROWS:
                f.write(",".join(r) + "\n")

    def tearDown(self):
        self.dir.cleanup()

    def test_maxima_in_the_window(self):
        w = hp.window_maxima(self.dir.name, 600.0, 740.0, 4.0)
        self.assertEqual(w["amplitude_m"], 4.0)  # x = 700 at t = 3 (800 and t = 5 outside)
        self.assertEqual((w["x_m"], w["time_s"]), (700.0, 3.0))
        # x = 700: 4 - (-2.5) = 6.5; x = 600: 2 - (-3) = 5
        self.assertEqual(w["height_m"], 6.5)
        self.assertEqual(hp.window_maxima(self.dir.name, 600.0, 650.0, 4.0)["height_m"], 5.0)

    def test_windows_move_the_answer(self):
        self.assertEqual(hp.window_maxima(self.dir.name, 600.0, 850.0, 4.0)["amplitude_m"], 9.0)
        w = hp.window_maxima(self.dir.name, 600.0, 650.0, 5.0)
        self.assertEqual((w["amplitude_m"], w["height_m"]), (7.0, 10.0))


class NearFieldChart(unittest.TestCase):
    def test_draws_each_run_and_wants_one_label_per_run(self):
        import argparse
        with tempfile.TemporaryDirectory() as d:
            run = os.path.join(d, "r")
            os.makedirs(run)
            with open(os.path.join(run, "wave_gauges.csv"), "w") as f:
                f.write("time_s,eta_x50.000_m,eta_x100.000_m\n0.0,0.0,0.0\n1.0,2.0,1.0\n"
                        "2.0,-1.0,\n")
            png = os.path.join(d, "near.png")
            args = argparse.Namespace(runs=[run, run], labels=["a", "b"], x=50.0, until=17.0,
                                      png=png)
            hp.near_field(args)
            self.assertGreater(os.path.getsize(png), 1000)
            args.labels = ["a"]
            with self.assertRaises(SystemExit):
                hp.near_field(args)


class NearField(unittest.TestCase):
    def test_the_river_is_cut_by_a_vertical_wall(self):
        full, near = hp.config(end=17.0), hp.config(end=17.0, river_end=400.0)
        bank = near["sets"]["walls"]["polylines"][0]["points"]
        self.assertEqual(bank[:2], full["sets"]["walls"]["polylines"][0]["points"][:2])
        self.assertEqual(bank[2:], [[400.0, -130.0], [400.0, hp.NEAR_WALL_TOP]])  # vertical
        self.assertEqual(near["sets"]["walls"]["polylines"][0]["solid_side"], "right")  # x > 400
        self.assertEqual(near["sets"]["fluid"]["blocks"][0]["max"][0], 401.0)
        self.assertLess(near["domain"]["max"][0], full["domain"]["max"][0])
        gauges = near["modules"]["probes"]["wave_gauges"]
        self.assertEqual([a["name"] for a in gauges["areas"]], ["A", "mid"])
        self.assertEqual(gauges["areas"][0], full["modules"]["probes"]["wave_gauges"]["areas"][0])
        self.assertEqual(gauges["areas"][1]["to"], 395.0)
        self.assertNotIn("runup", gauges)  # no far bank
        self.assertIn("runup", full["modules"]["probes"]["wave_gauges"])
        self.assertIn("cut at x = 400 m", near["notes"])

    def test_a_wall_whose_reflection_reaches_area_a_in_time_is_refused(self):
        # release 2 s + (2 x 300 - 150) / 37.05 m/s = 14.1 s < 17 s; 353 m is the nearest wall
        with self.assertRaises(SystemExit) as e:
            hp.config(end=17.0, river_end=300.0)
        self.assertIn("at least 353 m", str(e.exception))
        with self.assertRaises(SystemExit):
            hp.config(end=17.0, river_end=700.0)  # on the far bank, not the bed
        with self.assertRaises(SystemExit):
            hp.config(end=4.0, river_end=155.0)  # inside area A's reach


if __name__ == "__main__":
    unittest.main()
