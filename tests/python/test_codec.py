"""qlift.compress / qlift.decompress (python/qlift_module.cpp): one clip as bytes, within the bound
on every joint and frame (measured here with numpy, independently of the codec's own metric),
the same bytes for any thread count, and one ValueError for a bad stream or bad input."""

import os

import numpy as np
import pytest

import qlift

DATA = os.environ.get("QLIFT_TEST_DATA", os.path.join(os.path.dirname(__file__), "..", "data"))
CMU_UNIT = 2.54 / 0.45


def qmul(a, b):
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack([aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw], axis=-1)


def qrot(q, v):
    p = np.concatenate([np.zeros(v.shape[:-1] + (1,)), v], axis=-1)
    conj = q * np.array([1, -1, -1, -1])
    return qmul(qmul(q, p), conj)[..., 1:]


def vertices(clip, rotations, translations, shell):
    """Object-space vertices [frames, joints, 3 axes, 3] at `shell` along each joint's axes."""
    q = rotations / np.linalg.norm(rotations, axis=-1, keepdims=True)
    frames, joints = q.shape[:2]
    local = np.broadcast_to(clip["offsets"], (frames, joints, 3)).copy()
    for j, channels in enumerate(clip["channels"]):
        for k, axis in enumerate("XYZ"):
            if axis + "position" in channels:
                local[:, j, k] = translations[:, j, k]
    orient = np.zeros((frames, joints, 4))
    pos = np.zeros((frames, joints, 3))
    for j, p in enumerate(clip["parents"]):
        if p < 0:
            orient[:, j], pos[:, j] = q[:, j], local[:, j]
        else:
            orient[:, j] = qmul(orient[:, p], q[:, j])
            pos[:, j] = pos[:, p] + qrot(orient[:, p], local[:, j])
    axes = np.eye(3) * shell
    return np.stack([pos + qrot(orient, np.broadcast_to(axes[a], pos.shape)) for a in range(3)], axis=2)


@pytest.fixture(scope="module")
def cmu():
    c = qlift.read_bvh(os.path.join(DATA, "cmu_131_03.bvh"))
    c["rotations"] = c["rotations"].astype(np.float32)
    return c


def compress(c, **kw):
    return qlift.compress(c["rotations"], parents=c["parents"], offsets=c["offsets"], translations=c["translations"],
                          channels=c["channels"], unit=CMU_UNIT, **kw)


@pytest.mark.parametrize("precision", [0.01, 0.1])
def test_round_trip_within_the_bound(cmu, precision):
    stream = compress(cmu, precision=precision)
    d = qlift.decompress(stream)
    assert d["rotations"].dtype == np.float32 and d["rotations"].shape == cmu["rotations"].shape
    assert d["precision"] == precision and d["unit"] == CMU_UNIT
    shell = 3.0 / CMU_UNIT
    a = vertices(cmu, cmu["rotations"].astype(np.float64), cmu["translations"], shell)
    b = vertices(cmu, d["rotations"].astype(np.float64), d["translations"], shell)
    err = np.linalg.norm(a - b, axis=-1).max() * CMU_UNIT
    assert err <= precision * (1 + 1e-9)
    assert err > precision / 4  # the bound is spent, not met by accident
    assert len(stream) * 10 < cmu["rotations"].size * 7  # under a tenth of 28 bytes per joint and frame


def test_bytes_do_not_depend_on_threads(cmu):
    assert compress(cmu, threads=1) == compress(cmu, threads=2) == compress(cmu, threads=0)


def test_bad_streams_and_inputs_are_value_errors(cmu):
    stream = compress(cmu)
    for bad in (stream[:-1], stream[:10], b"", bytes([stream[0] ^ 1]) + stream[1:], stream[:200] + bytes([stream[200] ^ 4]) + stream[201:]):
        with pytest.raises(ValueError):
            qlift.decompress(bad)
    with pytest.raises(ValueError, match="precision"):
        compress(cmu, precision=0)
    with pytest.raises(ValueError, match="offsets and parents"):
        qlift.compress(cmu["rotations"])
    with pytest.raises(ValueError, match="threads"):
        compress(cmu, threads=-1)
    with pytest.raises(ValueError, match="rotations"):
        qlift.compress(cmu["rotations"][..., :3])
