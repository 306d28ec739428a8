#pragma once
// An archive transform in one call: decompose, reconstruct or denoise the selected clips of an
// archive into a new one. Clip by clip, read and written in order, transformed in parallel, a
// few clips in memory at a time; a clip longer than one block is processed in frame blocks the
// same way (engine/transform/frame_blocks.hpp), so memory follows the block length, not the clip length, and the
// result is bitwise the same.
//
// The three commands are one job: read a clip's input (its rotations, or its wavelet group for
// reconstruct) block by block -> transform -> write the output (rotations, or a wavelet group
// for decompose) into a copy of the clip. No printing: progress goes to a TransformProgress.

#include <cstddef>
#include <filesystem>
#include <new>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "engine/transform/frame_blocks.hpp"
#include "engine/denoise/denoise.hpp"
#include "engine/parallel/exec.hpp"
#include "engine/jobs/block_transforms.hpp"
#include "base/scheme.hpp"
#include "io/compression.hpp"
#include "io/rotation_io.hpp"

namespace qlift::jobs {

enum class Operation {
    decompose,    ///< rotations -> wavelet group (the rotations stay)
    reconstruct,  ///< wavelet group -> rotations (the wavelet group is dropped)
    denoise,      ///< rotations -> denoised rotations
    edit,         ///< rotations -> rotations with their levels' details scaled (gains)
};
/// "decomposing", "reconstructing", "denoising", "editing"
std::string_view operation_gerund(Operation op) noexcept;

struct TransformRequest {
    Operation op = Operation::denoise;
    std::filesystem::path in, out;
    Scheme scheme = Scheme::linear;  ///< decompose, denoise (reconstruct uses the stored one)
    int levels = 0;                  ///< decompose, denoise (reconstruct uses the stored one)
    int zero = 0;                    ///< denoise: the finest levels whose details are reset
    /// denoise: thresholds (engine/denoise/denoise.hpp) instead of resetting `zero` levels; levels = 0 then
    /// picks default_denoise_levels(frames). A clip longer than a block is read three times (noise,
    /// the rules' details, the denoise: ThresholdStream), bitwise what one piece gives.
    std::optional<ThresholdOptions> thresholds;
    /// denoise with thresholds: also the position channels (the `translations` components each joint's
    /// `channels` give it), by the same scheme, levels, mode and rule (engine/denoise/positions.hpp);
    /// false: the translations are copied as they are.
    bool positions = true;
    /// edit: level j's gain (gains[j - 1], >= 0 and finite; levels beyond gains.size() keep 1):
    /// each detail's rotation angle is scaled by it (engine/transform/transform.hpp, edit). levels = 0
    /// then picks gains.size().
    std::vector<double> gains;
    /// edit: the coarse signal's gain (>= 0 and finite; 1: unchanged), about each joint's mean
    /// orientation over the clip (engine/transform/coarse_gain.hpp). A clip longer than a block is
    /// read twice (the mean, the edit).
    double coarse_gain = 1;
    /// edit: the joints the gains apply to, by the clips' joint_names (every name must be a joint
    /// of every selected clip); empty: every joint. The other joints are copied bit for bit.
    std::vector<std::string> joints;
    bool overwrite = false;          ///< replace an existing `out`
    bool renormalize = false;        ///< accept rotations off unit norm beyond the tolerance (counted)
    std::size_t block_frames = 0;    ///< clips longer than this go in frame blocks (0: about 64 MiB of rotations)
    std::vector<std::string> clips;  ///< empty: every clip
    /// New rotations (denoise, reconstruct) and wavelet groups (decompose); unset: as the input's
    /// rotations are stored (io::kDefaultQuatCompression when qlift cannot re-encode that layout).
    std::optional<io::Compression> compression;
    /// How rotations and wavelet bands are moved (io/rotation_io.hpp); the defaults are the fast
    /// paths, the switches are for comparing them (the outputs' values are the same).
    io::StorageOptions storage;
    Exec exec;                       ///< exec.threads: 0 = all cores
};

/// One clip done.
struct ClipResult {
    std::string clip;
    std::size_t frames = 0, joints = 0;
    Scheme scheme = Scheme::linear;  ///< the transform's (reconstruct: the stored one)
    int levels = 0;
    std::size_t off_unit = 0;        ///< rotations (reconstruct: coefficients) renormalized (with renormalize)
    Change change;                   ///< denoise, edit: rotation change per quaternion (radians)
    double noise = 0;                ///< denoise with thresholds: estimated noise per axis, mean over joints (radians)
    std::vector<FaultRepair> faults; ///< denoise with faults detect or repair: by joint, then first frame
    std::size_t clamped = 0;         ///< edit: details whose scaled angle was clamped at 180 degrees
    double position_noise = 0;       ///< denoise with positions: estimated noise per axis, mean over the axes denoised (archive units)
    std::size_t position_axes = 0;   ///< ... and those axes (joint x axis pairs)
};

struct TransformResult {
    std::size_t clips = 0;
    std::size_t off_unit = 0;
    Change change;  ///< denoise: mean over every quaternion of every clip, and max
    double noise = 0;  ///< denoise with thresholds: estimated noise per axis, mean over every joint of every clip (radians)
    std::size_t fault_samples = 0;  ///< denoise with faults: samples (frame x joint) found in faults, every clip
    double max_fault = 0;           ///< ... and the largest repair angle (radians)
    std::size_t clamped = 0;        ///< edit: details clamped at 180 degrees, every clip
    double position_noise = 0;      ///< denoise with positions: estimated noise per axis, mean over every axis denoised (archive units)
    std::size_t position_axes = 0;  ///< ... and those axes, every clip
};

/// Where a job reports how far it is. Every call comes from the thread that writes, one at a
/// time, in order; a long clip's blocks are reported between blocks_started and blocks_finished.
class TransformProgress {
public:
    virtual ~TransformProgress() = default;
    virtual void started(std::size_t /*clips*/) {}
    virtual void blocks_started(const std::string& /*clip*/, std::size_t /*blocks*/) {}
    virtual void block_done(const std::string& /*clip*/, const FrameBlock& /*block*/) {}
    virtual void blocks_finished(const std::string& /*clip*/) {}
    virtual void clip_done(const ClipResult& /*result*/) {}
};

/// Memory ran out while a clip was transformed: what() names the operation, the clip, the file
/// and the blocks' shape ("out of memory while denoising clip 'c' of big.h5 (blocks of 50000
/// frames x 31 joints)"); the fields let a caller say what to change.
class OutOfMemory : public qlift::OutOfMemory {
public:
    OutOfMemory(Operation op, const std::filesystem::path& file, const std::string& clip, std::size_t block_frames,
                std::size_t joints);
    Operation op;
    std::size_t joints;
};

/// Runs the job. Throws InputError (bad levels; OptionError for shifts or zero out of range for a
/// clip), FileError (a malformed archive, an existing output: OutputExists), OutOfMemory; no
/// output is left. The output is complete and renamed into place on return.
TransformResult transform_archive(const TransformRequest& request, TransformProgress* progress = nullptr);

}  // namespace qlift::jobs
