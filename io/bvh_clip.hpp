#pragma once
// The BVH-in-archive schema: a parsed BVH file stored as a clip in the layout `qlift import`
// writes (docs/archive-format.md), and the BVH motion rebuilt from such a clip for
// `qlift export`, with the quaternion -> channel values conversion in between.

#include "io/archive.hpp"
#include "io/bvh.hpp"
#include "io/chunks.hpp"

#include <array>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace qlift::io {

/// Fills m.values (resized to m.frames x m.channel_count()) from `rotations` [frames, joints, 4]
/// (w, x, y, z) and `translations` [frames, joints, 3], with m.joints and m.frames as given:
/// position channels copy the translation component, rotation channels get euler_from_quat in
/// the joint's rotation-channel order, continuous from frame to frame per joint. Either span
/// may be empty if no joint has channels of its kind. A rotation of a joint without rotation
/// channels cannot be expressed and is ignored (likewise translations). Throws
/// std::invalid_argument on a size mismatch or a bad channel list.
void set_motion_values(BvhMotion& m, std::span<const double> rotations, std::span<const double> translations);
/// The same for one block of a longer motion: each joint's angles continue from `angles` (the
/// previous block's last frame; empty for the first block), which receives this block's last.
void set_motion_values(BvhMotion& m, std::span<const double> rotations, std::span<const double> translations,
                       std::vector<std::array<double, 3>>& angles);

/// Stores a parsed BVH file as a new clip `name` in the layout `qlift import` writes (see
/// docs/archive-format.md): rotations (bvh_rotations, stored in `precision`), joint_names, parents, offsets,
/// translations, channels, end_site_joints, end_site_offsets, and frame_rate = 1/frame_time.
/// Rotations and translations are converted from m.values and written `block_frames` frames at
/// a time (0: about 64 MiB of them), so that memory follows the parsed file, not frames x
/// joints (a file of many joints without channels is small but would be large converted).
void write_bvh_clip(ArchiveWriter& w, const std::string& name, const BvhMotion& m, Precision precision,
                    std::size_t block_frames = 0);

/// A parsed file's rotations and translations converted ahead of writing (on any thread, no
/// HDF5 call), so that the thread that writes only writes: rotations in the stored precision
/// (float32 in `f32`, float64 in `f64`), translations in float64, each either as values or, when
/// the writer stores the dataset in chunks (its planned_rows_layout), as those chunks encoded
/// (shuffled and deflated here, on the converting thread, when the layout says so).
struct BvhClipArrays {
    Precision precision = Precision::f32;
    std::vector<float> f32;
    std::vector<double> f64, translations;
    ChunkLayout rotation_layout, translation_layout;  ///< direct: the values are in the chunks below
    std::vector<EncodedChunk> rotation_chunks, translation_chunks;
};
/// The arrays of write_bvh_clip for `m` as `w` will store them, or an empty optional when they
/// would exceed `max_bytes` (write_bvh_clip then converts block by block while it writes).
/// Safe on any thread while `w` writes on another (ArchiveWriter::planned_rows_layout).
std::optional<BvhClipArrays> convert_bvh_clip(const BvhMotion& m, Precision precision, std::size_t max_bytes,
                                              const ArchiveWriter& w);
/// write_bvh_clip with the rotations and translations already converted (convert_bvh_clip).
void write_bvh_clip(ArchiveWriter& w, const std::string& name, const BvhMotion& m, const BvhClipArrays& arrays);

/// Rebuilds the BVH motion of a clip made by `qlift import`: hierarchy from joint_names,
/// parents, offsets, channels and end_site_joints / end_site_offsets (both or neither),
/// frame_time = 1 / frame_rate, values from rotations and (if any joint has position channels)
/// translations. Throws ArchiveError ("<file>: clip 'c', dataset 'd': ...") if a dataset is
/// missing, malformed or inconsistent, or if the skeleton cannot be written as BVH.
BvhMotion motion_from_clip(const ArchiveReader& archive, const std::string& clip);
/// The same for frames [first, first + count) of the clip only (m.frames = count), so that a
/// long clip can be written in blocks (format_bvh_header, format_bvh_frames, write_bvh_pieces).
/// `angles` carries the Euler angles' continuity from block to block (set_motion_values).
BvhMotion motion_from_clip(const ArchiveReader& archive, const std::string& clip, std::size_t first, std::size_t count,
                           std::vector<std::array<double, 3>>& angles);

}  // namespace qlift::io
