#pragma once
// qlift's public C++ API, the clip codec: one clip's rotations and translations as a compressed
// byte stream that decodes within a stated bound on every sample (docs/compression.md). The same
// bytes as `qlift compress` stores per clip.
//
// Errors (base/errors.hpp): InputError for bad input (a precision <= 0, a rotation not unit, a
// skeleton without bones under the shell bound) and for a stream that is corrupt, truncated or of
// another version (one line saying which field or block, never a crash or a huge allocation).

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace qlift {

/// The error contract a compressed clip keeps on every joint and frame.
struct ClipBound {
    /// Shell bound (max_angle_deg = 0): the largest object-space displacement, in cm, of three
    /// virtual vertices at shell_cm along each joint's local x, y and z axes, through the whole
    /// hierarchy (ACL's error metric). Angle bound: the largest error of each translation
    /// component, in cm.
    double precision_cm = 0.01;
    double shell_cm = 3.0;
    /// Centimetres per unit of the clip's offsets and translations (BVH does not say; CMU's
    /// skeletons use 2.54 / 0.45).
    double unit_cm = 1.0;
    /// > 0: bound each local rotation's error by this angle (degrees) instead of the shell, for
    /// data without a meaningful skeleton.
    double max_angle_deg = 0;
};

/// Centimetres per unit named cm, mm, m or in, or given as a finite number > 0 (cm per unit);
/// std::nullopt for anything else. The one reading of --unit and Python's unit=.
std::optional<double> unit_cm(std::string_view name);

/// A clip to compress, in the layout read_bvh gives (engine/api/archives.hpp: BvhClip).
struct ClipToCompress {
    std::size_t frames = 0, joints = 0;
    /// Whether rotations decode as float64 (else float32: then give float32 values, as stored).
    bool float64 = false;
    const double* rotations = nullptr;     ///< [frames, joints, 4], w x y z, unit within 0.001
    const double* translations = nullptr;  ///< [frames, joints, 3], or nullptr (none)
    const double* offsets = nullptr;       ///< [joints, 3] (the shell bound needs them)
    const int* parents = nullptr;          ///< [joints], -1 for a root, each before its children
    /// Per joint, the channels it has ("Xposition", ..., "Zrotation"): a joint's local translation
    /// is its offset with the components it has position channels for replaced by the
    /// translations. Empty: every translation component replaces its offset's.
    std::vector<std::vector<std::string>> channels;
};

/// What the encoder measured on its own decoded output.
struct ClipCodecStats {
    double max_error_cm = 0;       ///< shell: largest vertex displacement; angle: largest translation error
    double max_angle_deg = 0;      ///< largest local rotation error (robust angle)
    std::size_t refined_frames = 0;  ///< frames whose steps were made finer to keep the bound
    std::size_t exact_frames = 0;    ///< frames stored verbatim
};

/// The clip's compressed stream. Its bytes do not depend on `threads` (0: all cores, 1: serial;
/// check_threads' range). block_frames: the frames of each independently decoded block, a power
/// of two from 2 to 4096 (0: 256, fewer for clips of over 4096 joints); a frame range decodes the
/// blocks that hold it and the next block's first frame.
std::vector<std::uint8_t> compress_clip(const ClipToCompress& clip, const ClipBound& bound, int threads = 0,
                                        ClipCodecStats* stats = nullptr, std::size_t block_frames = 0);

struct DecompressedClip {
    std::size_t frames = 0, joints = 0;
    bool float64 = false;              ///< the precision rotations were compressed in
    std::vector<double> rotations;     ///< [frames, joints, 4], values of that precision
    std::vector<double> translations;  ///< [frames, joints, 3], 0 where none was coded
    ClipBound bound;
};

/// Decodes a stream compress_clip made (the same values on every architecture).
DecompressedClip decompress_clip(std::span<const std::uint8_t> stream);

}  // namespace qlift
