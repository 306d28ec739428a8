// qlift import: BVH files and folders into one archive, parsed in parallel, written in order.

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstdio>
#include <map>
#include <optional>

#include "cli/commands.hpp"
#include "io/bvh.hpp"
#include "io/compression.hpp"
#include "io/bvh_write.hpp"
#include "io/quote.hpp"

namespace qlift::cli {
namespace {

struct Source {
    fs::path path;
    std::string clip;
};

std::string lowercase(std::string s) {
    std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    return s;
}

// "x.bvh", and ".bvh" itself (whose extension, to std::filesystem, is empty): a file the user
// meant as BVH, so it is reported if it cannot be imported rather than passed over.
bool looks_like_bvh(const fs::path& p) {
    return lowercase(p.extension().string()) == ".bvh" || lowercase(p.filename().string()) == ".bvh";
}

/// A path found in a folder that is not imported, and why: reported like a bad file.
struct Skip {
    fs::path path;
    std::string why;
};

/// Why a *.bvh entry found in a folder cannot be imported, or nothing if it is a regular file
/// that can. Never throws: a symlink loop or a dangling link is that entry's problem only.
std::optional<std::string> folder_entry_problem(const fs::path& p) {
    std::error_code ec;
    const fs::file_status st = fs::status(p, ec);  // follows links
    if (ec || !fs::exists(st)) {
        std::error_code lec;
        const bool link = fs::is_symlink(fs::symlink_status(p, lec));
        if (ec.value() == ELOOP) return "a symbolic link loop (" + ec.message() + ")";
        if (link) return "a symbolic link whose target does not exist";
        return "cannot be examined (" + (ec ? ec.message() : std::string("it disappeared")) + ")";
    }
    if (fs::is_directory(st)) return std::nullopt;  // a folder named *.bvh: searched, not imported
    if (!fs::is_regular_file(st)) return "not a regular file";
    if (p.stem().empty() || lowercase(p.filename().string()) == ".bvh")
        return "the name '.bvh' has no stem to name a clip after (rename the file)";
    return std::nullopt;
}

// Files name their clip by stem; files found in a folder by their path below it, with '/'
// turned into '_' (a clip name is one HDF5 link name), so that walk.bvh in two subject
// folders stays two clips.
std::vector<Source> collect(const std::vector<fs::path>& inputs, std::vector<Skip>& skips) {
    std::vector<Source> found;
    for (const auto& in : inputs) {
        std::error_code ec;
        const auto status = fs::status(in, ec);
        if (ec || !fs::exists(status)) throw UserError(io::escaped(in.string()) + ": no such file or folder");
        if (!fs::is_directory(status)) {
            found.push_back({in, in.stem().string()});
            continue;
        }
        std::vector<fs::path> files;
        for (auto it = fs::recursive_directory_iterator(in, fs::directory_options::skip_permission_denied, ec);
             !ec && it != fs::recursive_directory_iterator(); it.increment(ec)) {
            const fs::path& p = it->path();
            if (!looks_like_bvh(p)) continue;
            std::error_code dec;
            if (it->is_directory(dec) && !dec) continue;
            if (auto why = folder_entry_problem(p))
                skips.push_back({p, *why});
            else
                files.push_back(p);
        }
        if (ec) throw UserError(io::escaped(in.string()) + ": cannot list the folder (" + ec.message() + ")");
        std::sort(files.begin(), files.end());
        for (const auto& f : files) {
            std::string name = f.lexically_relative(in).replace_extension().generic_string();  // not fs::relative: it resolves links
            std::replace(name.begin(), name.end(), '/', '_');
            found.push_back({f, name});
        }
    }
    std::sort(skips.begin(), skips.end(), [](const Skip& a, const Skip& b) { return a.path < b.path; });
    std::map<std::string, fs::path> seen;
    for (const auto& s : found)
        if (auto [it, fresh] = seen.emplace(s.clip, s.path); !fresh)
            throw UserError(io::escaped(s.path.string()) + ": clip name " + io::in_quotes(s.clip) + " is taken by " +
                            io::escaped(it->second.string()) +
                            " (clips are named after the file stem, or the path below a folder)");
    return found;
}

/// OUT must look like an archive: `qlift import a.bvh b.bvh --force` would otherwise overwrite
/// b.bvh with HDF5.
void check_output_name(const fs::path& out) {
    const std::string ext = lowercase(out.extension().string());
    if (ext != ".h5" && ext != ".hdf5")
        throw UserError("import: the last argument, " + io::in_quotes(out.string()) +
                        ", is taken as the output archive but does not end in .h5 or .hdf5; did you forget OUT?");
}

struct Parsed {
    io::BvhMotion motion;
    std::optional<io::BvhClipArrays> arrays;  // converted on the compute thread (small enough files)
    std::optional<std::string> error;  // why the file is skipped
};

}  // namespace

int run_import(const ImportArgs& a) {
    if (a.paths.size() < 2)
        throw UserError("import needs BVH files or folders, then the output archive: qlift import A.bvh [DIR ...] OUT.h5");
    if (a.precision != "float" && a.precision != "double")
        throw UserError("unknown precision '" + a.precision + "' (expected float or double)");
    const io::Precision precision = a.precision == "float" ? io::Precision::f32 : io::Precision::f64;
    if (a.max_bvh_mib == 0 || a.max_bvh_mib > (std::uint64_t(1) << 43))
        throw UserError("--max-bvh-mib must be 1 to 8388608 (8 TiB), found " + std::to_string(a.max_bvh_mib));
    const std::uint64_t max_bytes = a.max_bvh_mib << 20;
    const fs::path out = a.paths.back();
    check_output_name(out);
    std::vector<Skip> skips;
    const std::vector<Source> sources = collect({a.paths.begin(), a.paths.end() - 1}, skips);
    if (!skips.empty() && a.strict)
        throw UserError(io::escaped(skips.front().path.string()) + ": " + skips.front().why +
                        " (--strict: nothing imported)");
    for (const Skip& s : skips) std::fprintf(stderr, "qlift: skipped %s: %s\n", io::escaped(s.path.string()).c_str(), s.why.c_str());
    if (sources.empty()) {
        if (!skips.empty())
            throw UserError("none of the " + std::to_string(skips.size()) + " .bvh files found could be imported");
        throw UserError("no .bvh files found in the given folders");
    }

    std::vector<fs::path> files;
    for (const auto& s : sources) files.push_back(s.path);
    check_room(out, files, 1.0);  // measured: an archive of doubles is 0.85 x its BVH text
    io::ArchiveWriter w(out, a.force);
    if (!a.compression.empty()) w.set_quaternion_compression(*io::parse_compression(a.compression));
    Progress progress(sources.size(), "files");
    std::map<std::string, const Source*> by_clip;
    for (const auto& s : sources) by_clip[s.clip] = &s;
    std::vector<std::string> clips;
    for (const auto& s : sources) clips.push_back(s.clip);

    std::size_t imported = 0, skipped = skips.size(), frames = 0, max_joints = 0;
    run_clips(clips, thread_count(a.exec.threads), [&](const std::string& clip) {
        const Source& src = *by_clip.at(clip);
        auto parsed = std::make_shared<Parsed>();
        return ClipTask{
            [parsed, &src, max_bytes, precision] {
                try {
                    parsed->motion = io::read_bvh(src.path, max_bytes);
                    if (parsed->motion.frames == 0) throw io::BvhError(src.path.string(), 0, "the file has no frames (Frames: 0)");
                    if (parsed->motion.joints.empty()) throw io::BvhError(src.path.string(), 0, "the file has no joints");
                    // Converted here, in parallel, unless larger than a block of write_bvh_clip.
                    parsed->arrays = io::convert_bvh_clip(parsed->motion, precision, std::size_t(64) << 20);
                } catch (const io::BvhError& e) {
                    parsed->error = e.what();
                }
            },
            [&, parsed, clip] {
                if (parsed->error) {
                    if (a.strict) throw UserError(*parsed->error + " (--strict: nothing imported)");
                    ++skipped;
                    progress.note("qlift: skipped " + *parsed->error);
                    progress.step(io::escaped(clip) + ": skipped");
                    return;
                }
                if (parsed->arrays) io::write_bvh_clip(w, clip, parsed->motion, *parsed->arrays);
                else io::write_bvh_clip(w, clip, parsed->motion, precision);
                const io::BvhMotion& m = parsed->motion;
                ++imported;
                frames += m.frames;
                max_joints = std::max(max_joints, m.joints.size());
                progress.step(io::escaped(clip) + ": " + std::to_string(m.frames) + " frames, " + std::to_string(m.joints.size()) +
                              " joints, " + std::to_string(1.0 / m.frame_time) + " Hz");
                parsed->motion = {};  // free it now: memory stays bounded to the clips in flight
                parsed->arrays.reset();
            }};
    });
    progress.finish();
    if (imported == 0) throw UserError("none of the " + std::to_string(sources.size() + skips.size()) + " files could be imported");
    w.commit();
    std::printf("imported %zu clip%s (%zu frames, up to %zu joints) into %s", imported, imported == 1 ? "" : "s", frames,
                max_joints, out.string().c_str());
    if (skipped) std::printf("; skipped %zu bad file%s (listed above)", skipped, skipped == 1 ? "" : "s");
    std::printf("\n");
    return skipped ? 2 : 0;
}

}  // namespace qlift::cli
