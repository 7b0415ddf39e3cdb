#!/usr/bin/env bash
# Renders a run's particle series without a GUI: tools/render.sh RUN_DIR OUT_DIR [options of
# tools/render_particles.py]. Uses pvpython from PATH or from tools/install_paraview.sh's prefix
# ($UPM_PARAVIEW_PREFIX, default /opt/upm-paraview), on a private Xvfb display when there is no
# display.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
prefix="${UPM_PARAVIEW_PREFIX:-/opt/upm-paraview}"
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
xvfb_pid=""
cleanup() { [ -n "$xvfb_pid" ] && kill "$xvfb_pid" 2>/dev/null || true; }
trap cleanup EXIT
if [ -z "${DISPLAY:-}" ]; then
  command -v Xvfb >/dev/null 2>&1 || { echo "error: no display and no Xvfb" >&2; exit 2; }
  for n in $(seq 90 120); do  # a free display number
    [ -e "/tmp/.X11-unix/X$n" ] || [ -e "/tmp/.X$n-lock" ] || break
  done
  Xvfb ":$n" -screen 0 1920x1080x24 -nolisten tcp >/dev/null 2>&1 &
  xvfb_pid=$!
  export DISPLAY=":$n"
  for _ in $(seq 50); do [ -e "/tmp/.X11-unix/X$n" ] && break; sleep 0.1; done
fi
# VTK's X connection sometimes fails at once ("bad X server connection", seen under load): retry.
for attempt in 1 2 3; do
  if "${pv[@]}" "$here/render_particles.py" "$@"; then exit 0; fi
  echo "render.sh: pvpython failed (attempt $attempt), retrying" >&2
  sleep 1
done
exit 1
