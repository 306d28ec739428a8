"""qlift: multi-resolution analysis of motion-capture rotations with the quaternion lifting scheme.

Arrays are numpy arrays of unit quaternions (w, x, y, z), [frames, joints, 4] or [frames, 4],
float32 or float64, any strides; results keep the dtype and rank. Bad input raises ValueError,
file problems OSError, with the command line's one-line messages.
"""
from os import PathLike
from typing import Any, Callable, Mapping, Optional, Sequence, Union

import numpy as np
import numpy.typing as npt

__version__: str

_Path = Union[str, PathLike[str]]
_Quats = npt.NDArray[np.floating[Any]]

class Decomposition:
    """A multi-level decomposition: coarse [n_L, joints, 4], details finest first.

    From decompose(): the coefficients stay in the engine's memory; coarse and details are
    writable strided views into it, built on first access (the same objects every time). Writes
    to them are what reconstruct() reads (then checked as any arrays); a replaced band or a
    changed scheme/levels/frames makes reconstruct() read the arrays held instead."""
    coarse: _Quats
    details: list[_Quats]
    scheme: str
    levels: int
    frames: int
    def __init__(self, coarse: _Quats, details: Sequence[_Quats], scheme: str, levels: int, frames: int) -> None: ...

def decompose(q: npt.ArrayLike, scheme: str = "linear", levels: int = 4, renormalize: bool = False,
              threads: int = 0, arch: Optional[str] = None, out: Optional[Decomposition] = None) -> Decomposition:
    """Decomposes each joint's rotation signal into `levels` levels (Haar or linear lifting).

    out: a Decomposition to reuse (its memory, when it fits and no band view is alive); returned."""
def reconstruct(dec: Decomposition, renormalize: bool = False, threads: int = 0,
                arch: Optional[str] = None, out: Optional[_Quats] = None) -> _Quats:
    """Rebuilds the rotations from a Decomposition.

    out: an array of the result's dtype and shape to write into (fastest: one an earlier reconstruct() returned)."""
def denoise(q: npt.ArrayLike, method: str = "automatic", scheme: str = "linear", levels: Optional[int] = None,
            zero: Optional[int] = None, mode: Optional[str] = None, rule: Optional[str] = None,
            tau: Optional[float] = None, shifts: Optional[int] = None, renormalize: bool = False, threads: int = 0,
            arch: Optional[str] = None, return_report: bool = False, faults: Optional[str] = None) -> Any:
    """Denoises as `qlift denoise` does (bitwise, same architecture).

    method: "automatic" (default: soft thresholds by SURE, 1 shift (4 at the ends), levels min(5, allowed)),
    "threshold" (mode "hard"|"soft", rule "universal"|"sure"|"bayes" or tau in RADIANS, shifts 1..2**levels)
    or "zero" (the finest `zero` levels' details reset; needs levels). zero= selects "zero", and
    mode/rule/tau/shifts select "threshold", as the CLI's options do. Returns an array of q's shape and
    dtype, or with return_report=True (array, {"scheme", "levels", "noise": per-joint radians per axis,
    "mean_noise", "faults": [{"joint", "first", "last", "angle"}], "fault_samples", "max_fault"}).
    faults: "off" | "detect" | "repair" (capture faults before the thresholds); None: "repair" for
    "automatic", "off" for "threshold"; not with "zero".
    """
def edit(q: npt.ArrayLike, gains: Mapping[int, float] = {}, scheme: str = "linear", levels: Optional[int] = None,
         joints: Optional[Sequence[int]] = None, renormalize: bool = False, threads: int = 0,
         arch: Optional[str] = None, return_report: bool = False, coarse_gain: float = 1.0) -> Any:
    """Multi-resolution editing as `qlift edit` does it (bitwise, same architecture).

    gains: {level: gain}, level 1 the finest; each detail's rotation angle of that level is scaled about
    its own axis (> 1 enhances, < 1 calms, 0 resets the level; past 180 degrees: clamped and counted).
    levels: None = the coarsest level given. joints: indices the gains apply to (None: every joint); a
    joint whose gains are all 1 comes back bit for bit. coarse_gain: the coarse signal's motion at `levels`
    about each joint's mean orientation over the clip (1: unchanged, 0: held at the mean pose). Returns an array of q's shape and dtype, or with
    return_report=True (array, {"scheme", "levels", "clamped"}).
    """
