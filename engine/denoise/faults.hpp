#pragma once
// Fault detection and repair before the threshold denoiser (docs/method.md "Faults"): capture
// glitches (a joint turned for a frame or two, runs of held or identity frames) found against the
// lane's robust noise estimate, each replaced by a smooth curve through its good neighbours.
//
// Per lane and frame t: s_t = the eighth difference of the neighbours' rotation vectors in the
// tangent space at x_t, / 70 (a one-frame excursion e gives s_t = e; motion of degree <= 7 gives 0;
// noise of sigma per axis gives 1.621 sigma per axis). t is an outlier when |s_t| is the largest
// within 4 frames and above both fault_k * 1.621 sigma and fault_c times the median of |s| 5 to 12
// frames away. Frames equal to the one before (held) or the identity are suspects. A run of
// outliers and suspects (at most fault_max_run frames, holding an outlier or two suspects) is a
// fault when a frame of it lies off the least-squares cubic through its anchors (the nearest 4
// frames on each side within fault_reach that are none of these; near an edge, 8 in all with at
// least one on each side) by more than fault_a times max(sigma, the anchors' misfit) per axis,
// the curve's own deviation there allowed for; repair writes that cubic. An anchor that is itself
// that far off the curve through the others is replaced by the next frame out (at most
// fault_drops times), and the anchors so dropped are then tested as runs. Two passes
// (fault_passes). Every decision and repair of frame t reads frames t - fault_radius ..
// t + fault_radius only, so a window repairs its frames that far from its edges as the whole
// signal does (bitwise).

#include <cstddef>
#include <vector>

#include "base/threshold.hpp"  // FaultMode, FaultRepair
#include "engine/transform/planes.hpp"

namespace qlift {

/// The longest run of frames repaired as one fault.
inline constexpr std::size_t fault_max_run = 16;
/// The outlier threshold in noise deviations of s_t, in local medians of |s|, and the run test's
/// in noise or anchor misfit deviations per axis (bench/quality's fault cases and clean clips).
inline constexpr double fault_k = 12, fault_c = 5, fault_a = 5;
/// Passes of detection and repair (the second finds the faults the first's hid: a spike beside a
/// larger one, faults among a repair's anchors).
inline constexpr int fault_passes = 2;
/// Anchors lie within fault_reach frames of a run, or within fault_edge_reach where an edge is
/// nearer than fault_reach; at most fault_drops of them are replaced per test.
inline constexpr std::size_t fault_reach = 8, fault_edge_reach = 12, fault_drops = 2;
/// Frames a frame's decision and repair read on each side, per pass: a dropped anchor's own
/// anchors (fault_edge_reach, dropped ones among them decided as below), the run that dropped it
/// (within fault_edge_reach of it, its length plus one, its anchors), and the marks' reach (the
/// median's 12 frames of statistics, each 4 more) beyond each.
inline constexpr std::size_t fault_radius = fault_passes * (2 * fault_edge_reach + fault_max_run + 1 + 2 * 16);

/// Finds the faults of `window` (rows: clip frames [begin, begin + window.frames()) of a clip of
/// `frames` frames; sigma per lane) and, if `repair`, writes their repairs into it. Appends to
/// `found` (if not null) the faults whose first frame is in [o0, o1), in lane then frame order.
/// Results are valid for the window's frames at least fault_radius from an edge that is not the
/// clip's.
template <class T>
void find_faults(QuatPlanes<T>& window, std::size_t begin, std::size_t frames, const std::vector<double>& sigma,
                 bool repair, std::size_t o0, std::size_t o1, std::vector<FaultRepair>* found);

}  // namespace qlift
