#pragma once
// The ranks of an MPI launch (mpirun, srun), the only code that calls MPI (engine/jobs/ranks.cpp;
// built with MPI when QLIFT_MPI is on). Everything the sharded jobs agree on goes through these
// few collectives, called from the main thread only (MPI_THREAD_FUNNELED): the jobs' threads never
// touch MPI.
//
// A process that no launcher started, or that is the only rank of its launch, never calls MPI at
// all (Open MPI's singleton init is slow and prints warnings on machines without a network): the
// launch is read from the launcher's environment first (launch_from_environment) and MPI is
// initialized only for more than one rank.

#include <cstdint>
#include <string>
#include <vector>

namespace qlift::jobs {

/// What the launcher's environment says of this process: its rank and the launch's size
/// (OMPI_COMM_WORLD_RANK/SIZE of Open MPI; PMI_RANK/SIZE of MPICH, Intel MPI and Slurm's PMI-2;
/// PMIX_RANK with SLURM_STEP_NUM_TASKS of Slurm's PMIx). {0, 1} when none is set.
struct LaunchEnv {
    int rank = 0, size = 1;
    const char* variable = nullptr;  ///< the variable that gave the size, or nullptr
};
LaunchEnv launch_from_environment() noexcept;

/// True in a build with MPI (QLIFT_MPI).
bool mpi_built() noexcept;

/// This process's rank and the launch's size, MPI initialized (once, process-wide) when the
/// environment says there is more than one rank; {0, 1} and no MPI call otherwise. InputError
/// when the environment says more than one rank and this build has no MPI. MPI is finalized at
/// exit (std::atexit), so an executable calls this, never the library on its own.
struct World {
    int rank = 0, size = 1;
};
World join_world();

// ---- collectives over the joined world (size > 1; each a no-op for a world of one) ----
/// The largest of every rank's `v` (MPI_Allreduce, MPI_MAX).
int max_over_ranks(int v);
/// Every rank's `s`, indexed by rank (MPI_Allgather of the lengths, then MPI_Allgatherv).
std::vector<std::string> gather_all(const std::string& s);
/// Rank 0's `s` on every rank (MPI_Bcast of its length, then of its bytes).
std::string broadcast_from_root(const std::string& s);

}  // namespace qlift::jobs
