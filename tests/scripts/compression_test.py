#!/usr/bin/python3
"""ctest (label bench) of bench/compression: one small clip (tests/data/cmu_131_03.bvh, its first
240 frames, a CMU-skeleton file) at 0.01 cm through the front script and qlift_compression.

Checks, from the JSON, against ACL as the independent reference: the one metric's max on ACL's
output agrees with ACL's own calculate_compression_error to 1%; qlift's max (the same metric on
its output) is within its 0.01 cm bound; both codecs compress; the table and the plot are
written. Then it breaks each rule on purpose (qlift_compression --break metric: the metric 2% off;
--break bound: qlift encoded at 4x the precision it is held to) and checks that the run fails
(exit status 1) and says which check failed.

    tests/scripts/compression_test.py PATH/TO/qlift_compression
"""

import json
import os
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
CLIP = os.path.join(ROOT, "tests", "data", "cmu_131_03.bvh")
PRECISION = 0.01


def run(program, tmp, *extra):
    out = os.path.join(tmp, "c.json")
    cmd = [sys.executable, os.path.join(ROOT, "bench", "compression"), "--program", program, "--precision",
           str(PRECISION), "--max-frames", "240", "--json", out, CLIP]
    if extra:  # --break goes to the program itself: the front script has no such option
        r = subprocess.run([program, "--precision", str(PRECISION), "--max-frames", "240", "--json", out, *extra,
                            CLIP], capture_output=True, text=True)
    else:
        r = subprocess.run(cmd, capture_output=True, text=True)
    with open(out) as f:
        return r, json.load(f)


def main():
    program = sys.argv[1]
    with tempfile.TemporaryDirectory() as tmp:
        r, d = run(program, tmp)
        assert r.returncode == 0, (r.returncode, r.stdout, r.stderr)
        assert "| 0.01 cm | qlift |" in r.stdout and "| 0.01 cm | ACL 2.1.0 |" in r.stdout, r.stdout
        try:
            import matplotlib  # noqa: F401
            assert os.path.getsize(os.path.join(tmp, "c.png")) > 0
        except ImportError:
            pass
        (clip,) = d["clips"]
        assert clip["frames"] == 240 and abs(clip["unit_cm"] - 2.54 / 0.45) < 1e-8, clip
        (run0,) = clip["runs"]
        q, a = run0["qlift"], run0["acl"]
        # The metric against ACL's own measurement of ACL's output.
        assert a["own_max_cm"] > 0 and abs(a["max_cm"] - a["own_max_cm"]) <= 0.01 * a["own_max_cm"], a
        assert a["agrees"], a
        # qlift within its bound, as measured by the same metric on its decoder's output.
        assert 0 < q["max_cm"] <= PRECISION, q
        assert q["within_bound"], q
        for c in (q, a):
            assert c["bytes"] > 0 and c["ratio"] > 1 and c["compress_mb_s"] > 0 and c["decompress_mb_s"] > 0, c
            assert abs(c["ratio"] * c["bytes"] - clip["raw_bytes"]) <= 1e-5 * clip["raw_bytes"], c
        assert clip["raw_bytes"] == 240 * clip["joints"] * 28, clip
        assert d["ok"] and d["broken_on_purpose"] is None, d

        # Each check must catch its rule broken on purpose.
        r, d = run(program, tmp, "--break", "metric")
        assert r.returncode == 1 and not d["ok"], (r.returncode, r.stderr)
        assert "DISAGREE" in r.stderr and not d["clips"][0]["runs"][0]["acl"]["agrees"], r.stderr
        r, d = run(program, tmp, "--break", "bound")
        assert r.returncode == 1 and not d["ok"], (r.returncode, r.stderr)
        assert "OVER ITS BOUND" in r.stderr and not d["clips"][0]["runs"][0]["qlift"]["within_bound"], r.stderr
    print("compression_test: ok")


if __name__ == "__main__":
    main()
