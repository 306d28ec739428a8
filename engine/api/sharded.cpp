// The archive jobs sharded over a cluster's ranks (engine/api/detail/sharded.hpp): each rank runs
// the one-process job on its share into its shard; the results are combined as one process
// would have computed them (sums, maxima, means weighted as the job weights them).

#include <algorithm>

#include "engine/api/detail/job_control.hpp"
#include "engine/api/detail/sharded.hpp"
#include "io/sharded_archive.hpp"

namespace qlift::api {

ClipCosts clip_costs(const jobs::World& w, const std::filesystem::path& in, const std::vector<std::string>& names) {
    ClipCosts cc;
    jobs::agree(w, [&] {
        const Archive a(in);
        cc.clips = select_clips(a, names);
        for (const std::string& c : cc.clips) {
            const ClipInfo i = a.info(c);
            cc.costs.push_back(std::uint64_t(i.frames) * std::uint64_t(i.joints));
            cc.joints.push_back(i.joints);
        }
    });
    return cc;
}

namespace {
using Numbers = std::vector<std::vector<double>>;
using Loads = std::vector<double>;
double sum(const Numbers& n, std::size_t k) {
    double s = 0;
    for (const auto& v : n) s += v[k];
    return s;
}
double most(const Numbers& n, std::size_t k) {
    double s = 0;
    for (const auto& v : n) s = std::max(s, v[k]);
    return s;
}
// The mean of field k over every rank, each weighted by w[rank].
double weighted(const Numbers& n, std::size_t k, const Loads& w) {
    double s = 0, total = 0;
    for (std::size_t r = 0; r < n.size(); ++r) s += n[r][k] * w[r], total += w[r];
    return total > 0 ? s / total : 0;
}
}  // namespace

ArchiveJobResult sharded_archive_job(const ArchiveJob& job, const JobControl& control) {
    return run_sharded_archive(
        job, control, [](const ArchiveJob& j, const JobControl& c) { return run_archive_job(j, c); },
        [](const ArchiveJobResult& r) {
            return std::vector<double>{double(r.clips), double(r.off_unit), r.mean_change, r.max_change,
                                       r.noise, double(r.fault_samples), r.max_fault};
        },
        [](const Numbers& n, const Loads& quaternions, const Loads& joints) {
            ArchiveJobResult r;
            r.clips = std::size_t(sum(n, 0));
            r.off_unit = std::size_t(sum(n, 1));
            r.mean_change = weighted(n, 2, quaternions);  // the job's mean: over every quaternion
            r.max_change = most(n, 3);
            r.noise = weighted(n, 4, joints);  // the job's mean: over every clip's joints
            r.fault_samples = std::size_t(sum(n, 5));
            r.max_fault = most(n, 6);
            return r;
        });
}

ResampleJobResult sharded_resample(const ResampleJob& job, const JobControl& control) {
    return run_sharded_archive(
        job, control, [](const ResampleJob& j, const JobControl& c) { return resample_archive(j, c); },
        [](const ResampleJobResult& r) { return std::vector<double>{double(r.clips), double(r.dropped_wavelets)}; },
        [](const Numbers& n, const Loads&, const Loads&) {
            return ResampleJobResult{std::size_t(sum(n, 0)), std::size_t(sum(n, 1))};
        });
}

CompressJobResult sharded_compress(const CompressJob& job, const JobControl& control) {
    return run_sharded_archive(
        job, control, [](const CompressJob& j, const JobControl& c) { return compress_archive(j, c); },
        [](const CompressJobResult& r) {
            return std::vector<double>{double(r.clips),        double(r.frames),      double(r.stored_bytes),
                                       double(r.float32_bytes), double(r.input_bytes), r.max_error_cm,
                                       r.max_angle_deg};
        },
        [](const Numbers& n, const Loads&, const Loads&) {
            return CompressJobResult{std::size_t(sum(n, 0)), std::size_t(sum(n, 1)), std::size_t(sum(n, 2)),
                                     std::size_t(sum(n, 3)), std::size_t(sum(n, 4)), most(n, 5), most(n, 6)};
        });
}

DecompressJobResult sharded_decompress(const DecompressJob& job, const JobControl& control) {
    return run_sharded_archive(
        job, control, [](const DecompressJob& j, const JobControl& c) { return decompress_archive(j, c); },
        [](const DecompressJobResult& r) { return std::vector<double>{double(r.clips), double(r.decoded)}; },
        [](const Numbers& n, const Loads&, const Loads&) {
            return DecompressJobResult{std::size_t(sum(n, 0)), std::size_t(sum(n, 1))};
        });
}

}  // namespace qlift::api

namespace qlift {

std::size_t repack_archive(const std::filesystem::path& in, const std::filesystem::path& out, bool overwrite) {
    return api::run_job("repack", JobControl{}, out, [&] { return io::repack_archive(in, out, overwrite); });
}

}  // namespace qlift
