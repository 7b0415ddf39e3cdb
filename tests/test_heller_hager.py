"""Unit tests of tools/heller_hager.py: published worked example, limits and identities."""
import math
import os
import sys
import unittest

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tools"))
import heller_hager as hh  # noqa: E402


class HellerHager(unittest.TestCase):
    def test_lake_askja_worked_example(self):
        # VAW-Mitteilung 211 (2nd ed.) Sec. 4.2.1, Lake Askja 2014: m_s = 2e10 kg, b = 550 m,
        # s = 35.5 m, alpha = 10.4 deg, V_s = 30.1 m/s, h = 138 m -> P = 0.49, H_M = 43.3 m,
        # x_M = 531 m (printed to 2-3 digits: tolerances are the rounding of the printed values
        # plus P's 0.005 rounding carried through P^0.8 and P^0.5).
        rho_s = 2000.0
        area = 2e10 / rho_s / 550.0
        p = hh.impulse_product(30.1, 35.5, area, 138.0, 10.4, rho_s)
        self.assertAlmostEqual(p["F"], 0.82, delta=0.005)
        self.assertAlmostEqual(p["S"], 0.26, delta=0.005)
        self.assertAlmostEqual(p["M"], 1.91, delta=0.005)
        self.assertAlmostEqual(p["P"], 0.49, delta=0.01)
        m = hh.maxima(p["P"], 138.0)
        self.assertAlmostEqual(m["H_M"], 43.3, delta=43.3 * 0.02)
        self.assertAlmostEqual(m["x_M"], 531.0, delta=531.0 * 0.02)

    def test_amplitude_is_four_fifths_of_height(self):
        for P in (0.2, 1.0, 5.0):
            m = hh.maxima(P, 100.0)
            self.assertAlmostEqual(m["a_M"], 0.8 * m["H_M"], places=12)
            d = hh.decay(P, 100.0, 1000.0)
            self.assertAlmostEqual(d["a"], 0.8 * d["H"], places=12)

    def test_decay_exponent_is_minus_four_fifteenths(self):
        d1, d2 = hh.decay(1.0, 100.0, 500.0), hh.decay(1.0, 100.0, 1000.0)
        self.assertAlmostEqual(math.log(d2["H"] / d1["H"]) / math.log(2.0), -4.0 / 15.0,
                               places=12)

    def test_impact_velocity(self):
        # Frictionless: free fall of the drop height, at any slope.
        self.assertAlmostEqual(hh.impact_velocity(100.0, 45.0, 0.0), math.sqrt(2 * 9.81 * 100),
                               places=10)
        # tan(delta) = tan(alpha)/2 halves the energy.
        a = 40.0
        v = hh.impact_velocity(100.0, a, 0.5 * math.tan(math.radians(a)))
        self.assertAlmostEqual(v, math.sqrt(9.81 * 100), places=10)
        with self.assertRaises(ValueError):
            hh.impact_velocity(100.0, 20.0, 0.5)

    def test_synolakis_runup(self):
        # R/h = 2.831 sqrt(cot beta) (a/h)^1.25: on a 45 deg slope, a/h = 0.1 -> 0.1592 h.
        R, ok = hh.runup_synolakis(10.0, 100.0, 45.0)
        self.assertAlmostEqual(R, 2.831 * 0.1 ** 1.25 * 100.0, places=10)
        self.assertTrue(ok)
        _, ok = hh.runup_synolakis(50.0, 100.0, 10.0)  # breaks on a gentle slope
        self.assertFalse(ok)

    def test_huangping_inputs_lie_outside_the_fitted_ranges(self):
        e = hh.estimate()
        self.assertIn("S", e["outside_ranges"])  # a 4 m slide in 130 m of water
        self.assertIn("M", e["outside_ranges"])
        self.assertGreater(e["a_M_m"], 0)
        self.assertLess(e["a_M_m"], 130.0)


if __name__ == "__main__":
    unittest.main()
