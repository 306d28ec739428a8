#!/usr/bin/python3
"""The Python module's overhead over the C++ engine, measured in one run (same machine state):

1. qlift.decompose + qlift.reconstruct of a C-contiguous float32 [8192, 1000, 4] array (linear,
   6 levels, --threads T, default 1) against qlift_bench's
   - roundtrip/linear/float/1000x8192/threads:T: the engine's forward + inverse on planes already
     in SoA form (the target: <= 1.3x);
   - api/arrays/linear/float/1000x8192/threads:T: the C++ public API's decompose into band arrays
     + reconstruct from them, on the same interleaved array;
   - api/planar/linear/float/1000x8192/threads:T: the C++ API's decompose_planar + reconstruct
     (the module's own path: what the module adds itself is the rest).
   - api/planar_reuse/linear/float/1000x8192/threads:T: the same with the planes and the result
     buffer of the previous iteration reused (decompose_planar_into: the reuse path's engine side).
   The four C++ cases run in one qlift_bench process after the Python timings, and the two take
   turns --rounds times (a change in the machine's load then touches both sides of the ratio).
   Two ways to call it, each its own row:
   - plain: qlift.reconstruct(qlift.decompose(q)), new objects every call (their memory comes from
     the kept blocks, engine/transform/planes_memory.cpp, after the first call);
   - reuse: qlift.decompose(q, out=dec) and qlift.reconstruct(dec, out=back), the objects of the
     previous call reused (for loops over clips of one shape);
   - keep: b = qlift.reconstruct(qlift.decompose(q)) with the previous b still alive while the new
     one is made (a pipeline that keeps its results; the kept blocks then hold three);
   - the plain call's two halves timed apart (decompose; reconstruct of that decomposition);
   and, for the record, the first plain call of the process (the kept blocks empty: page faults).
2. Two Python threads calling qlift.denoise at once (each threads=1) against one call alone, for two
   calls on 4096 x 500 float32: zero=2 (linear, 4 levels: the paper's zeroing, a memory-bound call)
   and the default method (qlift.denoise(q, threads=1), the call users make). Two ways: a pool of
   two worker threads kept for the run (one call on one worker against one on each: the target's
   figure), and new threads every time (one new thread against two: Python's thread start-up on
   both sides). Target: < 1.3x the time of one call (the GIL is released while the engine computes).

Usage: PYTHONPATH=build/python bench/python_overhead.py [--bench build/bin/qlift_bench] [--reps 5]
       [--rounds 2] [--threads 1]   (run it under the shared lock: flock /work/briefs/bench.lock ...)
Prints a table; --json FILE also writes the figures.
"""
import argparse
import json
import os
import subprocess
import sys
import threading
import time

import numpy as np

import qlift


def random_rotations(frames, joints, seed=0):
    """Smooth unit quaternions (a random walk per joint), float32, C-contiguous."""
    rng = np.random.default_rng(seed)
    steps = rng.normal(scale=0.02, size=(frames, joints, 4)).astype(np.float32)
    steps[..., 0] += 1
    q = np.cumsum(steps, axis=0, dtype=np.float32)
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    return np.ascontiguousarray(q, dtype=np.float32)


def samples(reps, f):
    """[(wall, CPU)] seconds of reps calls of f (CPU: the process's user + sys, all threads)."""
    runs = []
    for _ in range(reps):
        c0 = time.process_time()
        t0 = time.perf_counter()
        f()
        runs.append((time.perf_counter() - t0, time.process_time() - c0))
    return runs


def summary(runs):
    """(min, median) of the wall times and the min of the CPU times."""
    wall = [w for w, _ in runs]
    return min(wall), float(np.median(wall)), min(c for _, c in runs)


