#include "io/compression.hpp"

namespace qlift::io {

std::optional<Compression> parse_compression(std::string_view s) noexcept {
    if (s == "none") return Compression{-1};
    if (s == "deflate") return Compression{1};
    constexpr std::string_view prefix = "deflate:";
    if (s.size() == prefix.size() + 1 && s.substr(0, prefix.size()) == prefix && s.back() >= '1' && s.back() <= '9')
        return Compression{s.back() - '0'};
    return std::nullopt;
}

std::string compression_name(Compression c) {
    return c.deflate_level < 0 ? std::string("none") : "deflate:" + std::to_string(c.deflate_level);
}

}  // namespace qlift::io
