// The archive jobs of the public API (engine/api/jobs.hpp) over engine/jobs/: decompose,
// reconstruct, denoise, resample and features of an archive, with progress reported to a
// JobObserver, a CancelFlag checked between clips and blocks, and the API's exceptions.

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <string>
#include <utility>

#include "engine/api/detail/denoise_options.hpp"
#include "engine/api/detail/codec_bound.hpp"
#include "engine/api/detail/errors.hpp"
#include "engine/api/detail/job_control.hpp"
#include "engine/api/detail/sharded.hpp"
#include "engine/denoise/denoise.hpp"
#include "engine/jobs/archive_transform.hpp"
#include "engine/jobs/common.hpp"
#include "engine/jobs/compress_archive.hpp"
#include "engine/jobs/feature_archive.hpp"
#include "engine/jobs/profile.hpp"
#include "engine/jobs/resample_archive.hpp"
#include "engine/api/qlift.hpp"
#include "io/archive.hpp"
#include "io/compression.hpp"
#include "io/feature_table.hpp"
#include "base/quote.hpp"

namespace qlift {
namespace api {

void check_cancelled(const JobControl& c, const std::filesystem::path& out) {
    if (c.cancel && c.cancel->requested()) throw Cancelled(out.string() + ": cancelled; nothing written");
}

}  // namespace api

namespace {

// The jobs layer's progress interfaces (one per job kind), forwarded to the public observer,
// with the cancel flag checked after each report.
template <class Progress>
class Forwarding : public Progress {
public:
    Forwarding(const JobControl& c, std::filesystem::path out) : c_(c), out_(std::move(out)) {}
    void started(std::size_t clips) override {
        if (c_.observer) c_.observer->started(clips);
        api::check_cancelled(c_, out_);
    }

protected:
    // A clip's summary to the observer (made only when there is one).
    template <class MakeClip>
    void report_clip(MakeClip&& make) {
        if (c_.observer) c_.observer->clip_done(make());
        api::check_cancelled(c_, out_);
    }
    const JobControl& c_;
    std::filesystem::path out_;
};

class TransformObserver : public Forwarding<jobs::TransformProgress> {
public:
    using Forwarding::Forwarding;
    void blocks_started(const std::string& clip, std::size_t blocks) override {
        if (c_.observer) c_.observer->blocks_started(clip, blocks);
    }
    void block_done(const std::string& clip, const FrameBlock& b) override {
        if (c_.observer) c_.observer->block_done(clip, b.first, b.last);
        api::check_cancelled(c_, out_);
    }
    void blocks_finished(const std::string& clip) override {
        if (c_.observer) c_.observer->blocks_finished(clip);
    }
    void clip_done(const jobs::ClipResult& r) override {
        report_clip([&] {
            JobClip j;
            j.clip = r.clip;
            j.frames = r.frames;
            j.joints = r.joints;
            j.scheme = r.scheme;
            j.levels = r.levels;
            j.off_unit = r.off_unit;
            j.mean_change = r.change.mean;
            j.max_change = r.change.max;
            j.noise = r.noise;
            j.faults = r.faults;
            j.clamped = r.clamped;
            j.position_noise = r.position_noise;
            return j;
        });
    }
};

class ResampleObserver : public Forwarding<jobs::ResampleProgress> {
public:
    using Forwarding::Forwarding;
    void clip_done(const jobs::ResampledClip& r) override {
        report_clip([&] {
            JobClip j;
            j.clip = r.clip;
            j.frames = r.frames_in;
            j.frames_out = r.frames_out;
            j.joints = r.joints;
            j.frame_rate = r.rate_in;
            j.dropped_wavelet = r.dropped_wavelet;
            return j;
        });
    }
};

class FeatureObserver : public Forwarding<jobs::FeatureProgress> {
public:
    using Forwarding::Forwarding;
    void clip_done(const jobs::FeatureClip& r) override {
        report_clip([&] {
            JobClip j;
            j.clip = r.clip;
            j.frames = r.frames;
            j.frames_out = r.frames_at_rate;
            j.rows = r.rows;
            j.levels = r.levels;
            return j;
        });
    }
};

class CompressObserver : public Forwarding<jobs::CompressProgress> {
public:
    using Forwarding::Forwarding;
    void clip_done(const jobs::CompressedClipResult& r) override {
        report_clip([&] {
            JobClip j;
            j.clip = r.clip;
            j.frames = r.frames;
            j.joints = r.joints;
            j.stored_bytes = r.stored_bytes;
            j.input_bytes = r.input_bytes;
            j.max_error_cm = r.stats.max_error_cm;
            j.max_angle_deg = r.stats.max_angle_deg;
            return j;
        });
    }
};

class DecompressObserver : public Forwarding<jobs::DecompressProgress> {
public:
    using Forwarding::Forwarding;
    void clip_done(const jobs::DecompressedClipResult& r) override {
        report_clip([&] {
            JobClip j;
            j.clip = r.clip;
            j.frames = r.frames;
            j.joints = r.joints;
            j.decoded = r.decoded;
            return j;
        });
    }
};

}  // namespace

// ---- compress, decompress -----------------------------------------------------------------

CompressJobResult compress_archive(const CompressJob& job, const JobControl& control) {
    if (api::sharded(control)) return api::run_job("compress", control, job.out, [&] { return api::sharded_compress(job, control); });
    return api::run_job("compress", control, job.out, [&] {
        jobs::CompressRequest r;
        r.in = job.in;
        r.out = job.out;
        r.bound = api::codec_bound(job.bound);
        r.overwrite = job.overwrite;
        r.clips = job.clips;
        r.threads = job.threads;
        r.block_frames = job.block_frames;
        CompressObserver progress(control, job.out);
        const jobs::CompressResult t = jobs::compress_archive(r, &progress);
        return CompressJobResult{t.clips, t.frames, t.stored_bytes, t.float32_bytes, t.input_bytes, t.max_error_cm,
                                 t.max_angle_deg};
    });
}

DecompressJobResult decompress_archive(const DecompressJob& job, const JobControl& control) {
    if (api::sharded(control)) return api::run_job("decompress", control, job.out, [&] { return api::sharded_decompress(job, control); });
    return api::run_job("decompress", control, job.out, [&] {
        jobs::DecompressRequest r;
        r.in = job.in;
        r.out = job.out;
        r.compression = job.compression;
        r.overwrite = job.overwrite;
        r.clips = job.clips;
        r.threads = job.threads;
        r.block_frames = job.block_frames;
        DecompressObserver progress(control, job.out);
        const jobs::DecompressResult t = jobs::decompress_archive(r, &progress);
        return DecompressJobResult{t.clips, t.decoded};
    });
}

// ---- decompose, reconstruct, denoise ------------------------------------------------------

ArchiveJobResult run_archive_job(const ArchiveJob& job) { return run_archive_job(job, JobControl{}); }

ArchiveJobResult run_archive_job(const ArchiveJob& job, const JobControl& control) {
    const char* name = job.op == ArchiveOperation::decompose     ? "decompose"
                       : job.op == ArchiveOperation::reconstruct ? "reconstruct"
                       : job.op == ArchiveOperation::edit        ? "edit"
                                                                 : "denoise";
    if (api::sharded(control)) return api::run_job(name, control, job.out, [&] { return api::sharded_archive_job(job, control); });
    return api::run_job(name, control, job.out, [&] {
        jobs::TransformRequest r;
        r.op = job.op == ArchiveOperation::decompose     ? jobs::Operation::decompose
               : job.op == ArchiveOperation::reconstruct ? jobs::Operation::reconstruct
               : job.op == ArchiveOperation::edit        ? jobs::Operation::edit
                                                         : jobs::Operation::denoise;
        const DenoiseOptions& o = job.options;
        r.in = job.in;
        r.out = job.out;
        r.scheme = o.scheme;
        r.levels = o.levels;
        if (job.op == ArchiveOperation::denoise) {
            o.validate();  // the per-clip checks (zero, shifts against the clip's levels) in the job
            if (o.method == DenoiseMethod::zero) r.zero = o.zero;
            else r.thresholds = threshold_options_of(o);
            r.positions = !job.rotations_only;
        }
        if (job.op == ArchiveOperation::edit) {
            EditOptions e;
            e.scheme = o.scheme, e.levels = o.levels, e.gains = job.gains, e.coarse_gain = job.coarse_gain;
            e.validate();  // the per-clip checks (levels against the clip's) in the job
            r.gains = job.gains;
            r.coarse_gain = job.coarse_gain;
            r.joints = job.joints;
        }
        r.compression = job.compression;
        r.overwrite = job.overwrite;
        r.renormalize = o.renormalize;
        r.block_frames = job.block_frames;
        r.clips = job.clips;
        r.exec = o.exec;
        TransformObserver progress(control, job.out);
        jobs::profile::Totals totals;
        const jobs::profile::Recording recording(control.stage_times ? &totals : nullptr);
        const jobs::TransformResult t = jobs::transform_archive(r, &progress);
        if (control.stage_times) {
            control.stage_times->clear();
            for (std::size_t i = 0; i < jobs::profile::stages; ++i)
                if (const long long n = totals.calls[i].load())
                    control.stage_times->push_back({jobs::profile::stage_name(jobs::profile::Stage(i)),
                                                    double(totals.ns[i].load()) * 1e-9, std::size_t(n)});
        }
        return ArchiveJobResult{t.clips, t.off_unit, t.change.mean, t.change.max, t.noise, t.fault_samples, t.max_fault,
                                t.clamped, t.position_noise, t.position_axes};
    });
}

// ---- resample, features -------------------------------------------------------------------

ResampleJobResult resample_archive(const ResampleJob& job, const JobControl& control) {
    if (api::sharded(control)) return api::run_job("resample", control, job.out, [&] { return api::sharded_resample(job, control); });
    return api::run_job("resample", control, job.out, [&] {
        jobs::ResampleRequest r;
        r.in = job.in;
        r.out = job.out;
        r.rate = job.rate;
        r.method = job.method;
        r.overwrite = job.overwrite;
        r.clips = job.clips;
        r.exec = job.exec;
        ResampleObserver progress(control, job.out);
        const jobs::ResampleResult res = jobs::resample_archive(r, &progress);
        return ResampleJobResult{res.clips, res.dropped_wavelets};
    });
}

namespace {

jobs::FeatureRequest feature_request(const FeaturesJob& job) {
        const FeaturesOptions& o = job.options;
        jobs::FeatureRequest r;
        r.in = job.in;
        r.out = job.out;
        r.options.scheme = o.scheme;
        r.options.levels = o.levels;
        r.options.rate = o.rate;
        r.options.method = o.method;
        r.options.frame = o.frame;
        r.options.exec = o.exec;
        r.all_statistics = o.all_statistics;
        if (o.window != 0) r.window = o.window;  // the job checks them (> 0, finite)
        if (o.hop != 0) r.hop = o.hop;
        r.overwrite = job.overwrite;
        r.clips = job.clips;
        r.exec = o.exec;
        return r;
}

// A feature table as bytes, and back: what a rank of a sharded run sends rank 0. Names are
// separated by '\n' (no clip or column name holds a control character).
std::string table_bytes(const io::FeatureTable& t) {
    std::string b;
    auto put = [&](const void* p, std::size_t n) { b.append(static_cast<const char*>(p), n); };
    const std::uint64_t rows = t.clip.size(), cols = t.columns.size();
    put(&rows, 8);
    put(&cols, 8);
    for (const auto& c : t.columns) b += c + '\n';
    for (const auto& c : t.clip) b += c + '\n';
    put(t.start_frame.data(), rows * 8);
    put(t.end_frame.data(), rows * 8);
    put(t.values.data(), rows * cols * sizeof(float));
    return b;
}
io::FeatureTable table_of(const std::string& b) {
    io::FeatureTable t;
    std::size_t at = 0;
    std::uint64_t rows = 0, cols = 0;
    std::memcpy(&rows, b.data(), 8);
    std::memcpy(&cols, b.data() + 8, 8);
    at = 16;
    auto name = [&] {
        const std::size_t end = b.find('\n', at);
        std::string s = b.substr(at, end - at);
        at = end + 1;
        return s;
    };
    for (std::uint64_t i = 0; i < cols; ++i) t.columns.push_back(name());
    for (std::uint64_t i = 0; i < rows; ++i) t.clip.push_back(name());
    t.start_frame.resize(rows);
    t.end_frame.resize(rows);
    t.values.resize(rows * cols);
    std::memcpy(t.start_frame.data(), b.data() + at, rows * 8), at += rows * 8;
    std::memcpy(t.end_frame.data(), b.data() + at, rows * 8), at += rows * 8;
    std::memcpy(t.values.data(), b.data() + at, rows * cols * sizeof(float));
    return t;
}

}  // namespace

namespace api {

// Each rank computes its clips' rows; rank 0 gathers them, puts them in the one-process order
// (clips in the selection's order, each clip's rows as computed) and writes the one table.
FeaturesJobResult sharded_features(const FeaturesJob& job, const JobControl& control) {
    const jobs::World world = world_of(*control.cluster);
    const ClipCosts cc = clip_costs(world, job.in, job.clips);
    jobs::agree(world, [&] {  // refused before any work, as one process does
        if (!job.overwrite && std::filesystem::exists(job.out)) throw OutputExists(job.out, true);
        io::check_feature_table_dest(job.out, jobs::is_csv(job.out), job.overwrite);
    });
    const std::vector<int> owner = jobs::partition_by_cost(cc.costs, world.size);
    const std::vector<std::string> mine = share_of(cc.clips, owner, world.rank);
    io::FeatureTable table;
    jobs::FeatureResult local;
    jobs::agree(world, [&] {
        if (mine.empty()) return;
        jobs::FeatureRequest r = feature_request(job);
        r.clips = mine;
        r.table_out = &table;
        FeatureObserver progress(control, job.out);
        local = jobs::features_archive(r, &progress);
    });
    const auto all = gather_numbers({double(local.clips), double(local.rows), double(local.short_clips)});
    const std::vector<std::string> tables = jobs::gather_all(mine.empty() ? std::string() : table_bytes(table));
    FeaturesJobResult result;
    for (const auto& v : all) result.clips += std::size_t(v[0]), result.rows += std::size_t(v[1]), result.short_clips += std::size_t(v[2]);
    jobs::agree(world, [&] {
        if (world.rank != 0) return;
        std::vector<io::FeatureTable> parts(tables.size());
        int first = -1;
        for (std::size_t k = 0; k < tables.size(); ++k) {
            if (tables[k].empty()) continue;
            parts[k] = table_of(tables[k]);
            if (first < 0) first = int(k);
            else if (parts[k].columns != parts[std::size_t(first)].columns)
                throw Hinted<InputError>(Phrase(jobs::where(job.in, parts[k].clip.empty() ? std::string() : parts[k].clip[0]) +
                                                ": its skeleton differs from clip " + in_quotes(parts[std::size_t(first)].clip[0]) +
                                                "'s; features need one skeleton per run: select clips of one skeleton with ")
                                             .add(Option::clips));
        }
        // Where each clip's rows are: parts[rank], rows [begin, end).
        std::vector<std::size_t> next(parts.size(), 0);
        // The parameters, as one process states them (its source, its rate, ...): rank 0's table's
        // (LPT gives rank 0 the largest clip, so it has one whenever there are clips).
        auto text_params = table.text_params;
        auto number_params = table.number_params;
        if (mine.empty()) {
            jobs::FeatureRequest r = feature_request(job);
            r.clips = {cc.clips.front()};
            io::FeatureTable params;
            r.table_out = &params;
            (void)jobs::features_archive(r, nullptr);
            text_params = params.text_params;
            number_params = params.number_params;
        }
        // The rows in the one-process order, streamed to the table's writer: each clip's rows
        // are contiguous in its owner's part.
        io::FeatureTableHead head{parts[std::size_t(first)].columns, text_params, number_params, 0, 0};
        for (const auto& p : parts) {
            head.rows += p.clip.size();
            for (const auto& c : p.clip) head.longest_clip_name = std::max(head.longest_clip_name, c.size());
        }
        const std::size_t cols = head.columns.size();
        io::FeatureTableWriter out(job.out, jobs::is_csv(job.out), job.overwrite, std::move(head));
        for (std::size_t i = 0; i < cc.clips.size(); ++i) {
            const io::FeatureTable& p = parts[std::size_t(owner[i])];
            std::size_t& k = next[std::size_t(owner[i])];
            const std::size_t begin = k;
            while (k < p.clip.size() && p.clip[k] == cc.clips[i]) ++k;
            if (k > begin)
                out.add_rows(cc.clips[i], k - begin, p.start_frame.data() + begin, p.end_frame.data() + begin,
                             p.values.data() + begin * cols);
        }
        out.commit();
    }, true);
    for (const auto& v : gather_numbers({double(local.columns)})) result.columns = std::max(result.columns, std::size_t(v[0]));
    return result;
}

}  // namespace api

FeaturesJobResult features_archive(const FeaturesJob& job, const JobControl& control) {
    if (api::sharded(control)) return api::run_job("features", control, job.out, [&] { return api::sharded_features(job, control); });
    return api::run_job("features", control, job.out, [&] {
        jobs::FeatureRequest r = feature_request(job);
        FeatureObserver progress(control, job.out);
        const jobs::FeatureResult res = jobs::features_archive(r, &progress);
        return FeaturesJobResult{res.clips, res.rows, res.columns, res.short_clips};
    });
}

}  // namespace qlift
