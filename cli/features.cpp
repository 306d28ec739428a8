// qlift features IN.h5 OUT.h5|OUT.csv: the public API's features_archive
// (engine/api/jobs.hpp) with a progress display and a summary.

#include <cstdio>
#include <memory>
#include <optional>

#include "cli/analysis_commands.hpp"
#include "cli/commands.hpp"
#include "cli/common.hpp"
#include "cli/options.hpp"

namespace qlift::cli {
namespace {

struct FeatureArgs {
    std::string in, out, scheme = "haar", method = "squad", frame = "both";
    int levels = 3;
    std::string statistics = "default";
    double rate = 30;
    std::optional<double> window, hop;
    bool force = false;
    Selection sel;
    ExecOptions exec;
};

class Display : public JobObserver {
public:
    void started(std::size_t clips) override { bar_.emplace(clips, "clips"); }
    void clip_done(const JobClip& c) override {
        bar_->step(bare_or_quoted(c.clip) + ": " + std::to_string(c.frames) + " frames, " + std::to_string(c.frames_out) +
                   " at the common rate, " + std::to_string(c.rows) + " row" + (c.rows == 1 ? "" : "s") + ", " +
                   std::to_string(c.levels) + " levels");
    }
    void finish() {
        if (bar_) bar_->finish();
    }

private:
    std::optional<Progress> bar_;
};

void run(const FeatureArgs& a) {
    FeaturesJob r;
    r.in = a.in;
    r.out = a.out;
    r.options.scheme = scheme_or_throw(a.scheme);
    r.options.levels = a.levels;
    r.options.rate = a.rate;
    r.options.method = *parse_interp(a.method);
    r.options.frame = a.frame == "local" ? JointFrame::local : a.frame == "root" ? JointFrame::root : JointFrame::both;
    r.options.all_statistics = a.statistics == "all";
    r.options.window = a.window.value_or(0);  // given: > 0 (positive_seconds)
    r.options.hop = a.hop.value_or(0);
    r.overwrite = a.force;
    r.clips = a.sel.clips;
    r.options.exec = resolve(a.exec);
    Display d;
    const FeaturesJobResult res = features_archive(r, command_control(&d));
    d.finish();
    std::printf("features of %zu clip%s: %zu row%s x %zu columns (%s, %d levels at %g Hz%s) into %s\n", res.clips,
                res.clips == 1 ? "" : "s", res.rows, res.rows == 1 ? "" : "s", res.columns, a.scheme.c_str(), a.levels, a.rate,
                res.short_clips ? ("; " + std::to_string(res.short_clips) + " clip(s) too short for every level").c_str() : "",
                a.out.c_str());
}

}  // namespace

RegisteredCommand add_features_command(CLI::App& app) {
    auto a = std::make_shared<FeatureArgs>();
    CLI::App* cmd = app.add_subcommand(
        "features", "Fixed-length recognition features per clip (or window): resample to a common rate, decompose,\n"
                    "statistics of detail angles per joint and level and of the coarse signal (README: Features)");
    cmd->add_option("IN", a->in, "Input archive (one skeleton)")->required();
    cmd->add_option("OUT", a->out, "Output: OUT.csv (CSV with a header row) or OUT.h5 (HDF5: features, columns, clip, ...)")
        ->required();
    cmd->add_option("--scheme", a->scheme, "Lifting scheme: haar or linear")
        ->capture_default_str()
        ->check(CLI::IsMember({"haar", "linear"}));
    cmd->add_option("--levels", a->levels, "Decomposition levels (a shorter clip uses the levels it allows)")
        ->capture_default_str()
        ->check(CLI::Range(1, 16));
    cmd->add_option("--rate", a->rate, "Common rate in Hz every clip is resampled to first (levels then mean the same Hz bands)")
        ->capture_default_str()
        ->check(positive_hz());
    cmd->add_option("--method", a->method, "Resampling curve: slerp, squad or bezier")
        ->capture_default_str()
        ->check(CLI::IsMember({"slerp", "squad", "bezier"}));
    cmd->add_option("--frame", a->frame,
                    "Joint rotations described: local (each relative to its parent, as stored), root (each non-root\n"
                    "joint relative to the root: columns <joint>@root/...) or both")
        ->capture_default_str()
        ->check(CLI::IsMember({"local", "root", "both"}));
    cmd->add_option("--statistics", a->statistics,
                    "default: every coarse statistic of every lane and the detail log_energy per level of the local\n"
                    "lanes (the set that recognized best, README: Features); all: every statistic of every lane")
        ->capture_default_str()
        ->check(CLI::IsMember({"default", "all"}));
    auto* win = cmd->add_option("--window", a->window, "One row per window of this many seconds (default: one row per clip)")
                    ->check(positive_seconds());
    cmd->add_option("--hop", a->hop, "Seconds between window starts (default: the window)")->check(positive_seconds())->needs(win);
    cmd->add_option("--clip", a->sel.clips, "Only this clip (repeat for several; default: every clip)");
    cmd->add_flag("--force", a->force, "Overwrite OUT if it exists");
    add_exec_options(cmd, a->exec, true);
    cmd->footer("Example:\n  qlift features motions.h5 features.csv --levels 4 --rate 30 --window 2 --hop 1");
    return registered(cmd, a, [](const auto& args) { run(args); });
}

}  // namespace qlift::cli
