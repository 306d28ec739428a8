// qlift: the command line. Every command reads its input read-only, writes its output to a
// temporary beside OUT and renames it only when complete, and on any error prints one line
// (file, clip, dataset or line, what was expected) and exits non-zero with no output left.

#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>
#include <set>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "cli/pipeline.hpp"
#include "engine/transform.hpp"
#include "io/archive.hpp"
#include "io/bvh.hpp"

namespace fs = std::filesystem;
using namespace qlift;
using namespace qlift::cli;

namespace {

/// An error already phrased for the user.
struct UserError : std::runtime_error {
    using std::runtime_error::runtime_error;
};

std::string where(const fs::path& file, const std::string& clip) {
    return file.string() + ": clip '" + clip + "'";
}

struct Selection {
    std::vector<std::string> clips;  // --clip, empty = all
};

// --threads / --arch, shared by every command that transforms.
Exec exec_options;
std::string arch_option;

Exec resolved_exec() {
    Exec e = exec_options;
    if (!arch_option.empty()) {
        e.arch = parse_arch(arch_option);
        if (!e.arch) throw UserError("unknown --arch '" + arch_option + "' (expected scalar, sse4.2, avx2 or avx512)");
        if (!arch_supported(*e.arch))
            throw UserError("--arch " + arch_option + ": this CPU does not support it (best: " + std::string(arch_name(best_arch())) + ")");
    } else {
        try {
            e.arch = default_arch();
        } catch (const std::invalid_argument& err) {
            throw UserError(err.what());
        }
    }
    return e;
}

std::vector<std::string> selected_clips(const io::ArchiveReader& in, const Selection& sel) {
    const std::vector<std::string> all = in.clips();
    if (sel.clips.empty()) {
        if (all.empty()) throw UserError(in.path().string() + ": the archive holds no clips");
        return all;
    }
    const std::set<std::string> have(all.begin(), all.end());
    for (const auto& c : sel.clips)
        if (!have.count(c)) {
            std::string names;
            for (const auto& a : all) {
                if (!names.empty()) names += ", ";
                names += a;
            }
            throw UserError(in.path().string() + ": no clip '" + c + "' (clips: " + (names.empty() ? "none" : names) + ")");
        }
    return sel.clips;
}

Scheme scheme_or_throw(const std::string& name) {
    if (auto s = parse_scheme(name)) return *s;
    throw UserError("unknown scheme '" + name + "' (expected haar or linear)");
}

void progress(std::size_t k, std::size_t n, const std::string& clip, const std::string& what) {
    std::fprintf(stderr, "[%zu/%zu] %s: %s\n", k, n, clip.c_str(), what.c_str());
}

std::string degrees(double rad) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.4g deg", rad * 180 / 3.14159265358979323846);
    return buf;
}

// Runs f.template operator()<T>() with T the clip's stored precision.
template <class F>
void with_precision(io::Precision p, F&& f) {
    if (p == io::Precision::f32) f.template operator()<float>();
    else f.template operator()<double>();
}

// ---- import ------------------------------------------------------------------------------
struct ImportArgs {
    std::vector<std::string> paths;  // inputs..., output
    std::string precision = "float";
    bool force = false;
};

