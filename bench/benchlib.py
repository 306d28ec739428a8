"""Helpers the regression tools in bench/ share (bench/instructions, bench/ab, bench/compare,
bench/history): the machine a result was measured on, the build's toolchain, the git commit,
reading JSON, and building and timing any revision.

Not a program; the tools put their own folder first on sys.path and import it.
"""

import json
import os
import platform
import re
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

# The CPU flags that decide which of qlift's kernels run (kernels/cpu.hpp) and how fast.
KEY_FLAGS = ("sse4_2", "avx", "avx2", "fma", "avx512f", "avx512bw", "avx512dq", "avx512cd")


class ToolError(Exception):
    """A one-line error the tools print as 'bench/<tool>: <message>' before exiting 2."""


def cpu_info():
    """CPU model and the KEY_FLAGS it has, from /proc/cpuinfo (the first processor)."""
    model, flags = None, None
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                key, _, val = line.partition(":")
                key = key.strip()
                if key == "model name" and model is None:
                    model = val.strip()
                elif key == "flags" and flags is None:
                    flags = set(val.split())
    except OSError:
        pass
    model, flags = model or platform.processor() or "unknown", flags or set()
    return model, [f for f in KEY_FLAGS if f in flags]


def machine(memory_gbs=None):
    """What a result was measured on: CPU model, key flags, cores, load average and, when the
    caller measured it (the in-place streaming passes), the memory speed in GB/s."""
    model, flags = cpu_info()
    m = {"cpu": model, "flags": flags, "cores": os.cpu_count(), "load": [round(x, 2) for x in os.getloadavg()],
         "host": platform.node()}
    if memory_gbs is not None:
        m["memory_gbs"] = round(memory_gbs, 2)
    return m


def machine_line(m):
    """One line for a report: 'AMD EPYC (avx2 fma ...), 2 cores, load 1.02 0.97 0.88, memory 9.1 GB/s'."""
    text = f"{m.get('cpu', '?')} ({' '.join(m.get('flags', [])) or 'no SIMD flags'}), {m.get('cores', '?')} cores"
    if m.get("load"):
        text += ", load " + " ".join(f"{x:.2f}" for x in m["load"])
    if m.get("memory_gbs") is not None:
        text += f", memory {m['memory_gbs']:.1f} GB/s (in-place passes)"
    return text


def same_cpu(a, b):
    """Whether two machine records name the same CPU model and flags (what makes times comparable)."""
    return a.get("cpu") == b.get("cpu") and a.get("flags") == b.get("flags")


def git(*args, cwd=ROOT):
    return subprocess.run(["git", *args], cwd=cwd, check=True, capture_output=True, text=True).stdout.strip()


def commit_name(cwd=ROOT):
    """The short commit of the tree, with -dirty when it has changes (untracked files count)."""
    try:
        name = git("rev-parse", "--short", "HEAD", cwd=cwd)
        return name + ("-dirty" if git("status", "--porcelain", cwd=cwd) else "")
    except (OSError, subprocess.CalledProcessError):
        return "nogit"


def toolchain(build):
    """The compiler (its --version line), build type and flags of a CMake build folder: what an
    instruction count depends on besides the source."""
    cache = {}
    path = os.path.join(build, "CMakeCache.txt")
    try:
        with open(path) as f:
            for line in f:
                m = re.match(r"^([A-Za-z_0-9]+):[A-Z]+=(.*)$", line.rstrip("\n"))
                if m:
                    cache[m.group(1)] = m.group(2)
    except OSError as e:
        raise ToolError(f"cannot read {path}: {e.strerror} (is {build} a CMake build folder?)")
    cxx = cache.get("CMAKE_CXX_COMPILER", "")
    try:
        version = subprocess.run([cxx, "--version"], capture_output=True, text=True).stdout.splitlines()[0]
    except (OSError, IndexError):
        version = cxx or "unknown"
    build_type = cache.get("CMAKE_BUILD_TYPE", "")
    flags = " ".join(x for x in (cache.get("CMAKE_CXX_FLAGS", ""), cache.get(f"CMAKE_CXX_FLAGS_{build_type.upper()}", ""))
                     if x).strip()
    return {"compiler": version, "build_type": build_type, "cxx_flags": flags}


