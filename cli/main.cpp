// qlift: the command line. Every command reads its input read-only, writes its output to a
// temporary beside OUT and renames it only when complete, and on any error prints one line
// (file, clip, dataset or line, what was expected) and exits non-zero with no output left.

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <new>
#include <set>
#include <iterator>
#include <string>

#include <CLI/CLI.hpp>

#include "cli/commands.hpp"
#include "cli/options.hpp"
#include "engine/api/qlift.hpp"
// The process-wide parts the library must not own (engine/api/qlift.hpp installs no handler): the
// signal handlers that remove the temporaries being written, and the fault guard / watchdog.
#include "io/interrupt.hpp"

using namespace qlift::cli;

namespace {

// A usage error (the command line itself is wrong): one line, this status, before any work.
constexpr int kUsageStatus = 64;  // EX_USAGE (sysexits.h)


}  // namespace

int main(int argc, char** argv) {
    qlift::io::skip_hdf5_cleanup_at_exit();
    CLI::App app{
        "qlift: multi-resolution analysis of motion-capture rotations with the quaternion lifting scheme\n"
        "(Szczesna, Slupik, Janiak). Joint rotations are unit-quaternion signals; qlift splits them into a\n"
        "coarse signal and detail quaternions per level (haar or linear scheme), reconstructs them exactly,\n"
        "denoises by thresholding the details (or, as the paper does, resetting the finest ones), resamples\n"
        "with slerp/squad/Bezier, and turns clips into fixed-length feature rows for motion recognition.\n\n"
        "Typical session:\n"
        "  qlift import captures/ motions.h5            # every *.bvh below the folder, one clip per file\n"
        "  qlift info motions.h5\n"
        "  qlift denoise motions.h5 clean.h5            # automatic: SURE soft thresholds, noise estimated\n"
        "  qlift features clean.h5 features.csv         # one row per clip, columns <joint>/<level>/<statistic>\n"
        "  qlift resample motions.h5 m30.h5 --rate 30\n"
        "  qlift decompose motions.h5 coeffs.h5 --levels 6 && qlift reconstruct coeffs.h5 back.h5\n"
        "  qlift compress motions.h5 small.h5 --precision 0.01   # every command reads small.h5 as it is\n\n"
        "Outputs are written to a temporary file and renamed when complete; an existing output is kept\n"
        "unless --force. The archive layout is documented in README.md."};
    app.footer("Run 'qlift COMMAND --help' for a command's options, defaults and an example.\n"
               "Exit status: 0 done; 1 an error (one line: file, clip, what was expected; no output left);\n"
               "2 import skipped bad files; 64 a usage error (an unknown option, a value out of range).");
    app.require_subcommand(1);
    app.set_help_all_flag("--help-all", "Print help for every command");

    // The commands, in the order --help lists them.
    const RegisteredCommand commands[] = {add_import_command(app),      add_info_command(app),
                                          add_decompose_command(app),   add_reconstruct_command(app),
                                          add_denoise_command(app),     add_edit_command(app),
                                          add_export_command(app),
                                          add_resample_command(app),    add_features_command(app),
                                          add_compress_command(app),    add_decompress_command(app),
                                          add_repack_command(app),      add_verify_command(app)};

    // Usage errors: one line, status kUsageStatus; --help (CLI11's "errors" of status 0) prints help.
    auto usage_error = [&](const std::string& what) {
        std::string cmd = "qlift";
        for (const CLI::App* sub : app.get_subcommands()) cmd += " " + sub->get_name();
        // Under mpirun every rank finds the same usage error: rank 0 says it.
        if (qlift::Cluster::from_environment().rank() == 0)
            std::fprintf(stderr, "qlift: error: %s (%s --help explains the options)\n", what.c_str(), cmd.c_str());
        return kUsageStatus;
    };
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        if (e.get_exit_code() == 0) return app.exit(e);
        if (app.get_subcommands().empty()) {
            std::string expected = "expected ";
            for (std::size_t i = 0; i < std::size(commands); ++i)
                expected += (i == 0 ? "" : i + 1 == std::size(commands) ? " or " : ", ") + commands[i].cmd->get_name();
            if (argc < 2) return usage_error("no command given; " + expected);
            if (argv[1][0] != '-') return usage_error("unknown command '" + std::string(argv[1]) + "'; " + expected);
        }
        return usage_error(e.what());
    }
    const RegisteredCommand* chosen = nullptr;
    for (const RegisteredCommand& c : commands)
        if (*c.cmd) chosen = &c;
    if (const std::string wrong = chosen->check(); !wrong.empty()) return usage_error(wrong);
    if (chosen->selection) {
        std::set<std::string> seen;
        for (const auto& c : chosen->selection->clips)
            if (!seen.insert(c).second) return usage_error("--clip " + qlift::bare_or_quoted(c) + ": given twice");
    }
    // An --arch that is unknown or that this CPU lacks: resolve_arch()'s line, as a usage error.
    if (chosen->exec && !chosen->exec->arch.empty()) {
        try {
            (void)qlift::resolve_arch(chosen->exec->arch);
        } catch (const std::exception& e) {
            return usage_error(error_line(e));
        }
    }
    // Under an MPI launcher (mpirun -np N, srun) of more than one rank, every command that writes
    // runs sharded (README "On a cluster"): joined here, before any work. Rank 0 prints the
    // summary and the error line (every rank throws the same one); the others print only the
    // files import skips. info, repack and verify run on rank 0 alone.
    {
        const std::string name = chosen->cmd->get_name();
        if (name == "info" || name == "repack" || name == "verify") {
            if (qlift::Cluster::from_environment().rank() != 0) return 0;
        } else {
            try {
                set_cluster(qlift::Cluster::join_launch());
            } catch (const std::exception& e) {
                std::fprintf(stderr, "qlift: error: %s\n", error_line(e).c_str());
                return 1;
            }
            if (cluster().rank() != 0 && !std::freopen("/dev/null", "w", stdout)) return 1;
        }
    }
    // SIGINT, SIGTERM, SIGHUP, SIGXFSZ remove the temporaries being written (io/interrupt.hpp):
    // the executable's choice, never the library's. The command ends at once (the signal's
    // default action, after the cleanup) rather than through the jobs' CancelFlag
    // (engine/api/jobs.hpp), which would wait for the clip or block in progress: a program
    // that keeps running after Ctrl-C (Python) uses the flag instead.
    qlift::io::install_interrupt_handlers();
