#include "engine/api/cluster.hpp"

#include "engine/jobs/ranks.hpp"

namespace qlift {

Cluster Cluster::join_launch() {
    const jobs::World w = jobs::join_world();
    return Cluster(w.rank, w.size);
}

Cluster Cluster::from_environment() noexcept {
    const jobs::LaunchEnv e = jobs::launch_from_environment();
    return Cluster(e.rank, e.size);
}

bool Cluster::available() noexcept { return jobs::mpi_built(); }

}  // namespace qlift
