#pragma once
// qlift's clip codec: a clip's rotations and translations as one compressed byte stream whose
// decoded values stay within a stated bound on every sample (docs/compression.md).
//
// Method (predict-only lifting, closed loop): the clip is cut into blocks of block_frames frames.
// A block's first frame is coded on its own; the frames between it and the next block's first
// frame (or the clip's last frame) are coded by bisection, coarse to fine: each midpoint is
// predicted from the already decoded frames around it (the linear scheme's predict, in
// quaternions), and the residual rotation vec(conj(prediction) * q) is quantized with a step per
// joint. The encoder predicts from the values the decoder will have, so each sample's error is
// its own quantization error; it checks every frame's bound after decoding it and refines the
// frame's steps where it does not hold. Quantized integers are coded by an adaptive binary range
// coder. Each block decodes on its own given the next block's first frame, so a frame range
// decodes only the blocks that cover it.
//
// Determinism: the decoder uses IEEE +, -, *, / and sqrt in double only (no libm call, compiled
// without FMA contraction), so decoded values are the same bits on every architecture, and the
// encoder's output does not depend on the thread count (blocks are independent).

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

namespace qlift::io::codec {

/// The stream format this code writes and reads.
inline constexpr std::uint32_t stream_version = 1;

/// A bad stream (corrupt, truncated, wrong version) or bad encoder input. what() is one line
/// stating what was expected and what was found; callers prefix the file and the clip.
class CodecError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

/// What the error metric needs of a clip's hierarchy, in the clip's own length unit.
/// A joint's local translation is its offset with the components it has position channels for
/// (position_axes) replaced by those channels' values.
struct Skeleton {
    std::vector<int> parents;                    ///< per joint, -1 for a root; parents[j] < j
    std::vector<std::array<double, 3>> offsets;  ///< per joint
    std::vector<std::uint8_t> position_axes;     ///< per joint: bit 0 x, bit 1 y, bit 2 z
};

/// The error contract the encoder keeps on every sample.
struct Bound {
    enum class Kind : std::uint8_t { shell, angle };
    Kind kind = Kind::shell;
    /// shell: the largest object-space displacement of the three virtual vertices at distance
    /// shell_cm along each joint's local x, y and z axes (ACL's error metric), in cm. angle: the
    /// largest displacement of each translation component, in cm.
    double precision_cm = 0.01;
    double shell_cm = 3.0;
    /// Centimetres per unit of the clip's offsets and translations (BVH does not state it).
    double unit_cm = 1.0;
    /// angle: the largest local rotation error of every joint and frame, in degrees (robust angle).
    double max_angle_deg = 0;
};

/// A clip to encode. Rotations [frames, joints, 4] (w, x, y, z), unit within 0.001, as stored
/// (float32 or float64, given as double: the bound is measured against these values);
/// translations [frames, joints, 3] in the clip's unit (nullptr: all zero); only the components
/// skeleton.position_axes names are coded, the others decode as 0.
struct ClipInput {
    std::size_t frames = 0, joints = 0;
    bool float64 = false;  ///< the precision the rotations decode to (the clip's)
    const double* rotations = nullptr;
    const double* translations = nullptr;
    const Skeleton* skeleton = nullptr;
};

/// The block lengths a stream may have: a power of two from 2 to 4096 frames, with blocks of at
/// most 2^20 joint-frames (block_frames * joints). The encoder's default (block_frames = 0):
/// 256, or the largest power of two that keeps to that for skeletons of over 4096 joints.
bool valid_block_frames(std::size_t block_frames, std::size_t joints) noexcept;
std::size_t default_block_frames(std::size_t joints) noexcept;

/// What the encoder measured on its own decoded output.
struct EncodeStats {
    double max_error_cm = 0;       ///< shell: largest vertex displacement; angle: largest translation error
    double max_angle_deg = 0;      ///< largest local rotation error
    std::size_t refined_frames = 0;  ///< frames whose steps were refined to keep the bound
    std::size_t exact_frames = 0;    ///< frames stored verbatim (refinement did not reach the bound)
};

/// One encoded block (Encoder::encode_block), for Encoder::assemble.
struct EncodedBlock {
    std::vector<std::uint8_t> bytes;
    EncodeStats stats;
};

/// Encodes a clip. Construction validates the input and derives the steps; encode_block may run
/// for different blocks on different threads at once; assemble joins them in block order. The
/// bytes depend only on the input and the bound.
class Encoder {
public:
    /// Throws CodecError: frames or joints 0 or too many, a rotation not finite or not unit, a
    /// translation not finite, a precision, shell or unit not finite or <= 0, a parent out of
    /// order, a skeleton whose bones all have zero length (shell kind).
    Encoder(const ClipInput& clip, const Bound& bound, std::size_t block_frames = 0 /* default */);
    ~Encoder();
    Encoder(Encoder&&) noexcept;
    std::size_t blocks() const noexcept;
    EncodedBlock encode_block(std::size_t block) const;
    std::vector<std::uint8_t> assemble(std::vector<EncodedBlock>&& blocks, EncodeStats* stats = nullptr) const;

