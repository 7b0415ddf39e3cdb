"""Render a UPM run's particle series to PNG frames (and an MP4 where ffmpeg is installed).

pvpython script (ParaView 5.11, no GUI): run it through tools/render.sh, which finds pvpython and
an X server (Xvfb) for it. Water is coloured by velocity magnitude, the slide (or box) is drawn
in one solid colour on top, the walls in grey.

  tools/render.sh RUN_DIR OUT_DIR [--area A|B|all] [--x0 X --x1 X --z0 Z --z1 Z] [--every N]
                  [--start T] [--end T] [--vmax V] [--size W H] [--title TEXT]

The picture frames the run's own extent by default: the union of the bounds of the first frame
of walls.pvd and fluid.pvd (those that exist), plus a margin of 5 % of its larger side. x is the
first coordinate, z the second (vertical). Named areas of the Huangping scene instead: A (slide
entry) x -120..220 m, B (run-up on the far bank) x 560..870 m, `all` the whole cross-section.
Each of --x0 --x1 --z0 --z1 given overrides that edge of either. Frames go to
OUT_DIR/frame_NNNN.png.
"""
import argparse
import os
import shutil
import subprocess
import sys

# pvpython puts the system's dist-packages (with python3-vtk9's vtkmodules) first: ParaView's own
# modules, unpacked elsewhere by tools/install_paraview.sh, must come before them.
if os.environ.get("UPM_PARAVIEW_PYTHONPATH"):
    sys.path.insert(0, os.environ["UPM_PARAVIEW_PYTHONPATH"])

from paraview.simple import (ColorBy, CreateView, GetColorTransferFunction,  # noqa: E402
                             GetScalarBar, PVDReader, Render, SaveScreenshot, Show, Text)

MARGIN = 0.05  # of the run's larger side, on each side of its extent
AREAS = {"A": (-120.0, 220.0, -135.0, 120.0), "B": (560.0, 870.0, -135.0, 85.0),
         "all": (-130.0, 870.0, -140.0, 125.0)}
SOLID_COLOURS = {"slide": [0.55, 0.33, 0.12], "box": [0.55, 0.33, 0.12],
                 "grains": [0.55, 0.33, 0.12]}


