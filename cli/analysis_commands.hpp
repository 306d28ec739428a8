#pragma once
// The validators qlift resample and qlift features share (cli/resample.cpp, cli/features.cpp).


#include <CLI/CLI.hpp>

namespace qlift::cli {

/// A frame rate in Hz: a finite number > 0 (at most 1e6); refused with what was given.
CLI::Validator positive_hz();
/// A duration in seconds: a finite number > 0.
CLI::Validator positive_seconds();

}  // namespace qlift::cli
