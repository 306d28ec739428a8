// qlift info, decompose, reconstruct, denoise. The three transforms are one job of the jobs
// layer (engine/jobs/archive_transform.hpp); here they are given their arguments, a progress
// display and a summary line.

#include <optional>
#include <string>

#include "cli/commands.hpp"
#include "engine/jobs/archive_transform.hpp"
#include "io/compression.hpp"

namespace qlift::cli {
namespace {

const char* plural(std::size_t n) { return n == 1 ? "" : "s"; }

std::string renormalized(std::size_t off_unit) {
    return off_unit ? "; " + std::to_string(off_unit) + " off-unit quaternions renormalized" : std::string();
}

// The job's progress on stderr: a bar of clips, and one of the blocks of a long clip.
class ProgressDisplay : public jobs::TransformProgress {
public:
    explicit ProgressDisplay(jobs::Operation op) : op_(op) {}
    void started(std::size_t clips) override { clips_.emplace(clips, "clips"); }
    void blocks_started(const std::string& clip, std::size_t blocks) override {
        blocks_.emplace(blocks, "blocks of clip '" + clip + "'");
    }
    void block_done(const std::string& clip, const FrameBlock& b) override {
        blocks_->step(clip + ": frames " + std::to_string(b.first) + " to " + std::to_string(b.last));
    }
    void blocks_finished(const std::string&) override {
        blocks_->finish();
        blocks_.reset();
    }
    void clip_done(const jobs::ClipResult& r) override {
        switch (op_) {
        case jobs::Operation::decompose:
            clips_->step(r.clip + ": " + std::string(scheme_name(r.scheme)) + ", " + std::to_string(r.levels) + " levels");
            break;
        case jobs::Operation::reconstruct: clips_->step(r.clip + ": reconstructed"); break;
        case jobs::Operation::denoise:
            clips_->step(r.clip + ": " + std::to_string(r.frames) + " frames x " + std::to_string(r.joints) +
                         " joints; rotation change mean " + degrees(r.change.mean) + ", max " + degrees(r.change.max));
            break;
        }
    }
    void finish() {
        if (clips_) clips_->finish();
    }

private:
    jobs::Operation op_;
    std::optional<Progress> clips_, blocks_;
};

jobs::TransformResult transform(jobs::Operation op, const TransformArgs& a) {
    jobs::TransformRequest r;
    r.op = op;
    if (op != jobs::Operation::reconstruct) r.scheme = scheme_or_throw(a.scheme);
    r.exec = resolve(a.exec);
    r.in = a.in;
    r.out = a.out;
    r.levels = a.levels;
    r.zero = a.zero;
    r.overwrite = a.force;
    r.renormalize = a.renormalize;
    r.block_frames = a.block_frames;
    r.clips = a.sel.clips;
    if (!a.compression.empty()) r.compression = io::parse_compression(a.compression);
    ProgressDisplay progress(op);
    const jobs::TransformResult result = jobs::transform_archive(r, &progress);
    progress.finish();
    return result;
}

}  // namespace

void run_info(const std::string& path, const Selection& sel) {
    const io::ArchiveReader in(path);
    const auto clips = selected_clips(in, sel);
    std::printf("%s: qlift archive, %zu clip%s\n", path.c_str(), clips.size(), plural(clips.size()));
    std::printf("  %-24s %8s %7s %9s %-9s %s\n", "clip", "frames", "joints", "rate(Hz)", "precision", "decomposition");
    for (const auto& c : clips) {
        const io::ClipInfo i = in.info(c);
        std::string wavelet = "-";
        if (i.wavelet) wavelet = i.wavelet->scheme + ", " + std::to_string(i.wavelet->levels) + " levels";
        std::printf("  %-24s %8zu %7zu %9.3f %-9s %s\n", c.c_str(), i.frames, i.joints, i.frame_rate,
                    std::string(io::precision_name(i.precision)).c_str(), wavelet.c_str());
    }
}

void run_decompose(const TransformArgs& a) {
    const auto r = transform(jobs::Operation::decompose, a);
    std::printf("decomposed %zu clip%s (%s, %d levels%s) into %s\n", r.clips, plural(r.clips), a.scheme.c_str(), a.levels,
                renormalized(r.off_unit).c_str(), a.out.c_str());
}

void run_reconstruct(const TransformArgs& a) {
    const auto r = transform(jobs::Operation::reconstruct, a);
    std::printf("reconstructed %zu clip%s%s into %s\n", r.clips, plural(r.clips),
                r.off_unit ? ("; " + std::to_string(r.off_unit) + " off-unit coefficients renormalized").c_str() : "",
                a.out.c_str());
}

void run_denoise(const TransformArgs& a) {
    const auto r = transform(jobs::Operation::denoise, a);
    std::printf("denoised %zu clip%s (%s, %d levels, finest %d zeroed%s; rotation change mean %s, max %s) into %s\n", r.clips,
                plural(r.clips), a.scheme.c_str(), a.levels, a.zero, renormalized(r.off_unit).c_str(),
                degrees(r.change.mean).c_str(), degrees(r.change.max).c_str(), a.out.c_str());
}

}  // namespace qlift::cli
