#pragma once
#include <optional>
#include <string_view>

namespace qlift {

/// The paper's two lifting schemes (section V).
enum class Scheme {
    haar,    ///< predict each odd sample by its even neighbour (V.B)
    linear,  ///< predict each odd sample by the geodesic midpoint of its even neighbours (V.C)
};

std::string_view scheme_name(Scheme s) noexcept;
std::optional<Scheme> parse_scheme(std::string_view name) noexcept;

}  // namespace qlift
