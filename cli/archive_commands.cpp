// qlift info, decompose, reconstruct, denoise. The three transforms are one job of the public
// API (run_archive_job, engine/api/qlift.hpp); here they are given their arguments, a progress
// display and a summary line.

#include <optional>
#include <string>

#include "cli/commands.hpp"

namespace qlift::cli {
namespace {

const char* plural(std::size_t n) { return n == 1 ? "" : "s"; }

std::string renormalized(std::size_t off_unit) {
    return off_unit ? "; " + std::to_string(off_unit) + " off-unit quaternions renormalized" : std::string();
}

// The job's progress on stderr: a bar of clips, and one of the blocks of a long clip.
class ProgressDisplay : public JobObserver {
public:
    explicit ProgressDisplay(ArchiveOperation op, bool thresholds = false) : op_(op), thresholds_(thresholds) {}
    void started(std::size_t clips) override { clips_.emplace(clips, "clips"); }
    void blocks_started(const std::string& clip, std::size_t blocks) override {
        blocks_.emplace(blocks, "blocks of clip '" + clip + "'");
    }
    void block_done(const std::string& clip, std::size_t first, std::size_t last) override {
        blocks_->step(clip + ": frames " + std::to_string(first) + " to " + std::to_string(last));
    }
    void blocks_finished(const std::string&) override {
        blocks_->finish();
        blocks_.reset();
    }
    void clip_done(const JobClip& r) override {
        switch (op_) {
        case ArchiveOperation::decompose:
            clips_->step(r.clip + ": " + std::string(scheme_name(r.scheme)) + ", " + std::to_string(r.levels) + " levels");
            break;
        case ArchiveOperation::reconstruct: clips_->step(r.clip + ": reconstructed"); break;
        case ArchiveOperation::denoise:
            clips_->step(r.clip + ": " + std::to_string(r.frames) + " frames x " + std::to_string(r.joints) +
                         " joints; " + (thresholds_ ? "noise " + degrees(r.noise) + "; " : std::string()) +
                         "rotation change mean " + degrees(r.mean_change) + ", max " + degrees(r.max_change));
            break;
        }
    }
    void finish() {
        if (clips_) clips_->finish();
    }

private:
    ArchiveOperation op_;
    bool thresholds_;
    std::optional<Progress> clips_, blocks_;
};

ArchiveJobResult transform(ArchiveOperation op, const TransformArgs& a) {
    ArchiveJob r;
    r.op = op;
    DenoiseOptions& o = r.options;
    if (op != ArchiveOperation::reconstruct) o.scheme = scheme_or_throw(a.scheme);
    o.exec = resolve(a.exec);
    o.levels = a.levels;
    o.renormalize = a.renormalize;
    r.in = a.in;
    r.out = a.out;
    bool thresholds = false;
    if (op == ArchiveOperation::denoise && a.zero < 0) {
        // Thresholds: the automatic default, or what --threshold/--rule/--tau/--shifts ask.
        const DenoiseOptions d = automatic_denoise_options();
        const bool automatic = a.threshold.empty() && a.rule.empty() && a.tau_degrees < 0 && a.shifts == 0;
        o.method = automatic ? DenoiseMethod::automatic : DenoiseMethod::threshold;
        o.mode = a.threshold.empty() ? d.mode : *parse_threshold_mode(a.threshold);
        o.rule = a.rule.empty() ? d.rule : *parse_threshold_rule(a.rule);
        o.tau = d.tau;
        if (a.tau_degrees >= 0) o.rule = ThresholdRule::fixed, o.tau = a.tau_degrees * 3.14159265358979323846 / 180;
        o.shifts = a.shifts > 0 ? a.shifts : d.shifts;
        if (!a.scheme_given) o.scheme = d.scheme;
        if (!a.levels_given) o.levels = 0;
        thresholds = true;
    } else if (op == ArchiveOperation::denoise) {
        o.method = DenoiseMethod::zero;
        o.zero = a.zero;
    }
    if (op == ArchiveOperation::denoise) o.validate();
    r.overwrite = a.force;
    r.block_frames = a.block_frames;
    r.clips = a.sel.clips;
    if (!a.compression.empty()) r.compression = Compression::parse(a.compression);  // checked by the option
    ProgressDisplay progress(op, thresholds);
    const ArchiveJobResult result = run_archive_job(r, command_control(&progress));
    progress.finish();
    return result;
}

const char* precision_name(Precision p) { return p == Precision::f32 ? "float32" : "float64"; }

}  // namespace

void run_info(const std::string& path, const Selection& sel) {
    const Archive in(path);
    const auto clips = select_clips(in, sel.clips);
    std::printf("%s: qlift archive, %zu clip%s\n", path.c_str(), clips.size(), plural(clips.size()));
    std::printf("  %-24s %8s %7s %9s %-9s %s\n", "clip", "frames", "joints", "rate(Hz)", "precision", "decomposition");
    for (const auto& c : clips) {
        const ClipInfo i = in.info(c);
        std::string wavelet = "-";
        if (i.has_decomposition) wavelet = std::string(scheme_name(i.scheme)) + ", " + std::to_string(i.levels) + " levels";
        std::printf("  %-24s %8zu %7zu %9.3f %-9s %s\n", c.c_str(), i.frames, i.joints, i.frame_rate,
                    precision_name(i.precision), wavelet.c_str());
    }
}

void run_decompose(const TransformArgs& a) {
    const auto r = transform(ArchiveOperation::decompose, a);
    std::printf("decomposed %zu clip%s (%s, %d levels%s) into %s\n", r.clips, plural(r.clips), a.scheme.c_str(), a.levels,
                renormalized(r.off_unit).c_str(), a.out.c_str());
}

void run_reconstruct(const TransformArgs& a) {
    const auto r = transform(ArchiveOperation::reconstruct, a);
    std::printf("reconstructed %zu clip%s%s into %s\n", r.clips, plural(r.clips),
                r.off_unit ? ("; " + std::to_string(r.off_unit) + " off-unit coefficients renormalized").c_str() : "",
                a.out.c_str());
}

void run_denoise(const TransformArgs& a) {
    if (a.zero < 0) {
        const auto r = transform(ArchiveOperation::denoise, a);
        const DenoiseOptions d = automatic_denoise_options();
        const bool automatic = a.threshold.empty() && a.rule.empty() && a.tau_degrees < 0 && a.shifts == 0;
        const std::string scheme = a.scheme_given ? a.scheme : std::string(scheme_name(d.scheme));
        const std::string levels = a.levels_given ? std::to_string(a.levels) + " levels" : "default levels";
        const std::string mode = a.threshold.empty() ? std::string(threshold_mode_name(d.mode)) : a.threshold;
        const std::string rule = a.tau_degrees >= 0 ? "tau " + degrees(a.tau_degrees * 3.14159265358979323846 / 180)
                                 : a.rule.empty()   ? std::string(threshold_rule_name(d.rule))
                                                    : a.rule;
        const int shifts = a.shifts > 0 ? a.shifts : d.shifts;
        std::printf("denoised %zu clip%s (%s%s, %s, %s thresholds by %s, %d shift%s%s; estimated noise %s per axis; "
                    "rotation change mean %s, max %s) into %s\n",
                    r.clips, plural(r.clips), automatic ? "automatic: " : "", scheme.c_str(), levels.c_str(), mode.c_str(),
                    rule.c_str(), shifts, plural(std::size_t(shifts)), renormalized(r.off_unit).c_str(),
                    degrees(r.noise).c_str(), degrees(r.mean_change).c_str(), degrees(r.max_change).c_str(), a.out.c_str());
        return;
    }
    const auto r = transform(ArchiveOperation::denoise, a);
    std::printf("denoised %zu clip%s (%s, %d levels, finest %d zeroed%s; rotation change mean %s, max %s) into %s\n", r.clips,
                plural(r.clips), a.scheme.c_str(), a.levels, a.zero, renormalized(r.off_unit).c_str(),
                degrees(r.mean_change).c_str(), degrees(r.max_change).c_str(), a.out.c_str());
}

}  // namespace qlift::cli
