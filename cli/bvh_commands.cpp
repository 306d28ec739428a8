// qlift import and qlift export: the public API's import_bvh and export_bvh
// (engine/api/jobs.hpp) with the command's own argument checks, a progress display and a
// summary line.

#include <cctype>
#include <cstdio>
#include <memory>
#include <optional>

#include "cli/commands.hpp"
#include "cli/options.hpp"

namespace qlift::cli {
namespace {

std::string lowercase(std::string s) {
    for (char& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
    return s;
}

/// OUT must look like an archive: `qlift import a.bvh b.bvh --force` would otherwise overwrite
/// b.bvh with HDF5.
void check_output_name(const fs::path& out) {
    const std::string ext = lowercase(out.extension().string());
    if (ext != ".h5" && ext != ".hdf5")
        throw UserError("import: the last argument, " + in_quotes(out.string()) +
                        ", is taken as the output archive but does not end in .h5 or .hdf5; did you forget OUT?");
}

// Files on stderr: skipped files on their own line, one line per file while there are few.
class ImportDisplay : public JobObserver {
public:
    void started(std::size_t files) override { bar_.emplace(files, "files"); }
    void skipped(const fs::path&, const std::string& message) override {
        if (bar_) bar_->note("qlift: skipped " + message);
        else std::fprintf(stderr, "qlift: skipped %s\n", message.c_str());
    }
    void skipped(const fs::path& file, const Phrase& message) override { skipped(file, message.phrased(flag)); }
    void clip_done(const JobClip& c) override {
        if (c.skipped) bar_->step(escaped(c.clip) + ": skipped");
        else
            bar_->step(escaped(c.clip) + ": " + std::to_string(c.frames) + " frames, " + std::to_string(c.joints) +
                       " joints, " + std::to_string(c.frame_rate) + " Hz");
    }
    void finish() {
        if (bar_) bar_->finish();
    }

private:
    std::optional<Progress> bar_;
};

class ExportDisplay : public JobObserver {
public:
    void started(std::size_t clips) override { bar_.emplace(clips, "clips"); }
    void clip_done(const JobClip& c) override {
        bar_->step(escaped(c.file.string()) + ": " + std::to_string(c.frames) + " frames, " + std::to_string(c.joints) +
                   " joints");
    }
    void finish() {
        if (bar_) bar_->finish();
    }

private:
    std::optional<Progress> bar_;
};

}  // namespace

int run_import(const ImportArgs& a) {
    if (a.paths.size() < 2)
        throw UserError("import needs BVH files or folders, then the output archive: qlift import A.bvh [DIR ...] OUT.h5");
    if (a.precision != "float" && a.precision != "double")
        throw UserError("unknown precision '" + a.precision + "' (expected float or double)");
    if (a.max_bvh_mib == 0 || a.max_bvh_mib > (std::uint64_t(1) << 43))
        throw UserError("--max-bvh-mib must be 1 to 8388608 (8 TiB), found " + std::to_string(a.max_bvh_mib));
    const fs::path out = a.paths.back();
    check_output_name(out);
    ImportJob job;
    job.inputs.assign(a.paths.begin(), a.paths.end() - 1);
    job.out = out;
    job.precision = a.precision == "float" ? Precision::f32 : Precision::f64;
    if (!a.compression.empty()) job.compression = *Compression::parse(a.compression);  // checked by the option
    job.overwrite = a.force;
    job.strict = a.strict;
    job.max_bvh_bytes = a.max_bvh_mib << 20;
    job.threads = a.exec.threads;
    ImportDisplay progress;
    const ImportResult r = import_bvh(job, command_control(&progress));
    progress.finish();
    std::printf("imported %zu clip%s (%zu frames, up to %zu joints) into %s", r.clips, r.clips == 1 ? "" : "s", r.frames,
                r.max_joints, out.string().c_str());
    if (r.skipped) std::printf("; skipped %zu bad file%s (listed above)", r.skipped, r.skipped == 1 ? "" : "s");
    std::printf("\n");
    return r.skipped ? 2 : 0;
}

void run_export(const ExportArgs& a) {
    ExportJob job;
    job.in = a.in;
    job.out_dir = a.out_dir;
    job.clips = a.sel.clips;
    job.overwrite = a.force;
    job.block_frames = a.block_frames;
    job.threads = a.exec.threads;
    ExportDisplay progress;
    const ExportResult r = export_bvh(job, command_control(&progress));
    progress.finish();
    std::printf("exported %zu clip%s to %s\n", r.clips, r.clips == 1 ? "" : "s", a.out_dir.c_str());
}

RegisteredCommand add_import_command(CLI::App& app) {
    auto imp = std::make_shared<ImportArgs>();
    auto* cmd = app.add_subcommand("import",
                                   "Import BVH files and folders (recursively, *.bvh) into a new archive, one clip per file");
    cmd->add_option("PATHS", imp->paths, "BVH files or folders, then the output archive: A.bvh [DIR ...] OUT.h5")->required();
    cmd->add_option("--precision", imp->precision, "Stored rotation precision: float or double")->capture_default_str();
    cmd->add_flag("--force", imp->force, "Overwrite OUT if it exists");
    cmd->add_flag("--strict", imp->strict,
                  "Fail on the first bad file (default: report it with file and line, skip it, exit with status 2)");
    cmd->add_option("--max-bvh-mib", imp->max_bvh_mib, "Refuse BVH files larger than this many MiB")->capture_default_str();
    add_compression_option(cmd, imp->compression,
                           "Storage of the rotations: none, deflate or deflate:1..9 (shuffle + deflate; default none:\n"
                           "README \"Storage\"). Translations are always shuffled and deflated (level 1)");
    add_exec_options(cmd, imp->exec, false);
    cmd->footer("Example:\n  qlift import captures/ motions.h5 --precision double   # every *.bvh below captures/");
    return registered(cmd, imp, run_import);
}

RegisteredCommand add_export_command(CLI::App& app) {
    auto exp = std::make_shared<ExportArgs>();
    auto* cmd = app.add_subcommand("export", "Write clips back as BVH files (OUTDIR/<clip>.bvh) with their original hierarchy,\n"
                                             "offsets, channel orders and position channels");
    cmd->add_option("IN", exp->in, "Input archive (clips made by qlift import)")->required();
    cmd->add_option("OUTDIR", exp->out_dir, "Output folder (created if missing)")->required();
    cmd->add_option("--clip", exp->sel.clips, "Only this clip (repeat for several; default: every clip)");
    cmd->add_flag("--force", exp->force, "Overwrite existing BVH files");
    cmd->add_option("--block-frames", exp->block_frames,
                    "Read and write a clip longer than N frames in blocks of N frames (the same file; memory then\n"
                    "follows N; 0: blocks of about 64 MiB of rotations and positions)")
        ->capture_default_str()
        ->check(whole_number(0, -1));
    add_exec_options(cmd, exp->exec, false);
    cmd->footer("Example:\n  qlift export clean.h5 bvh/ --clip subject01_walk   # writes bvh/subject01_walk.bvh");
    return registered(cmd, exp, run_export);
}

}  // namespace qlift::cli
