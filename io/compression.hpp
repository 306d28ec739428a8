#pragma once
// How qlift stores the quaternion datasets it writes (rotations, wavelet coefficients): the
// layouts every HDF5 reader opens without a plugin. Chosen from measurements
// (scripts/storage-table, docs/archive-format.md "Storage and compression"): shuffle + deflate packs float rotations and wavelet
// coefficients to only 72-84% of their size, at a cost several times the transform's, so they
// are stored unfiltered by default; translations (5-7% with deflate) and the small datasets keep
// shuffle + deflate level 1 whatever is chosen here.

#include <optional>
#include <string>
#include <string_view>

namespace qlift::io {

struct Compression {
    int deflate_level = -1;  ///< -1: no filter (chunked, raw); 1..9: shuffle + deflate at that level
    bool operator==(const Compression&) const = default;
};

/// The default for new rotations and wavelet coefficients (qlift import, decompose of an
/// archive whose rotations qlift cannot re-encode).
inline constexpr Compression kDefaultQuatCompression{-1};

/// "none" | "deflate" (level 1) | "deflate:N" with N in 1..9; nullopt for anything else.
std::optional<Compression> parse_compression(std::string_view s) noexcept;
/// "none" | "deflate:N"
std::string compression_name(Compression c);

}  // namespace qlift::io