def cpp_cases(bench, names, reps):
    """{name: [(wall, CPU)]} seconds of qlift_bench cases' repetitions, run in one process."""
    pattern = "^(" + "|".join(names) + ")(/real_time)?$"
    out = subprocess.run([bench, f"--benchmark_filter={pattern}", "--benchmark_format=json",
                          f"--benchmark_repetitions={reps}", "--benchmark_min_time=0.5",
                          "--benchmark_min_warmup_time=0.2"],
                         capture_output=True, text=True, check=True)
    scale = {"ns": 1e-9, "us": 1e-6, "ms": 1e-3, "s": 1.0}
    runs = [b for b in json.loads(out.stdout)["benchmarks"] if b.get("run_type") == "iteration"]
    result = {}
    for name in names:
        mine = [r for r in runs if r["run_name"].split("/real_time")[0] == name]
        if not mine:
            sys.exit(f"qlift_bench has no case {name}")
        result[name] = [(r["real_time"] * scale[r["time_unit"]], r.get("process_cpu_ms", float("nan")) * 1e-3)
                        for r in mine]
    return result


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bench", default=os.path.join(here, "..", "build", "bin", "qlift_bench"))
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--rounds", type=int, default=2,
                    help="turns of the Python and the C++ cases (default 2); figures are over all of them")
    ap.add_argument("--threads", type=int, default=1,
                    help="threads of the round trip, Python and C++ alike (default 1, the target's case)")
    ap.add_argument("--json")
    a = ap.parse_args()
    threads = a.threads if a.threads > 0 else (os.cpu_count() or 1)

    # 1. overhead of the module's round trip. The Python cases and the C++ cases take turns,
    # --rounds times, so that a change in the machine's load between them touches both sides; each
    # figure is the min (median) over all the rounds' repetitions.
    q = random_rotations(8192, 1000)
    rt = lambda: qlift.reconstruct(qlift.decompose(q, scheme="linear", levels=6, threads=threads),  # noqa: E731
                                   threads=threads)
    t0 = time.perf_counter()
    back = rt()
    first = time.perf_counter() - t0
    err = float(np.max(np.abs(np.abs(np.sum(back.astype(np.float64) * q, axis=-1)) - 1)))
    del back
    dec = qlift.decompose(q, scheme="linear", levels=6, threads=threads)
    out = qlift.reconstruct(dec, threads=threads)

    def reuse():
        qlift.decompose(q, scheme="linear", levels=6, threads=threads, out=dec)
        qlift.reconstruct(dec, threads=threads, out=out)

    reuse()
    if not np.array_equal(out, rt()):
        sys.exit("the reuse path differs from the plain calls")
    kept, halves = {}, {}

    def keep():
        kept["b"] = rt()

    def dec_half():
        halves["d"] = qlift.decompose(q, scheme="linear", levels=6, threads=threads)

    def rec_half():
        qlift.reconstruct(halves.pop("d"), threads=threads)

    case = {k: f"{k}/linear/float/1000x8192/threads:{threads}"
            for k in ("roundtrip", "api/arrays", "api/planar", "api/planar_reuse")}
    py = {k: [] for k in ("plain", "reuse", "keep", "dec", "rec")}
    cpp = {name: [] for name in case.values()}
    keep()
    for _ in range(a.rounds):
        py["plain"] += samples(a.reps, rt)
        py["reuse"] += samples(a.reps, reuse)
        py["keep"] += samples(a.reps, keep)
        kept.clear()
        for _ in range(a.reps):
            py["dec"] += samples(1, dec_half)
            py["rec"] += samples(1, rec_half)
        for name, runs in cpp_cases(a.bench, list(case.values()), a.reps).items():
            cpp[name] += runs
    del q, dec, out
    py_min, py_med, py_cpu = summary(py["plain"])
    re_min, re_med, re_cpu = summary(py["reuse"])
    kp_min, kp_med, kp_cpu = summary(py["keep"])
    dh_min, dh_med, dh_cpu = summary(py["dec"])
    rh_min, rh_med, rh_cpu = summary(py["rec"])
    cpp_min, cpp_med, cpp_cpu = summary(cpp[case["roundtrip"]])
    arr_min, arr_med, arr_cpu = summary(cpp[case["api/arrays"]])
    api_min, api_med, api_cpu = summary(cpp[case["api/planar"]])
    apr_min, apr_med, apr_cpu = summary(cpp[case["api/planar_reuse"]])

    # 2. two Python threads at once vs one call, taking turns (one call, then two at once) in
    # every repetition, two ways: (a) a pool of two threads kept for the whole run (the way a
    # pipeline calls: concurrent.futures, a worker per core), one call on one worker against a call
    # on each; (b) new threads for every repetition, one new thread against two (thread start-up is
    # timed on both sides). The same two inputs in both.
    qs = [random_rotations(4096, 500, seed=s) for s in (1, 2)]

    class Pool:
        """Two worker threads that run den(i) when told to: go(1) runs worker 0 only, go(2) both."""

        def __init__(self, den):
            self.den, self.n, self.quit = den, 0, False
            self.start, self.end = threading.Barrier(3), threading.Barrier(3)
            self.workers = [threading.Thread(target=self.work, args=(i,), daemon=True) for i in range(2)]
            for w in self.workers:
                w.start()

        def work(self, i):
            while True:
                self.start.wait()
                if self.quit:
                    return
                if i < self.n:
                    self.den(i)
                self.end.wait()

        def go(self, n):
            self.n = n
            self.start.wait()
            self.end.wait()

        def close(self):
            self.quit = True
            self.start.wait()
            for w in self.workers:
                w.join()

    def on_new_threads(den, n):
        ts = [threading.Thread(target=den, args=(i,)) for i in range(n)]
        for t in ts:
            t.start()
        for t in ts:
            t.join()

    def one_and_two(den):
        pool = Pool(den)
        pool.go(1), pool.go(2), on_new_threads(den, 1), on_new_threads(den, 2)
        runs = {k: [] for k in ("one", "two", "new one", "new two")}
        for _ in range(a.rounds * a.reps):
            runs["one"] += samples(1, lambda: pool.go(1))
            runs["two"] += samples(1, lambda: pool.go(2))
            runs["new one"] += samples(1, lambda: on_new_threads(den, 1))
            runs["new two"] += samples(1, lambda: on_new_threads(den, 2))
        pool.close()
        return {k: summary(v) for k, v in runs.items()}

    zero2 = one_and_two(lambda i: qlift.denoise(qs[i], scheme="linear", levels=4, zero=2, threads=1))
    default = one_and_two(lambda i: qlift.denoise(qs[i], threads=1))
    (one_min, one_med, one_cpu), (two_min, two_med, two_cpu) = zero2["one"], zero2["two"]
    (dd1_min, dd1_med, dd1_cpu), (dd2_min, dd2_med, dd2_cpu) = default["one"], default["two"]

    rows = [
        (f"round trip 8192x1000x4 float32, linear L=6, threads={threads}, qlift (Python), plain", py_min, py_med, py_cpu),
        ("round trip, qlift (Python), reuse: decompose(out=dec), reconstruct(out=back)", re_min, re_med, re_cpu),
        ("round trip, qlift (Python), keep: the previous result alive while the next is made", kp_min, kp_med, kp_cpu),
        ("  its decompose alone (qlift.decompose)", dh_min, dh_med, dh_cpu),
        ("  its reconstruct alone (qlift.reconstruct of that decomposition)", rh_min, rh_med, rh_cpu),
        ("round trip, qlift (Python), plain, first call of the process (one run)", first, first, float("nan")),
        (f"round trip, qlift_bench {case['roundtrip']} (C++, planes)", cpp_min, cpp_med, cpp_cpu),
        (f"round trip, qlift_bench {case['api/arrays']} (C++ API, arrays)", arr_min, arr_med, arr_cpu),
        (f"round trip, qlift_bench {case['api/planar']} (C++ API, planar)", api_min, api_med, api_cpu),
        (f"round trip, qlift_bench {case['api/planar_reuse']} (C++ API, planar, reuse)", apr_min, apr_med, apr_cpu),
        ("denoise 4096x500x4 float32 zero=2 (linear, 4 levels) threads=1, one call (pool of two threads)", one_min, one_med, one_cpu),
        ("denoise zero=2, two Python threads at once (one call each, pool)", two_min, two_med, two_cpu),
        ("denoise zero=2, one call on a new thread", *zero2["new one"]),
        ("denoise zero=2, two calls on two new threads", *zero2["new two"]),
        ("denoise 4096x500x4 float32 default method (automatic) threads=1, one call (pool)", dd1_min, dd1_med, dd1_cpu),
        ("denoise default method, two Python threads at once (one call each, pool)", dd2_min, dd2_med, dd2_cpu),
        ("denoise default method, one call on a new thread", *default["new one"]),
        ("denoise default method, two calls on two new threads", *default["new two"]),
    ]
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    print(f"{'case':<96} {'min s':>8} {'median s':>9} {'min CPU s':>10}")
    for name, mn, md, cp in rows:
        print(f"{name:<96} {mn:8.4f} {md:9.4f} {cp:10.4f}")
    print(f"overhead Python / C++ round trip on planes: {py_min / cpp_min:.3f}x (min), {py_med / cpp_med:.3f}x (median); "
          f"target <= 1.3")
    print(f"  in CPU time (less sensitive to other processes): {py_cpu / cpp_cpu:.3f}x")
    print(f"overhead Python reuse path / C++ round trip on planes: {re_min / cpp_min:.3f}x (min), "
          f"{re_med / cpp_med:.3f}x (median), CPU {re_cpu / cpp_cpu:.3f}x")
    print(f"overhead Python / C++ API arrays round trip: {py_min / arr_min:.3f}x (min), {py_med / arr_med:.3f}x (median), "
          f"CPU {py_cpu / arr_cpu:.3f}x")
    print(f"overhead Python / C++ API planar round trip: {py_min / api_min:.3f}x (min), {py_med / api_med:.3f}x (median), "
          f"CPU {py_cpu / api_cpu:.3f}x")
    print(f"overhead Python reuse / C++ API planar reuse: {re_min / apr_min:.3f}x (min), CPU {re_cpu / apr_cpu:.3f}x")
    print(f"C++ API arrays / planes: {arr_min / cpp_min:.3f}x (min); planar / planes: {api_min / cpp_min:.3f}x (min)")
    print(f"overhead Python keep / C++ round trip on planes: {kp_min / cpp_min:.3f}x (min); keep / plain: {kp_min / py_min:.3f}x")
    print(f"two threads / one call, denoise zero=2: {two_min / one_min:.3f}x (min), {two_med / one_med:.3f}x (median); "
          f"target < 1.3")
    print(f"  CPU time of the two calls / twice one call's: {two_cpu / (2 * one_cpu):.3f} (1 = no cost from running together)")
    print(f"two threads / one call, denoise default method: {dd2_min / dd1_min:.3f}x (min), {dd2_med / dd1_med:.3f}x (median); "
          f"target < 1.3")
    print(f"  CPU time of the two calls / twice one call's: {dd2_cpu / (2 * dd1_cpu):.3f}")
    for name, r in (("zero=2", zero2), ("default method", default)):
        print(f"new threads each time, denoise {name}: two / one {r['new two'][0] / r['new one'][0]:.3f}x (min), "
              f"{r['new two'][1] / r['new one'][1]:.3f}x (median)")
    print(f"round-trip check: max | |a.b| - 1 | = {err:.2e}")
    if a.json:
        with open(a.json, "w") as f:
            json.dump({"rows": rows, "overhead_min": py_min / cpp_min, "overhead_reuse_min": re_min / cpp_min, "overhead_arrays_min": py_min / arr_min,
                       "overhead_api_min": py_min / api_min, "overhead_median": py_med / cpp_med,
                       "overhead_keep_min": kp_min / cpp_min,
                       "threads_ratio_min": two_min / one_min, "threads_ratio_median": two_med / one_med,
                       "threads_ratio_default_min": dd2_min / dd1_min,
                       "threads_ratio_default_median": dd2_med / dd1_med,
                       "threads_ratio_new_threads_min": zero2["new two"][0] / zero2["new one"][0],
                       "threads_ratio_default_new_threads_min": default["new two"][0] / default["new one"][0]}, f, indent=1)


if __name__ == "__main__":
    main()
