#!/usr/bin/env bash
# ctest check that qlift features' outputs read as documented with Debian's python3: the CSV
# with the csv module (comment lines "# name: value", then the header row), the HDF5 with h5py
# (features [rows, columns] float32, columns, clip, start_frame, end_frame, attributes), and
# that both hold the same numbers. Also a short clip (40 frames: fewer levels than asked).
#   tests/cli/features_output_test.sh PATH/TO/qlift
# Exits 77 (ctest: skipped) when python3-h5py or python3-numpy is not installed.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(dirname "$(dirname "$here")")
qlift=${1:?usage: tests/cli/features_output_test.sh PATH/TO/qlift}

if ! /usr/bin/python3 -c 'import h5py, numpy' 2>/dev/null; then
  echo "features_output_test: python3-h5py or python3-numpy missing (scripts/setup installs them): skipped"
  exit 77
fi

tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

# A short clip: the hierarchy and the first 40 frames (1/3 s at 120 Hz; 10 frames at 30 Hz).
awk -v n=40 '
  /^MOTION/ { print; m = 1; next }
  m == 1 && /^Frames:/ { sub(/[0-9]+/, n); print; next }
  m == 1 && /^Frame Time:/ { print; m = 2; left = n; next }
  m == 2 { if (left-- > 0) print; next }
  { print }' "$root/tests/data/cmu_131_03.bvh" > "$tmp/short.bvh"
"$qlift" import "$root/tests/data/cmu_131_03.bvh" "$tmp/short.bvh" "$tmp/in.h5" > /dev/null
"$qlift" features "$tmp/in.h5" "$tmp/f.csv" --levels 5 > /dev/null
"$qlift" features "$tmp/in.h5" "$tmp/f.h5" --levels 5 > /dev/null
"$qlift" features "$tmp/in.h5" "$tmp/w.h5" --levels 2 --window 1 --hop 0.5 --clip cmu_131_03 > /dev/null

/usr/bin/python3 - "$tmp" <<'PY'
import csv, math, sys
import h5py, numpy as np
tmp = sys.argv[1]
with open(tmp + "/f.csv", newline="") as f:
    lines = f.read().splitlines()
params = dict(l[2:].split(": ", 1) for l in lines if l.startswith("# "))
rows = list(csv.reader(l for l in lines if not l.startswith("#")))
header, body = rows[0], rows[1:]
assert header[:3] == ["clip", "start_frame", "end_frame"], header[:3]
assert params["rate_hz"] == "30" and params["scheme"] == "haar" and params["levels"] == "5", params
assert [r[0] for r in body] == ["cmu_131_03", "short"], [r[0] for r in body]
assert body[0][1:3] == ["0", "1102"] and body[1][1:3] == ["0", "40"], (body[0][1:3], body[1][1:3])
for c in header[3:]:
    lane, level, stat = c.rsplit("/", 2)
    assert level == "coarse" or level in "12345", c
vals = np.array([[float(v) for v in r[3:]] for r in body])
assert np.isfinite(vals).all()
# The short clip (10 frames at 30 Hz) allows 4 levels: level 5 reports identity details.
le5 = header.index("Hips/5/log_energy")
assert abs(vals[1, le5 - 3] - math.log(1e-10)) < 1e-4, vals[1, le5 - 3]
assert vals[0, le5 - 3] > math.log(1e-10) + 1

with h5py.File(tmp + "/f.h5", "r") as h:
    X = h["features"][()]
    assert X.dtype == np.float32 and X.shape == (2, len(header) - 3), (X.dtype, X.shape)
    cols = [c.decode() for c in h["columns"][()]]
    assert cols == header[3:]
    assert [c.decode() for c in h["clip"][()]] == ["cmu_131_03", "short"]
    assert list(h["start_frame"][()]) == [0, 0] and list(h["end_frame"][()]) == [1102, 40]
    assert h.attrs["rate_hz"] == 30.0 and h.attrs["levels"] == 5.0
    assert h.attrs["scheme"] == "haar" and h.attrs["frame"] == "both", dict(h.attrs)
    assert np.allclose(X, vals, rtol=1e-6, atol=1e-6)
with h5py.File(tmp + "/w.h5", "r") as h:
    s, e = h["start_frame"][()], h["end_frame"][()]
    # 276 frames at 30 Hz in windows of 30 every 15: 17 windows, starting every 60 input frames.
    assert h["features"].shape[0] == 17 and list(s[:3]) == [0, 60, 120], (h["features"].shape, s[:3])
    assert all(b > a for a, b in zip(s, e)) and e[-1] <= 1102
    assert h.attrs["window_seconds"] == 1.0 and h.attrs["hop_seconds"] == 0.5
print("features_output_test: CSV and HDF5 read by csv and h5py, same values; short clip ok")
PY
