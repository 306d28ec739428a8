#pragma once
// Which architectures this CPU runs (defined in the baseline file, kernels/arch_scalar.cpp).

#include "base/arch.hpp"

namespace qlift {

/// This CPU can run `a` (scalar always).
bool arch_supported(Arch a) noexcept;
/// The widest supported architecture.
Arch best_arch() noexcept;

}  // namespace qlift
