#pragma once
// qlift's public C++ API: the one header a program includes (installed with the headers it
// includes; link qlift::qlift from find_package(qlift)). No SIMD, threading or HDF5 type
// appears here, and the library has no process-wide side effect: it installs no signal handler
// and reads no environment variable (the qlift executable does both, cli/main.cpp).
//
// Arrays: interleaved [frames, joints, 4] quaternions (w, x, y, z) of float or double, given as
// a QuatView (pointer, shape, strides in ELEMENTS, base/arrays.hpp); results are owned,
// C-contiguous QuatArrays or a Decomposition. Computation runs in the array's precision.
//
// Errors: InputError (std::invalid_argument) for bad data or arguments, FileError
// (std::runtime_error) for a file that cannot be read or written, OutOfMemory (std::bad_alloc);
// what() is the one line the CLI prints after "qlift: error: ". Every function is safe to call
// from several threads at once on different data.
//
// Minimal use:
//   qlift::QuatArray<double> clean = qlift::denoise(qlift::QuatView<const double>::contiguous(p, frames, joints),
//                                                   {.scheme = qlift::Scheme::linear, .levels = 4,
//                                                    .method = qlift::DenoiseMethod::zero, .zero = 2});

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <new>
#include <optional>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include "base/arch.hpp"
#include "base/errors.hpp"
#include "base/arrays.hpp"
#include "base/levels.hpp"
#include "base/scheme.hpp"
#include "base/interp.hpp"
#include "base/joint_frame.hpp"
#include "base/threshold.hpp"
#include "engine/parallel/exec.hpp"

