"""qlift.import_bvh and qlift.export_bvh (python/archive_jobs.cpp): the archive `qlift import`
writes, progress per file, skipped files, and a stop from Ctrl-C or from the progress callback
that leaves nothing behind."""

import os
import shutil
import signal
import subprocess
import time

import numpy as np
import pytest

import qlift

CLI = os.environ.get("QLIFT_CLI", "qlift")
DATA = os.environ.get("QLIFT_TEST_DATA", os.path.join(os.path.dirname(__file__), "..", "data"))
BVH = [os.path.join(DATA, "cmu_131_03.bvh"), os.path.join(DATA, "louise.bvh")]


def test_import_is_the_commands_archive(tmp_path):
    seen = []
    summary = qlift.import_bvh(BVH, tmp_path / "api.h5", precision="double", progress=seen.append)
    subprocess.run([CLI, "import", *BVH, str(tmp_path / "cli.h5"), "--precision", "double"], check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    assert summary["clips"] == 2 and summary["skipped"] == 0
    assert [s["clip"] for s in seen] == ["cmu_131_03", "louise"]
    with qlift.open(tmp_path / "api.h5") as a, qlift.open(tmp_path / "cli.h5") as c:
        assert a.clips() == c.clips()
        for clip in a.clips():
            assert np.array_equal(a.rotations(clip), c.rotations(clip))
            assert a.strings(clip, "joint_names") == c.strings(clip, "joint_names")
    bvh = qlift.read_bvh(BVH[0])
    assert seen[0]["frames"] == bvh["rotations"].shape[0]
    assert seen[0]["frame_rate"] == pytest.approx(bvh["frame_rate"])


def test_skipped_files_and_strict(tmp_path):
    folder = tmp_path / "in"
    folder.mkdir()
    shutil.copy(BVH[0], folder / "good.bvh")
    (folder / "bad.bvh").write_text("HIERARCHY\nROOT Hips\n{\n")
    summary = qlift.import_bvh([folder], tmp_path / "m.h5")
    assert summary["clips"] == 1 and summary["skipped"] == 1
    assert len(summary["skipped_files"]) == 1 and "bad.bvh" in summary["skipped_files"][0]
    with pytest.raises(OSError, match=r"\(strict: nothing imported\)"):
        qlift.import_bvh([folder], tmp_path / "strict.h5", strict=True)
    assert not (tmp_path / "strict.h5").exists()
    with pytest.raises(OSError, match=r"overwrite replaces it"):
        qlift.import_bvh([folder], tmp_path / "m.h5")


def test_export_reads_back(tmp_path):
    qlift.import_bvh(BVH[:1], tmp_path / "m.h5", precision="double")
    files = []
    assert qlift.export_bvh(tmp_path / "m.h5", tmp_path / "bvh", progress=lambda c: files.append(c["file"]))["clips"] == 1
    assert files == [str(tmp_path / "bvh" / "cmu_131_03.bvh")]
    a, b = qlift.read_bvh(BVH[0])["rotations"], qlift.read_bvh(files[0])["rotations"]
    assert np.max(np.abs(np.abs(np.sum(a * b, axis=-1)) - 1)) < 1e-8


def test_an_exception_in_progress_stops_the_job_leaving_nothing(tmp_path):
    class Stop(Exception):
        pass

    def progress(_):
        raise Stop()

    with pytest.raises(Stop):
        qlift.import_bvh(BVH, tmp_path / "m.h5", progress=progress)
    assert os.listdir(tmp_path) == []


def test_ctrl_c_raises_keyboard_interrupt_leaving_nothing(tmp_path):
    calls = []

    def progress(c):  # SIGINT to the process after the first file, as Ctrl-C would send it
        calls.append(c)
        if len(calls) == 1:
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.5)  # the calling thread looks every 50 ms: it has seen the signal before the next file

    with pytest.raises(KeyboardInterrupt):
        qlift.import_bvh(BVH, tmp_path / "m.h5", progress=progress)
    assert len(calls) == 1
    assert os.listdir(tmp_path) == []


