#!/usr/bin/env bash
# Build DSO's dso_dataset program (the peer run by `method=dso`) without the Pangolin GUI.
#
#   scripts/build_dso.sh SRC OUT [PATCH]      (what `make dso DSO_SRC=... DSO_PATCH=... DSO_OUT=...` runs)
#
# SRC    an upstream DSO checkout (a folder holding CMakeLists.txt) or a .tar.gz of one; it is copied, never
#        changed in place.
# OUT    the build folder, made afresh: OUT holds the (patched) source and OUT/build/bin/dso_dataset. The runner
#        looks for the program at ${DY3DGS_CACHE:-~/.cache/dy3dgs}/dso/build/bin/dso_dataset by default.
# PATCH  optional patch applied (patch -p1) to the copy. Upstream builds dso_dataset only with Pangolin and writes
#        only keyframe poses; ../shared/peers/dso/compat.patch builds it without Pangolin on a current toolchain
#        and adds result_all.txt (every tracked frame), which the runner reads.
#
# Needs cmake, a C++ compiler and the libraries DSO links (Debian: cmake g++ make libsuitesparse-dev
# libeigen3-dev libboost-system-dev libboost-thread-dev libopencv-dev libzip-dev zlib1g-dev). Prints the program's
# path on success.
set -euo pipefail

usage() { echo "usage: $0 SRC OUT [PATCH]   (SRC: DSO checkout or .tar.gz)" >&2; exit 2; }
[ $# -ge 2 ] && [ $# -le 3 ] || usage
SRC=$1
OUT=$2
PATCH=${3:-}
MARK=.dy3dgs-dso-build
DEPS="cmake g++ make libsuitesparse-dev libeigen3-dev libboost-system-dev libboost-thread-dev libopencv-dev libzip-dev zlib1g-dev"

[ -e "$SRC" ] || { echo "error: DSO_SRC=$SRC does not exist; give a DSO checkout or its .tar.gz" >&2; exit 1; }
[ -z "$PATCH" ] || [ -f "$PATCH" ] || { echo "error: DSO_PATCH=$PATCH does not exist" >&2; exit 1; }
for tool in cmake make c++ patch; do
  command -v "$tool" >/dev/null || { echo "error: $tool not found; install the build packages ($DEPS)" >&2; exit 1; }
done
PATCH=${PATCH:+$(cd "$(dirname "$PATCH")" && pwd)/$(basename "$PATCH")}

# OUT is emptied on every build: refuse a folder this script did not make
if [ -e "$OUT" ] && [ ! -e "$OUT/$MARK" ] && [ -n "$(ls -A "$OUT" 2>/dev/null)" ]; then
  echo "error: DSO_OUT=$OUT exists and was not made by this script; choose an empty or new folder" >&2; exit 1
fi
rm -rf "$OUT"
mkdir -p "$OUT"
touch "$OUT/$MARK"

if [ -d "$SRC" ]; then
  [ -f "$SRC/CMakeLists.txt" ] || { echo "error: $SRC has no CMakeLists.txt; is it a DSO checkout?" >&2; exit 1; }
  tar -C "$SRC" --exclude=.git --exclude=build -cf - . | tar -C "$OUT" -xf -
else
  UNPACK=$(mktemp -d)
  trap 'rm -rf "$UNPACK"' EXIT
  tar -xzf "$SRC" -C "$UNPACK"
  TOP=$(dirname "$(find "$UNPACK" -maxdepth 2 -name CMakeLists.txt | awk '{ print length($0) " " $0 }' | sort -n \
        | head -n 1 | cut -d' ' -f2-)")
  [ "$TOP" != "." ] || { echo "error: $SRC holds no CMakeLists.txt; is it a DSO source tarball?" >&2; exit 1; }
  tar -C "$TOP" -cf - . | tar -C "$OUT" -xf -
fi

if [ -n "$PATCH" ]; then
  (cd "$OUT" && patch -p1 -s < "$PATCH") || { echo "error: $PATCH does not apply to $SRC" >&2; exit 1; }
fi

mkdir -p "$OUT/build"
LOG="$OUT/build.log"
if ! (cd "$OUT/build" && cmake -DCMAKE_BUILD_TYPE=Release .. >"$LOG" 2>&1); then
  tail -n 20 "$LOG" >&2
  echo "error: cmake failed for $SRC (log: $LOG); missing libraries? Debian: apt-get install $DEPS" >&2
  exit 1
fi
if ! (cd "$OUT/build" && make -j"$(nproc)" dso_dataset >>"$LOG" 2>&1); then
  if grep -q "No rule to make target.*dso_dataset" "$LOG"; then
    echo "error: $SRC defines no dso_dataset target here: upstream builds it only with Pangolin; pass the" \
         "compat patch (DSO_PATCH=../shared/peers/dso/compat.patch) or install Pangolin" >&2
  else
    tail -n 20 "$LOG" >&2
    echo "error: the DSO build failed (log: $LOG); missing libraries? Debian: apt-get install $DEPS" >&2
  fi
  exit 1
fi
BIN="$OUT/build/bin/dso_dataset"
[ -x "$BIN" ] || { echo "error: the build finished without $BIN (log: $LOG)" >&2; exit 1; }
echo "$BIN"
