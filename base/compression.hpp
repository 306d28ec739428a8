#pragma once
// How the quaternion datasets a job writes (rotations, wavelet coefficients) are stored: the
// layouts every HDF5 reader opens without a plugin (docs/archive-format.md). Shuffle + deflate
// packs float rotations and wavelet coefficients to only about three quarters of their size, at a
// cost several times the transform's, so they are stored unfiltered by default; translations and
// the small datasets are always shuffled and deflated at level 1, whatever is chosen here.

#include <optional>
#include <string>
#include <string_view>

namespace qlift {

/// A storage choice for quaternion datasets: unfiltered, or shuffle + deflate at a level 1..9.
struct Compression {
    int deflate_level = -1;  ///< -1: no filter (chunked, raw); 1..9: shuffle + deflate at that level

    static constexpr Compression none() noexcept { return Compression{-1}; }
    /// Shuffle + deflate at `level` (1..9).
    static constexpr Compression deflate(int level = 1) noexcept { return Compression{level}; }

    /// "none" | "deflate" (level 1) | "deflate:N" with N in 1..9; nullopt for anything else.
    static std::optional<Compression> parse(std::string_view s) noexcept {
        if (s == "none") return none();
        if (s == "deflate") return deflate(1);
        constexpr std::string_view prefix = "deflate:";
        if (s.size() == prefix.size() + 1 && s.substr(0, prefix.size()) == prefix && s.back() >= '1' && s.back() <= '9')
            return deflate(s.back() - '0');
        return std::nullopt;
    }
    /// "none" | "deflate:N": what parse() reads back.
    std::string name() const { return deflate_level < 0 ? std::string("none") : "deflate:" + std::to_string(deflate_level); }

    bool operator==(const Compression&) const = default;
};

/// What parse() accepts, for messages.
inline constexpr const char* compression_choices = "none, deflate or deflate:N (N = 1..9)";

}  // namespace qlift
