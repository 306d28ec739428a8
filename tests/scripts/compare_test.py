#!/usr/bin/python3
"""ctest of bench/compare's two guards on synthetic JSON (nothing run, nothing timed):

  - quality metrics (format qlift-metrics-1, what bench/quality and bench/recognition write): an
    error up by more than 1% or an accuracy down by more than 1% is WORSE (exit 1), naming the
    metric; within 1%, or better, passes; a metric missing from NEW fails;
  - benchmark runs from different CPUs (model or flags, scripts/bench's qlift_machine record) are
    refused (exit 2) unless --force; the same CPU compares as before.

    tests/scripts/compare_test.py
"""

import copy
import json
import os
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
TOOL = os.path.join(ROOT, "bench", "compare")

METRICS = {"format": "qlift-metrics-1", "tool": "bench/quality", "commit": "synthetic", "settings": {},
           "metrics": {"quality/qlift default (automatic)/sigma 0.5/mean_deg": {"value": 0.2, "unit": "deg", "better": "lower"},
                       "recognition/qlift default/class/accuracy": {"value": 0.8, "unit": "accuracy", "better": "higher"}}}
ERROR = "quality/qlift default (automatic)/sigma 0.5/mean_deg"
ACCURACY = "recognition/qlift default/class/accuracy"
MACHINE = {"cpu": "Synthetic CPU 1", "flags": ["avx2", "fma"], "cores": 2, "load": [1.0, 1.0, 1.0]}
RUN = {"context": {"qlift_machine": MACHINE},
       "benchmarks": [{"name": "kernel/x", "run_name": "kernel/x", "run_type": "iteration", "real_time": 100.0,
                       "time_unit": "ns"}]}

failures = []


def check(what, ok, detail=""):
    print(("ok    " if ok else "FAIL  ") + what)
    if not ok:
        failures.append(what)
        print("      " + detail.replace("\n", "\n      "))


def compare(tmp, old, new, *extra):
    paths = [os.path.join(tmp, "old.json"), os.path.join(tmp, "new.json")]
    for path, data in zip(paths, (old, new)):
        with open(path, "w") as f:
            json.dump(data, f)
    r = subprocess.run([sys.executable, TOOL, *paths, *extra], capture_output=True, text=True)
    return r, r.stdout + r.stderr


def with_metric(name, factor):
    d = copy.deepcopy(METRICS)
    d["metrics"][name]["value"] *= factor
    return d


def main():
    with tempfile.TemporaryDirectory() as tmp:
        r, out = compare(tmp, METRICS, METRICS)
        check("equal metrics pass", r.returncode == 0, out)
        r, out = compare(tmp, METRICS, with_metric(ERROR, 1.015))
        check("an error up 1.5% is WORSE (exit 1), named", r.returncode == 1 and "WORSE" in out and ERROR in out, out)
        r, out = compare(tmp, METRICS, with_metric(ERROR, 1.005))
        check("an error up 0.5% passes", r.returncode == 0, out)
        r, out = compare(tmp, METRICS, with_metric(ERROR, 0.9))
        check("an error down 10% passes, as better", r.returncode == 0 and "better" in out, out)
        r, out = compare(tmp, METRICS, with_metric(ACCURACY, 0.985))
        check("an accuracy down 1.5% is WORSE", r.returncode == 1 and "WORSE" in out, out)
        r, out = compare(tmp, METRICS, with_metric(ACCURACY, 1.05))
        check("an accuracy up 5% passes", r.returncode == 0, out)
        r, out = compare(tmp, METRICS, with_metric(ERROR, 1.015), "--quality-tolerance", "0.02")
        check("--quality-tolerance 0.02 lets 1.5% pass", r.returncode == 0, out)
        gone = copy.deepcopy(METRICS)
        del gone["metrics"][ERROR]
        r, out = compare(tmp, METRICS, gone)
        check("a metric missing from NEW fails", r.returncode == 1 and "MISSING" in out, out)
        r, out = compare(tmp, METRICS, RUN)
        check("metrics against a benchmark run are refused (exit 2)", r.returncode == 2, out)

        r, out = compare(tmp, RUN, RUN)
        check("runs of the same CPU compare (exit 0), both machines printed",
              r.returncode == 0 and out.count("Synthetic CPU 1") == 2, out)
        other = copy.deepcopy(RUN)
        other["context"]["qlift_machine"]["flags"] = ["avx2", "fma", "avx512f"]
        r, out = compare(tmp, RUN, other)
        check("runs of different CPU flags are refused (exit 2)", r.returncode == 2 and "different CPUs" in out, out)
        other["context"]["qlift_machine"] = dict(MACHINE, cpu="Synthetic CPU 2")
        r, out = compare(tmp, RUN, other)
        check("runs of different CPU models are refused (exit 2)", r.returncode == 2 and "different CPUs" in out, out)
        r, out = compare(tmp, RUN, other, "--force")
        check("--force compares them", r.returncode == 0 and "--force" in out, out)
        slow = copy.deepcopy(RUN)
        slow["benchmarks"][0]["real_time"] = 120.0
        r, out = compare(tmp, RUN, slow)
        check("and a 20% slower case still fails the time comparison", r.returncode == 1 and "SLOWER" in out, out)
    print(f"\n{len(failures)} failed" if failures else "\nall passed")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
