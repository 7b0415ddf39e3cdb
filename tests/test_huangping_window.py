"""tools/huangping.py window_maxima on a hand-made gauge file: amplitude, crest-to-trough height, the x and time windows, and gaps (no surface found) in a gauge."""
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


if __name__ == "__main__":
    unittest.main()
