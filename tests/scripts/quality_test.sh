#!/usr/bin/env bash
# ctest smoke test of bench/quality --quick (tests/data, 600 frames, sigma 0.5 and 2): the table and
# the plot are written, and the automatic default beats the noisy input on every clip by 20%, and
# the same denoiser without fault repair by 10% on the spike and identity-run cases; on the position
# noise cases it halves every clip's position error and beats a 6 Hz Butterworth.
#   tests/scripts/quality_test.sh PATH/TO/qlift
# Exits 77 (ctest: skipped) when Debian's python3-numpy/scipy/pywt/h5py/matplotlib are missing.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(dirname "$(dirname "$here")")
qlift=${1:?usage: tests/scripts/quality_test.sh PATH/TO/qlift}
if ! /usr/bin/python3 -c 'import numpy, scipy, pywt, h5py, matplotlib' 2>/dev/null; then
  echo "quality_test: python3-numpy/scipy/pywt/h5py/matplotlib missing (scripts/setup installs them): skipped"
  exit 77
fi
if grep -q __asan_init "$qlift" 2>/dev/null; then
  echo "quality_test: a sanitizer build (the benchmark's runs would take minutes at -O0): skipped"
  exit 77
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
/usr/bin/python3 "$root/bench/quality" --quick --qlift "$qlift" --out "$tmp" --threads 1 >/dev/null
test -s "$tmp/quality.md" && test -s "$tmp/quality.png" && test -s "$tmp/quality_positions.png"
/usr/bin/python3 - "$tmp/quality.json" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
auto, noisy = d["qlift default (automatic)"], d["noisy input"]
for s in auto:
    for clip, f in auto[s].items():
        assert f["mean"] < 0.8 * noisy[s][clip]["mean"], (s, clip, f["mean"], noisy[s][clip]["mean"])
        assert not f["worse"], (s, clip, f)
        # (the first and last frames alone are not asserted: the default does not yet always beat the
        # noisy input there; docs/benchmarks.md "Denoising quality" reports how often)
# Positions: the default at least halves every clip's position error, and beats Butterworth at 6 Hz.
p = json.load(open(sys.argv[1].replace("quality.json", "quality_positions.json")))
for s in p["noisy input"]:
    for clip, f in p["qlift default (automatic)"][s].items():
        assert f["mean"] < 0.5 * p["noisy input"][s][clip]["mean"], (s, clip, f)
        assert f["mean"] < p["butterworth-6hz"][s][clip]["mean"], (s, clip, f)
print("quality_test: ok")
PY
# The fault cases: on every clip the default (faults repaired) beats the same denoiser without the
# repair where spikes are large, and repairs something.
/usr/bin/python3 - "$tmp/quality_faults.json" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
m = d["methods"]
auto, off = m["qlift default (automatic)"], m["qlift automatic, --faults off"]
for case in ("spikes 20° 1%", "spikes 45° 2%", "identity runs 3-10"):
    for clip, f in auto[case].items():
        assert f["mean"] < 0.9 * off[case][clip]["mean"], (case, clip, f["mean"], off[case][clip]["mean"])
        assert d["repaired"][case][clip] > 0, (case, clip)
print("quality_test: faults ok")
PY
# metrics.json: the tables' figures in the one layout bench/compare and bench/ab compare, equal to
# quality.json's (the mean over clips of the default's mean error, in degrees); a run compares
# clean with itself, and an error raised by 2% is a regression (exit 1).
/usr/bin/python3 - "$tmp/quality.json" "$tmp/metrics.json" "$root/bench/compare" <<'PY'
import json, math, subprocess, sys
q, m = json.load(open(sys.argv[1])), json.load(open(sys.argv[2]))
assert m["format"] == "qlift-metrics-1" and m["tool"] == "bench/quality", m.get("format")
auto = q["qlift default (automatic)"]
for s, clips in auto.items():
    want = math.degrees(sum(f["mean"] for f in clips.values()) / len(clips))
    got = m["metrics"][f"quality/qlift default (automatic)/sigma {float(s):g}/mean_deg"]
    assert abs(got["value"] - want) <= 1e-9 * want and got["better"] == "lower", (s, got, want)
r = subprocess.run([sys.executable, sys.argv[3], sys.argv[2], sys.argv[2]], capture_output=True, text=True)
assert r.returncode == 0, r.stdout + r.stderr
name = next(iter(m["metrics"]))
m["metrics"][name]["value"] *= 1.02
worse = sys.argv[2] + ".worse.json"
json.dump(m, open(worse, "w"))
r = subprocess.run([sys.executable, sys.argv[3], sys.argv[2], worse], capture_output=True, text=True)
assert r.returncode == 1 and "WORSE" in r.stdout, r.stdout + r.stderr
print("quality_test: metrics ok")
PY
