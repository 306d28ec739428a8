#pragma once
// The threshold denoiser's estimators at a clip's ends (engine/denoise/denoise.hpp, steps 1 and 6), per lane,
// in double precision: the line anchor the extension point-reflects through, and the James-Stein end
// guard's probe and step. engine/denoise/stream.cpp runs them (it gathers the frames, and denoises
// the probed end again between end_probe and end_guard). Internal to the engine.

#include <cstddef>

#include "base/quat.hpp"

namespace qlift {

/// The rotation an end of a lane is point-reflected through: `frames[i]` is the i-th frame from the
/// end (i < count, count <= 32); false (mirror that end) when no line fits within the noise or
/// sigma is not positive. See denoise_ends.cpp.
bool line_anchor(const Quat<double>* frames, std::size_t count, double sigma, Quat<double>& anchor);

/// The end guard's direction for the denoised end frame y of the input end frame x: e = d / |d|,
/// d = 2 log(y^-1 x), and the probe x turned by delta = sigma / 16 about e. false (no guard: y
/// stays) when d = 0 or sigma is not positive.
struct EndProbe {
    double e[3] = {0, 0, 0};
    double delta = 0, d2 = 0;  // the probe's turn; |d|^2
};
bool end_probe(const Quat<double>& y, const Quat<double>& x, double sigma, EndProbe& probe, Quat<double>& turned);

/// The guarded end frame from y, the end frame y_p denoised again from the probe, and the probe:
/// y exp(f d / 2), f = max(0, 1 - (1 - a) sigma^2 / |d|^2), a = the response of y along e (clamped to
/// [0, 1]). false when f = 0 (y stays).
bool end_guard(const Quat<double>& y, const Quat<double>& yp, const EndProbe& probe, double sigma, Quat<double>& z);

}  // namespace qlift
