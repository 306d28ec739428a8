#pragma once
// The unit-norm check of the public API's entry points (engine/api/transforms.cpp), for the
// other files of engine/api/. Internal to the library.

#include <cstddef>
#include <string>

#include "engine/api/qlift.hpp"

namespace qlift {

/// check_unit() from frame `from` on (the frames before it are known to pass).
template <class T>
std::size_t check_unit_from(QuatView<const T> q, bool renormalize, const std::string& what, std::size_t from);
/// check_unit() with a parallel first scan on exec's threads.
template <class T>
std::size_t check_unit_exec(QuatView<const T> q, bool renormalize, const std::string& what, const Exec& exec);

}  // namespace qlift
