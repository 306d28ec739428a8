#pragma once
// qlift features as one call: the features of every selected clip of an archive
// (engine/analysis/features.hpp), one row per clip or per window, written as HDF5 or CSV
// (io/feature_table.hpp). Clips are read in order and computed in parallel; each clip's rows are
// written as soon as the clips before it are (the one-process row order, for any thread count),
// into a staging file that becomes the output only when every clip succeeded. Memory holds at
// most threads + 1 clips in flight and one block of the table's rows, whatever the clip count.
//
// All clips must share one skeleton (the same joint count and joint_names, or the same count
// where names are absent): columns are named by joint, and a row of another skeleton would not
// fit them. Otherwise an InputError names the first clip that differs.

#include <cstddef>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "engine/analysis/features.hpp"
#include "io/feature_table.hpp"

namespace qlift::jobs {

struct FeatureRequest {
    std::filesystem::path in, out;   ///< out: *.csv is CSV, anything else HDF5
    FeatureOptions options;
    /// false (the default set): every coarse statistic of every lane, and the detail log_energy
    /// of each level of the local (parent-relative) lanes; true: every statistic of every lane.
    bool all_statistics = false;
    std::optional<double> window;    ///< seconds: one row per window instead of per clip
    std::optional<double> hop;       ///< seconds between window starts (default: the window)
    bool overwrite = false;
    std::vector<std::string> clips;  ///< empty: every clip
    Exec exec;                       ///< exec.threads: 0 = all cores
    /// Set: the table is given here instead of written, and out is not looked at (a sharded run's
    /// rank, whose rows rank 0 gathers and writes: engine/api/jobs.cpp).
    io::FeatureTable* table_out = nullptr;
};

/// True for a *.csv path (any case): the table is CSV, else HDF5.
bool is_csv(const std::filesystem::path& p);

struct FeatureClip {
    std::string clip;
    std::size_t frames = 0, frames_at_rate = 0, rows = 0;
    int levels = 0;  ///< levels the clip (or its windows) allowed, <= options.levels
};

struct FeatureResult {
    std::size_t clips = 0, rows = 0, columns = 0;
    std::size_t short_clips = 0;  ///< clips (or windows) decomposed into fewer levels than asked
};

class FeatureProgress {
public:
    virtual ~FeatureProgress() = default;
    virtual void started(std::size_t /*clips*/) {}
    virtual void clip_done(const FeatureClip& /*clip*/) {}
};

/// Throws OptionError (a bad option), InputError (a window longer than a clip, mixed skeletons),
/// FileError (a malformed archive, an existing output: OutputExists, a write that fails: as soon as
/// the block of rows it belongs to is written); nothing is left at out then.
FeatureResult features_archive(const FeatureRequest& request, FeatureProgress* progress = nullptr);

}  // namespace qlift::jobs