namespace qlift {

inline constexpr const char* version = "0.1.0";

// ---- errors: InputError, FileError, OutOfMemory, Cancelled and their structured kinds
// (OptionError, OutputExists) are base/errors.hpp's ----------------------------------------

/// Largest accepted | |q| - 1 | of an input quaternion (rotations and coefficients alike).
inline constexpr double unit_tolerance = 1e-3;

/// Memory for a large result array (64-byte aligned; from 16 MiB on, advised to use
/// transparent huge pages, and kept for reuse when freed, like the engine's own buffers: a
/// fresh array's page faults and zeroing cost as much as the transform): what the Python
/// module gives numpy for its results. Free with free_array_memory. Throws std::bad_alloc.
void* allocate_array_memory(std::size_t bytes);
void free_array_memory(void* p) noexcept;
/// The default of the most memory the kept blocks may hold together (at most six blocks, each
/// the size of a large signal's planes or result; a block larger than the limit is never kept,
/// and the smallest kept blocks make room for a larger one). What a process keeps between calls
/// is bounded by it. A round trip through a PlanarDecomposition (the Python module's) of a
/// [frames, joints, 4] signal of B bytes uses three large blocks of about B (coefficient planes,
/// their copy the inverse works in, result): past about 170 MB signals pay page faults again
/// unless the limit is raised, and a fresh block's page faults cost as much as the transform.
inline constexpr std::size_t kept_memory_limit = std::size_t(512) << 20;
/// Sets the limit (bytes; 0 keeps nothing), releasing kept blocks beyond it; returns the old one.
std::size_t set_cached_memory_limit(std::size_t bytes) noexcept;
/// Returns the kept blocks to the system; the number of bytes released.
std::size_t release_cached_memory() noexcept;
/// The bytes the kept blocks hold now (<= kept_memory_limit).
std::size_t cached_memory() noexcept;

// ---- transforms over arrays ----------------------------------------------------------------

struct DecomposeOptions {
    Scheme scheme = Scheme::linear;
    int levels = 4;            ///< 1 .. max_levels(frames)
    bool renormalize = false;  ///< accept quaternions off unit norm beyond unit_tolerance (they are renormalized)
    Exec exec;                 ///< architecture (default: the best the CPU has) and threads (0: all cores)
};

struct ReconstructOptions {
    bool renormalize = false;  ///< accept coefficients off unit norm beyond unit_tolerance
    Exec exec;
};

/// How the details are changed (the methods of `qlift denoise`):
///  - automatic: what `qlift denoise IN OUT` runs with neither --zero nor --threshold (the
///    default): soft thresholds by SURE, 1 shift, 4 at the ends (docs/method.md "Denoising"); mode, rule, tau and
///    shifts are ignored;
///  - threshold: each detail's rotation angle shrunk by a threshold per joint and level
///    (`--threshold MODE --rule RULE | --tau DEG --shifts N`);
///  - zero: the paper's rule (section VI): the finest `zero` levels' details become the identity
///    (`--zero K`).
enum class DenoiseMethod { automatic, threshold, zero };

struct DenoiseOptions {
    Scheme scheme = Scheme::linear;
    /// 1 .. max_levels(frames); 0 (the default): min(5, max_levels(frames)) for automatic and
    /// threshold, as the CLI picks without --levels (method zero needs levels given).
    int levels = 0;
    DenoiseMethod method = DenoiseMethod::automatic;
    int zero = 2;              ///< method zero: 0 .. levels finest levels reset to the identity
    ThresholdMode mode = ThresholdMode::soft;   ///< method threshold
    ThresholdRule rule = ThresholdRule::sure;   ///< method threshold; fixed: `tau` at every level
    double tau = 0;            ///< rule fixed: the threshold in RADIANS (the CLI's --tau is degrees), >= 0
    int shifts = automatic_shifts;  ///< method threshold: cycle spinning over 1 .. 2^levels shifts
    bool renormalize = false;  ///< accept rotations off unit norm beyond unit_tolerance
    Exec exec;
};

/// What a denoising did (denoise()'s optional `report`).
struct DenoiseReport {
    Scheme scheme = Scheme::linear;
    int levels = 0;                  ///< the levels used (the default picked when options.levels is 0)
    /// automatic, threshold: the estimated noise per joint, radians per axis (capped by the first
    /// quartile of the joints' estimates, as the thresholds use it); zero: empty.
    std::vector<double> noise;
    double mean_noise = 0;           ///< mean of `noise`: what `qlift denoise` prints as "estimated noise"
};

/// InputError unless 1 <= levels <= max_levels(frames) (the message every transform gives).
void check_levels_or_throw(std::size_t frames, int levels);

/// Checks every quaternion of q: finite and of norm within unit_tolerance of 1 (else InputError
/// naming frame and joint; with renormalize, off-unit ones of norm >= 1e-6 are accepted).
/// Returns how many are off unit norm beyond the tolerance. `what` starts the message ("" or
/// "coarse: ").
template <class T>
std::size_t check_unit(QuatView<const T> q, bool renormalize, const std::string& what = "");

/// Multi-level decomposition of each joint's signal. Checks the contract first: 1 <= levels <=
/// max_levels(frames), every quaternion finite and unit within unit_tolerance. The input is
/// renormalized to exact unit norm before transforming (as the CLI does).
template <class T>
Decomposition<T> decompose(QuatView<const T> q, const DecomposeOptions& o = {});

/// The same into arrays the caller holds (out.coarse, out.details[j - 1] of the shapes a
/// Decomposition's bands have, any strides): no allocation beyond the engine's planes. The
/// details are written as the transform finishes them: on an InputError for a non-unit
/// quaternion, the arrays' contents are unspecified.
template <class T>
void decompose(QuatView<const T> q, const DecompositionSpan<T>& out, const DecomposeOptions& o = {});

/// The inverse: the signal from its decomposition. Checks every band's shape against scheme,
/// levels, frames and joints, and every coefficient as check_unit() does.
template <class T>
QuatArray<T> reconstruct(const DecompositionView<T>& d, const ReconstructOptions& o = {});
/// The same into `out` ([d.frames, d.joints, 4], any strides; it may not overlap d's arrays).
/// The coefficients' unit check finishes after the transform: on an InputError for a non-unit
/// coefficient, out's contents are unspecified.
template <class T>
void reconstruct(const DecompositionView<T>& d, QuatView<T> out, const ReconstructOptions& o = {});
template <class T>
QuatArray<T> reconstruct(const Decomposition<T>& d, const ReconstructOptions& o = {}) {
    return reconstruct(view(d), o);
}

/// A decomposition kept in the engine's own layout (four planes w, x, y, z; the bands' rows
/// interleaved in place, as the lifting leaves them): decompose_planar() returns it without
/// transposing the bands out, and reconstruct() reads it without transposing them in. Its bands
/// are strided views into that memory: view() read-only, span() writable (after span() has been
/// called, reconstruct() checks every coefficient as for any DecompositionView, and renormalizes
/// a copy; the memory itself is never changed by the library). Copies share the memory; it is
/// freed with the last of them. What the Python module's Decomposition holds.
template <class T>
class PlanarDecomposition {
public:
    struct Memory;  ///< the planes (engine/api/planar.cpp)
    Scheme scheme = Scheme::linear;
    int levels = 0;
    std::size_t frames = 0, joints = 0;

