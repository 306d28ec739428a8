#include "engine/scheme.hpp"

namespace qlift {

std::string_view scheme_name(Scheme s) noexcept {
    switch (s) {
    case Scheme::haar: return "haar";
    case Scheme::linear: return "linear";
    }
    return "?";
}

std::optional<Scheme> parse_scheme(std::string_view name) noexcept {
    if (name == "haar") return Scheme::haar;
    if (name == "linear") return Scheme::linear;
    return std::nullopt;
}

}  // namespace qlift
