#!/usr/bin/env bash
# Builds oneTBB with ThreadSanitizer for `tools/sanitize.sh tsan`: Debian's libtbb is not
# instrumented, so TSan cannot see its synchronisation and reports races inside every flow graph.
# Uses the Debian source package of the installed version (onetbb 2021.8.0 in Debian 12), so the
# headers and the library match the normal build. Installs into build-tsan-tbb/install (not system-
# wide). Needs a deb-src entry for apt-get source; adds one for Debian 12 if none is configured. Run as
# root, about 5 minutes on 2 cores.
set -euo pipefail
cd "$(dirname "$0")/.."
root="$PWD/build-tsan-tbb"
if [[ -f "$root/install/lib/cmake/TBB/TBBConfig.cmake" ]]; then
  echo "build_tsan_tbb: $root/install is there"
  exit 0
fi
mkdir -p "$root"
cd "$root"
if ! ls onetbb_*.orig.tar.xz >/dev/null 2>&1; then
  if ! apt-get source --download-only onetbb >/dev/null 2>&1; then
    printf 'Types: deb-src\nURIs: http://deb.debian.org/debian\nSuites: bookworm\nComponents: main\nSigned-By: /usr/share/keyrings/debian-archive-keyring.gpg\n' \
      >/etc/apt/sources.list.d/upm-src.sources
    apt-get update
    apt-get source --download-only onetbb
  fi
fi
rm -rf src && mkdir src && tar xf onetbb_*.orig.tar.xz -C src --strip-components=1
cmake -S src -B build -DCMAKE_BUILD_TYPE=RelWithDebInfo -DTBB_TEST=OFF -DTBB_EXAMPLES=OFF \
  -DTBB_STRICT=OFF -DTBB_SANITIZE=thread -DCMAKE_INSTALL_PREFIX="$root/install"
cmake --build build -j"${JOBS:-2}"
cmake --install build
echo "build_tsan_tbb: installed into $root/install"