    PlanarDecomposition() = default;
    PlanarDecomposition(Scheme s, int l, std::size_t f, std::size_t j, std::shared_ptr<Memory> m) noexcept
        : scheme(s), levels(l), frames(f), joints(j), memory_(std::move(m)) {}
    /// The bands (coarse, details finest first) as views into the planes.
    DecompositionView<T> view() const;
    /// The same, writable; from now on reconstruct() checks the coefficients.
    DecompositionSpan<T> span();
    /// Whether span() was ever called (on this object or a copy).
    bool edited() const noexcept;
    /// The memory kept alive by this object (for a numpy base object, say).
    const std::shared_ptr<Memory>& memory() const noexcept { return memory_; }

private:
    std::shared_ptr<Memory> memory_;
};

/// decompose() into the engine's layout: the checks of decompose(), then one pass through the
/// input and one through the planes (engine/interleaved/transpose.hpp).
template <class T>
PlanarDecomposition<T> decompose_planar(QuatView<const T> q, const DecomposeOptions& o = {});
/// decompose_planar(q, o) into `into` (a decomposition's memory reused for the next clip of the
/// same shape: no allocation): its planes are overwritten when they have q's frames and joints and
/// nothing else holds them (no copy of `into`, no band view: memory().use_count() == 1), else it
/// gets new ones, as decompose_planar() makes them. Bitwise decompose_planar(q, o). On an
/// exception `into` is left empty.
template <class T>
void decompose_planar_into(QuatView<const T> q, const DecomposeOptions& o, PlanarDecomposition<T>& into);
/// reconstruct() of a planar decomposition into `out` ([d.frames, d.joints, 4], any strides):
/// one pass through the planes and one through `out`; bitwise reconstruct(d.view(), out).
template <class T>
void reconstruct(const PlanarDecomposition<T>& d, QuatView<T> out, const ReconstructOptions& o = {});
template <class T>
    requires(!std::is_const_v<T>)
PlanarDecomposition<T> decompose_planar(QuatView<T> q, const DecomposeOptions& o = {}) {
    return decompose_planar(QuatView<const T>(q), o);
}

/// The elements of a result buffer for reconstruct_in_buffer() and denoise_in_buffer(): at least
/// frames * joints * 4, with room for the engine's planes, which a one-thread transform then keeps
/// in the buffer itself instead of planes of its own (a third less memory traffic).
template <class T>
std::size_t result_buffer_elements(std::size_t frames, std::size_t joints) noexcept;
/// reconstruct(d, out) with out the C-contiguous [d.frames, d.joints, 4] at the start of `buffer`
/// (64-byte aligned, result_buffer_elements(d.frames, d.joints) elements; the rest is scratch):
/// bitwise the same. With o.exec.threads == 1 and d not edited, the inverse runs in the buffer.
template <class T>
void reconstruct_in_buffer(const PlanarDecomposition<T>& d, T* buffer, const ReconstructOptions& o = {});

/// Decompose, change the details (DenoiseOptions::method), reconstruct: bitwise what `qlift
/// denoise` writes for the same rotations, options and architecture.
/// `report`, if given, receives the levels used and the estimated noise.
template <class T>
QuatArray<T> denoise(QuatView<const T> q, const DenoiseOptions& o = {}, DenoiseReport* report = nullptr);
/// The same into `out` (q's shape, any strides; `out` may be q's own memory: an InputError then
/// leaves q as it was; otherwise out's contents are unspecified after one).
template <class T>
void denoise(QuatView<const T> q, QuatView<T> out, const DenoiseOptions& o = {}, DenoiseReport* report = nullptr);
/// The same into the C-contiguous [frames, joints, 4] at the start of `buffer` (64-byte aligned,
/// result_buffer_elements() elements, not overlapping q): with method zero and o.exec.threads == 1
/// the transform runs in the buffer itself.
template <class T>
void denoise_in_buffer(QuatView<const T> q, T* buffer, const DenoiseOptions& o = {}, DenoiseReport* report = nullptr);

// The same for a mutable view (the templates above deduce T only from a const one).
template <class T>
    requires(!std::is_const_v<T>)
Decomposition<T> decompose(QuatView<T> q, const DecomposeOptions& o = {}) {
    return decompose(QuatView<const T>(q), o);
}
template <class T>
    requires(!std::is_const_v<T>)
QuatArray<T> denoise(QuatView<T> q, const DenoiseOptions& o = {}, DenoiseReport* report = nullptr) {
    return denoise(QuatView<const T>(q), o, report);
}
template <class T>
    requires(!std::is_const_v<T>)
void denoise(QuatView<T> q, QuatView<T> out, const DenoiseOptions& o = {}, DenoiseReport* report = nullptr) {
    denoise(QuatView<const T>(q), out, o, report);
}
template <class T>
    requires(!std::is_const_v<T>)
std::size_t check_unit(QuatView<T> q, bool renormalize, const std::string& what = "") {
    return check_unit(QuatView<const T>(q), renormalize, what);
}

// ---- interpolation over arrays (base/quat.hpp's formulas, element by element) ---------------
// a, b, s0, s1, out hold n quaternions (4n values, w x y z); t holds n parameters. Inputs are
// unit quaternions (not checked: these are pure functions, NaN in gives NaN out).

/// slerp(a_i, b_i, t_i) along the shortest arc.
template <class T>
void slerp(std::size_t n, const T* a, const T* b, const T* t, T* out) noexcept;
/// Shoemake's squad(q0, q1, s0, s1, t) (paper, section IV).
template <class T>
void squad(std::size_t n, const T* q0, const T* q1, const T* s0, const T* s1, const T* t, T* out) noexcept;
/// The Bezier curve through q0, s0, s1, q1 by De Casteljau's construction with slerp.
template <class T>
void bezier(std::size_t n, const T* q0, const T* q1, const T* s0, const T* s1, const T* t, T* out) noexcept;
/// squad's control points s_i of keys q[0 .. n) (ends: s = q), for squad between keys i and i+1.
template <class T>
void squad_controls(std::size_t n, const T* q, T* out) noexcept;

// ---- resampling and recognition features (engine/api/analysis.cpp) ------------------------

/// The signal q, sampled at rate_in Hz, at rate_out Hz with the paper's curves (slerp, squad,
/// Bezier; docs/method.md "Resampling"): floor((frames - 1) rate_out / rate_in) + 1 frames, bitwise what
/// `qlift resample` writes. Rotations are checked as check_unit() does (not renormalized).
/// InputError for a rate that is not finite and > 0.
template <class T>
QuatArray<T> resample(QuatView<const T> q, double rate_in, double rate_out, Interp method = Interp::squad,
                      const Exec& exec = {});

struct FeaturesOptions {
    Scheme scheme = Scheme::haar;   ///< `qlift features` defaults
    int levels = 3;                 ///< 1 .. 16
    double rate = 30;               ///< Hz: the clip is resampled to it first
    Interp method = Interp::squad;  ///< the resampling curve
    JointFrame frame = JointFrame::both;  ///< root and both need parents
    bool all_statistics = false;    ///< false: the command's default set of columns
    double window = 0;              ///< seconds; > 0: one row per window instead of one per clip
    double hop = 0;                 ///< seconds between window starts (0: the window)
    Exec exec;
};
/// A features table: rows x columns float32, row-major, one row per clip or window.
struct FeatureTable {
    std::vector<std::string> columns;  ///< "<joint>/<level>/<statistic>" (docs/method.md "Recognition features")
    std::vector<float> values;
    std::size_t rows = 0;
    std::vector<std::int64_t> start_frame, end_frame;  ///< per row: the input frames [start, end)
    int levels = 0;                    ///< the levels the clip (or its windows) allowed
};
/// The recognition features of one clip (q at `rate` Hz): bitwise the row `qlift features`
/// writes for it. joint_names name the columns (empty: "joint<i>"); parents (-1 for a root) are
/// needed for JointFrame::root and both.
template <class T>
FeatureTable features(QuatView<const T> q, double rate, const std::vector<std::string>& joint_names,
                      const std::vector<int>& parents, const FeaturesOptions& o = {});

template <class T>
    requires(!std::is_const_v<T>)
QuatArray<T> resample(QuatView<T> q, double rate_in, double rate_out, Interp method = Interp::squad, const Exec& exec = {}) {
    return resample(QuatView<const T>(q), rate_in, rate_out, method, exec);
}

// ---- BVH -----------------------------------------------------------------------------------

/// A parsed BVH file in the archive's layout (what `qlift import` stores).
struct BvhClip {
    std::size_t frames = 0, joints = 0;
    double frame_rate = 0;                         ///< Hz, 1 / Frame Time
    std::vector<double> rotations;                 ///< [frames, joints, 4] local joint rotations, w x y z
    std::vector<double> translations;              ///< [frames, joints, 3] position channels (0 where none)
    std::vector<double> offsets;                   ///< [joints, 3]
    std::vector<int> parents;                      ///< [joints], -1 for a root
    std::vector<std::string> joint_names;          ///< [joints]
    std::vector<std::vector<std::string>> channels;  ///< per joint, in file order ("Zrotation", ...)
};
/// Reads a BVH file (FileError "<file>:<line>: ..." if it is malformed, not a regular file, or
/// larger than max_bytes).
BvhClip read_bvh(const std::filesystem::path& path, std::uint64_t max_bytes = std::uint64_t(1) << 30);

// ---- archives ------------------------------------------------------------------------------

enum class Precision { f32, f64 };

struct ClipInfo {
    std::string name;
    std::size_t frames = 0, joints = 0;
    Precision precision = Precision::f32;
    double frame_rate = 0;
    bool has_decomposition = false;
    Scheme scheme = Scheme::linear;  ///< of the stored decomposition, if any
    int levels = 0;                  ///< of the stored decomposition, if any
};

/// A qlift archive opened read-only (docs/archive-format.md).
class Archive {
public:
    /// FileError if missing, not HDF5 or not a qlift archive.
    explicit Archive(const std::filesystem::path& path);
    ~Archive();
    Archive(Archive&&) noexcept;
    Archive& operator=(Archive&&) noexcept;

