#pragma once
// Threshold denoising of rotation signals: decompose, shrink each detail's rotation
// angle by a threshold chosen per joint (lane) and per level from the data, reconstruct, and
// average over several shifts of the signal (cycle spinning) with a rotation mean.
//
// Pipeline for a signal of n frames and L levels (with ThresholdOptions::faults repair, the input of
// steps 1-6 is first repaired of capture faults from step 3's noise estimate: faults.hpp):
//  1. Boundary: the signal is extended by P = min(n - 1, 2^(L+1)) frames at each end (P + shifts - 1
//     after the end), so that the scheme's own boundary rules meet no jump: where the frames nearest
//     an end lie on a straight line within the noise (a least-squares line through the nearest 32,
//     16 or 8 frames whose residual variance is at most 1.5 sigma^2), the extension is the point
//     reflection x_-i = c x_i^-1 c through the line's value c at the end (continuing the motion's
//     trend, and replacing the noisy end frame by a local linear estimate); elsewhere (a curved or
//     still end) it is the mirror x_-i = x_i.
//  2. For each shift s = 0 .. shifts-1: the extended signal without its first s frames is decomposed
//     (engine/transform/transform.hpp), each level's details thresholded (kernels/threshold.hpp), reconstructed.
//  3. Noise: sigma per lane from the input's finest details (frame pairs from frame 0, the scheme's
//     own kernels; engine/denoise/noise.hpp), capped by the first quartile of the lanes' estimates (a
//     capture's joints share their noise; a fast joint's finest details also hold motion). Level j's
//     details then carry sigma_j = sigma * detail_gain(scheme, j) per axis.
//  4. Thresholds (shift 0's details, used for every shift): tau_j per lane by the rule, from the
//     detail angles theta = 2 atan2(|v|, |w|) (by a series in |v|) of the original frames' range:
//       fixed:     tau_j = tau (options.tau) at every level;
//       universal: tau_j = sigma_j sqrt(2 ln n_j) (VisuShrink);
//       sure:      tau_j minimizing Stein's unbiased risk estimate of the 3-D soft threshold
//                  (block soft threshold: for |x| = r in units of sigma_j, r <= t: r^2 - 3,
//                  r > t: t^2 + 3 - 4 t / r), over t = 0, 1/16, ..., 8 (a histogram: O(n));
//       bayes:     tau_j = sigma_j^2 / sigma_x, sigma_x^2 = max(mean(theta^2) / 3 - sigma_j^2, 0)
//                  per axis (BayesShrink; no signal: every detail goes).
//  5. The shifts' results are sign-aligned to the input frame, summed in shift order, normalized:
//     a rotation mean, bitwise the same for any thread count (lanes go in independent blocks of
//     64 floats / 32 doubles, one group of blocks per thread). At the ends (end_shifts > shifts,
//     every rule but fixed) shifts shifts .. end_shifts-1 join the sum with weight 1 - d / R at d
//     frames from the first or last frame, R = min(pad, n / 2) (0 from R on: those frames are the
//     shifts-shift mean bit for bit).
//  6. Ends (every rule but fixed): the first and last frame y of each lane is moved toward the input
//     frame x by the positive-part James-Stein factor toward the end's leave-one-out estimate z
//     (y = a x + (1 - a) z, a the end frame's own weight, measured by denoising the end again with x
//     turned slightly): y -> y exp(f d / 2), d = 2 log(y^-1 x), f = max(0, 1 - (1 - a) sigma^2 / |d|^2),
//     no worse than x in expected squared error for any motion at the end (engine/denoise/stream.cpp,
//     guard_end).
// Long signals: ThresholdStream runs the same steps over frame blocks (noise; rule samples; the
// shifts over windows of each block), bitwise what one piece gives (threshold_denoise is one block).

#include <cstddef>
#include <memory>
#include <stdexcept>
#include <string>
#include <string_view>
#include <optional>
#include <vector>

#include "base/errors.hpp"
#include "base/scheme.hpp"
#include "base/threshold.hpp"  // ThresholdMode, ThresholdRule and their names
#include "engine/denoise/faults.hpp"
#include "engine/transform/frame_blocks.hpp"
#include "engine/parallel/exec.hpp"
#include "engine/transform/planes.hpp"

