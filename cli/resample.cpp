// qlift resample IN OUT --rate HZ [--method slerp|squad|bezier]: the public API's
// resample_archive (engine/api/jobs.hpp) with a progress display and a summary.

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <optional>

#include "cli/analysis_commands.hpp"
#include "cli/commands.hpp"
#include "cli/common.hpp"
#include "cli/options.hpp"

namespace qlift::cli {
namespace {

CLI::Validator positive_number(const char* unit, double hi) {
    return CLI::Validator(
        [=](std::string& s) -> std::string {
            char* end = nullptr;
            const double v = std::strtod(s.c_str(), &end);
            if (s.empty() || end == s.c_str() || *end != '\0')
                return "'" + s + "' is not a number; expected " + unit + " > 0";
            if (!std::isfinite(v) || v <= 0 || v > hi)
                return s + " is out of range; expected " + unit + " > 0 and at most " + std::to_string(long(hi));
            return {};
        },
        unit, "positive number");
}

struct ResampleArgs {
    std::string in, out, method = "squad";
    double rate = 0;
    bool force = false;
    Selection sel;
    ExecOptions exec;
};

class Display : public JobObserver {
public:
    explicit Display(double rate) : rate_(rate) {}
    void started(std::size_t clips) override { bar_.emplace(clips, "clips"); }
    void clip_done(const JobClip& c) override {
        char buf[160];
        std::snprintf(buf, sizeof buf, ": %zu frames at %.6g Hz -> %zu at %.6g Hz%s", c.frames, c.frame_rate, c.frames_out,
                      rate_, c.dropped_wavelet ? " (wavelet group dropped)" : "");
        bar_->step(bare_or_quoted(c.clip) + buf);
    }
    void finish() {
        if (bar_) bar_->finish();
    }

private:
    double rate_;
    std::optional<Progress> bar_;
};

void run(const ResampleArgs& a) {
    ResampleJob r;
    r.in = a.in;
    r.out = a.out;
    r.rate = a.rate;
    r.method = *parse_interp(a.method);  // checked by CLI11
    r.overwrite = a.force;
    r.clips = a.sel.clips;
    r.exec = resolve(a.exec);
    Display d(a.rate);
    const ResampleJobResult res = resample_archive(r, command_control(&d));
    d.finish();
    std::printf("resampled %zu clip%s to %.6g Hz (%s)%s into %s\n", res.clips, res.clips == 1 ? "" : "s", a.rate,
                a.method.c_str(),
                res.dropped_wavelets ? ("; " + std::to_string(res.dropped_wavelets) +
                                        " stale wavelet group(s) dropped (decompose again at the new rate)")
                                           .c_str()
                                     : "",
                a.out.c_str());
}

}  // namespace

CLI::Validator positive_hz() { return positive_number("Hz", 1e6); }
CLI::Validator positive_seconds() { return positive_number("seconds", 1e9); }

RegisteredCommand add_resample_command(CLI::App& app) {
    auto a = std::make_shared<ResampleArgs>();
    CLI::App* cmd = app.add_subcommand(
        "resample", "Resample every clip to another frame rate (slerp, squad or Bezier, paper section IV); translations\n"
                    "linearly; frame_rate updated; a stale wavelet group is dropped");
    cmd->add_option("IN", a->in, "Input archive")->required();
    cmd->add_option("OUT", a->out, "Output archive")->required();
    cmd->add_option("--rate", a->rate, "Output frame rate in Hz; frame k is at time k/rate, up to the last input frame")
        ->required()
        ->check(positive_hz());
    cmd->add_option("--method", a->method,
                    "Interpolation: slerp, squad (smooth, exact on uniform rotations; the most accurate 120->30->120 Hz\n"
                    "round trip measured) or bezier (the paper's Shoemake-Bezier)")
        ->capture_default_str()
        ->check(CLI::IsMember({"slerp", "squad", "bezier"}));
    cmd->add_option("--clip", a->sel.clips, "Only this clip (repeat for several; default: every clip)");
    cmd->add_flag("--force", a->force, "Overwrite OUT if it exists");
    add_exec_options(cmd, a->exec, true);
    cmd->footer("Example:\n  qlift resample motions.h5 motions30.h5 --rate 30 --method squad");
    return registered(cmd, a, [](const auto& args) { run(args); });
}

}  // namespace qlift::cli
