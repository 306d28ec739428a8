#pragma once
// BVH (Biovision Hierarchy) reading. Conventions: a joint's CHANNELS list gives intrinsic
// rotations in the order listed, in degrees: `Zrotation Xrotation Yrotation` is
// R = Rz(z) * Rx(x) * Ry(y), rotating the joint's frame relative to its parent.

#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "base/errors.hpp"

namespace qlift::io {

enum class BvhChannel : std::uint8_t { Xposition, Yposition, Zposition, Xrotation, Yrotation, Zrotation };

/// The channel's name as BVH spells it ("Xposition", ..., "Zrotation").
std::string_view channel_name(BvhChannel c) noexcept;
/// Parses a channel name; std::nullopt for anything else.
std::optional<BvhChannel> parse_channel_name(std::string_view s) noexcept;
/// The position components a joint's channels give: bit 0 Xposition, bit 1 Yposition, bit 2
/// Zposition (the clip codec's Skeleton::position_axes: those replace the offset's components).
std::uint8_t position_axes(const std::vector<BvhChannel>& channels) noexcept;

struct BvhJoint {
    std::string name;
    int parent = -1;                                 ///< index into BvhMotion::joints, -1 for a root
    std::array<double, 3> offset{};
    std::vector<BvhChannel> channels;                ///< in file order
    std::optional<std::array<double, 3>> end_site;   ///< offset of the joint's End Site, if any
};

/// A parsed BVH file. Joints are the ROOT/JOINT entries in file order (End Sites left out).
struct BvhMotion {
    std::vector<BvhJoint> joints;
    std::size_t frames = 0;
    double frame_time = 0;        ///< seconds per frame, as written after "Frame Time:"
    std::vector<double> values;   ///< frames x channel_count(), in file order

    std::size_t channel_count() const noexcept;
};

/// A hierarchy deeper than this many joints (ROOT, JOINT, JOINT, ...) is refused.
inline constexpr std::size_t max_bvh_depth = 1000;
/// A file larger than this is refused unless the caller allows more (qlift import --max-bvh-mib).
inline constexpr std::uint64_t default_max_bvh_bytes = std::uint64_t(1) << 30;

/// A malformed file: what() is "<file>:<line>: <what was expected, what was found>", or
/// "<file>: <what>" with line 0 (the file as a whole: cannot be read, too large, no frames).
/// The file name is escaped (base/quote.hpp); echoed tokens are quoted, escaped and cut.
class BvhError : public FileError {
public:
    BvhError(const std::string& file, std::size_t line, const std::string& message);
    const std::string& file() const noexcept { return file_; }
    std::size_t line() const noexcept { return line_; }
private:
    std::string file_;
    std::size_t line_;
};

/// Reads and parses a file. Throws BvhError with line 0 if the file cannot be read, is not a
/// regular file (a FIFO or /dev/zero would never end), or is larger than max_bytes.
BvhMotion read_bvh(const std::filesystem::path& path, std::uint64_t max_bytes = default_max_bvh_bytes);
/// Parses BVH text; `source_name` is used in error messages. Refuses (BvhError) anything
/// malformed, UTF-16 text, joint names that repeat, have control characters or are not UTF-8,
/// and hierarchies deeper than max_bvh_depth.
BvhMotion parse_bvh(std::string_view text, const std::string& source_name);

/// Local joint rotations as unit quaternions, interleaved [frames, joints, 4] in (w, x, y, z)
/// order, computed in double. A joint without rotation channels gets the identity. Each joint's
/// sign is chosen per frame to stay in the hemisphere of the previous frame (q and -q are the
/// same rotation; continuity keeps the signal smooth).
std::vector<double> bvh_rotations(const BvhMotion& m);
/// Frames [first, first + count) of bvh_rotations(m), into out ([count, joints, 4]), for
/// converting in blocks: `previous` is frame first - 1 as this gave it ([joints, 4]; nullptr
/// when first = 0), from which the signs continue. Contract: first + count <= m.frames.
void bvh_rotations(const BvhMotion& m, std::size_t first, std::size_t count, const double* previous, double* out);
/// Position channels as [frames, joints, 3] (x, y, z); zero where a joint has none.
std::vector<double> bvh_translations(const BvhMotion& m);
/// Frames [first, first + count) of bvh_translations(m), into out ([count, joints, 3]).
void bvh_translations(const BvhMotion& m, std::size_t first, std::size_t count, double* out);

}  // namespace qlift::io
