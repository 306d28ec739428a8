#pragma once
// BVH writing, the inverse of io/bvh.hpp, in three parts: unit quaternions back to Euler angles
// in each joint's own channel order (io/euler.hpp), a BvhMotion rebuilt from a clip that
// `qlift import` stored in an archive (io/bvh_clip.hpp), and the text and file writer (here).
// This header includes the other two.

#include "io/bvh.hpp"
#include "io/bvh_clip.hpp"
#include "io/euler.hpp"

#include <array>
#include <filesystem>
#include <functional>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace qlift::io {

/// The BVH text of a motion: HIERARCHY with ROOT / JOINT / End Site blocks indented by one tab
/// per level up to 32 (deeper lines stay at 32 tabs, so the text is linear in the joints),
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
class BvhWriteError : public FileError {
public:
    using FileError::FileError;
};

/// Writes format_bvh(m) to `path` through io/atomic_file.hpp's AtomicFile: first to a temporary
/// file in the same folder (".<name>.tmp-<pid>-<random>"; stale ones of dead processes are
/// removed), synced, then made `path`, so `path` is either untouched or the complete new file.
/// On any failure the temporary is removed and BvhWriteError thrown; it is registered with
/// io/interrupt.hpp meanwhile, so SIGINT/SIGTERM/SIGHUP remove it as well. An existing `path`
/// is replaced only with overwrite (without it, the final step never replaces a file: link(),
/// or renameat2(RENAME_NOREPLACE) where there are no hard links). std::invalid_argument from
/// format_bvh is thrown before any file is touched.
void write_bvh(const std::filesystem::path& path, const BvhMotion& m, bool overwrite = false);
/// write_bvh with the text already formatted (format_bvh may run on another thread).
void write_bvh_text(const std::filesystem::path& path, std::string_view text, bool overwrite = false);
/// write_bvh_text with the text made piece by piece: next(piece) fills `piece` with the next
/// part and returns false when there is none (its exceptions abandon the file as any failure does).
void write_bvh_pieces(const std::filesystem::path& path, const std::function<bool(std::string& piece)>& next,
                      bool overwrite = false);

}  // namespace qlift::io
