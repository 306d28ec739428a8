// Skeleton checks: see io/bvh_checks.hpp.

#include "io/bvh_checks.hpp"

#include "io/euler.hpp"
#include "base/quote.hpp"

#include <unordered_map>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string_view>

namespace qlift::io::detail {

std::optional<std::string> joint_name_problem(const std::string& name) {
    if (name.empty()) return "empty joint name";
    for (const char ch : name) {
        const auto c = static_cast<unsigned char>(ch);
        if (c < 0x20 || c == 0x7F) return "joint name " + in_quotes(name) + " contains a control character";
        if (c == '{' || c == '}') return "joint name " + in_quotes(name) + " contains a brace";
    }
    // The reader refuses names that are not UTF-8 (the archive stores names as UTF-8 strings).
    if (!is_valid_utf8(name)) return "joint name " + in_quotes(name) + " is not valid UTF-8";
    if (name.front() == ' ' || name.back() == ' ')
        return "joint name " + in_quotes(name) + " has a leading or trailing space";
    if (name.find("  ") != std::string::npos) return "joint name " + in_quotes(name) + " has two spaces in a row";
    // The reader ends a name at a keyword (so that a whole joint may sit on one line).
    static constexpr std::array<std::string_view, 6> keywords{"OFFSET", "CHANNELS", "JOINT", "End", "ROOT", "MOTION"};
    std::size_t start = 0;
    while (start <= name.size()) {
        const std::size_t end = std::min(name.find(' ', start), name.size());
        const std::string_view word(name.data() + start, end - start);
        if (std::find(keywords.begin(), keywords.end(), word) != keywords.end())
            return "joint name " + in_quotes(name) + " contains the word " + in_quotes(word) +
                   ", which a BVH reader takes for a keyword";
        start = end + 1;
    }
    return std::nullopt;
}

std::string joint_label(const std::vector<BvhJoint>& joints, std::size_t j) {
    return "joint " + in_quotes(joints[j].name) + " (index " + std::to_string(j) + ")";
}

/// Whether the joints can be written as nested BVH blocks in their own order: every parent
/// before its children and each subtree contiguous (depth-first pre-order, as read).
std::optional<std::string> duplicate_name_problem(const std::vector<BvhJoint>& joints) {
    std::unordered_map<std::string_view, std::size_t> seen;
    for (std::size_t j = 0; j < joints.size(); ++j)
        if (const auto [at, fresh] = seen.emplace(joints[j].name, j); !fresh)
            return joint_label(joints, j) + ": the name is also " + joint_label(joints, at->second) +
                   "'s (the reader needs each joint's name once)";
    return std::nullopt;
}

std::optional<std::string> hierarchy_problem(const std::vector<BvhJoint>& joints) {
    if (joints.empty()) return "no joints (BVH needs at least one ROOT)";
    std::vector<std::size_t> open;  // the ancestors of the joint being placed, root first
    for (std::size_t j = 0; j < joints.size(); ++j) {
        const int p = joints[j].parent;
        if (p == -1) {
            open.clear();
        } else {
            if (p < 0 || static_cast<std::size_t>(p) >= j)
                return joint_label(joints, j) + " has parent " + std::to_string(p) +
                       ": expected -1 (a root) or the index of an earlier joint";
            while (!open.empty() && open.back() != static_cast<std::size_t>(p)) open.pop_back();
            if (open.empty())
                return joint_label(joints, j) + " has parent " + joint_label(joints, static_cast<std::size_t>(p)) +
                       ", whose subtree ended before it: joints must be in depth-first order (each "
                       "subtree contiguous)";
        }
        open.push_back(j);
    }
    return std::nullopt;
}

std::optional<std::string> channels_problem(const std::vector<BvhJoint>& joints) {
    for (std::size_t j = 0; j < joints.size(); ++j) {
        const auto& ch = joints[j].channels;
        for (std::size_t a = 0; a < ch.size(); ++a) {
            if (static_cast<std::size_t>(ch[a]) > static_cast<std::size_t>(BvhChannel::Zrotation))
                return joint_label(joints, j) + " has an invalid channel value " +
                       std::to_string(static_cast<int>(ch[a]));
            for (std::size_t b = 0; b < a; ++b)
                if (ch[a] == ch[b])
                    return joint_label(joints, j) + " has channel " + in_quotes(channel_name(ch[a])) + " twice";
        }
    }
    return std::nullopt;
}

/// Everything format_bvh needs to produce a file that reads back as `m`.
std::optional<std::string> motion_problem(const BvhMotion& m) {
    if (auto p = hierarchy_problem(m.joints)) return p;
    if (auto p = channels_problem(m.joints)) return p;
    auto finite3 = [](const std::array<double, 3>& v) {
        return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]);
    };
    if (auto p = duplicate_name_problem(m.joints)) return p;
    for (std::size_t j = 0; j < m.joints.size(); ++j) {
        const BvhJoint& b = m.joints[j];
        if (auto p = joint_name_problem(b.name)) return joint_label(m.joints, j) + ": " + *p;
        if (!finite3(b.offset)) return joint_label(m.joints, j) + " has a non-finite OFFSET";
        if (b.end_site && !finite3(*b.end_site)) return joint_label(m.joints, j) + " has a non-finite End Site OFFSET";
    }
    const std::size_t channels = m.channel_count();
    if (channels > 0 && m.frames > std::numeric_limits<std::size_t>::max() / channels)
        return "frames x channels overflows";
    if (m.values.size() != m.frames * channels)
        return "values has " + std::to_string(m.values.size()) + " entries, expected frames x channels = " +
               std::to_string(m.frames) + " x " + std::to_string(channels);
    if (channels == 0 && m.frames > 0) return std::to_string(m.frames) + " frames but no joint has channels";
    if (!std::isfinite(m.frame_time) || !(m.frame_time > 0))
        return "frame_time must be finite and > 0, found " + std::to_string(m.frame_time);
    for (std::size_t i = 0; i < m.values.size(); ++i)
        if (!std::isfinite(m.values[i]))
            return "non-finite value in frame " + std::to_string(i / channels + 1) + ", channel " +
                   std::to_string(i % channels + 1);
    return std::nullopt;
}

}  // namespace qlift::io::detail