def resample(q: npt.ArrayLike, rate_in: float, rate_out: float, method: str = "squad", threads: int = 0,
             arch: Optional[str] = None) -> _Quats:
    """q (at rate_in Hz) at rate_out Hz by "slerp", "squad" or "bezier" (`qlift resample`, bitwise)."""
def features(q: npt.ArrayLike, rate: float, joint_names: Optional[Sequence[str]] = None,
             parents: Optional[Sequence[int]] = None, scheme: str = "haar", levels: int = 3,
             feature_rate: float = 30.0, method: str = "squad", frame: str = "both", all_statistics: bool = False,
             window: Optional[float] = None, hop: Optional[float] = None, threads: int = 0,
             arch: Optional[str] = None) -> tuple[npt.NDArray[np.float32], list[str], npt.NDArray[np.int64]]:
    """Recognition features of one clip (`qlift features`, bitwise): (values [rows, columns], column names,
    input frames [rows, 2] of each row)."""
def slerp(a: npt.ArrayLike, b: npt.ArrayLike, t: npt.ArrayLike) -> _Quats:
    """Spherical linear interpolation, broadcast over a [..., 4], b [..., 4], t [...]."""
def squad(q0: npt.ArrayLike, q1: npt.ArrayLike, s0: npt.ArrayLike, s1: npt.ArrayLike, t: npt.ArrayLike) -> _Quats:
    """Shoemake's squad, broadcast."""
def bezier(q0: npt.ArrayLike, q1: npt.ArrayLike, s0: npt.ArrayLike, s1: npt.ArrayLike, t: npt.ArrayLike) -> _Quats:
    """Bezier curve through q0, s0, s1, q1 (De Casteljau with slerp), broadcast."""
def squad_controls(keys: npt.ArrayLike) -> _Quats:
    """squad's control points of keys [n, 4]."""
def release_memory() -> int:
    """Returns the large buffers kept for reuse to the system; the bytes released."""
def cached_memory() -> int:
    """The bytes of the buffers kept for reuse now (at most cached_memory_limit)."""
cached_memory_limit: int  # 512 MiB: the default of the kept buffers' total, at most six of them
def set_memory_limit(bytes: int) -> int:
    """Sets the kept buffers' limit in bytes (0: keep nothing), releasing those beyond it; the old limit."""
def read_bvh(path: _Path) -> dict[str, Any]:
    """rotations, translations, offsets, parents, joint_names, channels, frame_rate, frames, joints."""

def compress(rotations: _Quats, *, parents: Optional[npt.ArrayLike] = ..., offsets: Optional[npt.ArrayLike] = ...,
             translations: Optional[npt.ArrayLike] = ..., channels: Optional[Sequence[Sequence[str]]] = ..., precision: float = ...,
             shell: float = ..., unit: float = ..., max_angle: float = ..., threads: int = ...,
             block_frames: int = ...) -> bytes:
    """One clip as a compressed stream, within the bound on every joint and frame."""

def decompress(stream: bytes) -> dict[str, Any]:
    """rotations (the dtype compressed), translations, frames, joints, precision, shell, unit, max_angle."""

