#pragma once
// The paper's two lifting schemes, and their names as the archive and the command line spell them.

#include <optional>
#include <string_view>

namespace qlift {

/// The paper's two lifting schemes (section V).
enum class Scheme {
    haar,    ///< predict each odd sample by its even neighbour (V.B)
    linear,  ///< predict each odd sample by the geodesic midpoint of its even neighbours (V.C)
};

constexpr std::string_view scheme_name(Scheme s) noexcept {
    switch (s) {
    case Scheme::haar: return "haar";
    case Scheme::linear: return "linear";
    }
    return "?";
}

constexpr std::optional<Scheme> parse_scheme(std::string_view name) noexcept {
    for (Scheme s : {Scheme::haar, Scheme::linear})
        if (name == scheme_name(s)) return s;
    return std::nullopt;
}

}  // namespace qlift
