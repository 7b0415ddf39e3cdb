#!/usr/bin/env bash
# Renders a run's particle series without a GUI: tools/render.sh RUN_DIR OUT_DIR [options of
# tools/render_particles.py]. Uses pvpython from PATH or from tools/install_paraview.sh's prefix
# (/opt/upm-paraview), under xvfb-run when there is no display.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
prefix=/opt/upm-paraview
if command -v pvpython >/dev/null 2>&1; then
  pv=(pvpython)
elif [ -x "$prefix/usr/bin/pvpython" ]; then
  # Debian's python3-paraview conflicts with python3-vtk9 (needed by libvtk9-dev): its files are
  # unpacked under $prefix and put first on the path.
  pv=(env UPM_PARAVIEW_PYTHONPATH="$prefix/usr/lib/python3/dist-packages" "$prefix/usr/bin/pvpython")
else
  echo "error: no pvpython; run: bash tools/install_paraview.sh" >&2
  exit 2
fi
if [ -z "${DISPLAY:-}" ]; then
  command -v xvfb-run >/dev/null 2>&1 || { echo "error: no display and no xvfb-run" >&2; exit 2; }
  exec xvfb-run -a -s "-screen 0 1920x1080x24" "${pv[@]}" "$here/render_particles.py" "$@"
fi
exec "${pv[@]}" "$here/render_particles.py" "$@"