def run_extent(readers):
    """(x0, x1, z0, z1): the union of the first frame's bounds of walls and fluid, with MARGIN."""
    lo, hi = [float("inf")] * 2, [-float("inf")] * 2
    for name in ("walls", "fluid"):
        if name not in readers:
            continue
        r = readers[name]
        times = list(r.TimestepValues)
        r.UpdatePipeline(times[0] if times else 0.0)
        b = r.GetDataInformation().GetBounds()  # (xmin, xmax, ymin, ymax, zmin, zmax)
        if b[0] > b[1]:  # an empty set
            continue
        lo = [min(lo[0], b[0]), min(lo[1], b[2])]
        hi = [max(hi[0], b[1]), max(hi[1], b[3])]
    if lo[0] > hi[0]:
        sys.exit("no particles in the first frame of walls.pvd / fluid.pvd")
    m = MARGIN * max(hi[0] - lo[0], hi[1] - lo[1], 1e-9)
    return lo[0] - m, hi[0] + m, lo[1] - m, hi[1] + m


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("run")
    ap.add_argument("out")
    ap.add_argument("--area", choices=sorted(AREAS),
                    help="a named area of the Huangping scene (default: the run's own extent)")
    for k in ("x0", "x1", "z0", "z1", "start", "end", "vmax"):
        ap.add_argument("--" + k, type=float)
    ap.add_argument("--every", type=int, default=1, help="render every N-th frame")
    ap.add_argument("--size", type=int, nargs=2, default=[1280, 720])
    ap.add_argument("--title", default="")
    ap.add_argument("--point-size", type=float, default=3.0)
    a = ap.parse_args(argv)
    os.makedirs(a.out, exist_ok=True)

    view = CreateView("RenderView")
    view.ViewSize = a.size
    view.Background = [1.0, 1.0, 1.0]
    try:
        view.UseColorPaletteForBackground = 0
    except AttributeError:
        pass
    view.OrientationAxesVisibility = 0
    readers = {}
    for name in ("walls", "fluid", "slide", "box", "grains"):
        pvd = os.path.join(a.run, name + ".pvd")
        if os.path.exists(pvd):
            readers[name] = PVDReader(FileName=pvd)
    if "fluid" not in readers:
        sys.exit("no fluid.pvd in %s" % a.run)
    x0, x1, z0, z1 = AREAS[a.area] if a.area else run_extent(readers)
    x0, x1 = a.x0 if a.x0 is not None else x0, a.x1 if a.x1 is not None else x1
    z0, z1 = a.z0 if a.z0 is not None else z0, a.z1 if a.z1 is not None else z1
    for name, r in readers.items():
        d = Show(r, view)
        d.SetRepresentationType("Points")
        d.PointSize = a.point_size * (1.4 if name != "fluid" else 1.0)
        if name == "fluid":
            ColorBy(d, ("POINTS", "velocity", "Magnitude"))
            lut = GetColorTransferFunction("velocity")
            lut.ApplyPreset("Turbo", True)
            lut.AutomaticRescaleRangeMode = "Never"
            d.SetScalarBarVisibility(view, True)
            bar = GetScalarBar(lut, view)
            bar.Title = "water speed [m/s]"
            bar.ComponentTitle = ""
            bar.TitleColor = bar.LabelColor = [0.1, 0.1, 0.1]
            bar.WindowLocation = "Upper Right Corner"
        else:
            d.ColorArrayName = ["POINTS", ""]
            colour = SOLID_COLOURS.get(name, [0.6, 0.6, 0.6])
            d.AmbientColor = d.DiffuseColor = colour
    label = Text()
    label_display = Show(label, view)
    label_display.Color = [0.1, 0.1, 0.1]
    label_display.FontSize = 14
    label_display.WindowLocation = "Upper Left Corner"

    cx, cz = 0.5 * (x0 + x1), 0.5 * (z0 + z1)
    view.CameraPosition = [cx, cz, 1e4]
    view.CameraFocalPoint = [cx, cz, 0.0]
    view.CameraViewUp = [0.0, 1.0, 0.0]
    view.CameraParallelProjection = 1
    aspect = a.size[0] / a.size[1]
    view.CameraParallelScale = max(0.5 * (z1 - z0), 0.5 * (x1 - x0) / aspect)

    times = list(readers["fluid"].TimestepValues)
    times = [t for t in times if (a.start is None or t >= a.start - 1e-9) and
             (a.end is None or t <= a.end + 1e-9)][::max(1, a.every)]
    vmax = a.vmax
    if vmax is None:  # one colour scale for the whole animation: the largest speed shown
        vmax = 0.0
        for t in times:
            readers["fluid"].UpdatePipeline(t)
            vmax = max(vmax, readers["fluid"].PointData["velocity"].GetRange(-1)[1])
    GetColorTransferFunction("velocity").RescaleTransferFunction(0.0, max(vmax, 1e-6))
    Render(view)  # the first render resets the camera: place it afterwards
    view.CameraPosition = [cx, cz, 1e4]
    view.CameraFocalPoint = [cx, cz, 0.0]
    view.CameraViewUp = [0.0, 1.0, 0.0]
    view.CameraParallelScale = max(0.5 * (z1 - z0), 0.5 * (x1 - x0) / aspect)
    for k, t in enumerate(times):
        view.ViewTime = t
        label.Text = "%st = %.2f s" % (a.title + "   " if a.title else "", t)
        Render(view)
        SaveScreenshot(os.path.join(a.out, "frame_%04d.png" % k), view, ImageResolution=a.size)
    print("wrote %d frames to %s" % (len(times), a.out))
    if shutil.which("ffmpeg") and len(times) > 1:
        mp4 = os.path.join(a.out, "animation.mp4")
        subprocess.run(["ffmpeg", "-y", "-loglevel", "error", "-framerate", "10", "-i",
                        os.path.join(a.out, "frame_%04d.png"), "-pix_fmt", "yuv420p", "-vf",
                        "pad=ceil(iw/2)*2:ceil(ih/2)*2", mp4], check=True)
        print("wrote", mp4)


main(sys.argv[1:])