class Archive:
    """A qlift archive opened by qlift.open()."""
    @property
    def path(self) -> str: ...
    def clips(self) -> list[str]: ...
    def info(self, clip: str) -> dict[str, Any]: ...
    def rotations(self, clip: str) -> _Quats: ...
    def decomposition(self, clip: str) -> Decomposition: ...
    def has_dataset(self, clip: str, name: str) -> bool: ...
    def dataset(self, clip: str, name: str) -> npt.NDArray[np.float64]: ...
    def strings(self, clip: str, name: str) -> list[str]: ...
    def add_clip(self, clip: str, rotations: npt.ArrayLike, frame_rate: float, precision: Optional[str] = None,
                 joint_names: Sequence[str] = ..., parents: Sequence[int] = ...) -> None: ...
    def add_decomposition(self, clip: str, dec: Decomposition, precision: Optional[str] = None) -> None: ...
    def copy_clip(self, source: "Archive", clip: str) -> None: ...
    def commit(self) -> None: ...
    def close(self) -> None: ...
    def __enter__(self) -> "Archive": ...
    def __exit__(self, *args: Any) -> bool: ...

def open(path: _Path, mode: str = "r", overwrite: bool = False) -> Archive:
    """Opens an archive for reading ('r') or writes a new one atomically ('w')."""
def decompose_archive(input: _Path, output: _Path, scheme: str = "linear", levels: int = 4, compression: str = "",
                      overwrite: bool = False, renormalize: bool = False, clips: Sequence[str] = ...,
                      block_frames: int = 0, threads: int = 0, arch: Optional[str] = None) -> dict[str, Any]: ...
def reconstruct_archive(input: _Path, output: _Path, scheme: str = "linear", levels: int = 4, compression: str = "",
                        overwrite: bool = False, renormalize: bool = False, clips: Sequence[str] = ...,
                        block_frames: int = 0, threads: int = 0, arch: Optional[str] = None) -> dict[str, Any]: ...
def denoise_archive(input: _Path, output: _Path, method: str = "automatic", scheme: str = "linear",
                    levels: Optional[int] = None, zero: Optional[int] = None, mode: Optional[str] = None,
                    rule: Optional[str] = None, tau: Optional[float] = None, shifts: Optional[int] = None,
                    compression: str = "", overwrite: bool = False, renormalize: bool = False,
                    clips: Sequence[str] = ..., block_frames: int = 0, threads: int = 0,
                    arch: Optional[str] = None, faults: Optional[str] = None,
                    rotations_only: bool = False) -> dict[str, Any]:
    """`qlift denoise` in one call (denoise()'s options; compression as the command's). The threshold methods
    also denoise the position channels unless rotations_only. Summary dict with noise, fault_samples,
    max_fault and position_noise (archive units)."""
def compress_archive(input: _Path, output: _Path, precision: float, shell: float = 3.0, unit: Union[str, float] = "cm",
                     max_angle: Optional[float] = None, overwrite: bool = False, clips: Sequence[str] = ...,
                     block_frames: int = 0, threads: int = 0) -> dict[str, Any]:
    """`qlift compress` in one call (precision, shell in cm; unit: cm, mm, m, in or cm per unit). Summary dict."""
def decompress_archive(input: _Path, output: _Path, compression: str = "", overwrite: bool = False,
                       clips: Sequence[str] = ..., block_frames: int = 0, threads: int = 0) -> dict[str, Any]:
    """`qlift decompress` in one call: compressed clips as ordinary ones. Summary dict (clips, decoded)."""

# ---- BVH jobs (python/archive_jobs.cpp) ----
def import_bvh(inputs: Sequence[_Path], output: _Path, precision: str = "float", compression: str = "",
               overwrite: bool = False, strict: bool = False, max_bvh_bytes: int = 1 << 30, threads: int = 0,
               progress: Optional[Callable[[dict[str, Any]], None]] = None) -> dict[str, Any]:
    """`qlift import` in one call; progress per file; Ctrl-C stops it leaving nothing. Summary dict."""
def export_bvh(input: _Path, output_dir: _Path, clips: Sequence[str] = ..., overwrite: bool = False,
               block_frames: int = 0, threads: int = 0,
               progress: Optional[Callable[[dict[str, Any]], None]] = None) -> dict[str, Any]:
    """`qlift export` in one call: <output_dir>/<clip>.bvh per clip, all or nothing. Summary dict."""
