"""The Python module qlift (python/qlift_module.cpp), run by tests/python/python_test.sh from ctest.

References are independent of the module: the CLI's output files, rotation angles computed here
with numpy, closed forms, and identities (reconstruct(decompose(q)) == q to rounding).
"""
import os
import re
import signal
import subprocess
import threading

import numpy as np
import pytest

import qlift

CLI = os.environ.get("QLIFT_CLI", "qlift")
DATA = os.environ.get("QLIFT_TEST_DATA", os.path.join(os.path.dirname(__file__), "..", "data"))
ARCH = os.environ.get("QLIFT_ARCH") or None  # the CLI honours it; pass the same to the module


def rotation_distance(a, b):
    """2 atan2(|vec(conj(a) b)|, |w(conj(a) b)|), element by element, in float64."""
    a = np.asarray(a, np.float64)
    b = np.asarray(b, np.float64)
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    rw = aw * bw + ax * bx + ay * by + az * bz
    rx = aw * bx - ax * bw - ay * bz + az * by
    ry = aw * by + ax * bz - ay * bw - az * bx
    rz = aw * bz - ax * by + ay * bx - az * bw
    return 2 * np.arctan2(np.sqrt(rx * rx + ry * ry + rz * rz), np.abs(rw))


def random_signal(frames, joints, dtype, seed=0, step=0.2):
    """A random walk of rotations per joint (each frame turns by up to `step` radians)."""
    rng = np.random.default_rng(seed)
    q = rng.normal(size=(joints, 4))
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    out = np.empty((frames, joints, 4))
    for f in range(frames):
        axis = rng.normal(size=(joints, 3))
        axis /= np.linalg.norm(axis, axis=-1, keepdims=True)
        half = step * rng.uniform(-1, 1, size=(joints, 1)) / 2
        r = np.concatenate([np.cos(half), np.sin(half) * axis], axis=-1)
        w1, x1, y1, z1 = q.T
        w2, x2, y2, z2 = r.T
        q = np.stack([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                      w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2], axis=-1)
        q /= np.linalg.norm(q, axis=-1, keepdims=True)
        out[f] = q
    return out.astype(dtype)