    const std::filesystem::path& path() const noexcept;
    std::vector<std::string> clips() const;  ///< sorted
    ClipInfo info(const std::string& clip) const;
    /// Rotations converted to T, checked (finite, unit within tolerance: else FileError).
    template <class T>
    QuatArray<T> rotations(const std::string& clip) const;
    /// The stored decomposition (the clip's wavelet group) converted to T, checked.
    template <class T>
    Decomposition<T> decomposition(const std::string& clip) const;
    bool has_dataset(const std::string& clip, const std::string& name) const;
    /// A numeric dataset of the clip as doubles, row-major; `shape` receives its dimensions.
    std::vector<double> dataset(const std::string& clip, const std::string& name,
                                std::vector<std::size_t>* shape = nullptr) const;
    std::vector<std::string> strings(const std::string& clip, const std::string& name) const;

    struct Impl;

private:
    friend class ArchiveOutput;
    friend std::vector<std::string> select_clips(const Archive&, const std::vector<std::string>&);
    std::unique_ptr<Impl> impl_;
};

/// A new archive, written to a temporary beside `path` that becomes `path` on commit()
/// (atomically; destroyed without commit, it leaves nothing). FileError if `path` exists and
/// !overwrite, or exists and is not a qlift archive.
class ArchiveOutput {
public:
    ArchiveOutput(const std::filesystem::path& path, bool overwrite = false);
    ~ArchiveOutput();
    ArchiveOutput(ArchiveOutput&&) noexcept;
    ArchiveOutput& operator=(ArchiveOutput&&) noexcept;

