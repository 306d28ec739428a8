#pragma once
// Fixed-length multi-resolution features of a clip, for motion recognition.
//
// The clip is first resampled to a common rate (FeatureOptions::rate, default 30 Hz) so that a
// level means one frequency band in Hz whatever the capture's rate: detail_j holds the motion
// between rate / 2^(j+1) and rate / 2^j Hz (at 30 Hz: level 1 7.5-15 Hz, 2 3.75-7.5 Hz, 3
// 1.9-3.75 Hz, 4 0.9-1.9 Hz). Then it is decomposed (scheme, `levels`), and for every joint:
//
//   <joint>/<j>/<stat>      j = 1 (finest) .. levels, of the detail rotation angles
//                            theta_i = 2 atan2(|vec d_i|, |w d_i|) in radians:
//     log_energy             log(mean theta^2 + 1e-10)
//     mean, std, p90         mean, standard deviation (population), 90th percentile
//                            (nearest rank: the ceil(0.9 n)-th smallest)
//   <joint>/coarse/<stat>   of the coarse signal c_0 .. c_(m-1) (one sample per 2^levels frames):
//     mean_x, mean_y, mean_z the mean rotation mu (the normalized sum of the c_i, each taken in
//                            the hemisphere of c_0) as a rotation vector 2 log(mu), radians
//     spread                 RMS angle between c_i and mu, radians
//     range                  largest angle between c_i and mu, radians
//     spread_x, _y, _z       RMS of each component of the rotation vector 2 log(mu^-1 c_i)
//     speed_mean, speed_p90  angular speed between consecutive coarse samples, rad/s:
//                            angle(c_i, c_(i+1)) * rate / 2^levels (0 for a single sample)
//
// Every statistic is a mean over samples, never a sum: clips (and windows) of any length give
// comparable values. A clip too short for `levels` (a level needs 2 samples) is decomposed
// into as many levels as it allows; the levels it lacks report what identity details would
// (log_energy = log(1e-10), mean = std = p90 = 0) and the coarse statistics are those of the
// deepest level it has (their speed scaled by that level's sample spacing).

#include <cstddef>
#include <string>
#include <vector>

#include "base/interp.hpp"
#include "base/joint_frame.hpp"
#include "base/scheme.hpp"
#include "engine/parallel/exec.hpp"
#include "engine/transform/planes.hpp"

namespace qlift {

struct FeatureOptions {
    Scheme scheme = Scheme::haar;   ///< recognized best (docs/benchmarks.md "Recognition")
    int levels = 3;                 ///< 1 .. 16
    double rate = 30;               ///< Hz: clips are resampled to it first
    Interp method = Interp::squad;  ///< the resampling curve
    JointFrame frame = JointFrame::both;
    Exec exec;                      ///< exec.threads: 0 = all cores, 1 = serial; the result does not depend on it
};

/// The statistics of each detail level and of the coarse signal, in column order.
const std::vector<std::string>& detail_statistics();
const std::vector<std::string>& coarse_statistics();

/// The columns a features table keeps of feature_columns(...)'s full set, as indices: all of
/// them, or the default set (every coarse statistic of every lane, and the detail log_energy of
/// each level of the local, parent-relative lanes).
std::vector<std::size_t> kept_feature_columns(const std::vector<std::string>& columns, bool all_statistics);

/// Columns per joint: levels * detail_statistics().size() + coarse_statistics().size().
std::size_t columns_per_joint(int levels);
/// "<joint>/<level>/<stat>" for every joint, levels 1 .. levels then "coarse", in output order.
std::vector<std::string> feature_columns(const std::vector<std::string>& joints, int levels);

/// The lanes features are computed over: the joints (frame local), the non-root joints relative to
/// the root (frame root, named "<joint>@root"), or both (local lanes first). `parents[j]` is -1 for
/// a root, else < j. Throws std::invalid_argument for parents that do not fit.
template <class T>
QuatPlanes<T> feature_lanes(const QuatPlanes<T>& q, const std::vector<int>& parents, JointFrame frame);
std::vector<std::string> feature_lane_names(const std::vector<std::string>& joints, const std::vector<int>& parents,
                                            JointFrame frame);

/// The features of rows [first, first + count) of q, a clip already at options.rate, into
/// out[0 .. q.lanes() * columns_per_joint(levels)). Contract: count >= 1, unit quaternions.
template <class T>
void window_features(const QuatPlanes<T>& q, std::size_t first, std::size_t count, const FeatureOptions& options,
                     float* out);

}  // namespace qlift
