#pragma once
// Threshold denoising of position channels (a root's trajectory) beside the rotations: the lifting
// scheme on R^3, one axis at a time (docs/method.md "Positions"):
//   Haar:   d = o - e,                c = e + d / 2            (the pair's mean);
//   linear: d_i = o_i - (e_i + e_(i+1)) / 2 (the lerp midpoint), c_i = e_i + (d_(i-1) + d_i) / 4
//           (mean-preserving), with the quaternion scheme's boundary rules (a missing e_(i+1) is
//           e_i, a missing d_(-1) is d_0, an odd length's last even uses d_(i-1) twice).
// The noise per axis is the median absolute deviation of the finest details over 0.6745, divided
// by the finest level's noise gain; level j's details carry sigma times level j's gain (the root
// of the sum of squares of its analysis filter, measured on impulses). Thresholds per axis and
// level by the rotation denoiser's rules on |d| (1-D SURE, universal, BayesShrink; a fixed tau has
// no meaning in length units: SURE then), hard or soft, averaged over 8 shifts of the signal (cycle
// spinning: the signal without its first k frames); then each end frame is pulled toward the
// input by the rotation denoiser's positive-part James-Stein guard (engine/denoise/ends.hpp),
// over the joint's position axes. Internal to the engine.

#include <cstddef>
#include <cstdint>

#include "base/scheme.hpp"
#include "base/threshold.hpp"

namespace qlift {

/// Forward and inverse lifting of one scalar signal of n samples (stride between samples), to
/// `levels` levels, in place in the interleaved in-place layout of engine/transform/transform.hpp
/// (detail_j in detail_band's rows). The inverse undoes the forward to rounding.
void lift_forward_r1(double* x, std::size_t n, std::size_t stride, Scheme scheme, int levels);
void lift_inverse_r1(double* x, std::size_t n, std::size_t stride, Scheme scheme, int levels);

/// The standard deviation of level j's details per unit of white noise in the samples.
double position_detail_gain(Scheme scheme, int level);

/// Denoises one joint's positions in place: xyz[f * stride + a] is frame f's axis a (a < 3), of n
/// frames; only the axes set in `axes` (bit a) are changed. noise[a] receives each axis's estimated
/// sigma (0 for the others). Contract: 1 <= levels <= max_levels(n).
void denoise_positions(double* xyz, std::size_t n, std::size_t stride, std::uint8_t axes, Scheme scheme, int levels,
                       ThresholdMode mode, ThresholdRule rule, double noise[3]);

}  // namespace qlift
