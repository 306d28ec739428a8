// The MPI calls of engine/jobs/ranks.hpp. Compiled with QLIFT_MPI=1 (CMakeLists.txt) when the
// build has MPI; without it the world is always one process.

#include "engine/jobs/ranks.hpp"

#include <cstdlib>
#include <stdexcept>

#include "base/errors.hpp"

#if QLIFT_MPI
#include <mpi.h>
#endif

namespace qlift::jobs {
namespace {

// A non-negative decimal integer from the environment, or -1.
int env_int(const char* name) noexcept {
    const char* s = std::getenv(name);
    if (!s || !*s) return -1;
    char* end = nullptr;
    const long v = std::strtol(s, &end, 10);
    if (*end != '\0' || v < 0 || v > (1 << 30)) return -1;
    return int(v);
}

#if QLIFT_MPI
World joined;
bool initialized = false;

void check_mpi(int rc, const char* what) {
    if (rc == MPI_SUCCESS) return;
    char text[MPI_MAX_ERROR_STRING] = {};
    int len = 0;
    MPI_Error_string(rc, text, &len);
    throw FileError(std::string("MPI: ") + what + " failed (" + std::string(text, std::size_t(len)) + ")");
}

void finalize_at_exit() {
    int done = 0;
    MPI_Finalized(&done);
    if (!done) MPI_Finalize();
}
#endif

}  // namespace

LaunchEnv launch_from_environment() noexcept {
    struct Pair {
        const char* rank;
        const char* size;
    };
    for (const Pair p : {Pair{"OMPI_COMM_WORLD_RANK", "OMPI_COMM_WORLD_SIZE"}, Pair{"PMI_RANK", "PMI_SIZE"},
                         Pair{"PMIX_RANK", "SLURM_STEP_NUM_TASKS"}}) {
        const int size = env_int(p.size), rank = env_int(p.rank);
        if (size >= 1 && rank >= 0 && rank < size) return LaunchEnv{rank, size, p.size};
    }
    return {};
}

bool mpi_built() noexcept {
#if QLIFT_MPI
    return true;
#else
    return false;
#endif
}

World join_world() {
    const LaunchEnv env = launch_from_environment();
    if (env.size <= 1) return {};
#if QLIFT_MPI
    if (initialized) return joined;
    int provided = 0;
    int argc = 0;
    char** argv = nullptr;
    check_mpi(MPI_Init_thread(&argc, &argv, MPI_THREAD_FUNNELED, &provided), "MPI_Init_thread");
    initialized = true;
    std::atexit(finalize_at_exit);
    // Errors come back as return codes (check_mpi): one line, not MPI's abort.
    MPI_Comm_set_errhandler(MPI_COMM_WORLD, MPI_ERRORS_RETURN);
    check_mpi(MPI_Comm_rank(MPI_COMM_WORLD, &joined.rank), "MPI_Comm_rank");
    check_mpi(MPI_Comm_size(MPI_COMM_WORLD, &joined.size), "MPI_Comm_size");
    return joined;
#else
    throw InputError("started as rank " + std::to_string(env.rank) + " of " + std::to_string(env.size) + " (" +
                     env.variable + "), but this qlift was built without MPI: every rank would run the whole job "
                     "(build with MPI: Debian's libopenmpi-dev, QLIFT_MPI on)");
#endif
}

int max_over_ranks(int v) {
#if QLIFT_MPI
    if (!initialized || joined.size <= 1) return v;
    int out = 0;
    check_mpi(MPI_Allreduce(&v, &out, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD), "MPI_Allreduce");
    return out;
#else
    return v;
#endif
}

std::vector<std::string> gather_all(const std::string& s) {
#if QLIFT_MPI
    if (!initialized || joined.size <= 1) return {s};
    const int n = joined.size;
    if (s.size() > std::size_t(1) << 30) throw FileError("MPI: a message of " + std::to_string(s.size()) + " bytes is too long");
    int len = int(s.size());
    const std::size_t ranks = std::size_t(n);
    std::vector<int> lens(ranks), offsets(ranks);
    check_mpi(MPI_Allgather(&len, 1, MPI_INT, lens.data(), 1, MPI_INT, MPI_COMM_WORLD), "MPI_Allgather");
    long long total = 0;
    for (int r = 0; r < n; ++r) offsets[std::size_t(r)] = int(total), total += lens[std::size_t(r)];
    if (total > (1LL << 31) - 1) throw FileError("MPI: the gathered messages exceed 2 GiB");
    std::string all(std::size_t(total), '\0');
    check_mpi(MPI_Allgatherv(s.data(), len, MPI_CHAR, all.data(), lens.data(), offsets.data(), MPI_CHAR, MPI_COMM_WORLD),
              "MPI_Allgatherv");
    std::vector<std::string> out;
    for (int r = 0; r < n; ++r) out.push_back(all.substr(std::size_t(offsets[std::size_t(r)]), std::size_t(lens[std::size_t(r)])));
    return out;
#else
    return {s};
#endif
}

std::string broadcast_from_root(const std::string& s) {
#if QLIFT_MPI
    if (!initialized || joined.size <= 1) return s;
    unsigned long long len = s.size();
    check_mpi(MPI_Bcast(&len, 1, MPI_UNSIGNED_LONG_LONG, 0, MPI_COMM_WORLD), "MPI_Bcast");
    std::string out = joined.rank == 0 ? s : std::string(std::size_t(len), '\0');
    if (len > 0) check_mpi(MPI_Bcast(out.data(), int(len), MPI_CHAR, 0, MPI_COMM_WORLD), "MPI_Bcast");
    return out;
#else
    return s;
#endif
}

}  // namespace qlift::jobs
