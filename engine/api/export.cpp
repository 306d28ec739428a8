// qlift export (engine/api/jobs.hpp, export_bvh): clips back to BVH, each file written whole or
// not at all; a long clip in blocks of frames, so that memory follows the block, not the clip.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <memory>

#include "base/blocks.hpp"
#include "engine/api/detail/job_control.hpp"
#include "engine/api/detail/sharded.hpp"
#include "engine/jobs/common.hpp"
#include "engine/jobs/pipeline.hpp"
#include "engine/api/qlift.hpp"
#include "io/atomic_file.hpp"
#include "io/bvh_write.hpp"
#include "base/quote.hpp"

namespace qlift {
namespace {

namespace fs = std::filesystem;
using ClipTask = jobs::Task;

// Why clip `c` cannot name its file OUTDIR/<c>.bvh, or "": a name that is not printable UTF-8
// text (a newline or a terminal escape in a file name) or too long for one.
std::string file_name_problem(const std::string& c) {
    for (const char ch : c)
        if (const auto b = static_cast<unsigned char>(ch); b < 0x20 || b == 0x7F) return "a control character";
    if (!is_valid_utf8(c)) return "bytes that are not UTF-8";
    if (c.size() + 4 > 255) return std::to_string(c.size()) + " bytes; a file name holds at most 255 with '.bvh'";
    return {};
}

ExportResult export_files(const ExportJob& a, const JobControl& control) {
    JobObserver* const observer = control.observer;
    const io::ArchiveReader in(a.in);
    const auto clips = jobs::selected_clips(in, a.clips);
    for (const auto& c : clips) {
        if (const std::string why = file_name_problem(c); !why.empty())
            throw FileError(jobs::where(a.in, c) + ": the name cannot name a BVH file (" + why + ")");
        // BVH keeps the rate as its Frame Time, 1 / rate: a subnormal rate has no finite one.
        if (const double rate = in.info(c).frame_rate; !(std::isfinite(1 / rate) && 1 / rate > 0)) {
            char buf[64];
            std::snprintf(buf, sizeof buf, "%.6g", rate);
            throw FileError(jobs::where(a.in, c) + ": frame_rate " + buf + " Hz has no finite BVH Frame Time (1 / rate)");
        }
    }
    std::error_code ec;
    if (fs::exists(a.out_dir, ec) && !fs::is_directory(a.out_dir, ec))
        throw FileError(a.out_dir.string() + ": exists and is not a folder");
    if (!a.overwrite)  // refuse before writing anything rather than after half the clips
        for (const auto& c : clips)
            if (fs::exists(fs::path(a.out_dir) / (c + ".bvh")))
                throw OutputExists(fs::path(a.out_dir) / (c + ".bvh"), true);
    // The whole set or nothing (io/atomic_file.hpp): files go to a staging folder that becomes
    // OUTDIR, or is exchanged with an existing one, once every clip is written; a failure or a
    // signal before that removes it.
    io::AtomicFolder set(a.out_dir, a.overwrite);
    if (observer) observer->started(clips.size());
    api::check_cancelled(control, a.out_dir);
    // Reported as done: the file's final name, its frames and joints.
    auto done = [&](const std::string& c, std::size_t frames, std::size_t joints) {
        if (observer) {
            JobClip j;
            j.clip = c;
            j.file = a.out_dir / (c + ".bvh");
            j.frames = frames;
            j.joints = joints;
            observer->clip_done(j);
        }
        api::check_cancelled(control, a.out_dir);
    };
    jobs::run_clips(clips, jobs::thread_count(a.threads), [&](const std::string& c) {
        const io::ClipInfo info = in.info(c);
        // default_block_bytes of rotations and positions per block (the text takes about as much again).
        const std::size_t block = a.block_frames ? a.block_frames : default_block_frames(info.joints * 7 * sizeof(double));
        if (info.frames > block) {  // a long clip: read, formatted and written block by block
            return ClipTask{[] {}, [&, c, info, block] {
                                const fs::path file = set.staging() / (c + ".bvh");
                                std::size_t first = 0;
                                std::vector<std::array<double, 3>> angles;  // continuity across blocks
                                io::write_bvh_pieces(
                                    file,
                                    [&](std::string& piece) {
                                        if (first == info.frames) return false;
                                        const std::size_t count = std::min(block, info.frames - first);
                                        const io::BvhMotion m = io::motion_from_clip(in, c, first, count, angles);
                                        piece = first == 0 ? io::format_bvh_header(m, info.frames) + io::format_bvh_frames(m)
                                                           : io::format_bvh_frames(m);
                                        first += count;
                                        return true;
                                    },
                                    false);
                                done(c, info.frames, info.joints);
                            }};
        }
        auto motion = std::make_shared<io::BvhMotion>(io::motion_from_clip(in, c));
        auto text = std::make_shared<std::string>();
        return ClipTask{[motion, text] { *text = io::format_bvh(*motion); },
                        [&, motion, text, c] {
                            io::write_bvh_text(set.staging() / (c + ".bvh"), *text, false);
                            done(c, motion->frames, motion->joints.size());
                        }};
    });
    set.commit();
    return ExportResult{clips.size()};
}

}  // namespace

namespace api {

// Each rank writes its clips' files into its own part of one staging folder; rank 0 gathers them
// into OUTDIR as one set (engine/jobs/sharded.hpp, ShardedFolder).
ExportResult sharded_export(const ExportJob& job, const JobControl& control) {
    const jobs::World world = world_of(*control.cluster);
    const ClipCosts cc = clip_costs(world, job.in, job.clips);
    jobs::agree(world, [&] {  // what one process refuses before writing anything
        std::error_code ec;
        if (fs::exists(job.out_dir, ec) && !fs::is_directory(job.out_dir, ec))
            throw FileError(job.out_dir.string() + ": exists and is not a folder");
        if (!job.overwrite)
            for (const auto& c : cc.clips)
                if (fs::exists(fs::path(job.out_dir) / (c + ".bvh")))
                    throw OutputExists(fs::path(job.out_dir) / (c + ".bvh"), true);
    });
    const std::vector<int> owner = jobs::partition_by_cost(cc.costs, world.size);
    const std::vector<std::string> mine = share_of(cc.clips, owner, world.rank);
    jobs::ShardedFolder out(world, job.out_dir, job.overwrite);
    ExportResult local{};
    jobs::agree(world, [&] {
        local = run_share(job, control, mine, [&](ExportJob& j) { j.out_dir = out.part(); },
                          [](const ExportJob& j, const JobControl& c) { return export_files(j, c); });
    });
    ExportResult r;
    for (const auto& v : gather_numbers({double(local.clips)})) r.clips += std::size_t(v[0]);
    out.commit();
    return r;
}

}  // namespace api

ExportResult export_bvh(const ExportJob& job, const JobControl& control) {
    if (api::sharded(control)) return api::run_job("export", control, job.out_dir, [&] { return api::sharded_export(job, control); });
    return api::run_job("export", control, job.out_dir, [&] { return export_files(job, control); });
}

}  // namespace qlift
