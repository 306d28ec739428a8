#include "cli/options.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>

namespace qlift::cli {

CLI::Validator whole_number(long long lo, long long hi) {
    const std::string expected = std::to_string(lo) + (hi < 0 ? " or more" : " to " + std::to_string(hi));
    return CLI::Validator(
        [=](std::string& s) -> std::string {
            const std::size_t digits = s.find_first_not_of("0123456789", s[0] == '-' ? 1 : 0);
            if (s.empty() || s == "-" || digits != std::string::npos)
                return "'" + s + "' is not a whole number; expected " + expected;
            errno = 0;
            const long long v = std::strtoll(s.c_str(), nullptr, 10);
            if (errno == ERANGE || v < lo || (hi >= 0 && v > hi)) return s + " is out of range; expected " + expected;
            return {};
        },
        hi < 0 ? std::string() : std::to_string(lo) + ".." + std::to_string(hi), "whole number");
}

CLI::Validator degrees_at_least_zero() {
    return CLI::Validator(
        [](std::string& s) -> std::string {
            char* end = nullptr;
            const double v = std::strtod(s.c_str(), &end);
            if (s.empty() || end == s.c_str() || *end != '\0' || !std::isfinite(v))
                return "'" + s + "' is not a number; expected degrees >= 0";
            if (v < 0) return s + " is out of range; expected degrees >= 0";
            return {};
        },
        "DEG >= 0", "degrees");
}

void add_compression_option(CLI::App* cmd, std::string& value, const char* what) {
    cmd->add_option("--compression", value, what)->check(CLI::Validator(
        [](std::string& s) -> std::string {
            if (qlift::Compression::parse(s)) return {};
            return "'" + s + "' is not a compression; expected none, deflate or deflate:1 to deflate:9";
        },
        "none|deflate[:1-9]", "compression"));
}

void add_exec_options(CLI::App* cmd, ExecOptions& o, bool arch) {
    cmd->add_option("--threads", o.threads, "Worker threads (0: all cores; 1: serial). Results are identical for any count")
        ->capture_default_str()
        ->check(whole_number(0, qlift::max_threads));
    if (arch)
        // This build's names: "scalar, sse4.2, avx2 or avx512" on x86-64, "scalar or neon" on aarch64.
        cmd->add_option("--arch", o.arch,
                        "Instruction set: scalar (the reference)" + qlift::arch_choices().substr(6) +
                            " (default: the best this CPU has, or $QLIFT_ARCH)");
}

}  // namespace qlift::cli
