#pragma once
// qlift compress and qlift decompress as one call each. compress: every selected clip's rotations
// and translations into one codec stream (io/codec/clip_codec.hpp) kept as
// /clips/<name>/compressed (io/archive.hpp), every other dataset carried through, the wavelet
// group dropped; the blocks of a clip are encoded in parallel and joined in order, so the bytes
// are the same for any thread count. decompress: every selected clip as an ordinary one, its
// rotations in the stream's precision and its translations float64, bit for bit what the reader
// decodes (a clip that is not compressed is copied as it is); a long clip is decoded in frame blocks.
//
// The error metric's skeleton comes from the clip: parents from `parents`, offsets from
// `offsets`, and which translation components are coded from `channels` (a joint's Xposition,
// Yposition, Zposition: bits 0, 1, 2; every component when the clip has no channel lists); a
// component without a channel is not coded (it decodes as 0), so a clip whose translations are
// not 0 there is refused rather than changed. Under the angle bound a clip without parents or
// offsets is encoded without a skeleton. The codec input is what the public API's compress_clip
// (engine/api/clip_codec.hpp) makes of the same fields: the same stream.

#include <cstddef>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "base/compression.hpp"
#include "io/codec/clip_codec.hpp"

namespace qlift::jobs {

struct CompressRequest {
    std::filesystem::path in, out;
    /// The bound: precision_cm (finite, > 0), shell_cm, unit_cm (centimetres per unit of the
    /// clips' offsets and translations, finite, > 0), and for Kind::angle max_angle_deg.
    io::codec::Bound bound;
    bool overwrite = false;
    std::vector<std::string> clips;  ///< empty: every clip
    int threads = 0;                 ///< 0: all cores
    std::size_t block_frames = 0;    ///< frames per codec block: a power of two, 2 .. 4096 (0: the codec's default)
};

struct CompressedClipResult {
    std::string clip;
    std::size_t frames = 0, joints = 0;
    std::size_t stored_bytes = 0;   ///< the stream
    std::size_t input_bytes = 0;    ///< the rotations and translations as the input stored them
    io::codec::EncodeStats stats;   ///< measured by the encoder on its own decoded output
};

struct CompressResult {
    std::size_t clips = 0, frames = 0;
    std::size_t stored_bytes = 0;    ///< the streams, summed
    std::size_t float32_bytes = 0;   ///< rotations + translations as float32: 28 B per joint and frame
    std::size_t input_bytes = 0;     ///< the input's rotations and translations as stored
    double max_error_cm = 0;         ///< the largest EncodeStats::max_error_cm of any clip
    double max_angle_deg = 0;        ///< the largest EncodeStats::max_angle_deg of any clip
};

class CompressProgress {
public:
    virtual ~CompressProgress() = default;
    virtual void started(std::size_t /*clips*/) {}
    virtual void clip_done(const CompressedClipResult& /*clip*/) {}
};

/// Throws OptionError (a precision, shell or unit not finite or <= 0, a max_angle not finite
/// or <= 0 under the angle bound), InputError (a clip the codec refuses, a shell-bound clip
/// without parents or offsets, translations where no channel codes them, a clip compressed
/// already), FileError (an unknown clip, a malformed archive, an existing output: OutputExists);
/// no output is left.
CompressResult compress_archive(const CompressRequest& request, CompressProgress* progress = nullptr);

struct DecompressRequest {
    std::filesystem::path in, out;
    std::optional<Compression> compression;  ///< of the rotations written (unset: the default)
    bool overwrite = false;
    std::vector<std::string> clips;  ///< empty: every clip
    int threads = 0;                 ///< clips decoded in parallel (0: all cores)
    /// A clip longer than this is decoded and written in blocks of this many frames on the
    /// writing thread (memory then follows the block, not the clip); a shorter one whole, on a
    /// compute thread. 0: about 64 MiB of rotations and translations as float64. The values are
    /// the same either way.
    std::size_t block_frames = 0;
};

struct DecompressedClipResult {
    std::string clip;
    std::size_t frames = 0, joints = 0;
    bool decoded = false;  ///< the clip was compressed (else copied as it is)
};

struct DecompressResult {
    std::size_t clips = 0, decoded = 0, frames = 0;
};

class DecompressProgress {
public:
    virtual ~DecompressProgress() = default;
    virtual void started(std::size_t /*clips*/) {}
    virtual void clip_done(const DecompressedClipResult& /*clip*/) {}
};

DecompressResult decompress_archive(const DecompressRequest& request, DecompressProgress* progress = nullptr);

}  // namespace qlift::jobs
