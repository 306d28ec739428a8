#pragma once
// Fault detection and repair before the threshold denoiser (docs/method.md "Faults"): capture
// glitches (a joint turned for a frame or two, runs of held or identity frames) found from the
// finest-scale prediction residual against the lane's robust noise estimate, and each replaced by a
// smooth curve through its good neighbours.
//
// Per lane and frame t (2 <= t < frames - 2): r_t = |linear prediction of x_t from x_{t-2}, x_{t-1},
// x_{t+1}, x_{t+2}| in the tangent space at x_t (the cubic interpolation weights -1/6, 4/6, 4/6, -1/6:
// exact for motion up to cubic in time; under noise of sigma per axis r_t is sigma * sqrt(70/36) times
// a chi(3) variable). t is an outlier when r_t > max(k sigma sqrt(70/36), c M_t), M_t the median of
// r over the frames 3 to 8 away (the local motion the predictor does not follow; a fault's own
// residuals reach 2 frames). A frame equal to the one before (held) or the identity is a suspect. A
// fault is a maximal run of outliers and suspects of at most fault_max_run frames holding an outlier,
// its 4 frames on each side inside the clip; it is replaced by the least-squares cubic (tangent space
// at the frame before it) through those 8 frames.
// Every decision and repair of frame t reads frames t - fault_radius .. t + fault_radius only, so a
// window repairs its frames that far from its edges as the whole signal does (bitwise).

#include <cstddef>
#include <vector>

#include "base/threshold.hpp"  // FaultMode, FaultRepair
#include "engine/transform/planes.hpp"

namespace qlift {

inline constexpr std::size_t fault_max_run = 16;
/// The outlier threshold in noise deviations (a chi(3) tail of about 1e-6 per sample) and in local
/// motion medians.
inline constexpr double fault_k = 5.5, fault_c = 3.0;
/// Frames a frame's decision and repair read on each side: the median's 8, a run's length plus one,
/// its 4 anchors.
inline constexpr std::size_t fault_radius = 16 + fault_max_run + 1 + 4;

/// Finds the faults of `window` (rows: clip frames [begin, begin + window.frames()) of a clip of
/// `frames` frames; sigma per lane) and, if `repair`, writes their repairs into it. Appends to
/// `found` (if not null) the faults whose first frame is in [o0, o1), in lane then frame order.
/// Results are valid for the window's frames at least fault_radius from an edge that is not the
/// clip's.
template <class T>
void find_faults(QuatPlanes<T>& window, std::size_t begin, std::size_t frames, const std::vector<double>& sigma,
                 bool repair, std::size_t o0, std::size_t o1, std::vector<FaultRepair>* found);

}  // namespace qlift