    struct Impl;  ///< opaque (io/codec/clip_codec.cpp)

private:
    std::unique_ptr<Impl> impl_;
};

/// The whole clip, serially (Encoder, every block, assemble).
std::vector<std::uint8_t> encode(const ClipInput& clip, const Bound& bound, EncodeStats* stats = nullptr);

/// A stream's header: everything but the blocks' payloads.
struct StreamInfo {
    std::size_t frames = 0, joints = 0, block_frames = 0, blocks = 0;
    bool float64 = false;
    Bound bound;
    std::vector<std::uint8_t> position_axes;  ///< per joint, as encoded
    std::size_t header_bytes = 0;             ///< the header's length at the stream's start
    std::size_t stream_bytes = 0;             ///< the whole stream's length
};

/// Bytes a stream starts with that say how long its header is (header_size).
inline constexpr std::size_t prefix_bytes = 16;
/// The header's length from the stream's first prefix_bytes bytes. Throws CodecError (not a qlift
/// stream, another version, a length out of bounds).
std::size_t header_size(std::span<const std::uint8_t> prefix);

/// A parsed, checked header, from which ranges of frames are decoded.
class StreamReader {
public:
    /// `header`: the stream's first header_size() bytes (more is fine). Checks the checksum and
    /// every field's bounds. Throws CodecError.
    explicit StreamReader(std::span<const std::uint8_t> header);
    const StreamInfo& info() const noexcept { return info_; }
    /// The stream's bytes [begin, end) that frames [first, first + count) need.
    std::pair<std::size_t, std::size_t> bytes_for(std::size_t first, std::size_t count) const;
    /// Decodes frames [first, first + count) from `bytes`, which are the stream's bytes from
    /// offset `begin` on, at least those bytes_for(first, count) names. rotations: [count, joints,
    /// 4] (T float or double: the values decoded in the stream's precision, converted);
    /// translations: [count, joints, 3] or nullptr. Throws CodecError on a
    /// checksum mismatch or a field out of bounds; never reads outside `bytes`.
    template <class T>
    void decode(std::span<const std::uint8_t> bytes, std::size_t begin, std::size_t first, std::size_t count,
                T* rotations, double* translations) const;

private:
    template <class S, class T>
    void decode_as(std::span<const std::uint8_t> bytes, std::size_t begin, std::size_t first, std::size_t count,
                   T* rotations, double* translations) const;
    StreamInfo info_;
    std::vector<std::uint64_t> block_offsets_;  ///< blocks + 1 offsets into the stream
    std::vector<std::uint32_t> block_crcs_;
    std::vector<float> levers_;
    std::vector<std::int8_t> axes_;
    std::vector<std::uint8_t> block_scales_;
};

/// The whole stream decoded (StreamReader on the whole stream).
template <class T>
void decode(std::span<const std::uint8_t> stream, T* rotations, double* translations);

}  // namespace qlift::io::codec
