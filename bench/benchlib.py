"""Helpers the regression tools in bench/ share (bench/instructions, bench/ab, bench/compare):
the machine a result was measured on, the build's toolchain, the git commit, and reading JSON.

Not a program; the tools put their own folder first on sys.path and import it.
"""

import json
import os
import platform
import re
import subprocess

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