void run_import(const ImportArgs& a) {
    if (a.paths.size() < 2) throw UserError("import needs at least one BVH file and the output archive: qlift import A.bvh [B.bvh ...] OUT.h5");
    const fs::path out = a.paths.back();
    const std::vector<fs::path> inputs(a.paths.begin(), a.paths.end() - 1);
    if (a.precision != "float" && a.precision != "double")
        throw UserError("unknown precision '" + a.precision + "' (expected float or double)");
    const io::Precision precision = a.precision == "float" ? io::Precision::f32 : io::Precision::f64;

    std::map<std::string, fs::path> names;
    for (const auto& p : inputs) {
        const std::string name = p.stem().string();
        if (auto [it, fresh] = names.emplace(name, p); !fresh)
            throw UserError(p.string() + ": clip name '" + name + "' is taken by " + it->second.string() + " (clips are named after the file stem)");
    }

    io::ArchiveWriter w(out, a.force);
    std::size_t k = 0, frames = 0;
    for (const auto& p : inputs) {
        const io::BvhMotion m = io::read_bvh(p);
        const std::string name = p.stem().string();
        const std::size_t joints = m.joints.size();
        if (m.frames == 0) throw UserError(p.string() + ": the file has no frames");
        w.create_clip(name, 1.0 / m.frame_time);
        w.write_rotations(name, io::QuatArray<double>{m.frames, joints, io::bvh_rotations(m)}, precision);

        std::vector<std::string> joint_names, channels;
        std::vector<std::int32_t> parents, end_site_joints;
        std::vector<double> offsets, end_site_offsets;
        for (std::size_t j = 0; j < joints; ++j) {
            const io::BvhJoint& b = m.joints[j];
            joint_names.push_back(b.name);
            parents.push_back(b.parent);
            offsets.insert(offsets.end(), b.offset.begin(), b.offset.end());
            std::string list;
            for (auto c : b.channels) {
                if (!list.empty()) list += ' ';
                list += io::channel_name(c);
            }
            channels.push_back(list);
            if (b.end_site) {
                end_site_joints.push_back(std::int32_t(j));
                end_site_offsets.insert(end_site_offsets.end(), b.end_site->begin(), b.end_site->end());
            }
        }
        w.write_strings(name, "joint_names", joint_names);
        w.write_dataset(name, "parents", parents.data(), {joints});
        w.write_dataset(name, "offsets", offsets.data(), {joints, 3});
        const std::vector<double> translations = io::bvh_translations(m);
        w.write_dataset(name, "translations", translations.data(), {m.frames, joints, 3});
        w.write_strings(name, "channels", channels);
        w.write_dataset(name, "end_site_joints", end_site_joints.data(), {end_site_joints.size()});
        w.write_dataset(name, "end_site_offsets", end_site_offsets.data(), {end_site_joints.size(), 3});
        frames += m.frames;
        progress(++k, inputs.size(), name, std::to_string(m.frames) + " frames, " + std::to_string(joints) + " joints, " +
                                            std::to_string(1.0 / m.frame_time) + " Hz");
    }
    w.commit();
    std::printf("imported %zu clip%s (%zu frames) into %s\n", inputs.size(), inputs.size() == 1 ? "" : "s", frames,
                out.string().c_str());
}

// ---- info --------------------------------------------------------------------------------
void run_info(const std::string& path, const Selection& sel) {
    const io::ArchiveReader in(path);
    const auto clips = selected_clips(in, sel);
    std::printf("%s: qlift archive, %zu clip%s\n", path.c_str(), clips.size(), clips.size() == 1 ? "" : "s");
    std::printf("  %-24s %8s %7s %9s %-9s %s\n", "clip", "frames", "joints", "rate(Hz)", "precision", "decomposition");
    for (const auto& c : clips) {
        const io::ClipInfo i = in.info(c);
        std::string wavelet = "-";
        if (i.wavelet) wavelet = i.wavelet->scheme + ", " + std::to_string(i.wavelet->levels) + " levels";
        std::printf("  %-24s %8zu %7zu %9.3f %-9s %s\n", c.c_str(), i.frames, i.joints, i.frame_rate,
                    std::string(io::precision_name(i.precision)).c_str(), wavelet.c_str());
    }
}

// ---- decompose / reconstruct / denoise -----------------------------------------------------
struct TransformArgs {
    std::string in, out;
    std::string scheme = "linear";
    int levels = 0;
    int zero = 0;
    bool force = false;
    Selection sel;
};

// Engine errors carry no file or clip: name them.
template <class F>
void in_clip(const fs::path& file, const std::string& clip, F&& f) {
    try {
        f();
    } catch (const TransformError& e) {
        throw UserError(where(file, clip) + ": " + e.what());
    }
}

