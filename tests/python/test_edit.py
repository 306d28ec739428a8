"""qlift.edit and denoise_archive's positions (python/qlift_module.cpp): bitwise `qlift edit` for the same rotations and options,
gains of 1 and unselected joints bit for bit, gain 0 equal to denoise(method="zero"), the clamp count
reported, the coarse gain (1: bit for bit, 0 with every level reset: the mean pose), and the CLI's
refusals as ValueError."""
import os
import subprocess

import numpy as np
import pytest

import qlift

CLI = os.environ.get("QLIFT_CLI", "qlift")
DATA = os.environ.get("QLIFT_TEST_DATA", os.path.join(os.path.dirname(__file__), "..", "data"))
ARCH = os.environ.get("QLIFT_ARCH") or None


def run_cli(*args):
    r = subprocess.run([CLI, *map(str, args)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return r.stdout


@pytest.mark.parametrize("precision", ["float", "double"])
def test_edit_bitwise_the_cli(tmp_path, precision):
    src = tmp_path / "in.h5"
    run_cli("import", os.path.join(DATA, "louise.bvh"), src, "--precision", precision)
    out = run_cli("edit", src, tmp_path / "e.h5", "--gain", "1=40,2=0.5,3=3", "--scheme", "haar")
    q = qlift.open(src).rotations("louise")
    mine, report = qlift.edit(q, gains={1: 40, 2: 0.5, 3: 3}, scheme="haar", arch=ARCH, return_report=True)
    theirs = qlift.open(tmp_path / "e.h5").rotations("louise")
    assert mine.dtype == theirs.dtype and np.array_equal(mine, theirs)
    assert report["levels"] == 3 and report["scheme"] == "haar"
    assert f"{report['clamped']} detail" in out and report["clamped"] > 0
    # Joints chosen by index: the others are q's own values.
    names = qlift.open(src).strings("louise", "joint_names")
    run_cli("edit", src, tmp_path / "j.h5", "--gain", "1=2", "--joint", names[3])
    picked = qlift.edit(q, gains={1: 2}, joints=[3], arch=ARCH)
    assert np.array_equal(picked, qlift.open(tmp_path / "j.h5").rotations("louise"))
    others = [j for j in range(q.shape[1]) if j != 3]
    assert np.array_equal(picked[:, others], q[:, others]) and not np.array_equal(picked[:, 3], q[:, 3])


def test_gains_one_and_zero():
    q = qlift.read_bvh(os.path.join(DATA, "cmu_131_03.bvh"))["rotations"]
    assert np.array_equal(qlift.edit(q, gains={1: 1, 2: 1}, levels=3), q)
    zeroed = qlift.edit(q, gains={1: 0, 2: 0}, levels=4, arch=ARCH)
    assert np.array_equal(zeroed, qlift.denoise(q, method="zero", zero=2, levels=4, arch=ARCH))
    one = qlift.edit(q, gains={2: 1.7}, threads=1, arch=ARCH)
    assert np.array_equal(one, qlift.edit(q, gains={2: 1.7}, threads=3, arch=ARCH))
    # A [frames, 4] signal stays one.
    assert qlift.edit(q[:, 0], gains={1: 1.2}).shape == q[:, 0].shape


def test_coarse_gain(tmp_path):
    src = tmp_path / "in.h5"
    run_cli("import", os.path.join(DATA, "louise.bvh"), src)
    q = qlift.open(src).rotations("louise")
    assert np.array_equal(qlift.edit(q, levels=3, coarse_gain=1), q)
    run_cli("edit", src, tmp_path / "c.h5", "--levels", "3", "--coarse-gain", "1.4", "--gain", "2=0.5")
    mine = qlift.edit(q, gains={2: 0.5}, levels=3, coarse_gain=1.4, arch=ARCH)
    assert np.array_equal(mine, qlift.open(tmp_path / "c.h5").rotations("louise"))
    # Coarse gain 0 and every level reset: each joint at its mean orientation (the chordal mean of
    # its frames in the first frame's hemisphere), every frame.
    held = qlift.edit(q, gains={1: 0, 2: 0, 3: 0}, levels=3, coarse_gain=0, arch=ARCH).astype(np.float64)
    x = q.astype(np.float64)
    x = x / np.linalg.norm(x, axis=-1, keepdims=True)
    signs = np.where(np.sum(x * x[:1], axis=-1, keepdims=True) < 0, -1.0, 1.0)
    mean = np.sum(x * signs, axis=0)
    mean /= np.linalg.norm(mean, axis=-1, keepdims=True)
    assert np.all(np.abs(np.sum(held * mean[None], axis=-1)) > 1 - 1e-5)
    with pytest.raises(ValueError, match="coarse_gain"):
        qlift.edit(q, levels=3, coarse_gain=-1)


def test_refusals():
    q = qlift.read_bvh(os.path.join(DATA, "louise.bvh"))["rotations"]
    for kwargs, words in [({"gains": {1: -1}}, "gains level 1"), ({"gains": {0: 2}}, "level 0"),
                          ({"gains": {}}, "gains"), ({"gains": {5: 2}, "levels": 3}, "gains level 5"),
                          ({"gains": {1: 2}, "joints": [99]}, "joints 99"), ({"gains": {40: 2}}, "levels")]:
        with pytest.raises(ValueError, match=words):
            qlift.edit(q, **kwargs)


def test_denoise_archive_positions_as_the_cli(tmp_path):
    src = tmp_path / "in.h5"
    run_cli("import", os.path.join(DATA, "louise.bvh"), src)
    out = run_cli("denoise", src, tmp_path / "cli.h5")
    r = qlift.denoise_archive(src, tmp_path / "py.h5", arch=ARCH)
    assert f"estimated position noise {r['position_noise']:.4g} per axis" in out
    a, b = qlift.open(tmp_path / "cli.h5"), qlift.open(tmp_path / "py.h5")
    assert np.array_equal(a.dataset("louise", "translations"), b.dataset("louise", "translations"))
    kept = qlift.denoise_archive(src, tmp_path / "ro.h5", rotations_only=True, arch=ARCH)
    assert kept["position_noise"] == 0
    ro = qlift.open(tmp_path / "ro.h5")
    assert np.array_equal(ro.dataset("louise", "translations"), qlift.open(src).dataset("louise", "translations"))
    assert np.array_equal(ro.rotations("louise"), b.rotations("louise"))
    # Method zero never changes the translations; rotations_only is accepted there and changes nothing.
    z = qlift.denoise_archive(src, tmp_path / "z.h5", zero=2, levels=3, rotations_only=True)
    assert z["position_noise"] == 0
