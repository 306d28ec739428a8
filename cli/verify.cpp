// qlift verify: every checksum of one or more archives checked, one line per clip.

#include "cli/commands.hpp"

#include <cstdio>
#include <exception>
#include <memory>
#include <string>
#include <vector>

namespace qlift::cli {

namespace {

const char* plural(std::size_t n) { return n == 1 ? "" : "s"; }

struct VerifyArgs {
    std::vector<std::string> paths;
    bool require_checksums = false;
};

// One line per clip on stdout: "ok", "no checksum" (stored without one: older archives, data
// carried over from them) or "FAILED" with the error's one line; a file that does not open as
// an archive is one FAILED line. Then a summary. Status 1 on any failure (and, with
// --require-checksums, on any dataset without a checksum), else 0.
int run_verify(const VerifyArgs& a) {
    std::size_t clips = 0, failed = 0, unchecked = 0;
    for (const std::string& path : a.paths) {
        std::vector<std::string> names;
        std::unique_ptr<Archive> in;
        try {
            in = std::make_unique<Archive>(path);
            names = in->clips();
        } catch (const std::exception& e) {
            std::printf("FAILED       %s\n", error_line(e).c_str());
            ++failed;
            continue;
        }
        if (names.empty()) std::printf("ok           %s: no clips\n", escaped(path).c_str());
        for (const std::string& c : names) {
            ++clips;
            const std::string where = escaped(path) + ": clip " + bare_or_quoted(c);
            try {
                const Archive::Verified v = in->verify(c);
                if (v.no_checksum.empty()) {
                    std::printf("ok           %s: %zu dataset%s, every checksum verified\n", where.c_str(), v.datasets,
                                plural(v.datasets));
                } else {
                    ++unchecked;
                    std::string list;
                    for (std::size_t i = 0; i < v.no_checksum.size() && i < 8; ++i)
                        list += (i ? ", " : "") + bare_or_quoted(v.no_checksum[i]);
                    if (v.no_checksum.size() > 8) list += ", ...";
                    std::printf("no checksum  %s: %zu of %zu dataset%s stored without one (%s); read without error\n",
                                where.c_str(), v.no_checksum.size(), v.datasets, plural(v.datasets), list.c_str());
                }
            } catch (const std::exception& e) {
                ++failed;
                std::printf("FAILED       %s\n", error_line(e).c_str());
            }
        }
    }
    std::printf("%zu clip%s in %zu archive%s: %zu failed, %zu without checksums%s\n", clips, plural(clips), a.paths.size(),
                plural(a.paths.size()), failed, unchecked,
                unchecked > 0 && a.require_checksums ? " (refused: --require-checksums)" : "");
    std::fflush(stdout);
    return failed > 0 || (unchecked > 0 && a.require_checksums) ? 1 : 0;
}

}  // namespace

RegisteredCommand add_verify_command(CLI::App& app) {
    auto a = std::make_shared<VerifyArgs>();
    auto* cmd = app.add_subcommand(
        "verify",
        "Check archives: each clip's schema (what every command checks when it reads a clip) and the checksum\n"
        "of every stored chunk of every dataset; one line per clip: ok, no checksum or FAILED (naming the\n"
        "file, clip and dataset). Nothing is written.");
    cmd->add_option("ARCHIVE", a->paths, "Archives to check (one or more)")->required();
    cmd->add_flag("--require-checksums", a->require_checksums,
                  "Fail (status 1) on a dataset stored without a checksum (archives written by qlift before it\n"
                  "stored checksums, data carried over from them, datasets added by other tools); without it such\n"
                  "clips are reported \"no checksum\" and pass if they read without error");
    cmd->footer(
        "Every dataset qlift writes carries HDF5's Fletcher-32 checksum, which every read checks (a damaged\n"
        "chunk is an error, never a wrong value); verify reads every dataset whole to check them all at once,\n"
        "e.g. after copying archives or before archiving them.\n"
        "Exit status: 0 every clip ok (or without checksums); 1 a clip or a file failed.\n\n"
        "Example:\n  qlift verify motions.h5 clean.h5 --require-checksums");
    return registered(cmd, a, [](const VerifyArgs& args) { return run_verify(args); });
}

}  // namespace qlift::cli
