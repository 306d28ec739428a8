#pragma once
// qlift's public C++ API: the ranks of an MPI launch (mpirun, srun). A program started N times by
// the launcher joins the launch once (Cluster::join_launch) and gives the Cluster to its jobs
// (JobControl::cluster, engine/api/jobs.hpp); each job then runs sharded: its clips (import: its
// files) partitioned over the ranks by cost, each rank running the job on its share with its
// threads and writing its own shard, the outcome agreed by every rank, the output put in place
// whole by rank 0 or not at all (README "On a cluster", docs/archive-format.md#sharded-archives).
// No MPI type appears here: the MPI calls are the library's (a build with QLIFT_MPI).

namespace qlift {

class Cluster {
public:
    /// A cluster of one: the jobs run as in one process.
    Cluster() = default;
    /// This process's place in the launch that started it. When the launcher's environment says
    /// there is more than one rank (Open MPI's OMPI_COMM_WORLD_SIZE, PMI_SIZE of MPICH and Slurm's
    /// PMI-2, Slurm's PMIx), MPI is initialized (once; finalized at exit); otherwise — no launcher,
    /// or a launch of one rank — this is a cluster of one and MPI is never called. InputError
    /// when the launch has more than one rank and this build has no MPI (each rank would run the
    /// whole job). Process-wide: for an executable (the qlift command), never called by the library.
    static Cluster join_launch();
    /// The rank and size the launcher's environment states, without calling MPI ({0, 1} with no
    /// launcher): for a program that decides before joining (rank 0 alone prints, say).
    static Cluster from_environment() noexcept;
    /// True when this build can run jobs sharded (it was built with MPI).
    static bool available() noexcept;

    int rank() const noexcept { return rank_; }
    int size() const noexcept { return size_; }

private:
    Cluster(int rank, int size) noexcept : rank_(rank), size_(size) {}
    int rank_ = 0, size_ = 1;
};

}  // namespace qlift
