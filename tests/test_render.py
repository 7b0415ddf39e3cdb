"""tools/render.sh frames a run's own extent by default: the quick-start scene's first frame
(configs/scott_russell_d0210.json, a 2 m tank, written by build/apps/upm-engine) is rendered
and the water must fill a fair part of the picture, with the whole tank inside it.

Needs ParaView (tools/install_paraview.sh): pvpython on PATH or under $UPM_PARAVIEW_PREFIX
(default /opt/upm-paraview), as tools/render.sh looks for it; skipped without it, and then the
script exits with 77, which ctest reports as skipped. The engine is $UPM_ENGINE_EXE (ctest sets
it), else build/apps/upm-engine."""
import os
import shutil
import subprocess
import sys
import tempfile
import unittest

import numpy as np
from vtkmodules.util.numpy_support import vtk_to_numpy
from vtkmodules.vtkIOImage import vtkPNGReader

ROOT = os.path.abspath(os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
ENGINE = os.environ.get("UPM_ENGINE_EXE", os.path.join(ROOT, "build", "apps", "upm-engine"))
PREFIX = os.environ.get("UPM_PARAVIEW_PREFIX", "/opt/upm-paraview")
SKIP = 77  # SKIP_RETURN_CODE in tests/CMakeLists.txt

# The solid sets' colours in tools/render_particles.py: slide/box brown; walls, text and the
# white background are grey levels.
BROWN = np.array([140, 84, 31])


def have_pvpython():
    return shutil.which("pvpython") is not None or os.access(
        os.path.join(PREFIX, "usr", "bin", "pvpython"), os.X_OK)


def water_mask(png):
    """Pixels in the water's colour map (Turbo): coloured (not a grey level) and not the brown
    of the solid sets. Returns a (rows, columns) boolean array."""
    r = vtkPNGReader()
    r.SetFileName(png)
    r.Update()
    img = r.GetOutput()
    w, h, _ = img.GetDimensions()
    rgb = vtk_to_numpy(img.GetPointData().GetScalars())[:, :3].astype(int).reshape(h, w, 3)
    coloured = rgb.max(axis=2) - rgb.min(axis=2) > 20
    brown = np.abs(rgb - BROWN).max(axis=2) <= 30
    return coloured & ~brown


@unittest.skipUnless(have_pvpython(), "no pvpython on PATH nor under %s/usr/bin (ParaView: "
                     "bash tools/install_paraview.sh)" % PREFIX)
class RenderDefaultExtent(unittest.TestCase):
    def test_quick_start_tank_fills_the_picture(self):
        self.assertTrue(os.access(ENGINE, os.X_OK), "%s not found: build first" % ENGINE)
        with tempfile.TemporaryDirectory() as tmp:
            run, frames = os.path.join(tmp, "run"), os.path.join(tmp, "frames")
            subprocess.run([ENGINE, "--config", os.path.join(ROOT, "configs",
                                                             "scott_russell_d0210.json"),
                            "--set", "/time/end=0", "--out", run], check=True,
                           stdout=subprocess.DEVNULL)
            subprocess.run(["bash", os.path.join(ROOT, "tools", "render.sh"), run, frames],
                           check=True)
            water = water_mask(os.path.join(frames, "frame_0000.png"))
        fraction = water.mean()
        print("water fraction of the picture: %.4f" % fraction)
        # Measured: 15.5 % of the 1280 x 720 picture, of which the water block is 15.1 % (the
        # 2 m x 0.21 m block in the tank's 2.06 m x 0.88 m extent plus 5 % margins at 16:9 is
        # 14.5 % geometrically; its points, drawn 3 px wide, add the rest) and the colour bar
        # 0.4 %. The Huangping framing (--area all) draws the tank as a dot (< 0.5 % with the
        # colour bar), and a view twice as wide as the tank would give about 4 %: 10 % tells a
        # tank-sized frame from those, with room for changes of point size or margin.
        self.assertGreaterEqual(fraction, 0.10)
        # The whole water block is inside the picture: no water on its border.
        border = np.concatenate([water[0], water[-1], water[:, 0], water[:, -1]])
        self.assertFalse(border.any(), "water reaches the picture's edge: the tank is cut off")


if __name__ == "__main__":
    result = unittest.main(exit=False, verbosity=2).result
    if not result.wasSuccessful():
        sys.exit(1)
    sys.exit(SKIP if result.skipped and len(result.skipped) == result.testsRun else 0)
