#!/usr/bin/env bash
# Regenerates the committed seed corpus of the fuzz targets:
#   tests/fuzz/corpus/bvh/      hand-made edge cases + the bundled captures cut down to their
#                               hierarchy and a few frames (CRLF and tabs kept)
#   tests/fuzz/corpus/archive/  small valid archives made with the qlift CLI (import, decompose),
#                               float and double, contiguous, chunked unfiltered and chunked+deflated,
#                               1 and 2 clips, and compressed (qlift compress)
# Usage: tests/fuzz/make_corpus.sh [path/to/qlift]   (default build-plot/bin/qlift, then build/bin/qlift)
# scripts/fuzz adds the two full bundled BVH files to its working copy of the corpus at run time,
# so they are not duplicated here.
set -euo pipefail
cd "$(dirname "$0")/../.."
qlift=${1:-}
if [ -z "$qlift" ]; then
  for c in build-plot/bin/qlift build/bin/qlift; do [ -x "$c" ] && { qlift=$c; break; }; done
fi
[ -n "$qlift" ] && [ -x "$qlift" ] || { echo "make_corpus.sh: no qlift binary (build one: cmake --build build --target qlift)" >&2; exit 1; }

bvh=tests/fuzz/corpus/bvh
arc=tests/fuzz/corpus/archive
mkdir -p "$bvh" "$arc"

# The hierarchy and the first N frames of a capture, with "Frames:" rewritten to N.
cut() {  # cut SRC N DEST
  awk -v n="$2" '
    /^MOTION/ { print; motion = 1; next }
    motion == 1 && /^Frames:/ { sub(/[0-9]+/, n); print; next }
    motion == 1 && /^Frame Time:/ { print; motion = 2; left = n; next }
    motion == 2 { if (left-- > 0) print; next }
    { print }' "$1" > "$3"
}
cut tests/data/cmu_131_03.bvh 4 "$bvh/cmu_131_03_4frames.bvh"
cut tests/data/louise.bvh 4 "$bvh/louise_4frames.bvh"

# Hand-made edge cases.
printf 'HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n  End Site\n  {\n    OFFSET 0 1 0\n  }\n}\nMOTION\nFrames: 2\nFrame Time: 0.0333333\n0 1 2 10 20 30\n-1.5 +2 3e1 -170 95.5 181\n' > "$bvh/minimal.bvh"
# BOM, CRLF, tabs, a joint on one line, a name with a space, a joint without channels.
printf '\xef\xbb\xbfHIERARCHY\r\nROOT\tRoot\r\n{\r\n\tOFFSET\t0\t0\t0\r\n\tCHANNELS 3 Xposition Yposition Zposition\r\n\tJOINT Left Leg { OFFSET 1 0 0 CHANNELS 3 Xrotation Yrotation Zrotation End Site { OFFSET 0 -1 0 } }\r\n\tJOINT Still\r\n\t{\r\n\t\tOFFSET -1 0 0\r\n\t}\r\n}\r\nMOTION\r\nFrames:\t3\r\nFrame Time:\t.008333\r\n0\t0\t0\t1\t2\t3\r\n0.5\t0.25\t0\t-90\t45\t180\r\n\r\n1e-3\t-0\t7\t359\t-359\t0\r\n' > "$bvh/crlf_tabs_bom.bvh"
# Two roots, Frames: 0.
printf 'HIERARCHY\nROOT A\n{\nOFFSET 0 0 0\nCHANNELS 1 Zrotation\n}\nROOT B\n{\nOFFSET 0 0 0\nCHANNELS 2 Yrotation Xposition\n}\nMOTION\nFrames: 0\nFrame Time: 1\n' > "$bvh/two_roots_no_frames.bvh"
# Truncated in the middle of a frame, and in the middle of the hierarchy.
printf 'HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n}\nMOTION\nFrames: 3\nFrame Time: 0.01\n1 2 3\n4 5' > "$bvh/truncated_frames.bvh"
printf 'HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  JOINT Spine\n  {\n    OFFSET 0 10' > "$bvh/truncated_hierarchy.bvh"

