#!/usr/bin/env python3
"""The layers run one way (docs/contributing.md): every project #include in the sources points to
the same folder or to a lower layer, never up or sideways.

    base  <-  kernels  <-  engine/parallel  <-  engine/transform  <-  engine/{interleaved, denoise,
    analysis}  <-  engine/jobs  <-  engine/api  <-  cli, python;  io beside the engine, on base only.

cli/ and python/ are clients of the public API alone: the headers CMakeLists.txt installs
(engine/api/*.hpp but engine/api/detail/, and the base/ headers they include; cli/ also io/interrupt.hpp: the signal handlers and cleanup registry a program owns, not the
library), never a SIMD, threading, HDF5 or MPI header. engine/ itself holds only its sub-folders.

    tests/layers/include_layers_test.py [SOURCE_ROOT]

Checks the tree, then checks that the check catches a violation injected into a copy of the
include lists (an upward include, a sideways one, an internal header in cli/, a SIMD header).
"""
import os
import re
import sys

# folder -> rank; a file may include its own folder and folders of a lower rank, except that
# folders of equal rank (the engine's three users of the transform) never include each other.
RANKS = {
    "base": 0,
    "kernels": 1,
    "engine/parallel": 2,
    "engine/transform": 3,
    "engine/interleaved": 4,
    "engine/denoise": 4,
    "engine/analysis": 4,
    "engine/jobs": 5,
    "engine/api/detail": 6,
    "engine/api": 6,
    "cli": 7,
    "python": 7,
}
# io/ sits beside the engine: it may include base/ and itself; the jobs and the API above include it.
IO_ALLOWED = {"base", "io"}
PUBLIC = set()  # what CMakeLists.txt installs: the public headers (read by public_headers())
CLIENT_EXTRA = {"cli": {"io/interrupt.hpp"}, "python": set()}
FORBIDDEN_SYSTEM = re.compile(r"^(xsimd|tbb|oneapi|hdf5|H5|mpi)")
INCLUDE = re.compile(r'^\s*#\s*include\s*([<"])([^>"]+)[>"]')
SOURCES = ("base", "kernels", "engine", "io", "cli", "python")


def public_headers(root):
    """The headers CMakeLists.txt installs (its install(FILES ...) lines): the public API."""
    text = open(os.path.join(root, "CMakeLists.txt"), encoding="utf-8").read()
    found = set()
    for m in re.finditer(r"install\(FILES ([^)]*)\)", text):
        found.update(w for w in m.group(1).split() if w.endswith(".hpp"))
    return found


def folder_of(path):
    """The layer folder a project path belongs to (the longest RANKS key, or io)."""
    if path.startswith("io/"):
        return "io"
    best = None
    for f in RANKS:
        if path.startswith(f + "/") and (best is None or len(f) > len(best)):
            best = f
    return best


def violations(includes):
    """includes: {file: [(kind, target), ...]} with project-relative paths. Returns messages."""
    bad = []
    for src, lines in sorted(includes.items()):
        layer = folder_of(src)
        for kind, target in lines:
            if layer in ("cli", "python"):
                if kind == "<" and FORBIDDEN_SYSTEM.match(target):
                    bad.append(f"{src}: includes <{target}> (clients of the API see no SIMD, threading, HDF5 or MPI type)")
                    continue
            tfolder = folder_of(target) if "/" in target else None
            if tfolder is None:
                continue  # a system or third-party header
            if layer in ("cli", "python"):
                if tfolder == layer or target in PUBLIC or target in CLIENT_EXTRA[layer]:
                    continue
                bad.append(f"{src}: includes \"{target}\" (only the installed public headers)")
                continue
            if layer == "io":
                if tfolder not in IO_ALLOWED:
                    bad.append(f"{src}: includes \"{target}\" (io/ uses base/ only)")
                continue
            if tfolder == layer:
                continue
            if tfolder == "io":
                if RANKS[layer] < RANKS["engine/jobs"]:
                    bad.append(f"{src}: includes \"{target}\" (only the jobs and the API use io/)")
                continue
            if tfolder in ("cli", "python"):
                bad.append(f"{src}: includes \"{target}\" (nothing includes the front ends)")
                continue
            if layer == "engine/api" and tfolder == "engine/api/detail":
                continue
            if layer == "engine/api/detail" and tfolder == "engine/api":
                continue
            if RANKS[tfolder] >= RANKS[layer]:
                way = "up" if RANKS[tfolder] > RANKS[layer] else "sideways"
                bad.append(f"{src}: includes \"{target}\" ({way}: {tfolder} is not below {layer})")
    return bad


def scan(root):
    includes = {}
    for top in SOURCES:
        for d, _, files in os.walk(os.path.join(root, top)):
            for name in files:
                if not name.endswith((".hpp", ".cpp", ".h")):
                    continue
                path = os.path.join(d, name)
                rel = os.path.relpath(path, root).replace(os.sep, "/")
                lines = []
                with open(path, encoding="utf-8") as f:
                    for line in f:
                        m = INCLUDE.match(line)
                        if m:
                            lines.append((m.group(1), re.sub(r"^(\.\./)+", "", m.group(2))))
                includes[rel] = lines
    return includes


def main():
    root = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..")
    includes = scan(root)
    PUBLIC.update(public_headers(root))
    if "engine/api/qlift.hpp" not in PUBLIC:
        print("include_layers: CMakeLists.txt installs no engine/api/qlift.hpp: cannot tell the public headers")
        return 1
    if len(includes) < 50:
        print(f"include_layers: only {len(includes)} source files under {root}: wrong root?")
        return 1
    bad = violations(includes)
    bad += [f"engine/{n}: a source at engine/'s top level (each belongs to a sub-folder by job)"
            for n in sorted(os.listdir(os.path.join(root, "engine"))) if os.path.isfile(os.path.join(root, "engine", n))]
    if bad:
        print("includes against the layers (tests/layers/include_layers_test.py explains them):")
        print("\n".join(bad))
        return 1
    # The check must catch each kind of violation injected into a copy.
    injected = [
        ("base/quat.hpp", ('"', "kernels/dispatch.hpp")),
        ("engine/transform/transform.cpp", ('"', "engine/api/qlift.hpp")),
        ("engine/denoise/denoise.cpp", ('"', "engine/analysis/features.hpp")),
        ("io/bvh.cpp", ('"', "engine/transform/planes.hpp")),
        ("engine/analysis/features.cpp", ('"', "io/archive.hpp")),
        ("cli/main.cpp", ('"', "engine/jobs/common.hpp")),
        ("cli/main.cpp", ('"', "../base/quat.hpp".replace("../", ""))),
        ("cli/main.cpp", ("<", "xsimd/xsimd.hpp")),
        ("python/qlift_module.cpp", ('"', "engine/api/detail/errors.hpp")),
        ("python/qlift_module.cpp", ('"', "io/interrupt.hpp")),
        ("cli/main.cpp", ('"', "base/quat.hpp")),
    ]
    for src, line in injected:
        copy = {k: list(v) for k, v in includes.items()}
        copy.setdefault(src, []).append(line)
        if not violations(copy):
            print(f"include_layers: the check missed an injected include: {src}: {line[1]}")
            return 1
    print(f"include_layers: {len(includes)} files, every include one way; {len(injected)} injected violations caught")
    return 0


if __name__ == "__main__":
    sys.exit(main())
