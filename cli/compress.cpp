// qlift compress IN OUT --precision P [--shell S] [--unit U] [--max-angle DEG] and qlift
// decompress IN OUT: the public API's compress_archive / decompress_archive (engine/api/jobs.hpp)
// with a progress display and a summary.

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <optional>
#include <string>

#include "cli/commands.hpp"
#include "cli/common.hpp"
#include "cli/options.hpp"

namespace qlift::cli {
namespace {

/// A finite number > 0 ("'x' is not a number", "0 is out of range").
CLI::Validator finite_positive(const char* what) {
    return CLI::Validator(
        [=](std::string& s) -> std::string {
            char* end = nullptr;
            const double v = std::strtod(s.c_str(), &end);
            if (s.empty() || end == s.c_str() || *end != '\0') return "'" + s + "' is not a number; expected " + what;
            if (!std::isfinite(v) || v <= 0) return s + " is out of range; expected " + what;
            return {};
        },
        what, "finite positive");
}

std::string bytes_text(double b) {
    char buf[32];
    if (b < 1e3) std::snprintf(buf, sizeof buf, "%.0f B", b);
    else if (b < 1e6) std::snprintf(buf, sizeof buf, "%.3g kB", b / 1e3);
    else if (b < 1e9) std::snprintf(buf, sizeof buf, "%.3g MB", b / 1e6);
    else std::snprintf(buf, sizeof buf, "%.3g GB", b / 1e9);
    return buf;
}

std::string number(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.6g", v);
    return buf;
}

std::string ratio_text(double raw, double stored) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.3g:1", stored > 0 ? raw / stored : 0.0);
    return buf;
}

struct CompressArgs {
    std::string in, out;
    double precision = 0;
    double shell = 3.0;
    std::string unit = "cm";
    double max_angle = 0;
    bool max_angle_given = false;
    bool force = false;
    std::size_t block_frames = 0;
    Selection sel;
    ExecOptions exec;
};

class CompressDisplay : public JobObserver {
public:
    void started(std::size_t clips) override { bar_.emplace(clips, "clips"); }
    void clip_done(const JobClip& c) override {
        char buf[200];
        std::snprintf(buf, sizeof buf, ": %zu frames x %zu joints, %s (%s against float32), max error %.3g cm, %.3g deg",
                      c.frames, c.joints, bytes_text(double(c.stored_bytes)).c_str(),
                      ratio_text(28.0 * double(c.frames) * double(c.joints), double(c.stored_bytes)).c_str(),
                      c.max_error_cm, c.max_angle_deg);
        bar_->step(c.clip + buf);
    }
    void finish() {
        if (bar_) bar_->finish();
    }

private:
    std::optional<Progress> bar_;
};

void run_compress(const CompressArgs& a) {
    CompressJob j;
    j.in = a.in;
    j.out = a.out;
    j.bound.precision_cm = a.precision;
    j.bound.shell_cm = a.shell;
    j.bound.unit_cm = *unit_cm(a.unit);  // checked by the option
    j.bound.max_angle_deg = a.max_angle_given ? a.max_angle : 0;
    j.overwrite = a.force;
    j.clips = a.sel.clips;
    j.threads = a.exec.threads;
    j.block_frames = a.block_frames;
    CompressDisplay d;
    const CompressJobResult r = compress_archive(j, command_control(&d));
    d.finish();
    const std::string bound = a.max_angle_given
                                  ? "rotations within " + number(a.max_angle) + " deg, translations within " +
                                        number(a.precision) + " cm"
                                  : "shell bound " + number(a.precision) + " cm at " + number(a.shell) + " cm";
    std::printf("compressed %zu clip%s (%zu frames; %s; unit %s) into %s: %s stored, %s against float32 rotations + "
                "translations (%s), %s against the input as stored (%s); max error measured %.3g cm, %.3g deg\n",
                r.clips, r.clips == 1 ? "" : "s", r.frames, bound.c_str(), a.unit.c_str(), a.out.c_str(),
                bytes_text(double(r.stored_bytes)).c_str(), ratio_text(double(r.float32_bytes), double(r.stored_bytes)).c_str(),
                bytes_text(double(r.float32_bytes)).c_str(), ratio_text(double(r.input_bytes), double(r.stored_bytes)).c_str(),
                bytes_text(double(r.input_bytes)).c_str(), r.max_error_cm, r.max_angle_deg);
}

struct DecompressArgs {
    std::string in, out;
    std::string compression;
    bool force = false;
    std::size_t block_frames = 0;
    Selection sel;
    ExecOptions exec;
};

class DecompressDisplay : public JobObserver {
public:
    void started(std::size_t clips) override { bar_.emplace(clips, "clips"); }
    void clip_done(const JobClip& c) override {
        bar_->step(c.clip + ": " + std::to_string(c.frames) + " frames x " + std::to_string(c.joints) + " joints" +
                   (c.decoded ? ", decoded" : ", not compressed (copied)"));
    }
    void finish() {
        if (bar_) bar_->finish();
    }

private:
    std::optional<Progress> bar_;
};

void run_decompress(const DecompressArgs& a) {
    DecompressJob j;
    j.in = a.in;
    j.out = a.out;
    if (!a.compression.empty()) j.compression = Compression::parse(a.compression);  // checked by the option
    j.overwrite = a.force;
    j.clips = a.sel.clips;
    j.threads = a.exec.threads;
    j.block_frames = a.block_frames;
    DecompressDisplay d;
    const DecompressJobResult r = decompress_archive(j, command_control(&d));
    d.finish();
    std::printf("decompressed %zu clip%s (%zu copied as they were) into %s\n", r.decoded, r.decoded == 1 ? "" : "s",
                r.clips - r.decoded, a.out.c_str());
}

}  // namespace

