#pragma once
// Multi-resolution editing's coarse gain (docs/method.md "Editing", "The coarse gain"): the coarse
// signal's motion scaled about each joint's mean orientation, c' = m (m⁻¹ c)^G, by base/edit_gain.hpp's
// scale_angle on the rotation m⁻¹ c. Scalar double arithmetic on a few rows (the coarse band is
// frames / 2^levels rows): bitwise the same on every architecture and for any thread count.

#include <cstddef>
#include <utility>
#include <vector>

#include "base/quat.hpp"
#include "engine/transform/planes.hpp"

namespace qlift {

/// Each joint's mean orientation over a clip's frames, the reference of a coarse gain: the chordal
/// mean normalize(Σ s_f q_f), s_f = ±1 putting q_f in the hemisphere of the joint's first frame
/// (q and −q are one rotation), summed in double in frame order. Frames added in order in pieces
/// (a clip's frame blocks) give bitwise the mean of the clip added at once. A joint whose sum is
/// zero (no mean direction: rotations spread evenly over opposite ends) takes its first frame.
template <class T>
class MeanOrientation {
public:
    explicit MeanOrientation(std::size_t lanes) : first_(lanes), sum_(lanes, Quat<double>{0, 0, 0, 0}) {}
    /// Adds rows [r0, r1) of q, the clip's next frames, lanes [0, lanes).
    void add(const QuatPlanes<T>& q, std::size_t r0, std::size_t r1);
    /// The mean per lane (unit); the identity for a lane when nothing was added.
    std::vector<Quat<double>> mean() const;

private:
    std::vector<Quat<double>> first_, sum_;
    bool started_ = false;
};

/// A coarse gain per lane (>= 0 and finite; 1: that lane's coarse samples are left bit for bit)
/// and the orientation each lane's coarse motion is scaled about.
struct CoarseGains {
    std::vector<double> gain;
    std::vector<Quat<double>> reference;
};

/// Scales every coarse sample c of lane l (the rows of coarse_band(q.frames(), levels)) to
/// m (m⁻¹ c)^g, m = c.reference[l], g = c.gain[l]: the rotation from m to c keeps its axis, its
/// angle is scaled (clamped at 180 degrees, as the detail gains are) and its hemisphere kept (the
/// sign of c against m, on which the reconstruction's sign depends). g = 0 gives m exactly. Returns the
/// samples clamped, of the band indices in [counted.first, counted.second). Contract: q holds a
/// decomposition with `levels` levels; c.gain and c.reference have q.lanes() entries.
template <class T>
std::size_t scale_coarse(QuatPlanes<T>& q, int levels, const CoarseGains& c,
                         std::pair<std::size_t, std::size_t> counted = {0, std::size_t(-1)});

}  // namespace qlift
