#!/usr/bin/python3
"""ctest check that h5py, with no plugin, reads every dataset of every archive qlift writes, for
each --compression: import (none, deflate, deflate:6), denoise, decompose, reconstruct; and a
compressed archive's stream and its attributes.

    tests/cli/h5py_storage_test.py PATH/TO/qlift

Independent of qlift's reader: every dataset of every clip is read whole by h5py (HDF5's own
filters), the rotations of the `none` and deflated archives must be equal value for value, unit
quaternions, and the filters must be what was asked (h5py's dataset.compression / shuffle).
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
    print("h5py_storage_test: python3-h5py or python3-numpy missing (scripts/setup installs them): skipped")
    sys.exit(77)

HERE = os.path.dirname(os.path.abspath(__file__))
BVH = os.path.join(HERE, "..", "data", "cmu_131_03.bvh")


def fail(msg):
    print(f"h5py_storage_test: {msg}", file=sys.stderr)
    sys.exit(1)


def run(qlift, *args):
    p = subprocess.run([qlift, *args], capture_output=True, text=True)
    if p.returncode != 0:
        fail(f"qlift {' '.join(args)} exited {p.returncode}: {p.stderr.strip()}")


def read_all(path):
    """{dataset path: numpy array} of every dataset, read through h5py."""
    out = {}
    with h5py.File(path, "r") as f:
        def visit(name, obj):
            if isinstance(obj, h5py.Dataset):
                out[name] = (obj[...], obj.compression, obj.compression_opts, obj.shuffle)
                # Every dataset qlift writes carries HDF5's Fletcher-32 checksum, the chunks qlift
                # encodes itself included (h5py's read above checked each of them).
                if not obj.fletcher32:
                    fail(f"{path}: {name} has no Fletcher-32 checksum")
        f.visititems(visit)
    if not out:
        fail(f"{path}: no datasets")
    return out


def expect_storage(path, name, compression, level):
    d = read_all(path)[name]
    if d[1] != compression or (level is not None and d[2] != level) or d[3] != (compression is not None):
        fail(f"{path}: {name} stored as {d[1]}/{d[2]} shuffle={d[3]}, expected {compression}/{level}")


def main():
    if len(sys.argv) != 2:
        fail("usage: tests/cli/h5py_storage_test.py PATH/TO/qlift")
    qlift = sys.argv[1]
    with tempfile.TemporaryDirectory() as t:
        p = lambda n: os.path.join(t, n)  # noqa: E731
        rot = "clips/cmu_131_03/rotations"
        for c in ["none", "deflate", "deflate:6"]:
            run(qlift, "import", BVH, p(f"{c}.h5"), "--precision", "double", "--compression", c)
        expect_storage(p("none.h5"), rot, None, None)
        expect_storage(p("deflate.h5"), rot, "gzip", 1)
        expect_storage(p("deflate:6.h5"), rot, "gzip", 6)
        expect_storage(p("none.h5"), "clips/cmu_131_03/translations", "gzip", 1)
        ref = read_all(p("none.h5"))
        for c in ["deflate", "deflate:6"]:
            other = read_all(p(f"{c}.h5"))
            if sorted(other) != sorted(ref):
                fail(f"{c}: datasets {sorted(other)} differ from {sorted(ref)}")
            for name, v in ref.items():
                if v[0].dtype.kind == "f" and not np.array_equal(v[0], other[name][0]):
                    fail(f"{c}: {name} differs from the unfiltered archive's")
        q = ref[rot][0]
        if q.shape != (1102, 31, 4) or not np.allclose(np.linalg.norm(q, axis=-1), 1, atol=1e-12):
            fail(f"rotations of shape {q.shape} are not unit quaternions")

        lv = ["--scheme", "linear", "--levels", "4"]
        run(qlift, "denoise", p("deflate.h5"), p("den_kept.h5"), *lv, "--zero", "2")
        run(qlift, "denoise", p("deflate.h5"), p("den_none.h5"), *lv, "--zero", "2", "--compression", "none")
        expect_storage(p("den_kept.h5"), rot, "gzip", 1)
        expect_storage(p("den_none.h5"), rot, None, None)
        a, b = read_all(p("den_kept.h5"))[rot][0], read_all(p("den_none.h5"))[rot][0]
        if not np.array_equal(a, b):
            fail("denoised rotations depend on the storage")
        run(qlift, "decompose", p("none.h5"), p("w.h5"), *lv, "--compression", "deflate:3")
        w = read_all(p("w.h5"))
        for part in ["coarse", "detail_1", "detail_2", "detail_3", "detail_4"]:
            expect_storage(p("w.h5"), f"clips/cmu_131_03/wavelet/{part}", "gzip", 3)
            if not np.all(np.isfinite(w[f"clips/cmu_131_03/wavelet/{part}"][0])):
                fail(f"wavelet/{part} is not finite")
        run(qlift, "reconstruct", p("w.h5"), p("back.h5"))
        back = read_all(p("back.h5"))[rot][0]
        # q and -q are the same rotation: the rotation angle between unit a and s*b (s the sign
        # of <a, b>) is 4 atan2(|a - s b|, |a + s b|), accurate near 0 (arccos is not).
        s = np.where(np.sum(back * q, axis=-1, keepdims=True) < 0, -1.0, 1.0)
        angle = 4 * np.arctan2(np.linalg.norm(back - s * q, axis=-1), np.linalg.norm(back + s * q, axis=-1))
        if np.max(angle) > 1e-9:
            fail("reconstruct does not give the imported rotations back")

        # A compressed archive: the stream is a uint8 dataset (no filter but the checksum) h5py reads as it is, with
        # the attributes that describe it; the clip's other datasets stay.
        run(qlift, "compress", p("none.h5"), p("c.h5"), "--precision", "0.01")
        expect_storage(p("c.h5"), "clips/cmu_131_03/compressed", None, None)
        c = read_all(p("c.h5"))
        if rot in c or "clips/cmu_131_03/translations" in c or "clips/cmu_131_03/offsets" not in c:
            fail(f"compressed clip holds {sorted(c)}")
        with h5py.File(p("c.h5"), "r") as f:
            ds = f["clips/cmu_131_03/compressed"]
            a = dict(ds.attrs)
            if ds.dtype != np.uint8 or ds.ndim != 1 or f.attrs["format_version"] != 2:
                fail(f"compressed: {ds.dtype} {ds.shape}, format_version {f.attrs['format_version']}")
            want = {"codec": "qlift-lifting", "bound": "shell", "dtype": "float64", "frames": 1102, "joints": 31,
                    "precision_cm": 0.01, "shell_cm": 3.0, "unit_cm": 1.0, "translations": 1}
            for k, v in want.items():
                got = a.get(k)
                got = got.decode() if isinstance(got, bytes) else got
                if got != v:
                    fail(f"compressed: attribute {k} is {got!r}, expected {v!r}")
        # A flipped byte in a chunk qlift encoded itself (import writes its rotations as encoded
        # chunks) makes h5py's read fail: HDF5 checks the checksum qlift appended; h5dump too.
        for name in ["none", "deflate"]:
            damaged = p(f"{name}-damaged.h5")
            with open(p(f"{name}.h5"), "rb") as src, open(damaged, "wb") as dst:
                dst.write(src.read())
            with h5py.File(damaged, "r") as f:
                info = f[rot].id.get_chunk_info(0)
                offset, size = info.byte_offset, info.size
            if subprocess.run(["h5dump", "-d", "/" + rot, damaged], capture_output=True).returncode != 0:
                fail(f"h5dump does not read {name}'s rotations")
            with open(damaged, "r+b") as f:
                f.seek(offset + size // 2)
                b = f.read(1)
                f.seek(offset + size // 2)
                f.write(bytes([b[0] ^ 0x04]))
            try:
                with h5py.File(damaged, "r") as f:
                    f[rot][...]
                fail(f"{name}: h5py read a damaged chunk without an error")
            except OSError as e:
                if "letcher" not in str(e) and "filter" not in str(e).lower():
                    fail(f"{name}: h5py's error does not name the checksum: {e}")
            if subprocess.run(["h5dump", "-d", "/" + rot, damaged], capture_output=True).returncode == 0:
                fail(f"h5dump read {name}'s damaged chunk without an error")
    print("h5py_storage_test: every output read by h5py with HDF5's own filters, every checksum checked")


if __name__ == "__main__":
    main()
