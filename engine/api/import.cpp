// qlift import (engine/api/jobs.hpp, import_bvh): BVH files and folders into one archive,
// parsed in parallel, written in order.

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstdio>
#include <map>
#include <memory>
#include <optional>

#include "base/blocks.hpp"
#include "engine/api/detail/job_control.hpp"
#include "engine/api/detail/sharded.hpp"
#include "engine/jobs/common.hpp"
#include "engine/jobs/pipeline.hpp"
#include "engine/api/qlift.hpp"
#include "io/bvh.hpp"
#include "io/compression.hpp"
#include "io/bvh_write.hpp"
#include "base/quote.hpp"

namespace qlift {
namespace {

namespace fs = std::filesystem;
using ClipTask = jobs::Task;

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
        if (ec || !fs::exists(status)) throw FileError(escaped(in.string()) + ": no such file or folder");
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
        if (ec) throw FileError(escaped(in.string()) + ": cannot list the folder (" + ec.message() + ")");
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
            throw FileError(escaped(s.path.string()) + ": clip name " + in_quotes(s.clip) + " is taken by " +
                            escaped(it->second.string()) +
                            " (clips are named after the file stem, or the path below a folder)");
    return found;
}

// The first bad file with strict: its line and "(strict: nothing imported)".
Hinted<FileError> strict_failure(const Phrase& why) {
    return Hinted<FileError>(Phrase(why).add(" (").add(Option::strict).add(": nothing imported)"));
}

struct Parsed {
    io::BvhMotion motion;
    std::optional<io::BvhClipArrays> arrays;  // converted on the compute thread (small enough files)
    std::optional<Phrase> error;  // why the file is skipped
};

// With nothing imported, the first file's reason is kept in the error (a caller that shows no
// progress, Python's, sees no other).
Hinted<FileError> none_imported(const std::string& what, const Phrase& first) {
    return Hinted<FileError>(Phrase("none of the " + what + " could be imported (the first: ").add(first).add(")"));
}

// The files of the inputs, the folder entries skipped reported (and refused with strict), or
// the error of an import with no file to read.
std::vector<Source> sources_of(const ImportJob& a, const JobControl& control, std::vector<Skip>& skips, bool report) {
    const std::vector<Source> sources = collect(a.inputs, skips);
    if (!skips.empty() && a.strict)
        throw strict_failure(escaped(skips.front().path.string()) + ": " + skips.front().why);
    if (control.observer && report)
        for (const Skip& s : skips) control.observer->skipped(s.path, Phrase(escaped(s.path.string()) + ": " + s.why));
    if (sources.empty()) {
        if (!skips.empty())
            throw none_imported(std::to_string(skips.size()) + " .bvh files found",
                                Phrase(escaped(skips.front().path.string()) + ": " + skips.front().why));
        throw FileError("no .bvh files found in the given folders");
    }
    return sources;
}

// `sources` into a.out; `skips` are the folder entries skipped already. `shard`: one rank's share
// of a sharded import (engine/api/detail/sharded.hpp), which may import nothing: the run's total
// decides. `first_skip_out`: the first reason a file was skipped, if any.
ImportResult import_sources(const ImportJob& a, const std::vector<Source>& sources, const std::vector<Skip>& skips,
                            const JobControl& control, bool shard, std::optional<Phrase>* first_skip_out) {
    const io::Precision precision = a.precision == Precision::f32 ? io::Precision::f32 : io::Precision::f64;
    const std::uint64_t max_bytes = a.max_bvh_bytes;
    const fs::path out = a.out;
    JobObserver* const observer = control.observer;

    std::vector<fs::path> files;
    for (const auto& s : sources) files.push_back(s.path);
    jobs::check_room(out, files, 1.0);  // measured: an archive of doubles is 0.85 x its BVH text
    io::ArchiveWriter w(out, a.overwrite);
    w.set_quaternion_compression(a.compression);
    if (observer) observer->started(sources.size());
    api::check_cancelled(control, out);
    std::map<std::string, const Source*> by_clip;
    for (const auto& s : sources) by_clip[s.clip] = &s;
    std::vector<std::string> clips;
    for (const auto& s : sources) clips.push_back(s.clip);

    std::size_t imported = 0, skipped = skips.size(), frames = 0, max_joints = 0;
    std::optional<Phrase> first_skip;
    if (!skips.empty()) first_skip = Phrase(escaped(skips.front().path.string()) + ": " + skips.front().why);
    jobs::run_clips(clips, jobs::thread_count(a.threads), [&](const std::string& clip) {
        const Source& src = *by_clip.at(clip);
        auto parsed = std::make_shared<Parsed>();
        return ClipTask{
            [parsed, &src, &w, max_bytes, precision] {
                try {
                    parsed->motion = io::read_bvh(src.path, max_bytes);
                    if (parsed->motion.frames == 0) throw io::BvhError(src.path.string(), 0, "the file has no frames (Frames: 0)");
                    if (parsed->motion.joints.empty()) throw io::BvhError(src.path.string(), 0, "the file has no joints");
                    // Converted here, in parallel, unless larger than a block of write_bvh_clip.
                    parsed->arrays = io::convert_bvh_clip(parsed->motion, precision, default_block_bytes, w);
                } catch (const io::BvhError& e) {
                    const auto* hint = dynamic_cast<const OptionHint*>(&e);
                    parsed->error = hint ? hint->line : Phrase(e.what());
                }
            },
            [&, parsed, clip] {
                if (parsed->error) {
                    if (a.strict) throw strict_failure(*parsed->error);
                    ++skipped;
                    if (!first_skip) first_skip = *parsed->error;
                    if (observer) {
                        observer->skipped(src.path, *parsed->error);
                        JobClip j;
                        j.clip = clip;
                        j.file = src.path;
                        j.skipped = true;
                        observer->clip_done(j);
                    }
                    api::check_cancelled(control, out);
                    return;
                }
                if (parsed->arrays) io::write_bvh_clip(w, clip, parsed->motion, *parsed->arrays);
                else io::write_bvh_clip(w, clip, parsed->motion, precision);
                const io::BvhMotion& m = parsed->motion;
                ++imported;
                frames += m.frames;
                max_joints = std::max(max_joints, m.joints.size());
                if (observer) {
                    JobClip j;
                    j.clip = clip;
                    j.file = src.path;
                    j.frames = m.frames;
                    j.joints = m.joints.size();
                    j.frame_rate = 1.0 / m.frame_time;
                    observer->clip_done(j);
                }
                parsed->motion = {};  // free it now: memory stays bounded to the clips in flight
                parsed->arrays.reset();
                api::check_cancelled(control, out);
            }};
    });
    if (first_skip_out) *first_skip_out = first_skip;
    if (imported == 0 && !shard)  // every file was skipped: first_skip is set
        throw none_imported(std::to_string(sources.size() + skips.size()) + " files", first_skip.value_or(Phrase("?")));
    w.commit();
    return ImportResult{imported, skipped, frames, max_joints};
}

ImportResult import_files(const ImportJob& a, const JobControl& control) {
    std::vector<Skip> skips;
    const std::vector<Source> sources = sources_of(a, control, skips, true);
    return import_sources(a, sources, skips, control, false, nullptr);
}

}  // namespace