#if !defined(__SANITIZE_ADDRESS__)  // a sanitizer build reports faults itself
    {
        // Damaged files can crash Debian's HDF5 or loop it forever: end such a run with one line
        // and no output left (io/interrupt.hpp). $QLIFT_HDF5_STALL_SECONDS: CPU seconds a short
        // HDF5 read may take (default 60).
        double stall = 60;
        if (const char* s = std::getenv("QLIFT_HDF5_STALL_SECONDS")) {
            char* end = nullptr;
            const double v = std::strtod(s, &end);
            if (end != s && *end == '\0' && v > 0) stall = v;
        }
        qlift::io::install_fault_guard(stall);
    }
#endif
    const bool quiet_errors = cluster().rank() != 0;  // rank 0 prints the line every rank has
    try {
        return chosen->run();
    } catch (const qlift::OutOfMemory& e) {
        if (quiet_errors) return 1;  // the job says what ran out
        // A smaller block helps where the work ran in blocks, and in export (its clips always may);
        // fewer threads where several clips' or blocks' work was in flight.
        const bool blocks = e.block_frames > 0 || chosen->cmd->get_name() == "export";
        std::string helps = blocks ? "a smaller --block-frames" : "";
        if (e.fewer_threads_help) helps += (blocks ? " or " : "") + std::string("--threads 1");
        std::fprintf(stderr, "qlift: error: %s%s%s\n", e.what(), helps.empty() ? "" : "; try ", helps.c_str());
        return 1;
    } catch (const std::bad_alloc&) {
        if (quiet_errors) return 1;
        std::fprintf(stderr, "qlift: error: out of memory while running qlift %s; try %s--threads 1\n",
                     app.get_subcommands().empty() ? "" : app.get_subcommands()[0]->get_name().c_str(),
                     chosen->cmd->get_name() == "export" ? "a smaller --block-frames or " : "");
        return 1;
    } catch (const std::exception& e) {
        if (!quiet_errors) std::fprintf(stderr, "qlift: error: %s\n", error_line(e).c_str());
        return 1;
    }
}
