#pragma once
// The hierarchy check of the public API's entry points that take joint names and parents
// (engine/api/files.cpp, engine/api/analysis.cpp). Internal to the library.

#include <string>
#include <vector>

namespace qlift {

/// What import refuses, no writer or feature table produces: a joint name as the BVH reader
/// (io/bvh.cpp) takes it (not empty, no control character, valid UTF-8, each joint's its own),
/// and parents that make a hierarchy (each -1, a root, or an earlier joint's index). `at`
/// prefixes the message (e.g. "clip 'c': "). Throws InputError.
void check_skeleton(const std::string& at, const std::vector<std::string>& names, const std::vector<int>& parents);

}  // namespace qlift