def run_cli(*args):
    r = subprocess.run([CLI, *map(str, args)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return r


# ---- round trips ---------------------------------------------------------------------------

@pytest.mark.parametrize("dtype,tol", [(np.float32, 2e-5), (np.float64, 1e-12)])
@pytest.mark.parametrize("scheme", ["haar", "linear"])
def test_round_trip_is_exact_to_rounding(dtype, tol, scheme):
    q = random_signal(37, 5, dtype, seed=1)
    for levels in range(1, 6):
        d = qlift.decompose(q, scheme=scheme, levels=levels)
        assert (d.scheme, d.levels, d.frames) == (scheme, levels, 37)
        assert len(d.details) == levels
        n = 37
        for j, det in enumerate(d.details, start=1):  # finest first: floor(n_(j-1) / 2) rows
            assert det.shape == (n // 2, 5, 4) and det.dtype == dtype
            n = (n + 1) // 2
        assert d.coarse.shape == (n, 5, 4) and d.coarse.dtype == dtype
        back = qlift.reconstruct(d)
        assert back.dtype == dtype and back.shape == q.shape
        assert rotation_distance(back, q).max() <= tol


def test_haar_level_one_is_the_midpoint():
    q = random_signal(40, 3, np.float64, seed=2, step=1.0)
    d = qlift.decompose(q, scheme="haar", levels=1)
    e, o = q[0::2], q[1::2]
    half = rotation_distance(e, o) / 2
    np.testing.assert_allclose(rotation_distance(d.coarse, e), half, atol=1e-13)
    np.testing.assert_allclose(rotation_distance(d.coarse, o), half, atol=1e-13)


def test_edited_coefficients_reconstruct():
    q = random_signal(64, 2, np.float64, seed=3)
    d = qlift.decompose(q, levels=3)
    d.details[0][...] = [1, 0, 0, 0]  # what denoise(zero=1) does
    assert np.array_equal(qlift.reconstruct(d), qlift.denoise(q, levels=3, zero=1))
    built = qlift.Decomposition(d.coarse, list(d.details), "linear", 3, 64)
    assert np.array_equal(qlift.reconstruct(built), qlift.reconstruct(d))


# ---- the Decomposition's arrays: lazy views into the engine's planes ----------------------------

@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_bands_are_views_built_once_and_writes_are_seen(dtype):
    q = random_signal(70, 4, dtype, seed=12)
    d = qlift.decompose(q, "linear", 3)
    assert repr(d) == "<qlift.Decomposition linear, 3 levels of 70 frames, coarse (9, 4, 4)>"
    c = d.coarse
    assert repr(d) == "<qlift.Decomposition linear, 3 levels of 70 frames, coarse (9, 4, 4)>"
    assert d.coarse is c and d.details is d.details and d.details[1] is d.details[1]
    assert not c.flags.owndata and c.base is not None and c.flags.writeable  # a view, not a copy
    # The bands hold what the array path computes (a Decomposition built from copies).
    built = qlift.Decomposition(c.copy(), [x.copy() for x in d.details], "linear", 3, 70)
    assert np.array_equal(qlift.reconstruct(d), qlift.reconstruct(built))
    assert np.array_equal(qlift.reconstruct(qlift.decompose(q, "linear", 3)), qlift.reconstruct(built))
    # A write through a view is what reconstruct reads; a non-unit one is refused as the CLI does.
    d.details[0][...] = [1, 0, 0, 0]
    assert np.array_equal(qlift.reconstruct(d), qlift.denoise(q, levels=3, zero=1))
    d.details[1][3, 2] = [2, 0, 0, 0]
    with pytest.raises(ValueError, match=r"^detail_2: quaternion at frame 3, joint 2 has norm 2 "):
        qlift.reconstruct(d)
    qlift.reconstruct(d, renormalize=True)  # accepted; the coefficient itself stays as written
    assert np.array_equal(d.details[1][3, 2], [2, 0, 0, 0])


def test_replaced_bands_and_changed_fields_are_read():
    q = random_signal(64, 3, np.float64, seed=13)
    d = qlift.decompose(q, "haar", 2)
    want = qlift.reconstruct(qlift.decompose(q, "haar", 2))
    zeroed = np.zeros_like(d.details[0])
    zeroed[..., 0] = 1
    d.details[0] = zeroed  # a new array in the list: reconstruct reads it, not the planes
    assert np.array_equal(qlift.reconstruct(d), qlift.denoise(q, scheme="haar", levels=2, zero=1))
    d.details = list(qlift.decompose(q, "haar", 2).details)
    assert np.array_equal(qlift.reconstruct(d), want)
    d.coarse = d.coarse[:3]
    with pytest.raises(ValueError, match=r"^coarse has shape \[3, 3, 4\]; expected \[16, 3, 4\]"):
        qlift.reconstruct(d)
    e = qlift.decompose(q, "haar", 2)
    e.levels = 3  # no longer what the planes hold: the arrays are checked against it
    with pytest.raises(ValueError, match=r"^the decomposition has 2 detail arrays; expected 3"):
        qlift.reconstruct(e)
    g = qlift.decompose(q, "haar", 2)
    g.frames = 2**30  # the result would be 96 GiB: the shapes are refused before it is allocated
    with pytest.raises(ValueError, match=r"^coarse has shape \[16, 3, 4\]; expected \[268435456, 3, 4\] for haar, 2 levels of 1073741824 frames$"):
        qlift.reconstruct(g)
    g.frames = 2**62  # nor does a size that overflows
    with pytest.raises(ValueError, match=r"^coarse has shape \[16, 3, 4\]; expected \[1152921504606846976, 3, 4\]"):
        qlift.reconstruct(g)
    f = qlift.decompose(q, "linear", 2)
    f.scheme = "haar"  # the arrays inverted with the other scheme, as for built ones
    assert np.array_equal(qlift.reconstruct(f),
                          qlift.reconstruct(qlift.Decomposition(f.coarse, list(f.details), "haar", 2, 64)))


def test_views_keep_the_memory_alive():
    import gc
    q = random_signal(128, 5, np.float32, seed=14)
    d = qlift.decompose(q, "linear", 4)
    c, det, want = d.coarse, d.details[3], d.coarse.copy()
    del d
    gc.collect()
    qlift.decompose(q * np.float32(-1), "linear", 4)  # other planes may take freed memory
    assert np.array_equal(c, want) and det.shape == (8, 5, 4)


def test_one_decomposition_from_two_threads():
    q = random_signal(512, 40, np.float32, seed=15)
    d = qlift.decompose(q, "linear", 5)
    want = qlift.reconstruct(d)
    got, errors = [], []

    def work():
        try:
            for _ in range(5):
                got.append(qlift.reconstruct(d, threads=1))
        except Exception as e:  # noqa: BLE001 - reported below
            errors.append(repr(e))

    threads = [threading.Thread(target=work) for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == [] and len(got) == 10
    assert all(np.array_equal(g, want) for g in got)
    assert rotation_distance(want, q).max() < 2e-5


# ---- agreement with the CLI ------------------------------------------------------------------

@pytest.mark.parametrize("precision", ["float", "double"])
@pytest.mark.parametrize("clip", ["cmu_131_03", "louise"])
def test_bitwise_the_cli(tmp_path, precision, clip):
    src = tmp_path / "in.h5"
    run_cli("import", os.path.join(DATA, clip + ".bvh"), src, "--precision", precision)
    run_cli("denoise", src, tmp_path / "den.h5", "--scheme", "linear", "--levels", 4, "--zero", 2)
    run_cli("decompose", src, tmp_path / "dec.h5", "--scheme", "haar", "--levels", 3)
    a = qlift.open(src)
    q = a.rotations(clip)
    assert q.dtype == (np.float32 if precision == "float" else np.float64)
    mine = qlift.denoise(q, scheme="linear", levels=4, zero=2, arch=ARCH)
    theirs = qlift.open(tmp_path / "den.h5").rotations(clip)
    assert mine.dtype == theirs.dtype and np.array_equal(mine, theirs)
    d = qlift.decompose(q, scheme="haar", levels=3, arch=ARCH)
    stored = qlift.open(tmp_path / "dec.h5").decomposition(clip)
    assert (stored.scheme, stored.levels, stored.frames) == ("haar", 3, q.shape[0])
    assert np.array_equal(d.coarse, stored.coarse)
    for x, y in zip(d.details, stored.details):
        assert np.array_equal(x, y)
    # read_bvh gives the rotations `qlift import` stored (in double).
    if precision == "double":
        bvh = qlift.read_bvh(os.path.join(DATA, clip + ".bvh"))
        assert np.array_equal(bvh["rotations"], q)
        assert bvh["joint_names"] == a.strings(clip, "joint_names")
        assert np.array_equal(bvh["parents"], a.dataset(clip, "parents"))
        assert bvh["rotations"].shape == (bvh["frames"], bvh["joints"], 4)
        assert bvh["translations"].shape == (bvh["frames"], bvh["joints"], 3)
        assert abs(bvh["frame_rate"] - a.info(clip)["frame_rate"]) < 1e-9
    # The archive job is the command.
    r = qlift.denoise_archive(src, tmp_path / "job.h5", levels=4, zero=2, arch=ARCH)
    assert r["clips"] == 1 and r["max_change"] > 0
    assert np.array_equal(qlift.open(tmp_path / "job.h5").rotations(clip), theirs)


def cli_error(*args):
    r = subprocess.run([CLI, *map(str, args)], capture_output=True, text=True)
    assert r.returncode in (1, 64), r
    return r.returncode, r.stderr.strip()


def test_faults_bitwise_the_cli_and_its_report(tmp_path):
    """faults=: the CLI's --faults and --report; detect changes nothing; a planted spike is found."""
    clip = "louise"
    src = tmp_path / "in.h5"
    run_cli("import", os.path.join(DATA, clip + ".bvh"), src)
    q = qlift.open(src).rotations(clip)[:1200].copy()
    turn = np.array([np.cos(np.radians(15)), np.sin(np.radians(15)), 0, 0], np.float32)  # 30 deg about x
    w, x, y, z = q[600, 3]
    tw, tx, ty, tz = turn
    q[600, 3] = [w * tw - x * tx, w * tx + x * tw, y * tw + z * tx, z * tw - y * tx]
    with qlift.open(tmp_path / "spike.h5", "w") as a:
        a.add_clip(clip, q, 100.0)
    rep = run_cli("denoise", tmp_path / "spike.h5", tmp_path / "rep.h5", "--report", tmp_path / "rep.csv").stdout
    run_cli("denoise", tmp_path / "spike.h5", tmp_path / "off.h5", "--faults", "off")
    mine, report = qlift.denoise(q, arch=ARCH, return_report=True)
    assert np.array_equal(mine, qlift.open(tmp_path / "rep.h5").rotations(clip))
    off = qlift.denoise(q, faults="off", arch=ARCH)
    assert np.array_equal(off, qlift.open(tmp_path / "off.h5").rotations(clip))
    detect, dr = qlift.denoise(q, faults="detect", arch=ARCH, return_report=True)
    assert np.array_equal(detect, off)
    assert dr["faults"] == report["faults"]
    spike = [f for f in report["faults"] if f["joint"] == 3 and f["first"] <= 600 <= f["last"]]
    assert len(spike) == 1 and abs(np.degrees(spike[0]["angle"]) - 30) < 3, report["faults"]
    # The repair lands near the frame's neighbours, the fault-free denoise does not.
    assert rotation_distance(mine[600, 3], mine[599, 3]) < np.radians(3)
    assert rotation_distance(off[600, 3], off[599, 3]) > np.radians(10)
    rows = open(tmp_path / "rep.csv").read().splitlines()
    assert rows[0] == "clip,joint,first_frame,last_frame,frames,angle_deg"
    assert len(rows) - 1 == len(report["faults"])
    assert f"faults: {report['fault_samples']} sample" in rep
    with pytest.raises(ValueError, match="faults"):
        qlift.denoise(q, levels=3, zero=1, faults="repair")
    with pytest.raises(ValueError, match="faults"):
        qlift.denoise(q, faults="fix")


@pytest.mark.parametrize("precision", ["float", "double"])
def test_threshold_methods_bitwise_the_cli(tmp_path, precision):
    clip = "cmu_131_03"
    src = tmp_path / "in.h5"
    run_cli("import", os.path.join(DATA, clip + ".bvh"), src, "--precision", precision)
    out = run_cli("denoise", src, tmp_path / "auto.h5").stdout  # the automatic default
    run_cli("denoise", src, tmp_path / "thr.h5", "--threshold", "hard", "--rule", "universal", "--shifts", 4,
            "--scheme", "haar", "--levels", 3)
    run_cli("denoise", src, tmp_path / "tau.h5", "--tau", 1.5)
    q = qlift.open(src).rotations(clip)
    mine, report = qlift.denoise(q, arch=ARCH, return_report=True)  # method="automatic"
    assert np.array_equal(mine, qlift.open(tmp_path / "auto.h5").rotations(clip))
    assert report["levels"] == 5 and report["scheme"] == "linear"
    assert report["noise"].shape == (q.shape[1],)
    assert abs(report["mean_noise"] - report["noise"].mean()) < 1e-15
    # The command prints the same estimated noise (degrees, rounded).
    m = re.search(r"estimated noise ([0-9.e+-]+) deg", out)
    assert m, out
    assert abs(float(m.group(1)) - np.degrees(report["mean_noise"])) <= 1e-3 * float(m.group(1))
    thr = qlift.denoise(q, method="threshold", mode="hard", rule="universal", shifts=4, scheme="haar", levels=3,
                        arch=ARCH)
    assert np.array_equal(thr, qlift.open(tmp_path / "thr.h5").rotations(clip))
    # Giving threshold options selects the threshold method, as --threshold/--tau do; tau is in radians
    # (the CLI converts --tau as deg * pi / 180; np.radians rounds differently in the last bit).
    tau = qlift.denoise(q, tau=1.5 * np.pi / 180, arch=ARCH)
    assert np.array_equal(tau, qlift.open(tmp_path / "tau.h5").rotations(clip))
    r = qlift.denoise_archive(src, tmp_path / "job.h5", tau=1.5 * np.pi / 180, compression="deflate", arch=ARCH)
    assert np.array_equal(qlift.open(tmp_path / "job.h5").rotations(clip), tau)
    r = qlift.denoise_archive(src, tmp_path / "job.h5", overwrite=True, arch=ARCH)
    assert r["noise"] == report["mean_noise"]
    assert np.array_equal(qlift.open(tmp_path / "job.h5").rotations(clip), mine)
    # Errors in the CLI's words (without the option's dashes).
    code, err = cli_error("denoise", src, tmp_path / "x.h5", "--levels", 3, "--shifts", 9)
    with pytest.raises(ValueError, match=r"^shifts 9 must be between 1 and 2\^levels = 8$") as e:
        qlift.denoise(q, levels=3, shifts=9)
    assert "--" + str(e.value) in err
    code, err = cli_error("denoise", src, tmp_path / "x.h5", "--rule", "median")
    assert code == 64
    with pytest.raises(ValueError, match=r"^rule: median not in \{universal,sure,bayes\}$") as e:
        qlift.denoise(q, rule="median")
    assert "--" + str(e.value) in err
    with pytest.raises(ValueError, match=r"^mode: median not in \{hard,soft\}$"):
        qlift.denoise(q, mode="median")
    with pytest.raises(ValueError, match=r"^tau and rule: give one of them$"):
        qlift.denoise(q, rule="sure", tau=0.1)
    with pytest.raises(ValueError, match=r"^shifts: not with method zero \(it applies to thresholds\)$"):
        qlift.denoise(q, levels=3, zero=1, shifts=2)
    with pytest.raises(ValueError, match=r"^levels is required with method zero$"):
        qlift.denoise(q, method="zero")
    assert not os.path.exists(tmp_path / "x.h5")
    # The jobs' messages in the API's words: no --force, no option dashes (the CLI keeps its own).
    with pytest.raises(OSError, match=r"job\.h5: exists \(overwrite replaces it\)$"):
        qlift.denoise_archive(src, tmp_path / "job.h5")
    code, err = cli_error("denoise", src, tmp_path / "job.h5")
    assert err.endswith("exists (use --force to overwrite)"), err
    # (with levels given, checked before any clip is read, as in denoise(): a ValueError; the
    # levels a clip allows are checked per clip, named with the file and clip)
    with pytest.raises(ValueError, match=r"^shifts 9 must be between 1 and 2\^levels = 8$"):
        qlift.denoise_archive(src, tmp_path / "y.h5", levels=3, shifts=9)
    with pytest.raises(ValueError, match=r"^zero 3 must be between 0 and levels 2$"):
        qlift.denoise_archive(src, tmp_path / "y.h5", levels=2, zero=3)
    with pytest.raises(ValueError, match=r"in\.h5: clip 'cmu_131_03': cannot decompose 1102 frames into 12 levels"):
        qlift.denoise_archive(src, tmp_path / "y.h5", levels=12, zero=3)
    assert not os.path.exists(tmp_path / "y.h5")


# ---- dtypes and strides ----------------------------------------------------------------------

@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_any_strides_give_the_contiguous_result(dtype):
    q = random_signal(50, 4, dtype, seed=4)
    want = qlift.denoise(q, levels=3, zero=1)
    fortran = np.asfortranarray(q)
    assert not fortran.flags.c_contiguous
    assert np.array_equal(qlift.denoise(fortran, levels=3, zero=1), want)
    longer = np.repeat(q, 2, axis=0)  # every other frame of it is q
    assert np.array_equal(qlift.denoise(longer[::2], levels=3, zero=1), want)
    assert np.array_equal(qlift.denoise(q[::-1][::-1], levels=3, zero=1), want)
    reversed_joints = q[:, ::-1]
    assert np.array_equal(qlift.denoise(reversed_joints, levels=3, zero=1), want[:, ::-1])
    # [frames, 4]: one joint, results in the same rank.
    one = q[:, 2]
    out = qlift.denoise(one, levels=3, zero=1)
    assert out.shape == (50, 4) and out.dtype == dtype
    assert np.array_equal(out, want[:, 2])
    d = qlift.decompose(one, levels=3)
    assert d.coarse.ndim == 2 and d.details[0].shape == (25, 4)
    assert np.array_equal(qlift.reconstruct(d), qlift.reconstruct(qlift.decompose(q, levels=3))[:, 2])
    # The input is never modified.
    copy = q.copy()
    qlift.decompose(q)
    assert np.array_equal(q, copy)


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
@pytest.mark.parametrize("scheme", ["haar", "linear"])
def test_fused_transposes_any_layout_and_threads(dtype, scheme):
    """The transposes run inside the transforms' wavefront, per block of lanes (2 threads split 300
    joints into blocks): every layout and thread count gives the contiguous serial result bit for
    bit, the bands from the planes equal those gathered through the arrays' path, and the three
    ways back (planes, edited views, arrays) agree."""
    q = random_signal(97, 300, dtype, seed=21, step=0.3)
    d1 = qlift.decompose(q, scheme, 4, threads=1)
    want = qlift.reconstruct(d1, threads=1)  # from the planes, before any view exists
    want_denoised = qlift.denoise(q, scheme=scheme, levels=4, zero=2, threads=1)
    assert rotation_distance(want, q).max() < (2e-5 if dtype == np.float32 else 1e-12)
    layouts = {"fortran": np.asfortranarray(q), "step": np.repeat(q, 2, axis=0)[::2],
               "reversed": q[:, ::-1].copy()[:, ::-1]}
    for name, v in layouts.items():
        for threads in (1, 2):
            d = qlift.decompose(v, scheme, 4, threads=threads)
            assert np.array_equal(qlift.reconstruct(d, threads=threads), want), (name, threads)
            assert np.array_equal(d.coarse, d1.coarse), (name, threads)
            for a, b in zip(d.details, d1.details):
                assert np.array_equal(a, b), (name, threads)
            assert np.array_equal(qlift.denoise(v, scheme=scheme, levels=4, zero=2, threads=threads), want_denoised)
    # Views handed out: reconstruct reads them (the arrays' path), as copies do.
    built = qlift.Decomposition(d1.coarse.copy(), [x.copy() for x in d1.details], scheme, 4, 97)
    for threads in (1, 2):
        assert np.array_equal(qlift.reconstruct(d1, threads=threads), want)
        assert np.array_equal(qlift.reconstruct(built, threads=threads), want)
    # [frames, 4]: one joint.
    one = qlift.decompose(q[:, 7], scheme, 4)
    assert np.array_equal(qlift.reconstruct(one), want[:, 7])
    assert np.array_equal(qlift.denoise(q[:, 7], scheme=scheme, levels=4, zero=2), want_denoised[:, 7])


# ---- errors ------------------------------------------------------------------------------------

def test_every_error_path_has_the_cli_message(tmp_path):
    q = random_signal(10, 2, np.float64, seed=5)
    with pytest.raises(ValueError, match=r"^cannot decompose 10 frames into 5 levels: allowed 1 to 4 "
                                         r"\(each level needs at least 2 samples\)$"):
        qlift.decompose(q, levels=5)
    with pytest.raises(ValueError, match=r"^q: dtype int64 is not supported; expected float32 or float64$"):
        qlift.decompose(np.ones((10, 2, 4), np.int64))
    with pytest.raises(ValueError, match=r"^q has shape \(10, 2, 3\); expected \[frames, joints, 4\] or \[frames, 4\]"):
        qlift.denoise(q[..., :3])
    with pytest.raises(ValueError, match=r"^q has shape \(4,\)"):
        qlift.decompose(q[0, 0])
    bad = q.copy()
    bad[3, 1] *= 1.25
    with pytest.raises(ValueError, match=r"^quaternion at frame 3, joint 1 has norm 1.25 \(expected 1 within 0.001; "
                                         r"renormalize accepts it\)$"):
        qlift.decompose(bad)
    fixed = bad.copy()
    fixed[3, 1] /= 1.25
    assert rotation_distance(qlift.denoise(bad, levels=2, renormalize=True), qlift.denoise(fixed, levels=2)).max() < 1e-12
    bad[0, 1, 1] = np.nan
    with pytest.raises(ValueError, match=r"^non-finite value at frame 0, joint 1 \(x = nan\)$"):
        qlift.denoise(bad)
    with pytest.raises(ValueError, match=r"^scheme: unknown scheme 'cubic' \(expected haar or linear\)$"):
        qlift.decompose(q, scheme="cubic", levels=2)
    with pytest.raises(ValueError, match=r"^zero 3 must be between 0 and levels 2$"):
        qlift.denoise(q, levels=2, zero=3)
    with pytest.raises(ValueError, match=r"^method: 'soft' not in \{automatic,threshold,zero\}$"):
        qlift.denoise(q, levels=2, method="soft")
    with pytest.raises(ValueError, match=r"^threads -1 is out of range; expected 0 \(all cores\) to 1024$"):
        qlift.denoise(q, levels=2, threads=-1)
    with pytest.raises(ValueError, match=r"^threads 100000 is out of range; expected 0 \(all cores\) to 1024$"):
        qlift.denoise(q, levels=2, threads=100000)
    with pytest.raises(ValueError, match=r"^unknown arch 'sve' \(expected scalar, sse4\.2, avx2 or avx512\)$"):
        qlift.denoise(q, levels=2, arch="sve")
    with pytest.raises(ValueError, match=r"^the rotations array has shape \[0, 2, 4\]"):
        qlift.decompose(q[:0])
    d = qlift.decompose(q, levels=2)
    with pytest.raises(ValueError, match=r"^the decomposition has 1 detail arrays; expected 2"):
        qlift.reconstruct(qlift.Decomposition(d.coarse, d.details[:1], "linear", 2, 10))
    with pytest.raises(ValueError, match=r"^detail_1 has shape \[2, 2, 4\]; expected \[5, 2, 4\] for linear, 2 levels of 10"):
        qlift.reconstruct(qlift.Decomposition(d.coarse, d.details[::-1], "linear", 2, 10))
    with pytest.raises(ValueError, match=r"^detail_2: dtype float32 differs from coarse's float64$"):
        qlift.reconstruct(qlift.Decomposition(d.coarse, [d.details[0], d.details[1].astype(np.float32)], "linear", 2, 10))
    with pytest.raises(ValueError, match=r"^scheme: unknown scheme 'x'"):
        qlift.Decomposition(d.coarse, d.details, "x", 2, 10)
    edited = qlift.Decomposition(d.coarse, [d.details[0], d.details[1] * 2], "linear", 2, 10)
    with pytest.raises(ValueError, match=r"^detail_2: quaternion at frame 0, joint 0 has norm 2"):
        qlift.reconstruct(edited)
    with pytest.raises(OSError, match=r"missing\.h5: no such file"):
        qlift.open(tmp_path / "missing.h5")
    (tmp_path / "bad.bvh").write_text("HIERARCHY\nROOT a\n{\n")
    with pytest.raises(OSError, match=r"bad\.bvh:"):
        qlift.read_bvh(tmp_path / "bad.bvh")
    with pytest.raises(ValueError, match=r"^mode: unknown mode 'a'"):
        qlift.open(tmp_path / "x.h5", "a")
    with pytest.raises(ValueError, match=r"^a has shape \(3,\); expected \[\.\.\., 4\]"):
        qlift.slerp([1, 0, 0], [1, 0, 0, 0], 0.5)


# ---- archives and side effects -----------------------------------------------------------------

def test_archive_write_read_and_no_signal_handler(tmp_path):
    q = random_signal(20, 3, np.float32, seed=6)
    with qlift.open(tmp_path / "a.h5", "w") as out:
        out.add_clip("walk", q, 30.0, joint_names=["a", "b", "c"], parents=[-1, 0, 1])
        out.add_decomposition("walk", qlift.decompose(q, scheme="haar", levels=2))
    a = qlift.open(tmp_path / "a.h5")
    assert a.clips() == ["walk"]
    info = a.info("walk")
    assert (info["frames"], info["joints"], info["precision"]) == (20, 3, "float32")
    assert info["decomposition"] == {"scheme": "haar", "levels": 2}
    assert np.array_equal(a.rotations("walk"), q)
    assert np.array_equal(qlift.reconstruct(a.decomposition("walk")), qlift.reconstruct(qlift.decompose(q, "haar", 2)))
    with pytest.raises(OSError, match=r"exists \(overwrite replaces it\)$"):
        qlift.open(tmp_path / "a.h5", "w")
    # An uncommitted archive leaves nothing behind.
    with pytest.raises(RuntimeError):
        with qlift.open(tmp_path / "b.h5", "w") as out:
            out.add_clip("c", q, 30.0)
            raise RuntimeError("abandon")
    assert sorted(os.listdir(tmp_path)) == ["a.h5"]
    # The library installed no signal handler: Ctrl-C is still KeyboardInterrupt.
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    with pytest.raises(KeyboardInterrupt):
        os.kill(os.getpid(), signal.SIGINT)
        for _ in range(1000):  # the handler runs between bytecodes
            pass


def test_archive_add_clip_refuses_what_import_refuses(tmp_path):
    # Names import would refuse (twice, not UTF-8, a control character, empty) and parents that
    # are not -1 or an earlier joint's index: a ValueError naming the joint, and no clip written.
    q = random_signal(10, 3, np.float64, seed=7)
    cases = [
        (["a", "b", "a"], [-1, 0, 1], r"^clip 'c': joint 'a' \(index 2\): the name is also joint 0's \(each joint is named once\)$"),
        (["a", b"\xff", "c"], [-1, 0, 1], r"^clip 'c': joint '\\xff' \(index 1\): the name is not valid UTF-8$"),
        (["a", "b\nc", "d"], [-1, 0, 1], r"^clip 'c': joint 'b\\nc' \(index 1\): the name contains a control character$"),
        (["a", "b\x1b[2J", "d"], [-1, 0, 1], r"^clip 'c': joint 'b\\x1b\[2J' \(index 1\): the name contains a control character$"),
        (["a", "", "d"], [-1, 0, 1], r"^clip 'c': joint 1 has an empty name$"),
        ([], [5, 5, 5], r"^clip 'c': joint 0 has parent 5: expected -1 \(a root\) or the index of an earlier joint$"),
        (["a", "b", "c"], [-1, 2, 0], r"^clip 'c': joint 'b' \(index 1\) has parent 2: expected -1 \(a root\) or the index of an earlier joint$"),
        (["a", "b", "c"], [-1, 0, -2], r"^clip 'c': joint 'c' \(index 2\) has parent -2: expected -1 \(a root\) or the index of an earlier joint$"),
    ]
    for names, parents, message in cases:
        with qlift.open(tmp_path / "a.h5", "w", overwrite=True) as out:
            with pytest.raises(ValueError, match=message):
                out.add_clip("c", q, 30.0, joint_names=names, parents=parents)
            out.add_clip("ok", q, 30.0, joint_names=["a", "b", "c"], parents=[-1, 0, 0])
        assert qlift.open(tmp_path / "a.h5").clips() == ["ok"], names


def test_features_refuse_joint_names_that_would_repeat_or_blank_columns():
    # Joint names become the feature table's column names: the same rule as add_clip's, so no
    # table has two columns of one name or a column named "/1/log_energy".
    q = random_signal(64, 3, np.float32, seed=8)
    cases = [
        (["a", "b", "a"], r"^joint 'a' \(index 2\): the name is also joint 0's \(each joint is named once\)$"),
        (["a", "", "c"], r"^joint 1 has an empty name$"),
        (["a", "b\nc", "d"], r"^joint 'b\\nc' \(index 1\): the name contains a control character$"),
    ]
    for names, message in cases:
        with pytest.raises(ValueError, match=message):
            qlift.features(q, 30.0, joint_names=names, frame="local")
    _, columns, _ = qlift.features(q, 30.0, joint_names=["a", "b", "c"], frame="local")
    assert len(columns) == len(set(columns))


# ---- interpolation -----------------------------------------------------------------------------

def test_release_memory_returns_the_kept_buffers():
    q = random_signal(2, 1, np.float32, seed=11)
    big = np.ascontiguousarray(np.tile(q, (2048, 1024, 1)))  # [4096, 1024, 4]: 64 MiB, planes cached
    qlift.denoise(big, levels=2, zero=1)
    assert qlift.cached_memory() >= big.nbytes
    assert qlift.cached_memory() <= qlift.cached_memory_limit == 512 << 20
    old = qlift.set_memory_limit(0)  # keeps nothing: what was kept is released
    assert old == qlift.cached_memory_limit and qlift.cached_memory() == 0
    assert qlift.set_memory_limit(old) == 0
    qlift.denoise(big, levels=2, zero=1)
    assert qlift.release_memory() >= big.nbytes
    assert qlift.release_memory() == 0 and qlift.cached_memory() == 0


def test_interpolation_broadcasts_and_follows_the_closed_forms():
    rng = np.random.default_rng(7)
    a = rng.normal(size=(6, 4))
    a /= np.linalg.norm(a, axis=-1, keepdims=True)
    b = rng.normal(size=(6, 4))
    b /= np.linalg.norm(b, axis=-1, keepdims=True)
    t = np.linspace(0, 1, 5)[:, None]  # broadcasts to [5, 6]
    s = qlift.slerp(a, b, t)
    assert s.shape == (5, 6, 4) and s.dtype == np.float64
    whole = rotation_distance(a, b)
    np.testing.assert_allclose(rotation_distance(a, s), t * whole, atol=1e-12)
    np.testing.assert_allclose(rotation_distance(s, b), (1 - t) * whole, atol=1e-12)
    assert qlift.slerp(a.astype(np.float32), b.astype(np.float32), 0.5).dtype == np.float32
    np.testing.assert_allclose(rotation_distance(qlift.squad(a, b, a, b, t), s), 0, atol=1e-12)
    np.testing.assert_allclose(rotation_distance(qlift.bezier(a, b, a, b, 0.0), a), 0, atol=1e-12)
    np.testing.assert_allclose(rotation_distance(qlift.bezier(a, b, a, b, 1.0), b), 0, atol=1e-12)
    c = qlift.squad_controls(a)
    assert c.shape == a.shape and np.array_equal(c[0], a[0]) and np.array_equal(c[-1], a[-1])


# ---- threads -----------------------------------------------------------------------------------

def test_two_python_threads_at_once_give_the_serial_results():
    qs = [random_signal(400, 30, np.float32, seed=s) for s in (8, 9)]
    want = [qlift.denoise(q, levels=4, zero=2) for q in qs]
    got = [None, None]
    errors = []

    def work(i):
        try:
            for _ in range(5):
                r = qlift.denoise(qs[i], levels=4, zero=2)
                if not np.array_equal(r, want[i]):
                    errors.append(f"thread {i}: a different result")
            got[i] = qlift.reconstruct(qlift.decompose(qs[i], levels=4))
        except Exception as e:  # noqa: BLE001 - reported below
            errors.append(repr(e))

    threads = [threading.Thread(target=work, args=(i,)) for i in range(2)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert errors == []
    for i in range(2):
        assert rotation_distance(got[i], qs[i]).max() < 2e-5


def test_the_gil_is_released_while_the_engine_computes():
    """Another Python thread runs bytecode in the middle of a qlift.denoise call.

    The counter thread timestamps its loop; the main thread times each call. Were the GIL held
    inside the call, no timestamp could fall in the middle half of a call's interval (the counter
    may run only until the main thread gets the GIL back and enters the call).
    """
    import time
    q = random_signal(64, 8, np.float32, seed=10)
    big = np.ascontiguousarray(np.tile(q, (128, 40, 1)))  # [8192, 320, 4]
    stamps = []
    done = threading.Event()

    def count():
        while not done.is_set():
            stamps.append(time.perf_counter())

    counter = threading.Thread(target=count)
    counter.start()
    calls = []
    for _ in range(3):
        t0 = time.perf_counter()
        qlift.denoise(big, levels=4, zero=2, threads=1)
        calls.append((t0, time.perf_counter()))
    done.set()
    counter.join()
    ts = np.array(stamps)
    inside = [int(np.count_nonzero((ts > t0 + (t1 - t0) / 4) & (ts < t1 - (t1 - t0) / 4))) for t0, t1 in calls]
    assert sum(n > 0 for n in inside) >= 2, inside


# ---- resampling and features vs the commands ---------------------------------------------------

@pytest.mark.parametrize("precision", ["float", "double"])
def test_resample_and_features_bitwise_the_cli(tmp_path, precision):
    h5py = pytest.importorskip("h5py")
    clip = "cmu_131_03"
    src = tmp_path / "in.h5"
    run_cli("import", os.path.join(DATA, clip + ".bvh"), src, "--precision", precision)
    a = qlift.open(src)
    q, rate = a.rotations(clip), a.info(clip)["frame_rate"]
    for method in ("slerp", "squad", "bezier"):
        run_cli("resample", src, tmp_path / "r.h5", "--rate", 50, "--method", method, "--force")
        mine = qlift.resample(q, rate, 50, method=method, arch=ARCH)
        theirs = qlift.open(tmp_path / "r.h5").rotations(clip)
        assert mine.dtype == q.dtype and np.array_equal(mine, theirs), method
    assert np.array_equal(qlift.resample(q[:, 0], rate, rate), q[:, 0])  # [frames, 4], same rate: the input
    names, parents = a.strings(clip, "joint_names"), [int(p) for p in a.dataset(clip, "parents")]
    for extra, kw in (([], {}), (["--statistics", "all", "--window", 2, "--hop", 1, "--frame", "local", "--levels", 2],
                                 dict(all_statistics=True, window=2.0, hop=1.0, frame="local", levels=2))):
        run_cli("features", src, tmp_path / "f.h5", "--force", *extra)
        with h5py.File(tmp_path / "f.h5", "r") as f:
            want = f["features"][()]
            cols = [c.decode() if isinstance(c, bytes) else c for c in f["columns"][()]]
        values, columns, frames = qlift.features(q, rate, names, parents, arch=ARCH, **kw)
        assert columns == cols
        assert values.dtype == np.float32 and values.shape == want.shape and np.array_equal(values, want)
        assert frames.shape == (values.shape[0], 2) and frames[0, 0] == 0
    with pytest.raises(ValueError, match=r"^method: cubic not in \{slerp,squad,bezier\}$"):
        qlift.resample(q, rate, 50, method="cubic")
    with pytest.raises(ValueError, match=r"rate"):
        qlift.resample(q, rate, 0)
    with pytest.raises(ValueError, match=r"^parents missing"):
        qlift.features(q, rate)
