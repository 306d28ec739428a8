#pragma once
// The paper's interpolations used for resampling (section IV), and their names on the command line.

#include <optional>
#include <string_view>

namespace qlift {

enum class Interp {
    slerp,   ///< geodesic between neighbouring frames
    squad,   ///< slerp of slerps with the paper's control points s_i (C1 at the keys)
    bezier,  ///< Shoemake-Bezier by De Casteljau through q_i, s_i, s_i+1, q_i+1 (the paper's s_i)
};

constexpr std::string_view interp_name(Interp m) noexcept {
    switch (m) {
    case Interp::slerp: return "slerp";
    case Interp::squad: return "squad";
    case Interp::bezier: return "bezier";
    }
    return "?";
}

constexpr std::optional<Interp> parse_interp(std::string_view name) noexcept {
    for (Interp m : {Interp::slerp, Interp::squad, Interp::bezier})
        if (name == interp_name(m)) return m;
    return std::nullopt;
}

}  // namespace qlift
