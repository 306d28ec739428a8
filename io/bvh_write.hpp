#pragma once
// BVH writing, the inverse of io/bvh.hpp: unit quaternions back to Euler angles in each joint's
// own channel order, a BvhMotion rebuilt from a clip that `qlift import` stored in an archive,
// and the text writer.
//
// Conventions are those of the reader: a joint's rotation channels, in file order a, b, c, mean
// R = Ra(a) * Rb(b) * Rc(c) (intrinsic, degrees), with Rx, Ry, Rz the usual right-handed
// active rotations and quaternions (w, x, y, z) composed by the Hamilton product.

#include "io/archive.hpp"
#include "io/bvh.hpp"

#include <array>
#include <filesystem>
#include <functional>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace qlift::io {


/// Euler angles in degrees of the rotation q = (w, x, y, z) (normalized here; q and -q give the
/// same angles) for the rotation axes `axes` (0 to 3 distinct rotation channels, in channel
/// order): angles[i] belongs to axes[i], and R(q) = R_axes[0](angles[0]) * R_axes[1](angles[1])
/// * R_axes[2](angles[2]). Entries past axes.size() are 0.
///
/// - 3 axes: exact for every rotation. Without `previous` the middle angle is in [-90, 90] and
///   the outer ones in (-180, 180]. At gimbal lock (middle angle +-90 degrees, to within
///   cos(middle) < 1e-12) only the sum or difference of the outer angles is defined: the last
///   angle is set to 0 (or, with `previous`, kept at the previous frame's last angle) and the
///   first one takes the rest of the rotation.
/// - 2 axes (a, b): the (a, b, c) decomposition with c the remaining axis, taking the one of
///   its two solutions with |c| <= 90 and dropping c; exact when the rotation is Ra * Rb (at
///   gimbal lock c is 0 by the convention above, so exact there too). The second angle is in
///   (-180, 180]. For other rotations it is an approximation, not a best fit.
/// - 1 axis: the twist about that axis, 2 atan2(q_axis, w); exact for rotations about it.
/// - 0 axes: nothing (all zeros).
///
/// `previous` (the same joint's angles one frame earlier) asks for continuity: each angle is
/// moved by a multiple of 360 degrees to lie within 180 of its previous value and, for 3 axes,
/// the other solution (a + 180, 180 - b, c + 180) of the same rotation is used if it is closer.
/// The rotation is the same either way.
///
/// Throws std::invalid_argument for a non-rotation or repeated axis, more than 3 axes, or a
/// q that is non-finite or zero.
std::array<double, 3> euler_from_quat(const std::array<double, 4>& q, std::span<const BvhChannel> axes,
                                      const std::array<double, 3>* previous = nullptr);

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
/// README): rotations (bvh_rotations, stored in `precision`), joint_names, parents, offsets,
/// translations, channels, end_site_joints, end_site_offsets, and frame_rate = 1/frame_time.
/// Rotations and translations are converted from m.values and written `block_frames` frames at
/// a time (0: about 64 MiB of them), so that memory follows the parsed file, not frames x
/// joints (a file of many joints without channels is small but would be large converted).
void write_bvh_clip(ArchiveWriter& w, const std::string& name, const BvhMotion& m, Precision precision,
                    std::size_t block_frames = 0);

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

/// The BVH text of a motion: HIERARCHY with ROOT / JOINT / End Site blocks indented by tabs,
/// MOTION, "Frames: N", "Frame Time: T", one line per frame, LF line endings and a final newline.
/// Numbers are in fixed notation (no exponents, which some readers reject):
/// - offsets, end sites and position channels: the shortest text that reads back as the same
///   double (std::to_chars), so values read from a file are written exactly as they were read;
/// - rotation channels: 6 decimals (1e-6 degree steps, at most 3 * 0.5e-6 degree = 2.6e-8 rad
///   of rotation error per joint, gimbal lock included);
/// - Frame Time: the fewest decimals, at least 6, that reproduce frame_time exactly, or to
///   within one ulp if that takes at most 12 significant digits (so a decimal read from a file
///   survives the archive's frame_rate = 1 / t: 0.0083333 stays 0.0083333 after 1 / (1 / t)).
/// Throws std::invalid_argument ("format_bvh: ...") if the motion cannot be written so that
/// io/bvh.hpp reads it back the same: no joints, values of the wrong size, a non-finite number,
/// frame_time not > 0, frames but no channels, a repeated channel, joints not in depth-first
/// file order (every parent before its children, each subtree contiguous), or a joint name that
/// is empty, has a control character, brace, leading/trailing/double space, or a word the
/// reader takes for a keyword (OFFSET, CHANNELS, JOINT, End, ROOT, MOTION).
std::string format_bvh(const BvhMotion& m);
/// format_bvh(m) in two parts, for a file written in blocks of frames: the text up to and
/// including "Frame Time:" with "Frames: <frames>", then the lines of m's own frames (m holding
/// one block). format_bvh(m) == format_bvh_header(m, m.frames) + format_bvh_frames(m).
std::string format_bvh_header(const BvhMotion& m, std::size_t frames);
std::string format_bvh_frames(const BvhMotion& m);

/// A failure while writing a BVH file; what() is "<file>: <what failed>".
class BvhWriteError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

/// Writes format_bvh(m) to `path`: first to a temporary file in the same folder (".<name>.tmp-
/// <pid>-<random>"), synced, then renamed onto `path`, so `path` is either untouched or the
/// complete new file. On any failure the temporary is removed and BvhWriteError thrown; it is
/// registered with io/interrupt.hpp meanwhile, so SIGINT/SIGTERM/SIGHUP remove it as well.
/// An existing `path` is replaced only with overwrite (without it, the final step is an
/// atomic no-clobber link where the file system allows it). std::invalid_argument from
/// format_bvh is thrown before any file is touched.
void write_bvh(const std::filesystem::path& path, const BvhMotion& m, bool overwrite = false);
/// write_bvh with the text already formatted (format_bvh may run on another thread).
void write_bvh_text(const std::filesystem::path& path, std::string_view text, bool overwrite = false);
/// write_bvh_text with the text made piece by piece: next(piece) fills `piece` with the next
/// part and returns false when there is none (its exceptions abandon the file as any failure does).
void write_bvh_pieces(const std::filesystem::path& path, const std::function<bool(std::string& piece)>& next,
                      bool overwrite = false);

}  // namespace qlift::io
