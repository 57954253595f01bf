#!/usr/bin/env bash
#! Builds matiec's `iec2c` (the IEC 61131-3 compiler the PLC-code tests use,
#! issue #13) from the shared tools tarball into a cache OUTSIDE the
#! repository, once; prints the paths the tests read (web/tests/plc):
#!   HYDROTUNE_IEC2C=<cache>/matiec/iec2c
#!   HYDROTUNE_MATIEC_LIB=<cache>/matiec/lib
#!   HYDROTUNE_SHARED_TOOLS=<shared tools> (the PLCopen XSD is there)
#! Inputs (env): HYDROTUNE_SHARED_TOOLS (default: <repo>/../shared/tools),
#! HYDROTUNE_TOOLS (default: $HOME/.cache/hydrotune-tools).
#! Needs bison flex autoconf automake libtool (Debian), installed by .ci/run.
set -euo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
shared="${HYDROTUNE_SHARED_TOOLS:-$(dirname "$repo")/shared/tools}"
cache="${HYDROTUNE_TOOLS:-$HOME/.cache/hydrotune-tools}"
version=6bb2c33
tarball="$shared/matiec-$version.tar.gz"
dest="$cache/matiec-$version"
case "$dest" in
  "$repo"/*) echo "build-matiec: cache $dest is inside the repository" >&2; exit 1 ;;
esac
if [ ! -x "$dest/matiec/iec2c" ]; then
  [ -f "$tarball" ] || { echo "build-matiec: $tarball not found (set HYDROTUNE_SHARED_TOOLS)" >&2; exit 1; }
  rm -rf "$dest.tmp" && mkdir -p "$dest.tmp"
  tar xzf "$tarball" -C "$dest.tmp"
  log="$dest.tmp/build.log"
  if ! (cd "$dest.tmp/matiec" && autoreconf -i && ./configure && make -j"$(nproc)") >"$log" 2>&1; then
    tail -n 40 "$log" >&2
    echo "build-matiec: build failed (log: $log)" >&2
    exit 1
  fi
  rm -rf "$dest" && mv "$dest.tmp" "$dest"
fi
echo "HYDROTUNE_IEC2C=$dest/matiec/iec2c"
echo "HYDROTUNE_MATIEC_LIB=$dest/matiec/lib"
echo "HYDROTUNE_SHARED_TOOLS=$(cd "$shared" && pwd)"
