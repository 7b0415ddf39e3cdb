"""tools/repose_angle.py: the flank angle of a heap built at a known angle, the collapse scene it
writes from a scene's grains, and, end to end, that rolling resistance steepens the deposit of a
small collapse (it runs UPM_ENGINE_EXE)."""
import json
import math
import os
import sys
import tempfile
import unittest

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "tools"))
import repose_angle as ra  # noqa: E402
import upm_analysis as ua  # noqa: E402

CONFIG = os.path.join(HERE, "..", "configs", "nthmp_bp5_d10mm.json")


def heap(angle_deg, d=0.01, summit=0.2, plateau=0.1):
    """Grains in columns one diameter wide: a plateau `summit` high, then a flank at the angle."""
    t = math.tan(math.radians(angle_deg))
    pts = []
    for i in range(200):
        x = (i + 0.5) * d
        top = summit if x <= plateau else summit - (x - plateau) * t
        k = 0
        while (k + 1) * d <= top + 1e-12:
            pts.append((x, (k + 0.5) * d))
            k += 1
    pts.append((1.5, 0.005))  # a grain that rolled away: a column of one does not count
    return np.array(pts)


class Flank(unittest.TestCase):
    def test_angle_of_a_heap(self):
        for angle in (10.0, 25.0, 35.0):
            p = heap(angle)
            got, height, cols = ra.flank_angle(p[:, 0], p[:, 1], 0.01)
            self.assertAlmostEqual(got, angle, delta=1.5)  # the steps of one-grain columns
            self.assertAlmostEqual(height, 0.2, delta=0.011)
            self.assertGreater(cols, 5)

    def test_collapse_scene_carries_the_grains_material(self):
        with open(CONFIG) as f:
            cfg = json.load(f)
        s = ra.collapse_scene(cfg, 0.25)
        dem = s["modules"]["dem"]["hertz_mindlin"]
        self.assertEqual(dem["materials"]["grains"], cfg["modules"]["dem"]["hertz_mindlin"]["materials"]["grains"])
        self.assertEqual(sorted(tuple(i["sets"]) for i in dem["interactions"]),
                         [("grains", "grains"), ("grains", "walls")])
        self.assertTrue(all(i["rolling_friction"] == 0.25 for i in dem["interactions"]))
        self.assertEqual(s["spacing"], cfg["sets"]["grains"]["spacing"])
        self.assertNotIn("side_walls", dem)
        self.assertNotIn("fluid", s["sets"])
        self.assertEqual(dem["release_time"], cfg["modules"]["dem"]["hertz_mindlin"]["release_time"])


class Collapse(unittest.TestCase):
    def test_rolling_resistance_steepens_the_deposit(self):
        ua.ENGINE = os.environ.get("UPM_ENGINE_EXE", ua.ENGINE)
        ua.require_engine()
        with open(CONFIG) as f:
            cfg = json.load(f)
        angles = {}
        with tempfile.TemporaryDirectory() as tmp:
            for mu in (0.0, 0.3):
                scene = os.path.join(tmp, "c%g.json" % mu)
                with open(scene, "w") as f:
                    json.dump(ra.collapse_scene(cfg, mu, width=0.1, end=1.5), f)
                rc, _, err, _ = ua.run_engine(scene, [], os.path.join(tmp, "r%g" % mu), threads=2)
                self.assertEqual(rc, 0, err)
                angles[mu] = ra.measure(os.path.join(tmp, "r%g" % mu))[0]
        print("collapse of a 0.1 m column: flank %.1f deg without rolling resistance, %.1f with 0.3"
              % (angles[0.0], angles[0.3]))
        self.assertGreater(angles[0.3], angles[0.0] + 5.0)


if __name__ == "__main__":
    unittest.main()