namespace api {

// The files partitioned by size over the ranks; the folder entries skipped are rank 0's to
// report and count; the run fails when no rank imported a file, as one process does.
ImportResult sharded_import(const ImportJob& job, const JobControl& control) {
    const jobs::World world = world_of(*control.cluster);
    std::vector<Skip> skips;
    std::vector<Source> sources;
    std::vector<std::uint64_t> sizes;
    jobs::agree(world, [&] {
        sources = sources_of(job, control, skips, world.rank == 0);
        for (const Source& s : sources) {
            std::error_code ec;
            const std::uintmax_t n = fs::file_size(s.path, ec);
            sizes.push_back(ec ? 0 : std::uint64_t(n));
        }
    });
    const std::vector<int> owner = jobs::partition_by_cost(sizes, world.size);
    const std::vector<Source> mine = share_of(sources, owner, world.rank);
    jobs::ShardedArchive out(world, job.out, job.overwrite);
    ImportResult local{};
    std::optional<Phrase> first_skip;
    jobs::agree(world, [&] {
        if (mine.empty()) return;
        ImportJob j = job;
        j.out = out.shard();
        j.overwrite = false;
        JobControl c = control;
        c.cluster = nullptr;
        local = import_sources(j, mine, {}, c, true, &first_skip);
    });
    if (world.rank == 0) local.skipped += skips.size();
    const auto all = gather_numbers({double(local.clips), double(local.skipped), double(local.frames), double(local.max_joints)});
    ImportResult r;
    for (const auto& v : all)
        r.clips += std::size_t(v[0]), r.skipped += std::size_t(v[1]), r.frames += std::size_t(v[2]),
            r.max_joints = std::max(r.max_joints, std::size_t(v[3]));
    if (r.clips == 0) {  // every file skipped, on every rank: the first reason of the lowest rank
        std::string reason = first_skip ? first_skip->api() : std::string();
        if (world.rank == 0 && !skips.empty()) reason = escaped(skips.front().path.string()) + ": " + skips.front().why;
        std::string first;
        for (const std::string& s : jobs::gather_all(reason))
            if (first.empty()) first = s;
        throw none_imported(std::to_string(sources.size() + skips.size()) + " files", Phrase(first.empty() ? "?" : first));
    }
    out.commit();
    return r;
}

}  // namespace api

ImportResult import_bvh(const ImportJob& job, const JobControl& control) {
    if (api::sharded(control)) return api::run_job("import", control, job.out, [&] { return api::sharded_import(job, control); });
    return api::run_job("import", control, job.out, [&] { return import_files(job, control); });
}

}  // namespace qlift