namespace qlift {

struct ThresholdOptions {
    ThresholdMode mode = ThresholdMode::soft;
    ThresholdRule rule = ThresholdRule::sure;
    double tau = 0;   ///< radians, rule fixed; >= pi (or infinity) resets every detail
    int shifts = 1;   ///< cycle spinning: 1 .. 2^levels shifts s = 0 .. shifts-1
    /// The ends (all rules but fixed): this many shifts (at most 2^levels and the frames; none if
    /// <= shifts) at the first and last frame, the ones beyond `shifts` weighted down linearly to 0
    /// over 2^(levels+1) frames from each end (step 5).
    int end_shifts = 0;
    /// Capture faults found (and with repair, replaced) before the thresholds (engine/denoise/faults.hpp),
    /// from the noise estimate of pass 1.
    FaultMode faults = FaultMode::off;
};

/// The method `qlift denoise` runs with neither --zero nor --threshold (chosen by bench/quality;
/// docs/method.md "Denoising"), and its levels for a clip of `frames` frames.
ThresholdOptions default_threshold_options() noexcept;
Scheme default_denoise_scheme() noexcept;
int default_denoise_levels(std::size_t frames) noexcept;

/// The checks of a denoising's options that need the levels a clip gets (base/errors.hpp's
/// OptionError, `where` naming the file and clip or empty): 1 <= shifts <= 2^levels ("shifts 9
/// must be between 1 and 2^levels = 8"), 0 <= zero <= levels ("zero 3 must be between 0 and
/// levels 2"). Every front end's check is this one.
void check_shifts(int shifts, int levels, const std::string& where = {});
void check_zero(int zero, int levels, const std::string& where = {});

struct ThresholdReport {
    std::vector<double> noise;  ///< per lane: estimated sigma per axis, radians
    std::vector<FaultRepair> faults;  ///< ThresholdOptions::faults detect or repair: the faults found
};

/// Throws TransformError for bad levels (1 .. max_levels(frames)), shifts (1 .. 2^levels) or tau (< 0, NaN).
/// Contract: unit quaternions (renormalize() first).
template <class T>
ThresholdReport threshold_denoise(QuatPlanes<T>& q, Scheme scheme, int levels, const ThresholdOptions& options,
                                const Exec& exec = {});

/// A threshold denoise of a long signal in frame blocks, bitwise what threshold_denoise() gives
/// in one piece, with memory following the block length (plus a fixed amount per lane: the noise
/// and rule samples, and the first and last frames). Three passes over the blocks of blocks():
///   1. add_noise(window, b) for every block (any order), then finish_noise();
///   2. add_details(window, b) for every block (any order), then finish_details();
///   3. denoise(window, b) for each block (any order, from any thread: const): frames [b.first, b.last).
/// `window` holds input frames [b.begin, b.end) (unit quaternions, renormalize() first).
/// threshold_denoise() is the same passes over one block, its pass 2 fused into pass 3.
template <class T>
class ThresholdStream {
public:
    ThresholdStream(std::size_t frames, std::size_t lanes, Scheme scheme, int levels, const ThresholdOptions& options,
                    const Exec& exec = {});
    ~ThresholdStream();
    ThresholdStream(ThresholdStream&&) noexcept;
    ThresholdStream& operator=(ThresholdStream&&) noexcept;

    /// Input frames a block's window needs beyond the block on each side (a multiple of 2^levels).
    std::size_t context() const noexcept;
    /// frame_blocks_with_context(frames, levels, block_frames, align, context()).
    std::vector<FrameBlock> blocks(std::size_t block_frames, std::size_t align = 1) const;

    void add_noise(const QuatPlanes<T>& window, const FrameBlock& b);
    void finish_noise();
    void add_details(const QuatPlanes<T>& window, const FrameBlock& b);
    void finish_details();
    QuatPlanes<T> denoise(const QuatPlanes<T>& window, const FrameBlock& b) const;
    /// One piece: passes 2 and 3 fused, q (every frame, after pass 1) denoised in place.
    void denoise_whole(QuatPlanes<T>& q);
    /// After pass 1, faults on: the faults whose first frame is in [b.first, b.last) (window as for
    /// denoise; each fault of the clip is in exactly one block's), and denoise_whole's.
    std::vector<FaultRepair> faults(const QuatPlanes<T>& window, const FrameBlock& b) const;
    const std::vector<FaultRepair>& faults() const noexcept;

    /// Per lane: the estimated sigma per axis (radians), after finish_noise().
    const std::vector<double>& noise() const noexcept;

    struct State;

private:
    std::unique_ptr<State> s_;
};

/// Rotation mean of `count` unit quaternions per lane, given as `count` QuatPlanes of one shape:
/// each sign-aligned to `reference` (same shape), summed in order, normalized. Identical inputs give
/// the input (to rounding); flipping any input's sign changes nothing.
template <class T>
QuatPlanes<T> rotation_mean(const std::vector<const QuatPlanes<T>*>& inputs, const QuatPlanes<T>& reference);

/// Level thresholds of one lane from its detail angles (radians, any order; reordered) by a rule;
/// sigma_j is the level's noise per axis. Exposed for tests.
double rule_threshold(ThresholdRule rule, std::vector<double>& angles, double sigma_j);

}  // namespace qlift
