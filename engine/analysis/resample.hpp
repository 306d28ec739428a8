#pragma once
// Resampling a clip to another frame rate with the paper's interpolations (section IV).
//
// Input frame i is at time i / rate_in; output frame k at time k / rate_out, for every k whose
// time is not past the last input frame's ((frames - 1) / rate_in, with a 1e-9 relative slack
// for rates such as 1 / 0.0083333). Output frame k lies between input keys i = floor(u) and
// i + 1 at h = u - i, u = k rate_in / rate_out, and is the chosen curve between them:
//   slerp   slerp(q_i, q_i+1, h)
//   squad   squad(q_i, q_i+1, s_i, s_i+1, h), s_i the paper's control points
//   bezier  the paper's Shoemake-Bezier through q_i, s_i, s_i+1, q_i+1 (De Casteljau)
// with s_i = q_i at the two end keys (the natural end: as if the clip continued its last
// relative rotation, log(q^-1 q_prev) = -log(q^-1 q_next)). slerp and squad reproduce a uniform
// rotation (constant angular velocity) exactly; the paper's Bezier moves along the same
// geodesic but with an eased speed between keys (its s_i equal the keys there), so it does not.
// Every curve passes through its keys: an output frame at a key's time (h = 0) is that key.
// rate_out == rate_in returns the input bit for bit.
//
// The result has the same lanes (joints) as the input; it is a rotation of the input's
// quaternions (q and -q are one rotation: the curves take the shortest arc).

#include <cstddef>
#include <stdexcept>
#include <vector>

#include "base/errors.hpp"
#include "base/interp.hpp"
#include "engine/parallel/exec.hpp"
#include "engine/transform/planes.hpp"

namespace qlift {

/// Bad resampling arguments (a rate that is not finite and > 0, no frames): what() says which.
class ResampleError : public InputError {
public:
    using InputError::InputError;
};

struct ResampleOptions {
    Interp method = Interp::squad;
    Exec exec;  ///< exec.threads: 0 = all cores, 1 = serial; the result does not depend on it
};

/// The most frames a resampled clip may have (2^32: more than a year at 120 Hz).
inline constexpr std::size_t max_resampled_frames = std::size_t(1) << 32;

/// Output frames for `frames` input frames: floor((frames - 1) rate_out / rate_in) + 1.
/// Throws ResampleError for frames == 0, a rate that is not finite and > 0, or more than
/// max_resampled_frames output frames.
std::size_t resampled_frames(std::size_t frames, double rate_in, double rate_out);

/// Where output frame k falls: between keys `key` and key + 1 at `h` in [0, 1).
/// (key = frames - 1 and h = 0 for an output frame at the last key.)
struct SamplePoint {
    std::size_t key;
    double h;
};
SamplePoint sample_point(std::size_t k, std::size_t frames, double rate_in, double rate_out) noexcept;

/// The clip q (frames at rate_in) at rate_out. Contract: unit quaternions.
template <class T>
QuatPlanes<T> resample(const QuatPlanes<T>& q, double rate_in, double rate_out, const ResampleOptions& options = {});

/// Rows of `width` values (e.g. translations, [frames, joints * 3]) at rate_out, by linear
/// interpolation at the same sample points; rate_out == rate_in returns them unchanged. A point
/// between two finite values is finite, even where their difference overflows.
template <class T>
std::vector<T> resample_linear(const T* rows, std::size_t frames, std::size_t width, double rate_in, double rate_out);

}  // namespace qlift
