#pragma once
// qlift's public C++ API, arrays and transforms: decompose, reconstruct and denoise
// [frames, joints, 4] quaternion arrays; slerp, squad and Bezier over arrays; resampling and
// recognition features of one clip. No SIMD, threading or HDF5 type appears here, and nothing here
// has a process-wide side effect (no signal handler, no environment variable).
//
// Arrays: interleaved [frames, joints, 4] quaternions (w, x, y, z) of float or double, given as
// a QuatView (pointer, shape, strides in ELEMENTS, base/arrays.hpp); results are owned,
// C-contiguous QuatArrays or a Decomposition. Computation runs in the array's precision.
//
// Errors (base/errors.hpp): InputError for bad data or arguments (OptionError for an option's
// value), OutOfMemory; what() is one line. Every function is safe to call from several threads at
// once on different data.
//
// Minimal use:
//   qlift::QuatArray<double> clean = qlift::denoise(qlift::QuatView<const double>::contiguous(p, frames, joints),
//                                                   {.scheme = qlift::Scheme::linear, .levels = 4,
//                                                    .method = qlift::DenoiseMethod::zero, .zero = 2});

#include <cstddef>
#include <string>
#include <type_traits>
#include <vector>

#include "base/arch.hpp"
#include "base/arrays.hpp"
#include "base/errors.hpp"
#include "base/interp.hpp"
#include "base/joint_frame.hpp"
#include "base/levels.hpp"
#include "base/scheme.hpp"
#include "base/threshold.hpp"
#include "base/unit_norm.hpp"
#include "engine/parallel/exec.hpp"

namespace qlift {

inline constexpr const char* version = "0.1.0";

// unit_tolerance: the largest accepted | |q| - 1 | of an input quaternion (base/unit_norm.hpp).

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
    /// Capture faults (spikes, held or identity runs) found before the thresholds, from the noise
    /// estimate (docs/method.md "Faults"): detect reports them, repair also replaces them by their
    /// neighbours' curve. Unset: repair for automatic, off for threshold; zero: off only.
    std::optional<FaultMode> faults;
    Exec exec;

    /// The checks that need no clip, the same for every front end (the CLI, Python, the
    /// archive job): a known method, mode and rule; levels 0 .. 64 (0: the default, not with
    /// method zero); for rule fixed, tau finite and >= 0; with levels given, 0 <= zero <= levels
    /// (method zero) and 1 <= shifts <= 2^levels (method threshold). OptionError naming the
    /// option. With levels 0 the checks against a clip's levels follow once they are known
    /// (denoise(), run_archive_job per clip).
    void validate() const;
};

/// What a denoising did (denoise()'s optional `report`).
struct DenoiseReport {
    Scheme scheme = Scheme::linear;
    int levels = 0;                  ///< the levels used (the default picked when options.levels is 0)
    /// automatic, threshold: the estimated noise per joint, radians per axis (capped by the first
    /// quartile of the joints' estimates, as the thresholds use it); zero: empty.
    std::vector<double> noise;
    double mean_noise = 0;           ///< mean of `noise`: what `qlift denoise` prints as "estimated noise"
    /// faults detect or repair: the faults found, by joint then first frame (FaultRepair: joint,
    /// frames first..last inclusive, the largest repair angle in radians).
    std::vector<FaultRepair> faults;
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
/// The shape checks reconstruct() runs before anything else (a non-empty signal, levels it
/// allows, one detail array per level, every band's rows and joints): InputError. For a caller
/// that allocates the output itself, so that a wrong `frames` is refused before it is allocated.
template <class T>
void check_decomposition(const DecompositionView<T>& d);


/// Decompose, change the details (DenoiseOptions::method), reconstruct: bitwise what `qlift
/// denoise` writes for the same rotations, options and architecture.
/// `report`, if given, receives the levels used and the estimated noise.
template <class T>
QuatArray<T> denoise(QuatView<const T> q, const DenoiseOptions& o = {}, DenoiseReport* report = nullptr);
/// The same into `out` (q's shape, any strides; `out` may be q's own memory: an InputError then
/// leaves q as it was; otherwise out's contents are unspecified after one).
template <class T>
void denoise(QuatView<const T> q, QuatView<T> out, const DenoiseOptions& o = {}, DenoiseReport* report = nullptr);

/// Multi-resolution editing (`qlift edit`; docs/method.md "Editing"): decompose, scale the
/// rotation angle of every detail of level j about its own axis by gains[j - 1] (G > 1 enhances,
/// 0 <= G < 1 calms, 0 resets the level as DenoiseMethod::zero does; an angle scaled past 180
/// degrees is clamped there and counted), reconstruct. The clip's ends are the scheme's own
/// boundary rules, as for DenoiseMethod::zero. coarse_gain scales the coarse signal's motion (the
/// rotation from each joint's mean orientation over the clip to each coarse sample, about its own
/// axis; docs/method.md "The coarse gain"): 0 holds the coarse signal at the mean pose, leaving
/// the detail levels' motion about it.
struct EditOptions {
    Scheme scheme = Scheme::linear;
    int levels = 0;                   ///< 1 .. max_levels(frames); 0: gains.size() (the last level given)
    std::vector<double> gains;        ///< level j's gain at gains[j - 1]: finite, >= 0 (1: unchanged)
    double coarse_gain = 1;           ///< the coarse signal's gain at `levels`: finite, >= 0 (1: unchanged)
    std::vector<std::size_t> joints;  ///< the joints the gains apply to; empty: every joint
    bool renormalize = false;         ///< accept rotations off unit norm beyond unit_tolerance
    Exec exec;
    /// The checks that need no clip: levels 0 .. 64, some level to edit (levels or gains given),
    /// every gain and coarse_gain finite and >= 0, none beyond levels when levels is given.
    /// OptionError naming the option (gains, coarse_gain, levels).
    void validate() const;
};
/// What an edit did (edit()'s optional `report`).
struct EditReport {
    Scheme scheme = Scheme::linear;
    int levels = 0;           ///< the levels used
    std::size_t clamped = 0;  ///< details (and coarse samples) whose scaled angle was clamped at 180 degrees
};
/// Bitwise what `qlift edit` writes for the same rotations, options and architecture. A joint
/// whose gains are all 1 (every joint, with every gain 1) is q's own values bit for bit: the
/// transform's round trip is exact as a rotation, to a few ulp, not to the bit.
template <class T>
QuatArray<T> edit(QuatView<const T> q, const EditOptions& o, EditReport* report = nullptr);

// The same for a mutable view (the templates above deduce T only from a const one).
template <class T>
    requires(!std::is_const_v<T>)
QuatArray<T> edit(QuatView<T> q, const EditOptions& o, EditReport* report = nullptr) {
    return edit(QuatView<const T>(q), o, report);
}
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


}  // namespace qlift
