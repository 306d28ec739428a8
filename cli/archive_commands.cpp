// qlift info, decompose, reconstruct, denoise. The three transforms are one job of the public
// API (run_archive_job, engine/api/qlift.hpp); here they are given their arguments, a progress
// display and a summary line.

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "cli/commands.hpp"
#include "cli/options.hpp"

namespace qlift::cli {
namespace {

const char* plural(std::size_t n) { return n == 1 ? "" : "s"; }

std::string number_text(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.4g", v);
    return buf;
}

std::string renormalized(std::size_t off_unit) {
    return off_unit ? "; " + std::to_string(off_unit) + " off-unit quaternions renormalized" : std::string();
}

// The job's progress on stderr: a bar of clips, and one of the blocks of a long clip.
class ProgressDisplay : public JobObserver {
public:
    explicit ProgressDisplay(ArchiveOperation op, bool thresholds = false, std::optional<FaultMode> faults = {})
        : op_(op), thresholds_(thresholds), faults_(faults && *faults != FaultMode::off ? faults : std::nullopt) {}
    void started(std::size_t clips) override { clips_.emplace(clips, "clips"); }
    void blocks_started(const std::string& clip, std::size_t blocks) override {
        blocks_.emplace(blocks, "blocks of clip " + in_quotes(clip));
    }
    void block_done(const std::string& clip, std::size_t first, std::size_t last) override {
        blocks_->step(bare_or_quoted(clip) + ": frames " + std::to_string(first) + " to " + std::to_string(last));
    }
    void blocks_finished(const std::string&) override {
        blocks_->finish();
        blocks_.reset();
    }
    void clip_done(const JobClip& r) override {
        switch (op_) {
        case ArchiveOperation::decompose:
            clips_->step(bare_or_quoted(r.clip) + ": " + std::string(scheme_name(r.scheme)) + ", " + std::to_string(r.levels) + " levels");
            break;
        case ArchiveOperation::reconstruct: clips_->step(bare_or_quoted(r.clip) + ": reconstructed"); break;
        case ArchiveOperation::edit:
            clips_->step(bare_or_quoted(r.clip) + ": " + std::to_string(r.frames) + " frames x " + std::to_string(r.joints) +
                         " joints; " + std::to_string(r.clamped) + " detail" + plural(r.clamped) +
                         " clamped at 180 deg; rotation change mean " + degrees(r.mean_change) + ", max " +
                         degrees(r.max_change));
            break;
        case ArchiveOperation::denoise:
            clips_->step(bare_or_quoted(r.clip) + ": " + std::to_string(r.frames) + " frames x " + std::to_string(r.joints) +
                         " joints; " + (thresholds_ ? "noise " + degrees(r.noise) + "; " : std::string()) +
                         (faults_ ? faults_summary(r.faults) + "; " : std::string()) +
                         (r.position_noise > 0 ? "position noise " + number_text(r.position_noise) + "; " : std::string()) +
                         "rotation change mean " + degrees(r.mean_change) + ", max " + degrees(r.max_change));
            if (faults_) found.push_back({r.clip, r.faults});
            break;
        }
    }
    void finish() {
        if (clips_) clips_->finish();
    }
    // "3 samples repaired (largest 21.4 deg)"; detect mode: "found".
    std::string faults_summary(const std::vector<FaultRepair>& f) const {
        std::size_t samples = 0;
        double largest = 0;
        for (const FaultRepair& x : f) samples += x.last - x.first + 1, largest = std::max(largest, x.angle);
        return std::to_string(samples) + " sample" + plural(samples) +
               (*faults_ == FaultMode::repair ? " repaired" : " found faulty") + " (largest " + degrees(largest) + ")";
    }
    struct ClipFaults {
        std::string clip;
        std::vector<FaultRepair> faults;
    };
    std::vector<ClipFaults> found;  // faults on: every clip's, in the order they finished

private:
    ArchiveOperation op_;
    bool thresholds_;
    std::optional<FaultMode> faults_;
    std::optional<Progress> clips_, blocks_;
};

// --report FILE.csv: one row per fault (clip, joint index, first and last frame, frames, the largest
// repair angle in degrees), clips in the order they finished, joints then frames within a clip.
template <class Clips>
void write_fault_report(const std::string& path, const Clips& clips) {
    std::FILE* f = std::fopen(path.c_str(), "w");
    if (!f) throw FileError("cannot write the fault report " + path + ": " + std::strerror(errno));
    std::fprintf(f, "clip,joint,first_frame,last_frame,frames,angle_deg\n");
    for (const auto& c : clips)
        for (const FaultRepair& x : c.faults)
            std::fprintf(f, "%s,%zu,%zu,%zu,%zu,%.6g\n", c.clip.c_str(), x.joint, x.first, x.last, x.last - x.first + 1,
                         x.angle * 180 / 3.14159265358979323846);
    if (std::fclose(f) != 0) throw FileError("cannot write the fault report " + path + ": " + std::strerror(errno));
}

// The job's DenoiseOptions from the arguments, but for exec (resolved by the caller); `thresholds`:
// a threshold denoising (the automatic default or what --threshold/--rule/--tau/--shifts ask).
DenoiseOptions options_of(ArchiveOperation op, const TransformArgs& a, bool& thresholds) {
    DenoiseOptions o;
    if (op != ArchiveOperation::reconstruct) o.scheme = scheme_or_throw(a.scheme);
    o.levels = a.levels;
    o.renormalize = a.renormalize;
    thresholds = false;
    if (op == ArchiveOperation::denoise && a.zero < 0) {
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
        if (!a.faults.empty()) o.faults = *parse_fault_mode(a.faults);  // checked by the option
        thresholds = true;
    } else if (op == ArchiveOperation::denoise) {
        o.method = DenoiseMethod::zero;
        o.zero = a.zero;
    }
    return o;
}

ArchiveJobResult transform(ArchiveOperation op, const TransformArgs& a) {
    ArchiveJob r;
    r.op = op;
    bool thresholds = false;
    r.options = options_of(op, a, thresholds);
    DenoiseOptions& o = r.options;
    o.exec = resolve(a.exec);
    r.in = a.in;
    r.out = a.out;
    if (op == ArchiveOperation::denoise) o.validate();
    if (op == ArchiveOperation::edit) r.gains = a.gains, r.joints = a.joints, r.coarse_gain = a.coarse_gain;
    r.rotations_only = a.rotations_only;
    r.overwrite = a.force;
    r.block_frames = a.block_frames;
    r.clips = a.sel.clips;
    if (!a.compression.empty()) r.compression = Compression::parse(a.compression);  // checked by the option
    const std::optional<FaultMode> faults =
        thresholds ? std::optional(o.faults.value_or(o.method == DenoiseMethod::automatic ? FaultMode::repair : FaultMode::off))
                   : std::nullopt;
    ProgressDisplay progress(op, thresholds, faults);
    JobControl control = command_control(&progress);
    std::vector<StageTime> stages;
    if (profile_requested()) control.stage_times = &stages;
    const auto t0 = std::chrono::steady_clock::now();
    const ArchiveJobResult result = run_archive_job(r, control);
    progress.finish();
    if (!a.report.empty()) write_fault_report(a.report, progress.found);
    if (control.stage_times)
        print_stage_times(stages, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    return result;
}

const char* precision_name(Precision p) { return p == Precision::f32 ? "float32" : "float64"; }


}  // namespace

void run_info(const std::string& path, const Selection& sel) {
    const Archive in(path);
    const auto clips = select_clips(in, sel.clips);
    std::printf("%s: qlift archive, %zu clip%s\n", escaped(path).c_str(), clips.size(), plural(clips.size()));
    std::printf("  %-24s %8s %7s %9s %-9s %s\n", "clip", "frames", "joints", "rate(Hz)", "precision", "decomposition");
    for (const auto& c : clips) {
        const ClipInfo i = in.info(c);
        std::string wavelet = "-";
        if (i.has_decomposition) wavelet = std::string(scheme_name(i.scheme)) + ", " + std::to_string(i.levels) + " levels";
        std::printf("  %-24s %8zu %7zu %9.3f %-9s %s\n", bare_or_quoted(c).c_str(), i.frames, i.joints, i.frame_rate,
                    precision_name(i.precision), wavelet.c_str());
        if (i.compressed) {  // a line of its own: the table of an uncompressed archive stays as it was
            const ClipBound& b = i.bound;
            const double raw = 28.0 * double(i.frames) * double(i.joints);
            std::string bound = b.max_angle_deg == 0
                                    ? "shell bound " + number_text(b.precision_cm) + " cm at " + number_text(b.shell_cm) + " cm"
                                    : "angle bound " + number_text(b.max_angle_deg) + " deg, translations " +
                                          number_text(b.precision_cm) + " cm";
            std::printf("  %-24s compressed: %zu bytes, %s:1 against float32 rotations + translations; %s; unit %s cm; "
                        "decodes to %s\n",
                        "", i.stored_bytes, number_text(i.stored_bytes ? raw / double(i.stored_bytes) : 0).c_str(),
                        bound.c_str(), number_text(b.unit_cm).c_str(), precision_name(i.precision));
        }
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
        const FaultMode faults =
            a.faults.empty() ? (automatic ? FaultMode::repair : FaultMode::off) : *parse_fault_mode(a.faults);
        const std::string found =
            faults == FaultMode::off ? std::string()
                                     : "; faults: " + std::to_string(r.fault_samples) + " sample" + plural(r.fault_samples) +
                                           (faults == FaultMode::repair ? " repaired" : " found") + " (largest " +
                                           degrees(r.max_fault) + ")";
        const std::string positions =
            r.position_axes ? "; estimated position noise " + number_text(r.position_noise) + " per axis (archive units)"
                            : std::string();
        std::printf("denoised %zu clip%s (%s%s, %s, %s thresholds by %s, %d shift%s%s; estimated noise %s per axis%s%s; "
                    "rotation change mean %s, max %s) into %s\n",
                    r.clips, plural(r.clips), automatic ? "automatic: " : "", scheme.c_str(), levels.c_str(), mode.c_str(),
                    rule.c_str(), shifts, plural(std::size_t(shifts)), renormalized(r.off_unit).c_str(),
                    degrees(r.noise).c_str(), positions.c_str(), found.c_str(), degrees(r.mean_change).c_str(),
                    degrees(r.max_change).c_str(), a.out.c_str());
        return;
    }
    const auto r = transform(ArchiveOperation::denoise, a);
    std::printf("denoised %zu clip%s (%s, %d levels, finest %d zeroed%s; rotation change mean %s, max %s) into %s\n", r.clips,
                plural(r.clips), a.scheme.c_str(), a.levels, a.zero, renormalized(r.off_unit).c_str(),
                degrees(r.mean_change).c_str(), degrees(r.max_change).c_str(), a.out.c_str());
}

void run_edit(const TransformArgs& a) {
    const auto r = transform(ArchiveOperation::edit, a);
    std::string gains;
    for (std::size_t j = 0; j < a.gains.size(); ++j)
        if (a.gains[j] != 1) gains += (gains.empty() ? "" : ",") + std::to_string(j + 1) + "=" + number_text(a.gains[j]);
    if (gains.empty()) gains = a.coarse_gain != 1 ? "details all 1" : "all 1";
    if (a.coarse_gain != 1) gains += ", coarse " + number_text(a.coarse_gain);
    const int levels = a.levels_given ? a.levels : int(a.gains.size());
    std::printf("edited %zu clip%s (%s, %d level%s, gains %s, %s; %zu detail%s clamped at 180 deg%s; rotation change mean %s, "
                "max %s) into %s\n",
                r.clips, plural(r.clips), a.scheme.c_str(), levels, plural(std::size_t(levels)), gains.c_str(),
                a.joints.empty() ? "every joint" : (std::to_string(a.joints.size()) + " joint" + plural(a.joints.size())).c_str(),
                r.clamped, plural(r.clamped), renormalized(r.off_unit).c_str(), degrees(r.mean_change).c_str(),
                degrees(r.max_change).c_str(), a.out.c_str());
}

RegisteredCommand add_info_command(CLI::App& app) {
    struct InfoArgs {
        std::string path;
        Selection sel;
    };
    auto a = std::make_shared<InfoArgs>();
    auto* cmd = app.add_subcommand("info", "List an archive's clips: frames, joints, rate, precision, decompositions");
    cmd->add_option("ARCHIVE", a->path, "Archive to describe")->required();
    cmd->add_option("--clip", a->sel.clips, "Only this clip (repeat for several)");
    cmd->footer("Example:\n  qlift info motions.h5 --clip subject01_walk");
    return registered(cmd, a, [](const InfoArgs& args) { run_info(args.path, args.sel); });
}

namespace {

// The subcommand with the options decompose, reconstruct and denoise share.
CLI::App* add_transform_command(CLI::App& app, ArchiveOperation op, const std::shared_ptr<TransformArgs>& args,
                                        const char* name, const char* about, const char* example) {
    auto* cmd = app.add_subcommand(name, about);
    cmd->add_option("IN", args->in, "Input archive")->required();
    cmd->add_option("OUT", args->out, "Output archive")->required();
    cmd->add_flag("--renormalize", args->renormalize,
                  op == ArchiveOperation::reconstruct
                      ? "Accept coefficients whose norm is off 1 by more than 0.001 (they are renormalized and counted)"
                      : "Accept rotations whose norm is off 1 by more than 0.001 (they are renormalized and counted)");
    if (op != ArchiveOperation::reconstruct) {
        cmd->add_option("--scheme", args->scheme, "Lifting scheme: haar (paper V.B) or linear (V.C)")->capture_default_str();
        auto* levels = cmd->add_option("--levels", args->levels,
                                       op == ArchiveOperation::denoise
                                           ? "Decomposition levels L; each needs at least 2 samples (required with\n"
                                             "--zero; default for thresholds: min(5, what the clip allows))"
                                       : op == ArchiveOperation::edit
                                           ? "Decomposition levels L; each needs at least 2 samples (default: the\n"
                                             "coarsest level given a --gain)"
                                           : "Decomposition levels L; each needs at least 2 samples")
                           ->check(whole_number(1, 64));
        if (op == ArchiveOperation::decompose) levels->required();
    }
    cmd->add_option("--clip", args->sel.clips, "Only this clip (repeat for several; default: every clip)");
    cmd->add_flag("--force", args->force, "Overwrite OUT if it exists");
    cmd->add_option("--block-frames", args->block_frames,
                    "Process a clip longer than N frames in blocks of about N frames, each with enough neighbouring\n"
                    "frames that the result is bitwise the same as in one piece; memory then follows N, not the\n"
                    "clip (0: blocks of about 64 MiB of rotations)")
        ->capture_default_str()
        ->check(whole_number(0, -1));
    add_compression_option(cmd, args->compression,
                           op == ArchiveOperation::decompose
                               ? "Storage of the wavelet groups: none, deflate or deflate:1..9 (shuffle + deflate;\n"
                                 "default: as the input's rotations are stored; README \"Storage\")"
                               : "Storage of the new rotations: none, deflate or deflate:1..9 (shuffle + deflate;\n"
                                 "default: as the input's rotations are stored; README \"Storage\")");
    add_exec_options(cmd, args->exec, true);
    cmd->footer(std::string("Example:\n  ") + example);
    return cmd;
}

}  // namespace

RegisteredCommand add_decompose_command(CLI::App& app) {
    auto a = std::make_shared<TransformArgs>();
    CLI::App* cmd = add_transform_command(app, ArchiveOperation::decompose, a, "decompose",
                                          "Write each clip's wavelet coefficients (group /clips/<name>/wavelet) to OUT",
                                          "qlift decompose motions.h5 coeffs.h5 --scheme linear --levels 6");
    return registered(cmd, a, run_decompose);
}

RegisteredCommand add_reconstruct_command(CLI::App& app) {
    auto a = std::make_shared<TransformArgs>();
    CLI::App* cmd = add_transform_command(app, ArchiveOperation::reconstruct, a, "reconstruct",
                                          "Rebuild each clip's rotations from its wavelet group (possibly edited)",
                                          "qlift reconstruct coeffs.h5 back.h5   # the scheme and levels are the stored ones");
    return registered(cmd, a, run_reconstruct);
}

RegisteredCommand add_denoise_command(CLI::App& app) {
    auto den = std::make_shared<TransformArgs>();
    CLI::App* cmd = add_transform_command(
        app, ArchiveOperation::denoise, den, "denoise",
        "Decompose, shrink the details by thresholds (default) or reset the finest K\n"
        "levels' details to the identity, reconstruct",
        "qlift denoise motions.h5 clean.h5   # the automatic default\n"
        "  qlift denoise motions.h5 clean.h5 --threshold soft --rule bayes --shifts 8\n"
        "  qlift denoise motions.h5 clean.h5 --scheme linear --levels 4 --zero 2   # the paper's");
    cmd->add_option("--zero", den->zero, "K: how many of the finest levels lose their details (0..L); the paper's\n"
                                         "denoiser. Without --zero and --threshold: the automatic default (soft\n"
                                         "thresholds by SURE, 1 shift, 4 at the ends; README \"Denoising\")")
        ->check(whole_number(0, 64));
    cmd->add_option("--threshold", den->threshold, "Shrink each detail's rotation angle instead: hard (below tau -> identity)\n"
                                                   "or soft (the angle shrunk by tau)")
        ->check(CLI::IsMember({"hard", "soft"}));
    cmd->add_option("--rule", den->rule, "How tau is chosen per joint and level from the estimated noise:\n"
                                         "universal (VisuShrink), sure (Stein's risk) or bayes (BayesShrink)")
        ->check(CLI::IsMember({"universal", "sure", "bayes"}));
    cmd->add_option("--tau", den->tau_degrees, "A fixed threshold in degrees, at every level (instead of --rule)")
        ->check(degrees_at_least_zero());
    cmd->add_option("--shifts", den->shifts, "Average the denoised results of N shifts of the signal (cycle spinning;\n"
                                             "1 to 2^L)")
        ->check(whole_number(1, 1 << 20));
    cmd->add_option("--faults", den->faults, "Capture faults (a joint turned for a frame or two, runs of held or identity\n"
                                             "frames), found from the estimated noise before the thresholds: off,\n"
                                             "detect (reported only) or repair (replaced by a smooth curve through the\n"
                                             "neighbouring frames). Default: repair for the automatic method, off with\n"
                                             "--threshold/--rule/--tau/--shifts; not with --zero")
        ->check(CLI::IsMember({"off", "detect", "repair"}));
    cmd->add_flag("--rotations-only", den->rotations_only,
                  "Leave the position channels (translations) as they are. By default the threshold methods\n"
                  "denoise them too, per axis, by the same scheme, levels and rule (--zero never changes them)");
    cmd->add_option("--report", den->report, "Write the faults found to this CSV file (clip, joint, first_frame,\n"
                                             "last_frame, frames, angle_deg: the largest repair)");
    RegisteredCommand r = registered(cmd, den, run_denoise);
    r.check = [den, cmd]() -> std::string {
        den->scheme_given = cmd->count("--scheme") > 0;
        den->levels_given = cmd->count("--levels") > 0;
        const bool zero = cmd->count("--zero") > 0;
        if (zero && !den->threshold.empty()) return "--zero and --threshold: give one of them";
        if (zero && !den->levels_given) return "--levels is required with --zero";
        for (const char* o : {"--rule", "--tau", "--shifts", "--report"})
            if (zero && cmd->count(o)) return std::string(o) + ": not with --zero (it applies to thresholds)";
        if (zero && cmd->count("--faults") && den->faults != "off")
            return "--faults " + den->faults + ": not with --zero (it applies to thresholds)";
        if (cmd->count("--rule") && cmd->count("--tau")) return "--tau and --rule: give one of them";
        if (!zero) den->zero = -1;
        if (cmd->count("--report") && den->faults == "off") return "--report: not with --faults off";
        // Each rank sees its own clips' faults only: the report is one process's.
        if (cmd->count("--report") && Cluster::from_environment().size() > 1)
            return "--report: not under mpirun with more than one rank (each rank knows only its clips' faults); "
                   "run the denoise with --report in one process";
        // What the options say of each other, given --levels (--zero 3 --levels 2, --levels 1
        // --shifts 3): DenoiseOptions::validate(), the check the job would run on each clip.
        try {
            bool thresholds = false;
            options_of(ArchiveOperation::denoise, *den, thresholds).validate();
        } catch (const OptionError& e) {
            return error_line(e);
        }
        return {};
    };
    return r;
}

namespace {

// --gain LEVEL=G[,LEVEL=G...] (repeatable) into gains[level - 1] (1 where not given); "" or a line
// saying what is wrong with a value.
std::string parse_gains(const std::vector<std::string>& specs, std::vector<double>& gains) {
    gains.clear();
    std::vector<bool> given;
    for (const std::string& spec : specs) {
        std::size_t at = 0;
        while (at <= spec.size()) {
            const std::size_t comma = std::min(spec.find(',', at), spec.size());
            const std::string item = spec.substr(at, comma - at);
            at = comma + 1;
            const std::size_t eq = item.find('=');
            const std::string bad = "--gain: '" + item + "' ";
            if (eq == std::string::npos) return bad + "is not LEVEL=G (a level 1 to 64, a gain >= 0; e.g. 1=1.5,2=1.2)";
            const std::string level = item.substr(0, eq), value = item.substr(eq + 1);
            if (level.empty() || level.find_first_not_of("0123456789") != std::string::npos || level.size() > 2 ||
                std::stoi(level) < 1 || std::stoi(level) > 64)
                return bad + "has level '" + level + "'; expected a level 1 to 64 (1 is the finest)";
            char* end = nullptr;
            const double g = std::strtod(value.c_str(), &end);
            if (value.empty() || *end != '\0' || !std::isfinite(g) || g < 0)
                return bad + "has gain '" + value + "'; expected a number >= 0 (1: unchanged, 0: the level's details reset)";
            const std::size_t j = std::size_t(std::stoi(level));
            if (gains.size() < j) gains.resize(j, 1.0), given.resize(j, false);
            if (given[j - 1]) return "--gain: level " + level + " is given twice";
            gains[j - 1] = g, given[j - 1] = true;
        }
    }
    if (gains.empty()) return "--gain: give at least one LEVEL=G";
    return {};
}

}  // namespace

RegisteredCommand add_edit_command(CLI::App& app) {
    auto a = std::make_shared<TransformArgs>();
    CLI::App* cmd = add_transform_command(
        app, ArchiveOperation::edit, a, "edit",
        "Decompose, scale each chosen level's detail rotations by a gain (> 1 enhances the\n"
        "motion in that band, < 1 calms it, 0 removes it), reconstruct",
        "qlift edit walk.h5 lively.h5 --gain 1=1.5,2=1.5          # exaggerate the finest two levels\n"
        "  qlift edit walk.h5 calm.h5 --gain 1=0.5,2=0.5 --joint LeftArm --joint RightArm\n"
        "  qlift edit walk.h5 same.h5 --gain 1=1                    # gains 1: the input bit for bit\n"
        "  qlift edit walk.h5 wide.h5 --levels 3 --coarse-gain 1.3  # the slow motion (below level 3) wider");
    cmd->add_option("--gain", a->gain_specs,
                    "LEVEL=G[,LEVEL=G...]: scale the rotation angle of every detail of LEVEL (1 is the finest)\n"
                    "about its own axis by G >= 0; levels not given keep gain 1. A detail turned past 180\n"
                    "degrees is clamped there (counted in the summary). Repeatable; --gain or --coarse-gain\n"
                    "is required");
    cmd->add_option("--coarse-gain", a->coarse_gain,
                    "G >= 0: scale the coarse signal's motion (what is left below the coarsest level, --levels\n"
                    "or the coarsest level given a --gain): each coarse sample's rotation away from the joint's\n"
                    "mean orientation over the clip is scaled by G about its own axis (1: unchanged, 0: the\n"
                    "coarse signal held at the mean pose, the detail levels' motion kept about it; past 180\n"
                    "degrees clamped and counted as the details are)");
    cmd->add_option("--joint", a->joints,
                    "Apply the gains to this joint only, by its name in joint_names (repeat for several;\n"
                    "default: every joint). The other joints are copied bit for bit");
    RegisteredCommand r = registered(cmd, a, run_edit);
    r.check = [a, cmd]() -> std::string {
        a->scheme_given = cmd->count("--scheme") > 0;
        a->levels_given = cmd->count("--levels") > 0;
        const bool coarse = cmd->count("--coarse-gain") > 0;
        if (a->gain_specs.empty() && !coarse) return "give --gain LEVEL=G (the details of a level) or --coarse-gain G";
        a->gains.clear();
        if (!a->gain_specs.empty())
            if (std::string e = parse_gains(a->gain_specs, a->gains); !e.empty()) return e;
        try {
            EditOptions o;
            o.scheme = scheme_or_throw(a->scheme);
            o.levels = a->levels_given ? a->levels : 0;
            o.gains = a->gains;
            o.coarse_gain = a->coarse_gain;
            o.validate();
        } catch (const OptionError& e) {
            return error_line(e);
        }
        return {};
    };
    return r;
}

}  // namespace qlift::cli
