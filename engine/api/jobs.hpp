#pragma once
// qlift's public C++ API, part two: the dataset-scale jobs the qlift command runs, one call each
// (engine/api/qlift.hpp includes this header; include that one). Import BVH files into an archive,
// export clips as BVH, decompose / reconstruct / denoise an archive (run_archive_job), resample
// it, compute its features, list its clips. Every job reads its input read-only and writes its
// output atomically (a temporary renamed when complete; nothing is left on failure), and gives
// bitwise what the command writes for the same options.
//
// Progress goes to a JobObserver (plain virtuals, called from the thread that writes, one call
// at a time, in order); a CancelFlag stops a job between clips or blocks (Cancelled, nothing
// left). Errors are base/errors.hpp's (InputError, FileError, OutOfMemory, Cancelled) with
// one-line messages (file, clip, dataset, what was expected) that name options by their API
// names; the structured ones (OptionError, OutputExists, and any error that is also an
// OptionHint) let each front end rebuild the line in its own words (the qlift command: "use
// --force to overwrite"). A bad argument or option is an InputError (OptionError naming the
// option where one is at fault); a file that is missing, malformed or exists, a FileError.
//
// The library installs no signal handler: a program that wants SIGINT to stop a job calls
// CancelFlag::request() from its own handler (async-signal-safe) or from another thread.

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "base/compression.hpp"
#include "engine/api/archives.hpp"
#include "engine/api/cluster.hpp"
#include "engine/api/transforms.hpp"