void run_decompose(const TransformArgs& a) {
    const Exec exec = resolved_exec();
    const Scheme scheme = scheme_or_throw(a.scheme);
    const io::ArchiveReader in(a.in);
    const auto clips = selected_clips(in, a.sel);
    io::ArchiveWriter w(a.out, a.force);
    std::size_t k = 0;
    for (const auto& c : clips) {
        const io::ClipInfo info = in.info(c);
        in_clip(a.in, c, [&] { check_levels(info.frames, a.levels); });
        with_precision(info.precision, [&]<class T>() {
            const auto wavelet = decompose_clip(in.rotations<T>(c), scheme, a.levels, exec);
            w.copy_clip(in, c, /*drop_wavelet=*/true);
            w.write_wavelet(c, wavelet, info.precision);
        });
        progress(++k, clips.size(), c, "decomposed, " + a.scheme + ", " + std::to_string(a.levels) + " levels");
    }
    w.commit();
    std::printf("decomposed %zu clip%s into %s\n", clips.size(), clips.size() == 1 ? "" : "s", a.out.c_str());
}

void run_reconstruct(const TransformArgs& a) {
    const Exec exec = resolved_exec();
    const io::ArchiveReader in(a.in);
    const auto clips = selected_clips(in, a.sel);
    io::ArchiveWriter w(a.out, a.force);
    std::size_t k = 0;
    for (const auto& c : clips) {
        const io::ClipInfo info = in.info(c);
        if (!info.wavelet) throw UserError(where(a.in, c) + ": no wavelet group to reconstruct from (make one with qlift decompose)");
        if (!parse_scheme(info.wavelet->scheme))
            throw UserError(where(a.in, c) + ", group 'wavelet': unknown scheme '" + info.wavelet->scheme + "' (expected haar or linear)");
        if (info.wavelet->frames != info.frames)
            throw UserError(where(a.in, c) + ", group 'wavelet': frames = " + std::to_string(info.wavelet->frames) +
                            " but rotations has " + std::to_string(info.frames) + " frames");
        with_precision(info.precision, [&]<class T>() {
            const auto rotations = reconstruct_clip(in.wavelet<T>(c), exec);
            w.copy_clip(in, c, /*drop_wavelet=*/true);
            w.overwrite_rotations(c, rotations);
        });
        progress(++k, clips.size(), c, "reconstructed");
    }
    w.commit();
    std::printf("reconstructed %zu clip%s into %s\n", clips.size(), clips.size() == 1 ? "" : "s", a.out.c_str());
}

void run_denoise(const TransformArgs& a) {
    const Exec exec = resolved_exec();
    const Scheme scheme = scheme_or_throw(a.scheme);
    const io::ArchiveReader in(a.in);
    const auto clips = selected_clips(in, a.sel);
    io::ArchiveWriter w(a.out, a.force);
    std::size_t k = 0;
    for (const auto& c : clips) {
        const io::ClipInfo info = in.info(c);
        in_clip(a.in, c, [&] {
            check_levels(info.frames, a.levels);
            if (a.zero < 0 || a.zero > a.levels)
                throw TransformError("--zero " + std::to_string(a.zero) + " must be between 0 and --levels " + std::to_string(a.levels));
        });
        with_precision(info.precision, [&]<class T>() {
            const auto original = in.rotations<T>(c);
            const auto denoised = denoise_clip(original, scheme, a.levels, a.zero, exec);
            w.copy_clip(in, c, /*drop_wavelet=*/true);
            w.overwrite_rotations(c, denoised);
            const Change d = rotation_change(original, denoised);
            progress(++k, clips.size(), c,
                     "denoised (" + std::to_string(info.frames) + " frames x " + std::to_string(info.joints) +
                         " joints; rotation change mean " + degrees(d.mean) + ", max " + degrees(d.max) + ")");
        });
    }
    w.commit();
    std::printf("denoised %zu clip%s (%s, %d levels, finest %d zeroed) into %s\n", clips.size(),
                clips.size() == 1 ? "" : "s", a.scheme.c_str(), a.levels, a.zero, a.out.c_str());
}

void add_selection(CLI::App* cmd, Selection& sel) {
    cmd->add_option("--clip", sel.clips, "Only this clip (repeat for several; default: every clip)");
}

void add_transform_options(CLI::App* cmd, TransformArgs& a) {
    cmd->add_option("--scheme", a.scheme, "Lifting scheme: haar (V.B) or linear (V.C)")->capture_default_str();
    cmd->add_option("--levels", a.levels, "Decomposition levels L; each needs at least 2 samples")->required()->check(CLI::PositiveNumber);
}

}  // namespace