def test_thread_counts_out_of_range_are_refused_before_any_work(tmp_path):
    """One range for every entry point, as the command has: 0 (all cores) to 1024. A huge count
    crashed inside oneTBB and left a temporary; -1 was accepted by import_bvh."""
    archive = tmp_path / "in.h5"
    qlift.import_bvh([os.path.join(DATA, "cmu_131_03.bvh")], archive)
    for call in (lambda: qlift.denoise_archive(archive, tmp_path / "o.h5", threads=100000),
                 lambda: qlift.decompose_archive(archive, tmp_path / "o.h5", threads=-1),
                 lambda: qlift.import_bvh([os.path.join(DATA, "cmu_131_03.bvh")], tmp_path / "o.h5", threads=-1),
                 lambda: qlift.export_bvh(archive, tmp_path / "bvh", threads=5000)):
        with pytest.raises(ValueError, match=r"^threads -?[0-9]+ is out of range; expected 0 \(all cores\) to 1024$"):
            call()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["in.h5"]


def test_compressed_archive_reads_transparently(tmp_path):
    qlift.import_bvh(BVH, tmp_path / "m.h5")
    summary = qlift.compress_archive(tmp_path / "m.h5", tmp_path / "c.h5", precision=0.01, threads=2)
    assert summary["clips"] == 2 and summary["stored_bytes"] > 0
    assert summary["float32_bytes"] == sum(f * j * 28 for f, j in [(1102, 31), (2998, 18)])
    subprocess.run([CLI, "compress", str(tmp_path / "m.h5"), str(tmp_path / "cli.h5"), "--precision", "0.01"],
                   check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    assert qlift.decompress_archive(tmp_path / "c.h5", tmp_path / "d.h5") == {"clips": 2, "decoded": 2}
    with qlift.open(tmp_path / "c.h5") as c, qlift.open(tmp_path / "d.h5") as d, qlift.open(tmp_path / "cli.h5") as k:
        for clip in c.clips():
            info = c.info(clip)
            assert info["compressed"]["bound"] == "shell" and info["compressed"]["precision_cm"] == 0.01
            assert info["compressed"]["stored_bytes"] == k.info(clip)["compressed"]["stored_bytes"]
            assert d.info(clip)["compressed"] is None
            assert c.has_dataset(clip, "rotations") and c.has_dataset(clip, "translations")
            assert c.rotations(clip).dtype == np.float32
            assert np.array_equal(c.rotations(clip), d.rotations(clip))
            assert np.array_equal(c.rotations(clip), k.rotations(clip))
            assert np.array_equal(c.dataset(clip, "translations"), d.dataset(clip, "translations"))
            assert c.strings(clip, "joint_names") == d.strings(clip, "joint_names")


def test_compress_archive_refuses_bad_bounds(tmp_path):
    qlift.import_bvh(BVH[:1], tmp_path / "m.h5")
    for kwargs in [dict(precision=0), dict(precision=float("nan")), dict(precision=0.1, unit="furlong"),
                   dict(precision=0.1, unit=-2.0), dict(precision=0.1, max_angle=0.0)]:
        with pytest.raises(ValueError):
            qlift.compress_archive(tmp_path / "m.h5", tmp_path / "c.h5", **kwargs)
    assert not (tmp_path / "c.h5").exists()


@pytest.mark.parametrize("precision", ["float", "double"])
def test_the_commands_stream_is_qlift_compress_of_read_bvh(tmp_path, precision):
    """qlift compress takes the skeleton as qlift.compress does (parents, offsets, the channels'
    position components): the same stream from the archive as from read_bvh's fields."""
    subprocess.run([CLI, "import", *BVH, str(tmp_path / "m.h5"), "--precision", precision], check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    subprocess.run([CLI, "compress", str(tmp_path / "m.h5"), str(tmp_path / "c.h5"), "--precision", "0.05",
                    "--unit", "2.54"], check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    with qlift.open(tmp_path / "c.h5") as c:
        for path in BVH:
            clip = qlift.read_bvh(path)
            name = os.path.splitext(os.path.basename(path))[0]
            rotations = clip["rotations"].astype(np.float32 if precision == "float" else np.float64)
            stream = qlift.compress(rotations, parents=clip["parents"], offsets=clip["offsets"],
                                    translations=clip["translations"], channels=clip["channels"], precision=0.05,
                                    unit=2.54)
            stored = np.asarray(c.dataset(name, "compressed")).astype(np.uint8).tobytes()
            assert stored == bytes(stream), name
            assert np.array_equal(qlift.decompress(stream)["rotations"], c.rotations(name)), name
