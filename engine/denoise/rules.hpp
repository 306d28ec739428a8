#pragma once
// The threshold rules (engine/denoise/denoise.hpp, step 4) on one lane's detail angles of one level, as
// engine/denoise/stream.cpp gathers them (float, radians). Internal to the engine.

#include <cstddef>

#include "base/threshold.hpp"

namespace qlift {

double rule_threshold_samples(ThresholdRule rule, const float* angles, std::size_t n, double sigma_j);

}  // namespace qlift
