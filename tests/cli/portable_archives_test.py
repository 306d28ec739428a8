#!/usr/bin/python3
"""Archives read the same on every machine: ctest check, on x86-64 and under emulation.

    tests/cli/portable_archives_test.py PATH/TO/qlift            # check
    tests/cli/portable_archives_test.py PATH/TO/qlift --write D  # write this machine's files into D

tests/data/portable/<cpu>/ holds what the qlift of that CPU's build (x86_64; aarch64 and s390x
through scripts/cross-test, s390x being big-endian) wrote from tests/data/portable/louise_16.bvh:
an import, a decomposition, a feature table and a compressed clip (COMMANDS). The check runs the
qlift under test (native, or the emulated one of a cross build) on the same input and requires,
through h5py (HDF5's own reader, no qlift code):
  1. every dataset and attribute it writes bitwise equal (dtype, shape, bytes; strings as their
     text, stored fixed- or variable-length) to every CPU's file;
  2. the other way round: it reads every CPU's files (decompose of their import, decompress of
     their compressed clip) to bitwise what it computes from its own.
The transforms run with --arch scalar: the reference is the same arithmetic everywhere (no
contraction in the baseline files), where the SIMD kernels round differently by design.
Exits 77 (ctest: skipped) without Debian's python3-h5py / python3-numpy.
"""

import os
import subprocess
import sys
import tempfile

try:
    import h5py
    import numpy as np
except ImportError:
    print("portable_archives_test: python3-h5py or python3-numpy missing (scripts/setup installs them): skipped")
    sys.exit(77)

HERE = os.path.dirname(os.path.abspath(__file__))
DATA = os.path.join(HERE, "..", "data", "portable")
BVH = os.path.join(DATA, "louise_16.bvh")
CPUS = ("x86_64", "aarch64", "s390x")
# (output file, qlift arguments with IN / OUT / IMPORT placeholders)
COMMANDS = [
    ("import.h5", ["import", "IN", "OUT"]),
    ("decompose.h5", ["decompose", "IMPORT", "OUT", "--levels", "3", "--arch", "scalar"]),
    ("features.h5", ["features", "IMPORT", "OUT", "--frame", "local", "--arch", "scalar"]),
    ("compress.h5", ["compress", "IMPORT", "OUT", "--precision", "0.01"]),
]


def fail(msg):
    print(f"portable_archives_test: {msg}", file=sys.stderr)
    sys.exit(1)


def run(qlift, *args, cwd=None):
    p = subprocess.run([qlift, *args], capture_output=True, text=True, cwd=cwd)
    if p.returncode != 0:
        fail(f"qlift {' '.join(args)} exited {p.returncode}: {p.stderr.strip()}")


def write_all(qlift, out_dir):
    """COMMANDS' files in out_dir, written from inside it with relative names (a feature table
    records its source archive's name as given)."""
    os.makedirs(out_dir, exist_ok=True)
    for name, args in COMMANDS:
        if os.path.exists(os.path.join(out_dir, name)):
            os.remove(os.path.join(out_dir, name))
        run(qlift, *[{"IN": os.path.abspath(BVH), "OUT": name, "IMPORT": "import.h5"}.get(a, a) for a in args],
            cwd=out_dir)


def contents(path):
    """{name: (dtype, shape, bytes)} of every dataset and every attribute (of the file, groups
    and datasets), read through h5py."""
    out = {}

    def value(v):
        a = np.asarray(v)
        if a.dtype.kind in "OS":  # strings, variable- or fixed-length: compared as their text
            # (datasets of strings are stored fixed-length since they carry checksums, older
            # files hold them variable-length: docs/archive-format.md#checksums)
            text = [x.decode() if isinstance(x, bytes) else x for x in a.ravel().tolist()]
            return ("str", a.shape, repr(text).encode())
        # little-endian bytes of the values, whatever the file's or the host's order
        return (a.dtype.newbyteorder("<").str, a.shape, a.astype(a.dtype.newbyteorder("<")).tobytes())

    with h5py.File(path, "r") as f:
        for k, v in f.attrs.items():
            out[f"/@{k}"] = value(v)

        def visit(name, obj):
            for k, v in obj.attrs.items():
                out[f"/{name}@{k}"] = value(v)
            if isinstance(obj, h5py.Dataset):
                out[f"/{name}"] = value(obj[...])
        f.visititems(visit)
    if not out:
        fail(f"{path}: nothing in it")
    return out


def same(a_path, b_path, what):
    a, b = contents(a_path), contents(b_path)
    if a.keys() != b.keys():
        fail(f"{what}: {a_path} and {b_path} hold different things: only in the first "
             f"{sorted(a.keys() - b.keys())}, only in the second {sorted(b.keys() - a.keys())}")
    for k in sorted(a):
        if a[k] != b[k]:
            fail(f"{what}: {k} differs between {a_path} and {b_path} "
                 f"({a[k][0]} {a[k][1]} vs {b[k][0]} {b[k][1]})")
    return len(a)


def main():
    if len(sys.argv) == 4 and sys.argv[2] == "--write":
        write_all(os.path.abspath(sys.argv[1]), sys.argv[3])
        return
    if len(sys.argv) != 2:
        fail("usage: portable_archives_test.py PATH/TO/qlift [--write DIR]")
    qlift = os.path.abspath(sys.argv[1])
    with tempfile.TemporaryDirectory() as tmp:
        mine = os.path.join(tmp, "mine")
        write_all(qlift, mine)
        checked = 0
        for cpu in CPUS:
            theirs = os.path.join(DATA, cpu)
            if not os.path.isdir(theirs):
                fail(f"{theirs}: missing (tests/cli/portable_archives_test.py --write makes it)")
            for name, _ in COMMANDS:
                checked += same(os.path.join(mine, name), os.path.join(theirs, name), f"{cpu}'s {name}")
            # Their files, read here.
            dec = os.path.join(tmp, f"{cpu}-decompose.h5")
            run(qlift, "decompose", os.path.join(theirs, "import.h5"), dec, "--levels", "3", "--arch", "scalar")
            checked += same(dec, os.path.join(mine, "decompose.h5"), f"decompose of {cpu}'s import.h5")
            back, own = os.path.join(tmp, f"{cpu}-decompress.h5"), os.path.join(tmp, "own-decompress.h5")
            run(qlift, "decompress", os.path.join(theirs, "compress.h5"), back)
            if not os.path.exists(own):
                run(qlift, "decompress", os.path.join(mine, "compress.h5"), own)
            checked += same(back, own, f"decompress of {cpu}'s compress.h5")
    print(f"portable_archives_test: {checked} datasets and attributes bitwise equal across {', '.join(CPUS)}")


main()
