#include "engine/jobs/partition.hpp"

#include <algorithm>
#include <numeric>
#include <queue>
#include <utility>

namespace qlift::jobs {

std::vector<int> partition_by_cost(const std::vector<std::uint64_t>& costs, int ranks) {
    std::vector<std::size_t> order(costs.size());
    std::iota(order.begin(), order.end(), std::size_t(0));
    std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return costs[a] > costs[b]; });
    // (load, rank), the least first; equal loads: the lowest rank.
    using Load = std::pair<unsigned long long, int>;
    std::priority_queue<Load, std::vector<Load>, std::greater<Load>> loads;
    for (int r = 0; r < std::max(ranks, 1); ++r) loads.push({0, r});
    std::vector<int> owner(costs.size(), 0);
    for (const std::size_t i : order) {
        Load least = loads.top();
        loads.pop();
        owner[i] = least.second;
        least.first += costs[i];
        loads.push(least);
    }
    return owner;
}

double load_balance(const std::vector<std::uint64_t>& costs, const std::vector<int>& owner, int ranks) {
    std::vector<double> load(std::size_t(std::max(ranks, 1)), 0.0);
    double total = 0;
    for (std::size_t i = 0; i < costs.size(); ++i) load[std::size_t(owner[i])] += double(costs[i]), total += double(costs[i]);
    if (total == 0) return 1;
    return *std::max_element(load.begin(), load.end()) / (total / double(load.size()));
}

}  // namespace qlift::jobs
