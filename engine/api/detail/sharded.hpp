#pragma once
// The archive jobs run sharded over a Cluster of more than one rank (engine/api/cluster.hpp):
// the clips partitioned by cost (engine/jobs/partition.hpp), each rank's share run by the same
// job into its shard, the outcome agreed, the output committed whole (engine/jobs/sharded.hpp),
// the results combined. Internal to the library.

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "engine/api/qlift.hpp"
#include "engine/jobs/partition.hpp"
#include "engine/jobs/ranks.hpp"
#include "engine/jobs/sharded.hpp"

namespace qlift::api {

/// The job's cluster when it has more than one rank, else null (the job runs as one process).
inline const Cluster* sharded(const JobControl& c) noexcept {
    return c.cluster && c.cluster->size() > 1 ? c.cluster : nullptr;
}
inline jobs::World world_of(const Cluster& c) noexcept { return {c.rank(), c.size()}; }

/// The items of `owner` that are this rank's, in their order.
template <class T>
std::vector<T> share_of(const std::vector<T>& items, const std::vector<int>& owner, int rank) {
    std::vector<T> mine;
    for (std::size_t i = 0; i < items.size(); ++i)
        if (owner[i] == rank) mine.push_back(items[i]);
    return mine;
}

/// Every rank's numbers (the same count on each), indexed by rank.
inline std::vector<std::vector<double>> gather_numbers(const std::vector<double>& mine) {
    std::string text;
    for (double v : mine) {
        char buf[40];
        std::snprintf(buf, sizeof buf, "%.17g ", v);
        text += buf;
    }
    std::vector<std::vector<double>> all;
    for (const std::string& s : jobs::gather_all(text)) {
        std::vector<double> v;
        const char* p = s.c_str();
        char* end = nullptr;
        for (double x = std::strtod(p, &end); end != p; x = std::strtod(p, &end)) v.push_back(x), p = end;
        all.push_back(std::move(v));
    }
    return all;
}

/// The selected clips of `in` and their costs (frames x joints), read by every rank (agreed).
struct ClipCosts {
    std::vector<std::string> clips;
    std::vector<std::uint64_t> costs;
    std::vector<std::uint64_t> joints;
};
ClipCosts clip_costs(const jobs::World& w, const std::filesystem::path& in, const std::vector<std::string>& names);

/// What this rank runs on its share: `job` with its clips limited to `mine`, its output moved to
/// this rank's part by `to_part`, never replacing one, run as one process; a default result when
/// the share is empty.
template <class Job, class ToPart, class Run>
auto run_share(const Job& job, const JobControl& control, const std::vector<std::string>& mine, ToPart to_part, Run run) {
    decltype(run(job, control)) local{};
    if (mine.empty()) return local;
    Job j = job;
    to_part(j);
    j.clips = mine;
    j.overwrite = false;
    JobControl c = control;
    c.cluster = nullptr;
    return run(j, c);
}

/// An archive-to-archive job (Job has in, out, overwrite, clips) sharded: `run(job, control)` on
/// this rank's share into its shard, `numbers(result)` to combine, `combine(per rank, costs)`.
template <class Job, class Run, class Numbers, class Combine>
auto run_sharded_archive(const Job& job, const JobControl& control, Run run, Numbers numbers, Combine combine) {
    const jobs::World world = world_of(*control.cluster);
    const ClipCosts cc = clip_costs(world, job.in, job.clips);
    const std::vector<int> owner = jobs::partition_by_cost(cc.costs, world.size);
    const std::vector<std::string> mine = share_of(cc.clips, owner, world.rank);
    jobs::ShardedArchive out(world, job.out, job.overwrite);
    decltype(run(job, control)) local{};
    jobs::agree(world, [&] { local = run_share(job, control, mine, [&](Job& j) { j.out = out.shard(); }, run); });
    const auto all = gather_numbers(numbers(local));
    std::vector<double> load(std::size_t(world.size), 0.0), joints(std::size_t(world.size), 0.0);
    for (std::size_t i = 0; i < owner.size(); ++i)
        load[std::size_t(owner[i])] += double(cc.costs[i]), joints[std::size_t(owner[i])] += double(cc.joints[i]);
    out.commit();
    return combine(all, load, joints);
}

}  // namespace qlift::api

namespace qlift::api {
// The sharded runs of the jobs (engine/api/sharded.cpp; import and export in their own files).
ArchiveJobResult sharded_archive_job(const ArchiveJob& job, const JobControl& control);
ResampleJobResult sharded_resample(const ResampleJob& job, const JobControl& control);
CompressJobResult sharded_compress(const CompressJob& job, const JobControl& control);
DecompressJobResult sharded_decompress(const DecompressJob& job, const JobControl& control);
FeaturesJobResult sharded_features(const FeaturesJob& job, const JobControl& control);
ImportResult sharded_import(const ImportJob& job, const JobControl& control);
ExportResult sharded_export(const ExportJob& job, const JobControl& control);
}  // namespace qlift::api
