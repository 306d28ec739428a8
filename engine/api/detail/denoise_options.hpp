#pragma once
// DenoiseOptions onto the engine (engine/denoise/denoise.hpp), for the files of engine/api/ that
// denoise (arrays and archives). Internal to the library.

#include "engine/api/qlift.hpp"
#include "engine/denoise/denoise.hpp"

namespace qlift {

/// The engine's thresholds for method automatic or threshold: the one mapping (automatic is
/// default_threshold_options(), as automatic_denoise_options() reports it).
ThresholdOptions threshold_options_of(const DenoiseOptions& o);

}  // namespace qlift
