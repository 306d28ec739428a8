#!/usr/bin/python3
"""ctest of bench/instructions' gate on synthetic JSON (no valgrind, nothing timed): the rule is
"fail when a case's instructions per unit rose by more than the tolerance (3%), or a case of the
baseline is missing; a fall or a new case never fails", and the failure names the case and says
how to update the baseline on purpose. Also: --check refuses (exit 77) a baseline made with
another toolchain than the build's.

    tests/scripts/instructions_gate_test.py BUILD_DIR
"""

import copy
import json
import os
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
TOOL = os.path.join(ROOT, "bench", "instructions")

BASE = {
    "format": "qlift-instructions-1", "commit": "synthetic", "arch": "avx2", "valgrind": "valgrind-3.19.0",
    "toolchain": {"compiler": "synthetic", "build_type": "Release", "cxx_flags": ""},
    "machine": {"cpu": "synthetic", "flags": ["avx2"], "cores": 2},
    "cases": {
        "kernel/linear_predict/float/avx2": {"per_unit": 8.0, "unit": "quaternion", "instructions": 8, "units": 1},
        "roundtrip/linear/float/256x1024/threads:1": {"per_unit": 40.0, "unit": "quaternion", "instructions": 40, "units": 1},
        "job/import/cmu_131_03": {"per_unit": 100.0, "unit": "byte", "instructions": 100, "units": 1},
    },
}

failures = []


def check(what, ok, detail=""):
    print(("ok    " if ok else "FAIL  ") + what)
    if not ok:
        failures.append(what)
        if detail:
            print("      " + detail.replace("\n", "\n      "))


def compare(tmp, new, tolerance=None):
    old_path, new_path = os.path.join(tmp, "old.json"), os.path.join(tmp, "new.json")
    for path, data in ((old_path, BASE), (new_path, new)):
        with open(path, "w") as f:
            json.dump(data, f)
    cmd = [sys.executable, TOOL, "--compare", old_path, new_path]
    if tolerance is not None:
        cmd += ["--tolerance", str(tolerance)]
    return subprocess.run(cmd, capture_output=True, text=True)


def scaled(case, factor):
    new = copy.deepcopy(BASE)
    new["cases"][case]["per_unit"] *= factor
    return new


def main():
    if len(sys.argv) != 2:
        print(__doc__)
        return 2
    build = sys.argv[1]
    predict = "kernel/linear_predict/float/avx2"
    with tempfile.TemporaryDirectory() as tmp:
        r = compare(tmp, BASE)
        check("identical counts pass", r.returncode == 0, r.stdout + r.stderr)

        r = compare(tmp, scaled(predict, 1.05))
        check("a 5% rise fails (exit 1)", r.returncode == 1, r.stdout + r.stderr)
        check("the failure names the case and the change", predict in r.stderr and "+5.0%" in r.stderr, r.stderr)
        check("the failure says how to update the baseline", "bench/instructions --update" in r.stderr, r.stderr)

        r = compare(tmp, scaled(predict, 1.029))
        check("a 2.9% rise passes", r.returncode == 0, r.stdout + r.stderr)
        r = compare(tmp, scaled("job/import/cmu_131_03", 1.031))
        check("a 3.1% rise of a per-byte case fails", r.returncode == 1 and "job/import/cmu_131_03" in r.stderr,
              r.stdout + r.stderr)
        r = compare(tmp, scaled(predict, 1.05), tolerance=0.06)
        check("--tolerance 0.06 lets a 5% rise pass", r.returncode == 0, r.stdout + r.stderr)

        r = compare(tmp, scaled(predict, 0.8))
        check("a fall passes, reported as fell", r.returncode == 0 and "fell" in r.stdout, r.stdout + r.stderr)

        gone = copy.deepcopy(BASE)
        del gone["cases"][predict]
        r = compare(tmp, gone)
        check("a case missing from the run fails, named", r.returncode == 1 and predict in r.stderr, r.stdout + r.stderr)

        more = copy.deepcopy(BASE)
        more["cases"]["kernel/new/float/avx2"] = {"per_unit": 1.0, "unit": "quaternion", "instructions": 1, "units": 1}
        r = compare(tmp, more)
        check("a new case passes, listed as new", r.returncode == 0 and "new" in r.stdout, r.stdout + r.stderr)

        bad = os.path.join(tmp, "bad.json")
        with open(bad, "w") as f:
            json.dump({"benchmarks": []}, f)
        r = subprocess.run([sys.executable, TOOL, "--compare", bad, bad], capture_output=True, text=True)
        check("a file of another format is refused (exit 2)", r.returncode == 2 and "not bench/instructions JSON" in r.stderr,
              r.stdout + r.stderr)

        if os.path.exists(os.path.join(build, "CMakeCache.txt")):  # the toolchain guard of --check
            base = os.path.join(tmp, "base.json")
            with open(base, "w") as f:
                json.dump(BASE, f)
            r = subprocess.run([sys.executable, TOOL, "--check", "--baseline", base, "--build", build],
                               capture_output=True, text=True, timeout=60)
            check("--check skips (77) a baseline of another toolchain",
                  r.returncode == 77 and "not comparable" in r.stderr, r.stdout + r.stderr)
    print(f"\n{len(failures)} failed" if failures else "\nall passed")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
