#pragma once
// The storage choice for quaternion datasets (base/compression.hpp), as io/ uses it.

#include "base/compression.hpp"

namespace qlift::io {

using qlift::Compression;

/// The default for new rotations and wavelet coefficients (import, decompose of an archive whose
/// rotations qlift cannot re-encode): unfiltered.
inline constexpr Compression kDefaultQuatCompression = Compression::none();

}  // namespace qlift::io
