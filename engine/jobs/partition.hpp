#pragma once
// How a sharded job splits its clips (import: its files) over the ranks: by cost, with the
// deterministic greedy LPT rule (longest processing time first), so that every rank computes the
// same partition from the same list, with no message.

#include <cstdint>
#include <vector>

namespace qlift::jobs {

/// The rank (0 .. ranks-1) of each item: items taken by decreasing cost (equal costs by index),
/// each given to the rank with the least cost so far (equal loads: the lowest rank). Its largest
/// load is at most 4/3 of the best possible (Graham's bound) and at most the mean plus the
/// largest item. ranks >= 1.
std::vector<int> partition_by_cost(const std::vector<std::uint64_t>& costs, int ranks);

/// The largest rank's load over the mean load (1 for a perfect balance; 1 when there is no cost).
double load_balance(const std::vector<std::uint64_t>& costs, const std::vector<int>& owner, int ranks);

}  // namespace qlift::jobs