namespace qlift {

// ---- progress, cancellation ---------------------------------------------------------------

/// One clip a job has finished (import: one file read). Each job fills the fields it knows (the
/// others stay 0 / empty).
struct JobClip {
    std::string clip;            ///< the clip's name in the archive
    std::filesystem::path file;  ///< import: the BVH file read; export: the BVH file written
    bool skipped = false;        ///< import: the file was skipped (JobObserver::skipped said why)
    std::size_t frames = 0, joints = 0;
    double frame_rate = 0;       ///< import: the file's rate (1 / Frame Time); resample: the input's rate
    Scheme scheme = Scheme::linear;  ///< decompose, reconstruct, denoise
    int levels = 0;              ///< decompose, reconstruct, denoise; features: the levels the clip allowed
    std::size_t off_unit = 0;    ///< decompose, reconstruct, denoise: quaternions renormalized
    double mean_change = 0, max_change = 0;  ///< denoise, edit: rotation change per quaternion, radians
    std::size_t clamped = 0;     ///< edit: details clamped at 180 degrees
    double position_noise = 0;   ///< denoise with positions: estimated noise per axis, archive units (0: none)
    double noise = 0;            ///< denoise with thresholds: estimated noise per axis, mean over joints, radians
    /// denoise with faults detect or repair (DenoiseOptions::faults): the faults found, by joint then
    /// first frame.
    std::vector<FaultRepair> faults;
    /// resample: the frames at the new rate; features: the frames at the common rate.
    std::size_t frames_out = 0;
    bool dropped_wavelet = false;  ///< resample: the clip's wavelet group was not carried
    std::size_t rows = 0;          ///< features: rows of the table
    std::size_t stored_bytes = 0;  ///< compress: the clip's stream
    std::size_t input_bytes = 0;   ///< compress: its rotations and translations as the input stored them
    double max_error_cm = 0;       ///< compress: the largest error the encoder measured (shell: vertex displacement; angle: translation)
    double max_angle_deg = 0;      ///< compress: the largest local rotation error measured
    bool decoded = false;          ///< decompress: the clip was compressed (else copied as it was)
};

/// Where a job reports how far it is. Every call comes from one thread at a time, in order.
class JobObserver {
public:
    virtual ~JobObserver() = default;
    /// The job's clips (import: files) are known: `clips` of them will be reported by clip_done.
    virtual void started(std::size_t /*clips*/) {}
    /// A long clip is processed in `blocks` frame blocks, each reported by block_done.
    virtual void blocks_started(const std::string& /*clip*/, std::size_t /*blocks*/) {}
    /// Frames [first, last) of a long clip are done.
    virtual void block_done(const std::string& /*clip*/, std::size_t /*first*/, std::size_t /*last*/) {}
    virtual void blocks_finished(const std::string& /*clip*/) {}
    virtual void clip_done(const JobClip& /*clip*/) {}
    /// import: a file not imported; `message` is one line naming it (and the line) and why
    /// ("walk.bvh:12: expected ..."). Files found in folders are reported before started().
    virtual void skipped(const std::filesystem::path& /*file*/, const std::string& /*message*/) {}
    /// The same line in pieces (base/errors.hpp's Phrase: the options it names, such as
    /// max_bvh_bytes, kept apart) for an observer that names options its own way; by default
    /// skipped(file, message.api()). The job calls this one.
    virtual void skipped(const std::filesystem::path& file, const Phrase& message) { skipped(file, message.api()); }
};

/// A job's cancellation hook. request() is async-signal-safe (a lock-free atomic store): a
/// signal handler or another thread may call it. A job checks it before it starts and after
/// each clip, file and block, and then throws Cancelled, leaving no output.
class CancelFlag {
public:
    void request() noexcept { flag_.store(true, std::memory_order_relaxed); }
    bool requested() const noexcept { return flag_.load(std::memory_order_relaxed); }
    void reset() noexcept { flag_.store(false, std::memory_order_relaxed); }

private:
    std::atomic<bool> flag_{false};
    static_assert(std::atomic<bool>::is_always_lock_free);
};

/// One stage of a job's time (JobControl::stage_times): seconds summed over the threads that
/// ran it, and how many times it ran.
struct StageTime {
    std::string stage;
    double seconds = 0;
    std::size_t calls = 0;
};

struct JobControl {
    JobObserver* observer = nullptr;
    const CancelFlag* cancel = nullptr;
    /// decompose, reconstruct, denoise: receives where the job spent its time, stage by stage (a
    /// diagnostic, off when null; the stage names follow the code and are not a stable interface).
    std::vector<StageTime>* stage_times = nullptr;
    /// Of more than one rank (Cluster::join_launch): import, decompose, reconstruct, denoise,
    /// resample, compress, decompress, features and export run sharded over its ranks (every rank
    /// calls the job with the same arguments; engine/api/cluster.hpp). The observer then hears of
    /// this rank's clips only; the result is the whole run's. Null or of one rank: one process.
    const Cluster* cluster = nullptr;
};

// ---- decompose, reconstruct, denoise an archive ---------------------------------------------

/// The archive jobs of the CLI in one call: decompose, reconstruct or denoise the selected
/// clips of `in` into a new archive `out`, streamed clip by clip (and long clips in frame
/// blocks), bitwise what the qlift command writes.
enum class ArchiveOperation { decompose, reconstruct, denoise, edit };
struct ArchiveJob {
    ArchiveOperation op = ArchiveOperation::denoise;
    std::filesystem::path in, out;
    /// scheme and levels: decompose (levels 1 .. max_levels) and denoise (reconstruct uses the
    /// stored ones); the method and its fields: denoise, as denoise() takes them (levels 0:
    /// min(5, max_levels(frames)) per clip for automatic and threshold; tau in radians), checked
    /// by DenoiseOptions::validate() and per clip; renormalize and exec: every operation.
    DenoiseOptions options;
    /// edit: the gains per level (EditOptions::gains; scheme, levels, renormalize and exec are
    /// options' fields, levels 0 meaning gains.size()), and the joints they apply to by name (every
    /// name a joint of every selected clip; empty: every joint).
    std::vector<double> gains;
    std::vector<std::string> joints;
    /// edit: the coarse signal's gain (EditOptions::coarse_gain), about each joint's mean
    /// orientation over its clip; for the selected joints.
    double coarse_gain = 1;
    /// denoise, automatic and threshold: leave the position channels (`translations`) as they are;
    /// by default they are denoised too, by the same scheme, levels, mode and rule (docs/method.md
    /// "Positions"). Method zero never changes them.
    bool rotations_only = false;
    /// How the quaternion datasets written are stored; unset: as the input's rotations are.
    std::optional<Compression> compression;
    bool overwrite = false;
    std::size_t block_frames = 0;    ///< 0: about 64 MiB of rotations per block
    std::vector<std::string> clips;  ///< empty: every clip
};
struct ArchiveJobResult {
    std::size_t clips = 0;
    std::size_t off_unit = 0;  ///< quaternions renormalized (with renormalize)
    double mean_change = 0, max_change = 0;  ///< denoise: rotation change in radians
    double noise = 0;  ///< denoise, automatic and threshold: estimated noise per axis, mean over joints (radians)
    std::size_t fault_samples = 0;  ///< denoise with faults: samples (frames x joints) in faults found
    double max_fault = 0;           ///< ... and the largest repair angle (radians)
    std::size_t clamped = 0;        ///< edit: details whose scaled angle was clamped at 180 degrees
    /// denoise with positions: estimated noise per axis of the position channels, mean over every
    /// axis denoised, in the archive's units; and those axes (0: none)
    double position_noise = 0;
    std::size_t position_axes = 0;
};
ArchiveJobResult run_archive_job(const ArchiveJob& job);
/// The same with progress and cancellation.
ArchiveJobResult run_archive_job(const ArchiveJob& job, const JobControl& control);

/// The thresholds DenoiseMethod::automatic runs (method threshold with these fields gives the
/// same result): its scheme, mode, rule and shifts.
DenoiseOptions automatic_denoise_options() noexcept;

// ---- import and export ---------------------------------------------------------------------

struct ImportJob {
    /// BVH files, and folders searched recursively for *.bvh (in sorted order). A file names its
    /// clip by stem; a file found in a folder by its path below the folder, '/' turned into '_'.
    std::vector<std::filesystem::path> inputs{};
    std::filesystem::path out{};      ///< the new archive
    Precision precision = Precision::f32;  ///< of the stored rotations
    Compression compression{};        ///< of the rotations (default: unfiltered)
    bool overwrite = false;
    /// false: a file that cannot be read is reported (JobObserver::skipped) and skipped; true:
    /// the job fails on the first one, importing nothing.
    bool strict = false;
    std::uint64_t max_bvh_bytes = std::uint64_t(1) << 30;  ///< a larger file is refused (skipped)
    int threads = 0;                  ///< files parsed in parallel (0: all cores)
};
struct ImportResult {
    std::size_t clips = 0, skipped = 0;  ///< clips imported, files skipped
    std::size_t frames = 0;              ///< frames imported, over every clip
    std::size_t max_joints = 0;
};
/// FileError when no file can be imported (or, strict, when one cannot), when two files would
/// name the same clip, or when an input is missing.
ImportResult import_bvh(const ImportJob& job, const JobControl& control = {});

struct ExportJob {
    std::filesystem::path in{};     ///< an archive made by import (clips keep their BVH hierarchy)
    std::filesystem::path out_dir{};  ///< <out_dir>/<clip>.bvh; created if missing
    std::vector<std::string> clips{}; ///< empty: every clip
    bool overwrite = false;         ///< replace existing BVH files
    std::size_t block_frames = 0;   ///< clips longer than this are written in blocks (0: about 64 MiB of motion)
    int threads = 0;
};
struct ExportResult {
    std::size_t clips = 0;
};
/// Writes every selected clip back as BVH; the whole set appears or nothing does.
ExportResult export_bvh(const ExportJob& job, const JobControl& control = {});

// ---- resampling and features of an archive ------------------------------------------------

struct ResampleJob {
    std::filesystem::path in{}, out{};
    double rate = 0;                 ///< Hz, finite and > 0
    Interp method = Interp::squad;
    bool overwrite = false;
    std::vector<std::string> clips{};  ///< empty: every clip
    Exec exec{};
};
struct ResampleJobResult {
    std::size_t clips = 0;
    std::size_t dropped_wavelets = 0;  ///< stale wavelet groups not carried
};
/// Every selected clip at `rate` Hz (resample() per clip; translations linearly; frame_rate
/// updated; a stale wavelet group dropped), bitwise what `qlift resample` writes.
ResampleJobResult resample_archive(const ResampleJob& job, const JobControl& control = {});

struct FeaturesJob {
    std::filesystem::path in{};
    std::filesystem::path out{};      ///< *.csv: CSV with a header row; otherwise HDF5
    /// scheme, levels, rate, method, frame, all_statistics, window (> 0: one row per window),
    /// hop (0: the window), exec.
    FeaturesOptions options{};
    bool overwrite = false;
    std::vector<std::string> clips{};  ///< empty: every clip; they must share one skeleton
};
struct FeaturesJobResult {
    std::size_t clips = 0, rows = 0, columns = 0;
    std::size_t short_clips = 0;  ///< clips (or windows) decomposed into fewer levels than asked
};
/// The features table of every selected clip (features() per clip), written as `qlift features` does.
FeaturesJobResult features_archive(const FeaturesJob& job, const JobControl& control = {});

// ---- compressed archives ------------------------------------------------------------------

/// Every selected clip's rotations and translations as one codec stream within `bound` on every
/// joint and frame (docs/archive-format.md#compressed-clips): /clips/<name>/compressed replaces
/// rotations, translations and the wavelet group; every other dataset is carried through. The
/// error metric's skeleton is the clip's: parents, offsets, and the position components its
/// channels name (a joint's local translation is its offset with those components replaced by
/// the channels). Bytes identical for any thread count. InputError: a bound not finite or <= 0
/// (OptionError naming precision, shell or unit; max_angle: not finite or < 0), a shell-bound clip without parents
/// or offsets, a skeleton the codec refuses (zero-length bones), translations where the clip has
/// no position channel, a clip compressed already (compress the original, or decompress it).
struct CompressJob {
    std::filesystem::path in{}, out{};
    ClipBound bound{};  ///< engine/api/clip_codec.hpp: max_angle_deg > 0 bounds the rotations' angles instead of the shell
    bool overwrite = false;
    std::vector<std::string> clips{};  ///< empty: every clip
    int threads = 0;                   ///< blocks encoded in parallel (0: all cores)
    std::size_t block_frames = 0;      ///< frames per codec block (0: the codec's default)
};
struct CompressJobResult {
    std::size_t clips = 0, frames = 0;
    std::size_t stored_bytes = 0;   ///< the streams
    std::size_t float32_bytes = 0;  ///< the rotations and translations as float32 (28 B per joint and frame)
    std::size_t input_bytes = 0;    ///< the input's rotations and translations as stored
    double max_error_cm = 0, max_angle_deg = 0;  ///< the largest errors the encoder measured
};
CompressJobResult compress_archive(const CompressJob& job, const JobControl& control = {});

/// Every selected clip as an ordinary one: a compressed clip's rotations in the precision its
/// stream states (stored with `compression`, default unfiltered) and translations float64, bit for
/// bit what Archive::rotations decodes; other clips copied as they are.
struct DecompressJob {
    std::filesystem::path in{}, out{};
    std::optional<Compression> compression{};
    bool overwrite = false;
    std::vector<std::string> clips{};
    int threads = 0;  ///< clips decoded in parallel (0: all cores)
    std::size_t block_frames = 0;  ///< clips longer than this are decoded in blocks (0: about 64 MiB of them as float64)
};
struct DecompressJobResult {
    std::size_t clips = 0, decoded = 0;  ///< clips written, of them compressed ones decoded
};
DecompressJobResult decompress_archive(const DecompressJob& job, const JobControl& control = {});

// ---- sharded archives ---------------------------------------------------------------------

/// `in` — any archive; a sharded one (docs/archive-format.md#sharded-archives: its clips external
/// links into IN.shards/<rank>.h5) among them — written to `out` as one self-contained file
/// (atomically): every clip copied as it is stored, links followed, compressed streams kept.
/// Returns the clips copied. FileError for a link that dangles (a shard missing), naming it.
std::size_t repack_archive(const std::filesystem::path& in, const std::filesystem::path& out, bool overwrite = false);

// ---- small helpers the command shares -----------------------------------------------------

/// The named clips of `archive` in the order given (every clip, sorted, when `names` is
/// empty); FileError for an unknown or repeated name, or an archive without clips.
std::vector<std::string> select_clips(const Archive& archive, const std::vector<std::string>& names);

}  // namespace qlift
