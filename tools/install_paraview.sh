#!/usr/bin/env bash
# ParaView for the render scripts (not needed to build or run the engine): paraview, Xvfb and
# ffmpeg from Debian 12. Debian's python3-paraview (pvpython's modules) conflicts with
# python3-vtk9, which libvtk9-dev needs, so it is unpacked under /opt/upm-paraview instead of
# installed; tools/render.sh finds it there.
set -euo pipefail
export DEBIAN_FRONTEND=noninteractive
apt-get update
apt-get install -y --no-install-recommends paraview xvfb xauth ffmpeg
tmp="$(mktemp -d)"
(cd "$tmp" && apt-get download python3-paraview)
mkdir -p /opt/upm-paraview
dpkg -x "$tmp"/python3-paraview_*.deb /opt/upm-paraview
rm -rf "$tmp"
echo "pvpython: /opt/upm-paraview/usr/bin/pvpython (use tools/render.sh)"