def load_json(path, what):
    try:
        with open(path) as f:
            return json.load(f)
    except OSError as e:
        raise ToolError(f"cannot read {path}: {e.strerror}")
    except ValueError as e:
        raise ToolError(f"{path} is not JSON ({e}); expected {what}")


def write_json(path, data):
    """Writes data to path atomically (a temporary file renamed into place)."""
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        json.dump(data, f, indent=1, sort_keys=False)
        f.write("\n")
    os.replace(tmp, path)


def memory_gbs_from(bench_json):
    """The memory speed a Google Benchmark run measured: the in-place streaming passes'
    stream_bytes_per_second (inplace/<shape>, float, one thread; the median when repeated), in GB/s."""
    speeds = [float(b["stream_bytes_per_second"]) for b in bench_json.get("benchmarks", [])
              if re.match(r"^inplace/\d+x\d+$", b.get("run_name", b.get("name", ""))) and "stream_bytes_per_second" in b
              and b.get("run_type") == "iteration"]
    return sorted(speeds)[len(speeds) // 2] / 1e9 if speeds else None


def bench_machine(data):
    """The machine record of a Google Benchmark JSON file scripts/bench wrote (None if absent)."""
    return data.get("context", {}).get("qlift_machine") if isinstance(data, dict) else None


METRICS_FORMAT = "qlift-metrics-1"


def metrics_file(tool, metrics, settings, commit=None):
    """The one layout of bench/quality's and bench/recognition's results: metrics is
    name -> (value, unit, better), better "lower" (an error) or "higher" (an accuracy)."""
    return {"format": METRICS_FORMAT, "tool": tool, "commit": commit or commit_name(),
            "date": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
            "machine": machine(), "settings": settings,
            "metrics": {n: {"value": float(v), "unit": u, "better": b} for n, (v, u, b) in metrics.items()}}


def is_metrics(data):
    return isinstance(data, dict) and data.get("format") == METRICS_FORMAT and isinstance(data.get("metrics"), dict)


def compare_metrics(old, new, tolerance, out=sys.stdout):
    """Prints one row per metric of two metrics files and returns the number of regressions: a
    metric worse by more than tolerance relative to OLD (an error up by 1%, an accuracy down by
    1%, at the default 0.01), or missing from NEW."""
    rows, worse = [], 0
    for name in list(old["metrics"]) + [n for n in new["metrics"] if n not in old["metrics"]]:
        o, n = old["metrics"].get(name), new["metrics"].get(name)
        if n is None or o is None:
            rows.append((name, f"{o['value']:.4g}" if o else "-", f"{n['value']:.4g}" if n else "-", "",
                         "MISSING" if n is None else "new only"))
            worse += n is None
            continue
        change = n["value"] / o["value"] - 1 if o["value"] else (0.0 if n["value"] == o["value"] else float("inf"))
        bad = change if o["better"] == "lower" else -change  # > 0: worse
        status = "WORSE" if bad > tolerance else "better" if bad < -tolerance else "ok"
        worse += status == "WORSE"
        rows.append((name, f"{o['value']:.4g}", f"{n['value']:.4g}", f"{change:+.2%}", status))
    head = ("metric", "old", "new", "change", "status")
    width = [max(len(r[i]) for r in rows + [head]) for i in range(4)]
    for r in [head] + rows:
        print(f"{r[0]:<{width[0]}}  {r[1]:>{width[1]}}  {r[2]:>{width[2]}}  {r[3]:>{width[3]}}  {r[4]}", file=out)
    print(f"\n{len(rows)} metrics ({old.get('tool', '?')}), tolerance {tolerance:.0%}: {worse} worse or missing",
          file=out)
    return worse


# ---- revisions: builds and runs of any commit (bench/ab, bench/history) ------------------------------

REVISIONS_DIR = os.path.join(ROOT, "build", "ab")


def resolve(rev):
    """The full commit hash of a revision (anything `git rev-parse` takes)."""
    try:
        return git("rev-parse", "--verify", "--quiet", rev + "^{commit}")
    except subprocess.CalledProcessError:
        raise ToolError(f"{rev!r} is not a revision of this repository (git rev-parse)")


def build_revision(commit, log, tool="bench/ab", jobs=None):
    """The build folder of commit, building it first unless an earlier run did: the commit checked
    out as a detached worktree in build/ab/<commit>/ and built in its build/ (Release, only qlift and
    qlift_bench, ccache when installed, the paths relative to the tree so that every commit's
    unchanged files hit the cache). ToolError when it cannot be checked out or built."""
    import shutil
    src = os.path.join(REVISIONS_DIR, commit)
    out = os.path.join(src, "build")
    stamp = os.path.join(out, "ab-built")
    if os.path.exists(stamp):
        return out
    if not os.path.isdir(src):
        subprocess.run(["git", "worktree", "prune"], cwd=ROOT, capture_output=True)
        p = subprocess.run(["git", "worktree", "add", "--detach", src, commit], cwd=ROOT,
                           capture_output=True, text=True)
        if p.returncode != 0:
            raise ToolError(f"cannot check out {commit[:10]} in {src}: {p.stderr.strip()}")
    env = dict(os.environ)
    configure = ["cmake", "-S", src, "-B", out, "-DCMAKE_BUILD_TYPE=Release", "-DQLIFT_BUILD_TESTS=OFF",
                 "-DQLIFT_PYTHON=OFF", "-DQLIFT_BUILD_BENCH=ON"]
    if shutil.which("ccache"):
        configure += ["-DCMAKE_CXX_COMPILER_LAUNCHER=ccache", "-DCMAKE_C_COMPILER_LAUNCHER=ccache"]
        env["CCACHE_BASEDIR"] = src  # paths relative to the tree: every commit's unchanged files hit
    print(f"{tool}: building {commit[:10]} in {os.path.relpath(out, ROOT)}", file=log, flush=True)
    for cmd in (configure, ["cmake", "--build", out, "-j", str(jobs or os.cpu_count() or 2), "--target", "qlift",
                            "qlift_bench"]):
        p = subprocess.run(cmd, env=env, capture_output=True, text=True)
        if p.returncode != 0:
            tail = " | ".join(p.stdout.splitlines()[-3:] + p.stderr.splitlines()[-3:])
            raise ToolError(f"building {commit[:10]} failed: {tail}")
    with open(stamp, "w") as f:
        f.write(commit + "\n")
    return out


def run_bench(build_dir, pattern, metric, min_time, tmp, extra=()):
    """One fresh qlift_bench process of the cases matching pattern: case -> seconds per iteration
    (the median of its repetitions when `extra` asks for some)."""
    out = os.path.join(tmp, "bench.json")
    cmd = [os.path.join(build_dir, "bin", "qlift_bench"), f"--benchmark_filter={pattern}", f"--benchmark_out={out}",
           "--benchmark_out_format=json", *extra]
    if min_time is not None:
        cmd.append(f"--benchmark_min_time={min_time}")
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        raise ToolError(f"{' '.join(cmd)} exited with status {p.returncode}: {p.stderr.strip()[-300:]}")
    return bench_times(load_json(out, "Google Benchmark JSON"), metric)


def bench_times(data, metric="real_time"):
    """Google Benchmark JSON -> case -> seconds per iteration, the median of its repetitions."""
    scale = {"ns": 1e-9, "us": 1e-6, "ms": 1e-3, "s": 1.0}
    times = {}
    for b in data.get("benchmarks", []):
        if b.get("run_type") == "iteration" and not b.get("error_occurred"):
            times.setdefault(b.get("run_name", b["name"]), []).append(float(b[metric]) * scale[b.get("time_unit", "ns")])
    return {name: sorted(v)[len(v) // 2] for name, v in times.items()}


def main(argv):
    """python3 bench/benchlib.py annotate RUN.json [MEMORY.json]: adds the machine record (CPU,
    flags, cores, load average now, memory speed from MEMORY.json's or RUN.json's in-place
    passes) to RUN.json's context as qlift_machine and prints it in one line (scripts/bench)."""
    if len(argv) not in (2, 3) or argv[0] != "annotate":
        print(main.__doc__, file=sys.stderr)
        return 2
    try:
        data = load_json(argv[1], "Google Benchmark JSON")
        memory = memory_gbs_from(load_json(argv[2], "Google Benchmark JSON") if len(argv) == 3 else data)
    except ToolError as e:
        print(f"bench/benchlib.py: {e}", file=sys.stderr)
        return 2
    m = machine(memory)
    data.setdefault("context", {})["qlift_machine"] = m
    write_json(argv[1], data)
    print("machine: " + machine_line(m))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
