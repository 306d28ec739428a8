#pragma once
// Private to io/: what makes a skeleton writable as BVH, shared by the text writer
// (io/bvh_write.cpp, format_bvh) and the archive schema (io/bvh_clip.cpp, motion_from_clip).
// Each check returns what is wrong, std::nullopt when nothing is.

#include "io/bvh.hpp"

#include <optional>
#include <string>
#include <vector>

namespace qlift::io::detail {

/// A name the reader gives back unchanged: non-empty, no control character, brace,
/// leading/trailing/double space or keyword word.
std::optional<std::string> joint_name_problem(const std::string& name);
/// A name used by two joints (the reader refuses that).
std::optional<std::string> duplicate_name_problem(const std::vector<BvhJoint>& joints);
/// "joint 'name' (index j)".
std::string joint_label(const std::vector<BvhJoint>& joints, std::size_t j);
/// Whether the joints can be written as nested BVH blocks in their own order: every parent
/// before its children and each subtree contiguous (depth-first pre-order, as read).
std::optional<std::string> hierarchy_problem(const std::vector<BvhJoint>& joints);
/// A channel value out of range or repeated within a joint.
std::optional<std::string> channels_problem(const std::vector<BvhJoint>& joints);
/// Everything format_bvh needs to produce a file that reads back as `m`.
std::optional<std::string> motion_problem(const BvhMotion& m);

}  // namespace qlift::io::detail
