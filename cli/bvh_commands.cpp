// qlift import and qlift export: the public API's import_bvh and export_bvh
// (engine/api/jobs.hpp) with the command's own argument checks, a progress display and a
// summary line.

#include <cctype>
#include <cstdio>
#include <optional>

#include "cli/commands.hpp"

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

}  // namespace qlift::cli
