#include "cli/common.hpp"

#include <unistd.h>

#include <cstdio>
#include <cstdlib>


namespace qlift::cli {

namespace {
Cluster launch;  // a cluster of one until main joins the launch
}  // namespace

void set_cluster(const Cluster& c) noexcept { launch = c; }
const Cluster& cluster() noexcept { return launch; }

Exec resolve(const ExecOptions& o) {
    Exec e;
    e.threads = o.threads;
    // The library reads no environment variable: the command asks for $QLIFT_ARCH itself.
    e.arch = o.arch.empty() ? arch_from_environment() : resolve_arch(o.arch);
    return e;
}

std::string flag(Option o) {
    switch (o) {
        case Option::clips: return "--clip";
        case Option::overwrite: return "--force";
        case Option::gains: return "--gain";
        case Option::joints: return "--joint";
        case Option::max_bvh_bytes: return "qlift import --max-bvh-mib N";
        default: break;
    }
    std::string name = std::string("--") + option_name(o);
    for (char& c : name)
        if (c == '_') c = '-';
    return name;
}

std::string error_line(const std::exception& e) {
    if (const auto* o = dynamic_cast<const OptionError*>(&e)) return o->phrased_with(flag);
    if (const auto* x = dynamic_cast<const OutputExists*>(&e)) {
        const std::string path = x->path.string();
        if (!x->replaceable) return path + ": exists and " + x->why + ": never replaced, even with " + flag(Option::overwrite);
        return path + ": " + (x->why.empty() ? std::string("exists") : x->why) + " (use " + flag(Option::overwrite) +
               " to overwrite)";
    }
    if (const auto* h = dynamic_cast<const OptionHint*>(&e)) return h->line.phrased(flag);
    return e.what();
}

Scheme scheme_or_throw(const std::string& name) {
    if (auto s = parse_scheme(name)) return *s;
    throw UserError("unknown scheme '" + name + "' (expected haar or linear)");
}

std::string degrees(double radians) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.4g deg", radians * 180 / 3.14159265358979323846);
    return buf;
}

Progress::Progress(std::size_t total, std::string unit)
    : total_(total), unit_(std::move(unit)), tty_(::isatty(STDERR_FILENO) == 1) {}

void Progress::draw() {
    constexpr int width = 30;
    const int filled = total_ ? int(width * done_ / total_) : width;
    std::fprintf(stderr, "\r[%-*s] %zu/%zu %s", width, std::string(std::size_t(filled), '#').c_str(), done_, total_,
                 unit_.c_str());
    std::fflush(stderr);
    drawn_ = true;
}

void Progress::step(const std::string& line) {
    ++done_;
    if (cluster().rank() != 0) return;  // rank 0 shows its share's progress; the others are quiet
    if (tty_) draw();
    else if (total_ <= 20) std::fprintf(stderr, "[%zu/%zu] %s\n", done_, total_, line.c_str());
}

void Progress::note(const std::string& line) {
    if (drawn_) std::fprintf(stderr, "\r\033[K");
    std::fprintf(stderr, "%s\n", line.c_str());
    if (drawn_) draw();
}

void Progress::finish() {
    if (drawn_) std::fprintf(stderr, "\r\033[K");
    drawn_ = false;
}

bool profile_requested() noexcept {
    const char* v = std::getenv("QLIFT_PROFILE");
    return v != nullptr && *v != '\0' && *v != '0';
}

void print_stage_times(const std::vector<StageTime>& stages, double wall_seconds) {
    std::fprintf(stderr, "QLIFT_PROFILE: wall %.3f s (the job); thread-seconds per stage:\n", wall_seconds);
    for (const StageTime& s : stages)
        std::fprintf(stderr, "  %-14s %8.3f s  %7zu calls\n", s.stage.c_str(), s.seconds, s.calls);
}

}  // namespace qlift::cli
