#pragma once
// The qlift commands. Each registers its subcommand, options and example with add_*_command and
// returns what checks and runs it, so cli/main.cpp is a list of commands.

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <type_traits>
#include <vector>

#include <CLI/CLI.hpp>

#include "cli/common.hpp"

namespace qlift::cli {

/// A registered command: its subcommand, the usage check that runs after parsing and before any
/// work, and what runs it.
struct RegisteredCommand {
    CLI::App* cmd = nullptr;
    /// The exit status: 0, or (import) 2 when files were skipped; throws as the jobs do.
    std::function<int()> run;
    /// A usage error in the parsed options ("--tau and --rule: give one of them"), or "".
    std::function<std::string()> check = [] { return std::string(); };
    /// Its --clip names (refused when one is given twice), if it takes them.
    const Selection* selection = nullptr;
    /// Its --threads and --arch (an --arch this CPU cannot run is refused before any work), if it
    /// takes them.
    const ExecOptions* exec = nullptr;
};

/// The RegisteredCommand of `cmd` that runs run(*args) (status 0 when run returns nothing), with
/// args->sel as its selection when its arguments take --clip.
template <class Args, class Run>
RegisteredCommand registered(CLI::App* cmd, std::shared_ptr<Args> args, Run run) {
    RegisteredCommand r;
    r.cmd = cmd;
    if constexpr (requires { args->sel.clips; }) r.selection = &args->sel;
    if constexpr (requires { args->exec.arch; }) r.exec = &args->exec;
    r.run = [args, run] {
        if constexpr (std::is_void_v<decltype(run(*args))>) {
            run(*args);
            return 0;
        } else {
            return run(*args);
        }
    };
    return r;
}

RegisteredCommand add_import_command(CLI::App& app);
RegisteredCommand add_info_command(CLI::App& app);
RegisteredCommand add_decompose_command(CLI::App& app);
RegisteredCommand add_reconstruct_command(CLI::App& app);
RegisteredCommand add_denoise_command(CLI::App& app);
RegisteredCommand add_edit_command(CLI::App& app);
RegisteredCommand add_export_command(CLI::App& app);
RegisteredCommand add_resample_command(CLI::App& app);
RegisteredCommand add_features_command(CLI::App& app);
RegisteredCommand add_compress_command(CLI::App& app);
RegisteredCommand add_decompress_command(CLI::App& app);
RegisteredCommand add_repack_command(CLI::App& app);
RegisteredCommand add_verify_command(CLI::App& app);

struct ImportArgs {
    std::vector<std::string> paths;  ///< BVH files and folders, then the output archive
    std::string precision = "float";
    bool force = false;
    bool strict = false;             ///< one bad file fails the whole import
    std::uint64_t max_bvh_mib = 1024;  ///< a larger BVH file is refused (skipped)
    std::string compression;         ///< rotations: none|deflate[:N] ("": io::kDefaultQuatCompression)
    ExecOptions exec;
};
/// Returns the exit status: 0, or 2 when files were skipped (the archive holds the rest).
int run_import(const ImportArgs& a);

void run_info(const std::string& path, const Selection& sel);

struct TransformArgs {
    std::string in, out;
    std::string scheme = "linear";
    int levels = 0;
    int zero = -1;                 ///< denoise: -1 when not given
    std::string threshold;         ///< denoise: hard | soft; empty: not given
    std::string rule;              ///< denoise: universal | sure | bayes; empty: the default's
    double tau_degrees = -1;       ///< denoise: a fixed threshold; < 0: not given
    int shifts = 0;                ///< denoise: 0: the default's
    std::string faults;            ///< denoise: off | detect | repair; empty: repair (automatic), off (others)
    std::string report;            ///< denoise: the faults found, as CSV; empty: none
    std::vector<std::string> gain_specs;  ///< edit: the --gain values, LEVEL=G[,LEVEL=G...] each
    std::vector<double> gains;     ///< edit: parsed from gain_specs, level j's at [j - 1] (1 where not given)
    std::vector<std::string> joints;  ///< edit: --joint names (empty: every joint)
    double coarse_gain = 1;           ///< edit: --coarse-gain (1: the coarse signal unchanged)
    bool rotations_only = false;   ///< denoise: leave the position channels as they are
    bool scheme_given = false, levels_given = false;
    bool force = false;
    bool renormalize = false;  ///< accept rotations off unit norm beyond the tolerance
    std::size_t block_frames = 0;  ///< clips longer than this go in frame blocks (0: about 64 MiB of rotations)
    std::string compression;       ///< none|deflate[:N] ("": as the input's rotations)
    Selection sel;
    ExecOptions exec;
};
void run_decompose(const TransformArgs& a);
void run_reconstruct(const TransformArgs& a);
void run_denoise(const TransformArgs& a);
void run_edit(const TransformArgs& a);

struct ExportArgs {
    std::string in, out_dir;
    bool force = false;
    std::size_t block_frames = 0;  ///< clips longer than this are written in blocks (0: about 64 MiB of motion)
    Selection sel;
    ExecOptions exec;
};
/// Writes each selected clip as <out_dir>/<clip>.bvh.
void run_export(const ExportArgs& a);

}  // namespace qlift::cli