RegisteredCommand add_compress_command(CLI::App& app) {
    auto a = std::make_shared<CompressArgs>();
    CLI::App* cmd = app.add_subcommand(
        "compress",
        "Store each clip's rotations and translations as one compressed stream within an error bound that holds on\n"
        "every joint and frame; every command (and Python's Archive) reads such clips as if they were stored whole");
    cmd->add_option("IN", a->in, "Input archive")->required();
    cmd->add_option("OUT", a->out, "Output archive")->required();
    cmd->add_option("--precision", a->precision,
                    "The bound in cm. Shell bound (the default): for every joint and frame, the three virtual vertices\n"
                    "at --shell cm along the joint's local x, y and z axes, carried through the whole hierarchy\n"
                    "(offsets and translations) to object space, move by at most P cm (ACL's error metric). With\n"
                    "--max-angle: the largest error of each translation component, in cm")
        ->required()
        ->check(finite_positive("a finite number of cm > 0"));
    cmd->add_option("--shell", a->shell, "Distance of the virtual vertices from each joint, in cm")
        ->capture_default_str()
        ->check(finite_positive("a finite number of cm > 0"));
    cmd->add_option("--unit", a->unit,
                    "What one unit of the clips' offsets and translations is (BVH files do not say): cm, mm, m, in, or\n"
                    "a factor (cm per unit; e.g. 5.644 for CMU files, 2.54/0.45). It turns the data into cm for the\n"
                    "bound and is stored with the stream")
        ->capture_default_str()
        ->check(CLI::Validator(
            [](std::string& s) -> std::string {
                return unit_cm(s) ? std::string() : "'" + s + "' is not a unit; expected cm, mm, m, in or a finite factor > 0";
            },
            "cm|mm|m|in|FACTOR", "unit"));
    cmd->add_option_function<double>(
           "--max-angle",
           [a](double v) {
               a->max_angle = v;
               a->max_angle_given = true;
           },
           "Bound each joint's local rotation error by DEG degrees instead of the shell bound (for data without a\n"
           "meaningful skeleton: no offsets or parents); --precision then bounds the translations")
        ->check(finite_positive("a finite number of degrees > 0"));
    cmd->add_option("--clip", a->sel.clips, "Only this clip (repeat for several; default: every clip)");
    cmd->add_flag("--force", a->force, "Overwrite OUT if it exists");
    cmd->add_option("--block-frames", a->block_frames,
                    "Frames per independently decodable block of the stream: a power of two from 2 to 4096 (0: the\n"
                    "codec's default); a frame range decodes only its blocks")
        ->capture_default_str()
        ->check(CLI::Validator(
            [](std::string& s) -> std::string {
                char* end = nullptr;
                const unsigned long long v = std::strtoull(s.c_str(), &end, 10);
                const bool ok = !s.empty() && s[0] != '-' && *end == '\0' &&
                                (v == 0 || (v >= 2 && v <= 4096 && (v & (v - 1)) == 0));
                return ok ? std::string() : s + " is not a power of two from 2 to 4096 (or 0)";
            },
            "N", "power of two"));
    add_exec_options(cmd, a->exec, false);
    cmd->footer(
        "Every other dataset of a clip (joint_names, parents, offsets, channels, user data) is kept; its wavelet group\n"
        "is dropped. The metric's skeleton is the clip's: parents, offsets, and the position channels that replace\n"
        "offset components (a joint's local translation is its offset with the components it has Xposition,\n"
        "Yposition, Zposition channels for replaced by them). A clip compressed already is refused (compress the\n"
        "original). The bytes are the same for any --threads.\n"
        "Examples:\n"
        "  qlift compress motions.h5 small.h5 --precision 0.01\n"
        "  qlift compress cmu.h5 small.h5 --precision 0.1 --unit 5.644     # CMU units: 1/0.45 inch\n"
        "  qlift compress points.h5 small.h5 --precision 0.1 --max-angle 0.05");
    return registered(cmd, a, [](const auto& args) { run_compress(args); });
}

RegisteredCommand add_decompress_command(CLI::App& app) {
    auto a = std::make_shared<DecompressArgs>();
    CLI::App* cmd = app.add_subcommand(
        "decompress", "Write each compressed clip as an ordinary one: rotations in the precision the stream states,\n"
                      "translations float64, bit for bit what reading the compressed clip gives");
    cmd->add_option("IN", a->in, "Input archive")->required();
    cmd->add_option("OUT", a->out, "Output archive")->required();
    cmd->add_option("--clip", a->sel.clips, "Only this clip (repeat for several; default: every clip)");
    cmd->add_flag("--force", a->force, "Overwrite OUT if it exists");
    add_compression_option(cmd, a->compression,
                           "Storage of the rotations written: none, deflate or deflate:1..9 (shuffle + deflate;\n"
                           "default: none; README \"Storage\")");
    cmd->add_option("--block-frames", a->block_frames,
                    "Decode a clip longer than N frames in blocks of N frames (memory then follows N, not the clip; the\n"
                    "values are the same); 0: blocks of about 64 MiB")
        ->capture_default_str()
        ->check(whole_number(0, -1));
    add_exec_options(cmd, a->exec, false);
    cmd->footer("Clips that are not compressed are copied as they are.\nExample:\n  qlift decompress small.h5 motions.h5");
    return registered(cmd, a, [](const auto& args) { run_decompress(args); });
}

}  // namespace qlift::cli
