// qlift: the command line. Every command reads its input read-only, writes its output to a
// temporary beside OUT and renames it only when complete, and on any error prints one line
// (file, clip, dataset or line, what was expected) and exits non-zero with no output left.

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <new>
#include <set>
#include <utility>

#include <CLI/CLI.hpp>

#include "cli/analysis_commands.hpp"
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
        "  qlift decompose motions.h5 coeffs.h5 --levels 6 && qlift reconstruct coeffs.h5 back.h5\n\n"
        "Outputs are written to a temporary file and renamed when complete; an existing output is kept\n"
        "unless --force. The archive layout is documented in README.md."};
    app.footer("Run 'qlift COMMAND --help' for a command's options, defaults and an example.\n"
               "Exit status: 0 done; 1 an error (one line: file, clip, what was expected; no output left);\n"
               "2 import skipped bad files; 64 a usage error (an unknown option, a value out of range).");
    app.require_subcommand(1);
    app.set_help_all_flag("--help-all", "Print help for every command");

    ImportArgs imp;
    auto* import_cmd = app.add_subcommand(
        "import", "Import BVH files and folders (recursively, *.bvh) into a new archive, one clip per file");
    import_cmd->add_option("PATHS", imp.paths, "BVH files or folders, then the output archive: A.bvh [DIR ...] OUT.h5")->required();
    import_cmd->add_option("--precision", imp.precision, "Stored rotation precision: float or double")->capture_default_str();
    import_cmd->add_flag("--force", imp.force, "Overwrite OUT if it exists");
    import_cmd->add_flag("--strict", imp.strict,
                         "Fail on the first bad file (default: report it with file and line, skip it, exit with status 2)");
    import_cmd->add_option("--max-bvh-mib", imp.max_bvh_mib, "Refuse BVH files larger than this many MiB")->capture_default_str();
    add_compression_option(import_cmd, imp.compression,
                           "Storage of the rotations: none, deflate or deflate:1..9 (shuffle + deflate; default none:\n"
                           "README \"Storage\"). Translations are always shuffled and deflated (level 1)");
    add_exec_options(import_cmd, imp.exec, false);

    std::string info_path;
    Selection info_sel;
    auto* info_cmd = app.add_subcommand("info", "List an archive's clips: frames, joints, rate, precision, decompositions");
    info_cmd->add_option("ARCHIVE", info_path, "Archive to describe")->required();
    info_cmd->add_option("--clip", info_sel.clips, "Only this clip (repeat for several)");

    TransformArgs dec, rec, den;
    auto* dec_cmd = app.add_subcommand("decompose", "Write each clip's wavelet coefficients (group /clips/<name>/wavelet) to OUT");
    auto* rec_cmd = app.add_subcommand("reconstruct", "Rebuild each clip's rotations from its wavelet group (possibly edited)");
    auto* den_cmd = app.add_subcommand("denoise", "Decompose, shrink the details by thresholds (default) or reset the finest K\n"
                                                  "levels' details to the identity, reconstruct");
    for (auto [cmd, args] : {std::pair{dec_cmd, &dec}, std::pair{rec_cmd, &rec}, std::pair{den_cmd, &den}}) {
        cmd->add_option("IN", args->in, "Input archive")->required();
        cmd->add_option("OUT", args->out, "Output archive")->required();
        cmd->add_flag("--renormalize", args->renormalize,
                      cmd == rec_cmd ? "Accept coefficients whose norm is off 1 by more than 0.001 (they are renormalized and counted)"
                                     : "Accept rotations whose norm is off 1 by more than 0.001 (they are renormalized and counted)");
        if (cmd != rec_cmd) {
            cmd->add_option("--scheme", args->scheme, "Lifting scheme: haar (paper V.B) or linear (V.C)")->capture_default_str();
            auto* levels = cmd->add_option("--levels", args->levels,
                                           cmd == den_cmd ? "Decomposition levels L; each needs at least 2 samples (required with\n"
                                                            "--zero; default for thresholds: min(5, what the clip allows))"
                                                          : "Decomposition levels L; each needs at least 2 samples")
                               ->check(whole_number(1, 64));
            if (cmd != den_cmd) levels->required();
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
                               cmd == dec_cmd ? "Storage of the wavelet groups: none, deflate or deflate:1..9 (shuffle + deflate;\n"
                                                "default: as the input's rotations are stored; README \"Storage\")"
                                              : "Storage of the new rotations: none, deflate or deflate:1..9 (shuffle + deflate;\n"
                                                "default: as the input's rotations are stored; README \"Storage\")");
        add_exec_options(cmd, args->exec, true);
    }
    den_cmd->add_option("--zero", den.zero, "K: how many of the finest levels lose their details (0..L); the paper's\n"
                                            "denoiser. Without --zero and --threshold: the automatic default (soft\n"
                                            "thresholds by SURE, 1 shift, 4 at the ends; README \"Denoising\")")
        ->check(whole_number(0, 64));
    den_cmd->add_option("--threshold", den.threshold, "Shrink each detail's rotation angle instead: hard (below tau -> identity)\n"
                                                      "or soft (the angle shrunk by tau)")
        ->check(CLI::IsMember({"hard", "soft"}));
    den_cmd->add_option("--rule", den.rule, "How tau is chosen per joint and level from the estimated noise:\n"
                                            "universal (VisuShrink), sure (Stein's risk) or bayes (BayesShrink)")
        ->check(CLI::IsMember({"universal", "sure", "bayes"}));
    den_cmd->add_option("--tau", den.tau_degrees, "A fixed threshold in degrees, at every level (instead of --rule)")
        ->check(CLI::NonNegativeNumber);
    den_cmd->add_option("--shifts", den.shifts, "Average the denoised results of N shifts of the signal (cycle spinning;\n"
                                                "1 to 2^L)")
        ->check(whole_number(1, 1 << 20));

    ExportArgs exp;
    auto* export_cmd = app.add_subcommand("export", "Write clips back as BVH files (OUTDIR/<clip>.bvh) with their original hierarchy,\n"
                                                    "offsets, channel orders and position channels");
    export_cmd->add_option("IN", exp.in, "Input archive (clips made by qlift import)")->required();
    export_cmd->add_option("OUTDIR", exp.out_dir, "Output folder (created if missing)")->required();
    export_cmd->add_option("--clip", exp.sel.clips, "Only this clip (repeat for several; default: every clip)");
    export_cmd->add_flag("--force", exp.force, "Overwrite existing BVH files");
    export_cmd->add_option("--block-frames", exp.block_frames,
                           "Read and write a clip longer than N frames in blocks of N frames (the same file; memory then\n"
                           "follows N; 0: blocks of about 64 MiB of rotations and positions)")
        ->capture_default_str()
        ->check(whole_number(0, -1));
    add_exec_options(export_cmd, exp.exec, false);

    const RegisteredCommand resample_cmd = add_resample_command(app);
    const RegisteredCommand features_cmd = add_features_command(app);

    // An example per command, below its options.
    for (auto [cmd, example] : {std::pair{import_cmd, "qlift import captures/ motions.h5 --precision double   # every *.bvh below captures/"},
                                std::pair{info_cmd, "qlift info motions.h5 --clip subject01_walk"},
                                std::pair{dec_cmd, "qlift decompose motions.h5 coeffs.h5 --scheme linear --levels 6"},
                                std::pair{rec_cmd, "qlift reconstruct coeffs.h5 back.h5   # the scheme and levels are the stored ones"},
                                std::pair{den_cmd, "qlift denoise motions.h5 clean.h5   # the automatic default\n"
                                                   "  qlift denoise motions.h5 clean.h5 --threshold soft --rule bayes --shifts 8\n"
                                                   "  qlift denoise motions.h5 clean.h5 --scheme linear --levels 4 --zero 2   # the paper's"},
                                std::pair{export_cmd, "qlift export clean.h5 bvh/ --clip subject01_walk   # writes bvh/subject01_walk.bvh"}})
        cmd->footer(std::string("Example:\n  ") + example);

    // Usage errors: one line, status kUsageStatus; --help (CLI11's "errors" of status 0) prints help.
    auto usage_error = [&](const std::string& what) {
        std::string cmd = "qlift";
        for (const CLI::App* sub : app.get_subcommands()) cmd += " " + sub->get_name();
        std::fprintf(stderr, "qlift: error: %s (%s --help explains the options)\n", what.c_str(), cmd.c_str());
        return kUsageStatus;
    };
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        if (e.get_exit_code() == 0) return app.exit(e);
        if (app.get_subcommands().empty()) {
            const std::string commands = "expected import, info, decompose, reconstruct, denoise, export, resample or features";
            if (argc < 2) return usage_error("no command given; " + commands);
            if (argv[1][0] != '-') return usage_error("unknown command '" + std::string(argv[1]) + "'; " + commands);
        }
        return usage_error(e.what());
    }
    if (*den_cmd) {
        den.scheme_given = den_cmd->count("--scheme") > 0;
        den.levels_given = den_cmd->count("--levels") > 0;
        const bool zero = den_cmd->count("--zero") > 0;
        if (zero && !den.threshold.empty()) return usage_error("--zero and --threshold: give one of them");
        if (zero && !den.levels_given) return usage_error("--levels is required with --zero");
        for (const char* o : {"--rule", "--tau", "--shifts"})
            if (zero && den_cmd->count(o)) return usage_error(std::string(o) + ": not with --zero (it applies to thresholds)");
        if (den_cmd->count("--rule") && den_cmd->count("--tau")) return usage_error("--tau and --rule: give one of them");
        if (!zero) den.zero = -1;
    }
    for (const Selection* sel : {&info_sel, &dec.sel, &rec.sel, &den.sel, &exp.sel}) {
        std::set<std::string> seen;
        for (const auto& c : sel->clips)
            if (!seen.insert(c).second) return usage_error("--clip " + c + ": given twice");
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
    try {
        if (*import_cmd) return run_import(imp);
        if (*info_cmd) run_info(info_path, info_sel);
        else if (*dec_cmd) run_decompose(dec);
        else if (*rec_cmd) run_reconstruct(rec);
        else if (*den_cmd) run_denoise(den);
        else if (*export_cmd) run_export(exp);
        else if (*resample_cmd.cmd) resample_cmd.run();
        else if (*features_cmd.cmd) features_cmd.run();
    } catch (const qlift::OutOfMemory& e) {  // the job says what ran out
        // A smaller block helps where the work ran in blocks, and in export (its clips always may).
        std::fprintf(stderr, "qlift: error: %s; try %s--threads 1\n", e.what(),
                     e.block_frames > 0 || *export_cmd ? "a smaller --block-frames or " : "");
        return 1;
    } catch (const std::bad_alloc&) {
        std::fprintf(stderr, "qlift: error: out of memory while running qlift %s; try %s--threads 1\n",
                     app.get_subcommands().empty() ? "" : app.get_subcommands()[0]->get_name().c_str(),
                     *export_cmd ? "a smaller --block-frames or " : "");
        return 1;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "qlift: error: %s\n", error_line(e).c_str());
        return 1;
    }
    return 0;
}