# Archives. Temporary BVH cuts live in a scratch folder.
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
cut tests/data/cmu_131_03.bvh 16 "$tmp/cmu16.bvh"      # 16 x 31 x 4 < 4096 values: contiguous
cut tests/data/cmu_131_03.bvh 40 "$tmp/cmu40.bvh"      # 40 x 31 x 4 >= 4096 values: chunked
cut tests/data/louise.bvh 9 "$tmp/louise9.bvh"
rm -f "$arc"/*.h5
"$qlift" import "$tmp/cmu16.bvh" "$arc/cmu16_float.h5" >/dev/null 2>&1
"$qlift" decompose "$arc/cmu16_float.h5" "$arc/cmu16_haar3.h5" --scheme haar --levels 3 >/dev/null 2>&1
"$qlift" import --compression deflate "$tmp/cmu40.bvh" "$tmp/cmu40.h5" >/dev/null 2>&1
# The default storage (unfiltered chunks): the only layout the raw read path (io/raw_rows.hpp) takes.
"$qlift" import "$tmp/cmu40.bvh" "$arc/cmu40_raw_chunked.h5" >/dev/null 2>&1
"$qlift" decompose "$tmp/cmu40.h5" "$arc/cmu40_linear2_chunked.h5" --scheme linear --levels 2 >/dev/null 2>&1
"$qlift" import --precision double "$tmp/louise9.bvh" "$tmp/cmu16.bvh" "$tmp/two_clips_double.h5" >/dev/null 2>&1
"$qlift" decompose "$tmp/two_clips_double.h5" "$arc/two_clips_double_linear1.h5" --scheme linear --levels 1 >/dev/null 2>&1
# Tiny ones (1-3 joints, 2-3 frames): most of the bytes are HDF5 structure, which is what the
# mutations should hit.
"$qlift" import "$bvh/minimal.bvh" "$arc/tiny_float.h5" >/dev/null 2>&1
"$qlift" decompose "$arc/tiny_float.h5" "$arc/tiny_haar1.h5" --scheme haar --levels 1 >/dev/null 2>&1
"$qlift" import --precision double "$bvh/crlf_tabs_bom.bvh" "$tmp/tiny3.h5" >/dev/null 2>&1
"$qlift" decompose "$tmp/tiny3.h5" "$arc/tiny3_double_linear1.h5" --scheme linear --levels 1 >/dev/null 2>&1
# Compressed clips (qlift compress): the stream in blocks of 4 frames, so a range reads several.
"$qlift" compress "$arc/cmu16_float.h5" "$arc/cmu16_compressed.h5" --precision 0.1 --block-frames 4 >/dev/null 2>&1
"$qlift" compress "$tmp/two_clips_double.h5" "$arc/two_clips_double_compressed.h5" --precision 0.01 --block-frames 4 >/dev/null 2>&1
ls -l "$bvh" "$arc"

# Clip codec streams (fuzz_codec), made with the Python module's qlift.compress, small so that
# each input decodes in microseconds: blocks of 8 frames; a three-block float32 clip of four
# joints under the shell bound, a float64 one under the angle bound, a one-frame one.
codec=tests/fuzz/corpus/codec
mkdir -p "$codec"
module_dir=$(dirname "$qlift")/../python
PYTHONPATH="$module_dir" /usr/bin/python3 - "$codec" <<'PY'
import sys
import numpy as np
import qlift
out = sys.argv[1]
c = qlift.read_bvh("tests/data/cmu_131_03.bvh")
l = qlift.read_bvh("tests/data/louise.bvh")
def write(name, b):
    open(f"{out}/{name}", "wb").write(b)
J = 4  # the first four joints: their parents come before them
write("cmu20x4_shell.qlc", qlift.compress(c["rotations"][:20, :J].astype(np.float32), parents=c["parents"][:J],
      offsets=c["offsets"][:J], translations=c["translations"][:20, :J], channels=c["channels"][:J], precision=0.1,
      unit=2.54 / 0.45, block_frames=8))
write("louise9x4_angle_f64.qlc", qlift.compress(l["rotations"][:9, :J], translations=l["translations"][:9, :J],
      max_angle=1.0, precision=0.1, block_frames=8))
write("louise1x4_shell.qlc", qlift.compress(l["rotations"][:1, :J].astype(np.float32), parents=l["parents"][:J],
      offsets=l["offsets"][:J], translations=l["translations"][:1, :J], channels=l["channels"][:J], precision=0.1))
PY
