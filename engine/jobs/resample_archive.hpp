#pragma once
// qlift resample as one call: every selected clip of an archive to another frame rate
// (engine/analysis/resample.hpp) into a new archive. Per clip: rotations resampled with the chosen curve,
// translations (if present, [frames, joints, 3]) linearly, frame_rate set to the new rate, every
// other member carried through unchanged — except a wavelet group, which describes the old
// frames and is dropped (a clip already at the rate is copied whole, its wavelet group kept).
// Clips are read and written in order and resampled in parallel; a clip is held in memory whole.

#include <cstddef>
#include <filesystem>
#include <string>
#include <vector>

#include "base/interp.hpp"
#include "engine/parallel/exec.hpp"

namespace qlift::jobs {

struct ResampleRequest {
    std::filesystem::path in, out;
    double rate = 0;                 ///< Hz, finite and > 0
    Interp method = Interp::squad;
    bool overwrite = false;
    std::vector<std::string> clips;  ///< empty: every clip
    Exec exec;                       ///< exec.threads: 0 = all cores
};

struct ResampledClip {
    std::string clip;
    std::size_t frames_in = 0, frames_out = 0, joints = 0;
    double rate_in = 0;
    bool translations = false;     ///< translations were resampled
    bool dropped_wavelet = false;  ///< the clip had a wavelet group, not carried
};

struct ResampleResult {
    std::size_t clips = 0;
    std::size_t dropped_wavelets = 0;
};

class ResampleProgress {
public:
    virtual ~ResampleProgress() = default;
    virtual void started(std::size_t /*clips*/) {}
    virtual void clip_done(const ResampledClip& /*clip*/) {}
};

/// Throws OptionError (a bad rate), FileError (an unknown clip, a malformed archive, an existing
/// output: OutputExists); no output is left.
ResampleResult resample_archive(const ResampleRequest& request, ResampleProgress* progress = nullptr);

}  // namespace qlift::jobs
