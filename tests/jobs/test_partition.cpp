// The sharded jobs' partition (engine/jobs/partition.hpp): greedy LPT by cost, against an
// exhaustive search of the best partition on small sets, and its determinism.

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <random>
#include <vector>

#include "engine/jobs/partition.hpp"

namespace {

using qlift::jobs::load_balance;
using qlift::jobs::partition_by_cost;

std::uint64_t largest_load(const std::vector<std::uint64_t>& costs, const std::vector<int>& owner, int ranks) {
    std::vector<std::uint64_t> load(std::size_t(ranks), 0);
    for (std::size_t i = 0; i < costs.size(); ++i) load[std::size_t(owner[i])] += costs[i];
    return *std::max_element(load.begin(), load.end());
}

// The smallest largest load over every assignment (ranks^items of them).
std::uint64_t best_largest_load(const std::vector<std::uint64_t>& costs, int ranks) {
    std::vector<int> owner(costs.size(), 0);
    std::uint64_t best = ~std::uint64_t(0);
    for (;;) {
        best = std::min(best, largest_load(costs, owner, ranks));
        std::size_t i = 0;
        while (i < owner.size() && ++owner[i] == ranks) owner[i++] = 0;
        if (i == owner.size()) return best;
    }
}

TEST(Partition, WithinGrahamsBoundOfTheBestOnSmallSets) {
    std::mt19937_64 rng(7);
    for (int trial = 0; trial < 200; ++trial) {
        const int ranks = 2 + trial % 3;
        std::vector<std::uint64_t> costs(std::size_t(3 + trial % 6));
        for (auto& c : costs) c = 1 + rng() % 1000;
        const std::vector<int> owner = partition_by_cost(costs, ranks);
        ASSERT_EQ(owner.size(), costs.size());
        for (int o : owner) ASSERT_TRUE(o >= 0 && o < ranks);
        const std::uint64_t best = best_largest_load(costs, ranks);
        // Graham: LPT's largest load <= (4/3 - 1/(3 ranks)) x the best.
        EXPECT_LE(3.0 * double(ranks) * double(largest_load(costs, owner, ranks)), double(4 * ranks - 1) * double(best))
            << "trial " << trial;
    }
}

TEST(Partition, LargestFirstToTheLeastLoadedLowestRank) {
    // 10 to rank 0, 8 to rank 1, 7 to rank 2, 5 to rank 2 (7 is the least), 4 to rank 1 (8 < 10),
    // then both 1s to rank 0 (10, then 11, against 12 and 12): loads 12, 12, 12.
    const std::vector<std::uint64_t> costs{4, 10, 1, 7, 5, 8, 1};
    const std::vector<int> owner = partition_by_cost(costs, 3);
    EXPECT_EQ(owner, (std::vector<int>{1, 0, 0, 2, 2, 1, 0}));
    EXPECT_EQ(partition_by_cost(costs, 3), owner);  // deterministic
}

TEST(Partition, EqualCostsGoRoundTheRanks) {
    const std::vector<std::uint64_t> costs(7, 5);
    EXPECT_EQ(partition_by_cost(costs, 3), (std::vector<int>{0, 1, 2, 0, 1, 2, 0}));
    EXPECT_EQ(partition_by_cost(costs, 1), std::vector<int>(7, 0));
}

TEST(Partition, LoadBalanceOfALargeSetAndOfASkewedOne) {
    std::mt19937_64 rng(11);
    std::vector<std::uint64_t> costs(800);
    for (auto& c : costs) c = 1000 + rng() % 100000;
    for (int ranks : {2, 3, 8}) {
        const double b = load_balance(costs, partition_by_cost(costs, ranks), ranks);
        EXPECT_GE(b, 1.0);
        EXPECT_LE(b, 1.05) << ranks << " ranks";
    }
    std::vector<std::uint64_t> skewed(800, 1000);
    skewed[400] = 100000;  // one clip 100x the others
    EXPECT_LE(load_balance(skewed, partition_by_cost(skewed, 2), 2), 1.05);
    // Round robin would give that rank 400 clips + the big one: (399 + 100) / (899 / 2) = 1.11
    std::vector<int> round_robin(skewed.size());
    for (std::size_t i = 0; i < skewed.size(); ++i) round_robin[i] = int(i % 2);
    EXPECT_GT(load_balance(skewed, round_robin, 2), 1.1);
}

}  // namespace
