#pragma once
// A job's output when it runs sharded over the ranks of an MPI launch (engine/jobs/ranks.hpp):
// every rank writes its own shard into one staging folder, the ranks agree on the outcome, and
// only when every rank succeeded does rank 0 put the whole in place (io/sharded_archive.hpp:
// OUT linking into OUT.shards/<rank>.h5); on any failure every rank's shard and the staging
// folder are removed. All or nothing, as one process's output is (io/atomic_file.hpp).
//
// Every function here is collective: each rank calls it, in the same order.

#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "engine/jobs/ranks.hpp"

namespace qlift::io {
class ArchiveWriter;
}

namespace qlift::jobs {

/// Runs `work` on this rank (it may throw) and agrees with every rank on the outcome
/// (MPI_Allreduce of a status, then, if any rank failed, every rank's error line): returns when
/// every rank succeeded; else throws on every rank. The error is this rank's own exception, as
/// thrown, when every rank failed with the same line (a failure of the run, not of one rank: an
/// output that exists, an option out of range); otherwise FileError "rank R of N: <R's line>" for
/// the lowest rank R that failed (it names the clip and file, as one process's error does).
/// `root_only`: the work is rank 0's alone (the others' does nothing): its failure is thrown as
/// rank 0's own exception there and as a FileError of its line elsewhere.
void agree(const World& world, const std::function<void()>& work, bool root_only = false);

/// A sharded archive output: OUT, OUT.shards/<rank>.h5.
class ShardedArchive {
public:
    /// Collective. Rank 0 checks OUT (OutputExists without overwrite; never a file that is not a
    /// qlift archive, as ArchiveWriter) and OUT.shards (OutputExists without overwrite) and makes
    /// the staging folder ".<OUT>.shards.tmp-<pid>-<n>" beside OUT (registered with
    /// io/interrupt.hpp: a signal removes it); every rank learns its name.
    ShardedArchive(const World& world, std::filesystem::path out, bool overwrite);
    /// Without commit(): this rank's shard is removed, and on rank 0 the staging folder.
    ~ShardedArchive();
    ShardedArchive(const ShardedArchive&) = delete;
    ShardedArchive& operator=(const ShardedArchive&) = delete;

    /// Where this rank writes its shard (an ordinary archive; a rank with no work writes none).
    std::filesystem::path shard() const;
    /// Collective, after every rank's shard is written (and agreed): rank 0 writes OUT linking
    /// every clip of every shard, then replaces OUT.shards by the staging folder and OUT by the
    /// linking archive (a previous OUT.shards is removed after). Agreed: on failure, every rank throws
    /// and nothing is left of this output.
    void commit();

private:
    World world_;
    std::filesystem::path out_, staging_;
    bool overwrite_ = false;
    bool committed_ = false;
    std::unique_ptr<io::ArchiveWriter> linking_;  // rank 0
};

/// A sharded folder of files (export's OUTDIR): every rank writes its files into its own
/// sub-folder of one staging folder; on commit rank 0 gathers them into one io::AtomicFolder.
class ShardedFolder {
public:
    ShardedFolder(const World& world, std::filesystem::path out_dir, bool overwrite);
    ~ShardedFolder();
    ShardedFolder(const ShardedFolder&) = delete;
    ShardedFolder& operator=(const ShardedFolder&) = delete;
    /// This rank's folder (it does not exist yet: the job creates it as its output folder).
    std::filesystem::path part() const;
    void commit();

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace qlift::jobs