    /// A new clip with its rotations, stored in `precision`; joint_names and parents are
    /// optional (empty: not written), else one per joint.
    template <class T>
    void add_clip(const std::string& clip, QuatView<const T> rotations, double frame_rate, Precision precision,
                  const std::vector<std::string>& joint_names = {}, const std::vector<int>& parents = {});
    /// The clip's decomposition (its wavelet group), in the clip's precision.
    template <class T>
    void add_decomposition(const std::string& clip, const DecompositionView<T>& d, Precision precision);
    /// Copies a clip of another archive as is.
    void copy_clip(const Archive& from, const std::string& clip);
    void commit();

    struct Impl;

private:
    std::unique_ptr<Impl> impl_;
};

/// The archive jobs of the CLI in one call: decompose, reconstruct or denoise the selected
/// clips of `in` into a new archive `out`, streamed clip by clip (and long clips in frame
/// blocks), bitwise what the qlift command writes.
enum class ArchiveOperation { decompose, reconstruct, denoise };
struct ArchiveJob {
    ArchiveOperation op = ArchiveOperation::denoise;
    std::filesystem::path in, out;
    Scheme scheme = Scheme::linear;  ///< decompose, denoise (reconstruct uses the stored one)
    int levels = 0;                  ///< decompose: 1 .. max_levels; denoise: as DenoiseOptions::levels
    int zero = 2;                    ///< denoise, method zero
    /// denoise: as DenoiseOptions (levels 0: min(5, max_levels(frames)) per clip for automatic and
    /// threshold; tau in radians).
    DenoiseMethod method = DenoiseMethod::automatic;
    ThresholdMode mode = ThresholdMode::soft;
    ThresholdRule rule = ThresholdRule::sure;
    double tau = 0;
    int shifts = automatic_shifts;
    /// The quaternion datasets written, as `--compression` ("none", "deflate", "deflate:N");
    /// empty: as the input's rotations are stored.
    std::string compression;
    bool overwrite = false;
    bool renormalize = false;
    std::size_t block_frames = 0;    ///< 0: about 64 MiB of rotations per block
    std::vector<std::string> clips;  ///< empty: every clip
    Exec exec;
};
struct ArchiveJobResult {
    std::size_t clips = 0;
    std::size_t off_unit = 0;  ///< quaternions renormalized (with renormalize)
    double mean_change = 0, max_change = 0;  ///< denoise: rotation change in radians
    double noise = 0;  ///< denoise, automatic and threshold: estimated noise per axis, mean over joints (radians)
};
ArchiveJobResult run_archive_job(const ArchiveJob& job);

}  // namespace qlift

// The dataset-scale jobs (import, export, resample, features; progress, cancellation).
#include "engine/api/jobs.hpp"
