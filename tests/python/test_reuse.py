"""The reuse paths of the Python module: qlift.decompose(q, out=dec) and qlift.reconstruct(dec,
out=array) (python/qlift_module.cpp). Reference: the plain calls, which must give bitwise the same
bands and rotations; the plain calls themselves are held to independent references in
test_qlift.py. Also: the memory is really reused, live band views keep their coefficients, and
every bad out= raises ValueError.
"""
import numpy as np
import pytest

import qlift

from test_qlift import random_signal


def bands(d):
    return [np.array(d.coarse)] + [np.array(x) for x in d.details]


def same_bands(a, b):
    return all(np.array_equal(x, y) and x.dtype == y.dtype for x, y in zip(bands(a), bands(b))) and \
        len(a.details) == len(b.details)


def layouts(q):
    """q in the layouts the module accepts: C order, Fortran order, a slice with a step, one joint [frames, 4]."""
    longer = np.repeat(q, 2, axis=0)
    return {"c": q, "fortran": np.asfortranarray(q), "step": longer[::2], "rank2": q[:, 1]}


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
@pytest.mark.parametrize("scheme", ["haar", "linear"])
def test_decompose_out_is_the_plain_decomposition(dtype, scheme):
    qs = [random_signal(90, 5, dtype, seed=s) for s in (1, 2, 3)]
    d = None
    for q in qs:
        for name, v in layouts(q).items():
            want = qlift.decompose(v, scheme=scheme, levels=4)
            if d is None:
                d = qlift.decompose(v, scheme=scheme, levels=4)
            got = qlift.decompose(v, scheme=scheme, levels=4, out=d)
            assert got is d, name
            assert (d.scheme, d.levels, d.frames) == (scheme, 4, 90)
            assert same_bands(d, want), name
            assert np.array_equal(qlift.reconstruct(d), qlift.reconstruct(want)), name
    # another dtype, shape, scheme or level count: the same object, made anew
    q64 = random_signal(33, 2, np.float64 if dtype == np.float32 else np.float32, seed=9)
    assert qlift.decompose(q64, scheme="haar", levels=2, out=d) is d
    assert same_bands(d, qlift.decompose(q64, scheme="haar", levels=2)) and d.frames == 33


def address(a):
    return a.__array_interface__["data"][0]


def test_decompose_out_reuses_the_memory_unless_a_view_is_alive():
    q1, q2, q3 = (random_signal(64, 3, np.float32, seed=s) for s in (4, 5, 6))
    d = qlift.decompose(q1, levels=3)
    first = address(d.coarse)
    qlift.decompose(q2, levels=3, out=d)  # no view of d's bands held: the same memory
    assert address(d.coarse) == first
    assert same_bands(d, qlift.decompose(q2, levels=3))
    held = d.details[1]  # a live view: d gets new memory and the view keeps q2's coefficients
    kept = held.copy()
    qlift.decompose(q3, levels=3, out=d)
    assert address(d.coarse) != first
    assert np.array_equal(held, kept)
    assert same_bands(d, qlift.decompose(q3, levels=3))


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
@pytest.mark.parametrize("threads", [1, 2])
def test_reconstruct_out_is_the_plain_result(dtype, threads):
    q = random_signal(77, 6, dtype, seed=7)
    for name, v in layouts(q).items():
        d = qlift.decompose(v, levels=4, threads=threads)
        want = qlift.reconstruct(d, threads=threads)
        outs = {
            "returned": qlift.reconstruct(d),  # an array reconstruct() made: its own buffer
            "empty": np.empty_like(want),
            "fortran": np.asfortranarray(np.zeros_like(want)),
            "step": np.zeros((2 * want.shape[0],) + want.shape[1:], dtype)[::2],
        }
        for kind, out in outs.items():
            got = qlift.reconstruct(d, threads=threads, out=out)
            assert got is out, (name, kind)
            assert np.array_equal(out, want), (name, kind)
        # from arrays (the checked path), and after the bands were edited through the views
        arrays = qlift.Decomposition(np.array(d.coarse), [np.array(x) for x in d.details], d.scheme, d.levels, d.frames)
        out = np.empty_like(want)
        assert np.array_equal(qlift.reconstruct(arrays, out=out), want), name
        d.details[0][...] = d.details[0][::-1]
        edited = qlift.reconstruct(d)
        assert np.array_equal(qlift.reconstruct(d, out=outs["returned"]), edited), name


def test_a_loop_over_clips_with_both_outs():
    clips = [random_signal(128, 4, np.float32, seed=s) for s in range(4)]
    d = out = None  # out=None: the plain calls (docs/python-api.md's loop)
    for q in clips:
        d = qlift.decompose(q, levels=5, out=d)
        out = qlift.reconstruct(d, out=out)
        assert np.array_equal(out, qlift.reconstruct(qlift.decompose(q, levels=5)))


def test_bad_outs_raise_value_error():
    q = random_signal(40, 3, np.float32, seed=8)
    d = qlift.decompose(q, levels=3)
    with pytest.raises(ValueError, match="out: expected a qlift.Decomposition"):
        qlift.decompose(q, out=np.empty_like(q))
    with pytest.raises(ValueError, match="out: expected a numpy array"):
        qlift.reconstruct(d, out=[0.0] * 480)
    with pytest.raises(ValueError, match=r"out: dtype float64 differs from the decomposition's float32"):
        qlift.reconstruct(d, out=np.empty(q.shape, np.float64))
    with pytest.raises(ValueError, match=r"out has shape \(41, 3, 4\); expected \(40, 3, 4\)"):
        qlift.reconstruct(d, out=np.empty((41, 3, 4), np.float32))
    with pytest.raises(ValueError, match=r"out has shape \(40, 4\); expected \(40, 3, 4\)"):
        qlift.reconstruct(d, out=np.empty((40, 4), np.float32))
    ro = np.empty_like(q)
    ro.flags.writeable = False
    with pytest.raises(ValueError, match="out: the array is read-only"):
        qlift.reconstruct(d, out=ro)
    inside = np.lib.stride_tricks.as_strided(d.details[0], shape=q.shape, strides=(0, 0, 0))
    with pytest.raises(ValueError, match="out: overlaps the decomposition's coefficients"):
        qlift.reconstruct(d, out=inside)
    # nothing was written: the bands are still q's
    assert np.array_equal(qlift.reconstruct(d), qlift.reconstruct(qlift.decompose(q, levels=3)))


def test_a_failed_decompose_into_leaves_out_empty():
    q = random_signal(40, 3, np.float64, seed=10)
    d = qlift.decompose(q, levels=3)
    bad = q.copy()
    bad[5, 1] *= 3
    with pytest.raises(ValueError, match="norm"):
        qlift.decompose(bad, levels=3, out=d)
    assert d.coarse is None and d.details is None and d.frames == 0
    assert qlift.decompose(q, levels=3, out=d) is d  # usable again
    assert same_bands(d, qlift.decompose(q, levels=3))
