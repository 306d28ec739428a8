#!/usr/bin/env bash
# ctest check of scripts/plot: makes archives with the qlift CLI from the first 300 frames of
# tests/data/cmu_131_03.bvh (import, decompose --scheme linear --levels 4, denoise --zero 2), draws
# them, and asserts that the PNGs are real, non-trivial PNGs; then checks that a missing joint is
# refused with exit status 2 and the list of joints.
#   tests/scripts/plot_test.sh PATH/TO/qlift
# Exits 77 (ctest: skipped) when Debian's python3-matplotlib / python3-h5py / python3-numpy are
# not installed.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(dirname "$(dirname "$here")")
qlift=${1:?usage: tests/scripts/plot_test.sh PATH/TO/qlift}
plot=$root/scripts/plot

if ! /usr/bin/python3 -c 'import matplotlib, h5py, numpy' 2>/dev/null; then
  echo "plot_test: python3-matplotlib, python3-h5py or python3-numpy missing (scripts/setup installs them): skipped"
  exit 77
fi

tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

# Hierarchy + first 300 frames, "Frames:" rewritten.
awk -v n=300 '
  /^MOTION/ { print; m = 1; next }
  m == 1 && /^Frames:/ { sub(/[0-9]+/, n); print; next }
  m == 1 && /^Frame Time:/ { print; m = 2; left = n; next }
  m == 2 { if (left-- > 0) print; next }
  { print }' "$root/tests/data/cmu_131_03.bvh" > "$tmp/hop.bvh"

"$qlift" import "$tmp/hop.bvh" "$tmp/hop.h5" >/dev/null 2>&1
"$qlift" decompose "$tmp/hop.h5" "$tmp/hop_w.h5" --scheme linear --levels 4 >/dev/null 2>&1
"$qlift" denoise "$tmp/hop.h5" "$tmp/hop_d.h5" --scheme linear --levels 4 --zero 2 >/dev/null 2>&1

check_png() {  # check_png FILE
  [ -s "$1" ] || { echo "plot_test: $1 missing or empty" >&2; exit 1; }
  [ "$(head -c 8 "$1" | od -An -tx1 | tr -d ' \n')" = 89504e470d0a1a0a ] || { echo "plot_test: $1 is not a PNG" >&2; exit 1; }
  size=$(stat -c %s "$1")
  [ "$size" -gt 20000 ] || { echo "plot_test: $1 is only $size bytes" >&2; exit 1; }
  echo "plot_test: $(basename "$1") ok ($size bytes)"
}

# The stored decomposition and a given denoised archive.
"$plot" "$tmp/hop_w.h5" "$tmp/stored.png" --clip hop --joint LeftKnee --denoised "$tmp/hop_d.h5"
check_png "$tmp/stored.png"
# No wavelet group: decomposition and denoising computed through the CLI.
"$plot" "$tmp/hop.h5" "$tmp/computed.png" --clip hop --joint RightHip --scheme haar --levels 3 --zero 1 --qlift "$qlift"
check_png "$tmp/computed.png"
# Edits drawn beside the input (qlift edit through the CLI), on a window of frames.
"$plot" "$tmp/hop.h5" "$tmp/edit.png" --clip hop --joint LeftKnee --edit 1=0.5,2=0.5 --edit 1=1.5,2=1.5 --frames 50:250 --qlift "$qlift"
check_png "$tmp/edit.png"

# A missing joint: exit 2, the joints listed.
set +e
msg=$("$plot" "$tmp/hop_w.h5" "$tmp/none.png" --clip hop --joint knee 2>&1)
rc=$?
set -e
[ $rc -eq 2 ] || { echo "plot_test: missing joint gave exit $rc, expected 2: $msg" >&2; exit 1; }
grep -q "no joint 'knee'.*LeftKnee" <<<"$msg" || { echo "plot_test: unexpected message: $msg" >&2; exit 1; }
[ ! -e "$tmp/none.png" ] || { echo "plot_test: a PNG was written despite the error" >&2; exit 1; }
echo "plot_test: missing joint refused ok"
echo "plot_test: 5 passed, 0 failed"
