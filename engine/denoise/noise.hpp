#pragma once
// Noise of a rotation signal, as seen by the lifting schemes' details.
//
// Model: each sample is the clean rotation turned by exp(n / 2) with n ~ N(0, sigma^2 I_3), isotropic
// Gaussian noise of sigma per axis in the tangent space (rotation vectors, radians).
//
// Derivation. For small angles the schemes are linear in the rotation vectors (a product of
// rotations adds their rotation vectors, a midpoint averages them, a power scales them; the frames
// the relative rotations are expressed in rotate the noise, which stays isotropic):
//   Haar:   d_i = o_i m_i^-1 with m_i = slerp(e_i, o_i, 1/2)   ->  n_d = (n_o - n_e) / 2
//           c_i = m_i                                          ->  n_c = (n_o + n_e) / 2
//   linear: d_i = slerp(e_i, e_i+1, 1/2)^-1 o_i                ->  n_d = n_o - (n_e,i + n_e,i+1) / 2
//           c_i = e_i slerp(d_i-1, d_i, 1/2)^(1/2)             ->  n_c = n_e,i + (n_d,i-1 + n_d,i) / 4
// so the finest detail's rotation vector is Gaussian, isotropic, with sigma * g_1 per axis:
//   Haar g_1 = sqrt(1/4 + 1/4) = 1/sqrt(2) ~ 0.7071;  linear g_1 = sqrt(1 + 1/4 + 1/4) = sqrt(3/2) ~ 1.2247,
// and its angle theta = |n_d| is chi-distributed with 3 degrees of freedom scaled by sigma g_1 (not
// half-normal: three axes). The median of chi(3) is 1.5381722544550522 (the root of
// P(3/2, m^2/2) = 1/2; scipy.stats.chi(3).median()), so
//   sigma = median(theta_1) / (1.5382 g_1).
// The median is robust: the finest details of smooth motion are small, and the few large ones (fast
// turns) move it little. Deeper levels' gains g_j (detail_gain) are the norms of the linearized
// schemes' equivalent filters, computed from impulse responses: Haar g_j = 2^(-j/2) exactly; linear
// g_j ~ 1.2247, 0.8101, 0.5504, ... (a factor tending to 1/sqrt(2) per level).

#include <cstddef>
#include <span>

#include "base/scheme.hpp"

namespace qlift {

/// Median of the chi distribution with 3 degrees of freedom.
inline constexpr double chi3_median = 1.5381722544550522;

/// Per-axis standard deviation of level `level`'s detail rotation vectors (level 1 the finest)
/// under unit isotropic tangent-space noise, in the small-angle limit, away from the ends.
double detail_gain(Scheme scheme, int level);

/// sigma (radians, per axis) from the finest details' angles (radians) of one signal: their median
/// over chi3_median * detail_gain(scheme, 1). `angles` is reordered. 0 for no angles.
double noise_from_finest(Scheme scheme, std::span<double> angles);
/// The same from float angles, not reordered (the threshold denoiser's samples): bitwise the same
/// result, the median found by a radix selection (two passes over every value, two over the
/// middle one's top-11-bit bin; no sort).
double noise_from_finest(Scheme scheme, std::span<const float> angles);

}  // namespace qlift