int main(int argc, char** argv) {
    CLI::App app{
        "qlift: multi-resolution analysis of motion-capture rotations with the quaternion lifting scheme\n"
        "(Szczesna, Slupik, Janiak). Joint rotations are unit-quaternion signals; qlift splits them into a\n"
        "coarse signal and detail quaternions per level (haar or linear scheme), reconstructs them exactly,\n"
        "and denoises by resetting the finest details to the identity.\n\n"
        "Typical session:\n"
        "  qlift import walk.bvh run.bvh motions.h5     # BVH -> archive (one clip per file)\n"
        "  qlift info motions.h5\n"
        "  qlift denoise motions.h5 clean.h5 --scheme linear --levels 4 --zero 2\n"
        "  qlift decompose motions.h5 coeffs.h5 --levels 6 && qlift reconstruct coeffs.h5 back.h5\n\n"
        "Outputs are written to a temporary file and renamed when complete; an existing output is kept\n"
        "unless --force. The archive layout is documented in README.md."};
    app.require_subcommand(1);
    app.set_help_all_flag("--help-all", "Print help for every command");

    ImportArgs imp;
    auto* import_cmd = app.add_subcommand("import", "Import BVH files into a new archive, one clip per file (named after the file stem)");
    import_cmd->add_option("paths", imp.paths, "BVH files, then the output archive: A.bvh [B.bvh ...] OUT.h5")->required();
    import_cmd->add_option("--precision", imp.precision, "Stored rotation precision: float or double")->capture_default_str();
    import_cmd->add_flag("--force", imp.force, "Overwrite OUT if it exists");

    std::string info_path;
    Selection info_sel;
    auto* info_cmd = app.add_subcommand("info", "List an archive's clips: frames, joints, rate, precision, decompositions");
    info_cmd->add_option("archive", info_path, "Archive to describe")->required();
    add_selection(info_cmd, info_sel);

    TransformArgs dec, rec, den;
    auto* dec_cmd = app.add_subcommand("decompose", "Write each clip's wavelet coefficients (group /clips/<name>/wavelet) to OUT");
    auto* rec_cmd = app.add_subcommand("reconstruct", "Rebuild each clip's rotations from its wavelet group (possibly edited)");
    auto* den_cmd = app.add_subcommand("denoise", "Decompose, reset the details of the finest K levels to the identity, reconstruct");
    for (auto [cmd, args] : {std::pair{dec_cmd, &dec}, std::pair{rec_cmd, &rec}, std::pair{den_cmd, &den}}) {
        cmd->add_option("in", args->in, "Input archive")->required();
        cmd->add_option("out", args->out, "Output archive")->required();
        if (cmd != rec_cmd) add_transform_options(cmd, *args);
        add_selection(cmd, args->sel);
        cmd->add_flag("--force", args->force, "Overwrite OUT if it exists");
    }
    for (auto* cmd : {dec_cmd, rec_cmd, den_cmd}) {
        cmd->add_option("--threads", exec_options.threads, "Worker threads (0: all cores; 1: serial). Results are identical for any count")
            ->capture_default_str()
            ->check(CLI::NonNegativeNumber);
        cmd->add_option("--arch", arch_option, "Instruction set: scalar (the reference), sse4.2, avx2 or avx512 (default: the best this CPU has, or $QLIFT_ARCH)");
    }
    den_cmd->add_option("--zero", den.zero, "K: how many of the finest levels lose their details (0..L)")->required()->check(CLI::NonNegativeNumber);

    CLI11_PARSE(app, argc, argv);
    try {
        if (*import_cmd) run_import(imp);
        else if (*info_cmd) run_info(info_path, info_sel);
        else if (*dec_cmd) run_decompose(dec);
        else if (*rec_cmd) run_reconstruct(rec);
        else if (*den_cmd) run_denoise(den);
    } catch (const std::exception& e) {
        std::fprintf(stderr, "qlift: error: %s\n", e.what());
        return 1;
    }
    return 0;
}
