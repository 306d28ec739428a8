#pragma once
// Wall-clock timing for qlift_compression: the median of a few runs where one run is short.

#include <algorithm>
#include <chrono>
#include <cstddef>
#include <vector>

namespace qlift::bench::codec {

/// Runs fn() at least once and again (up to max_runs in all) while the runs so far took less
/// than budget_s together; returns the median run's seconds. fn must leave the same state after
/// every run (each run redoes the whole job).
template <class Fn>
double median_seconds(Fn&& fn, std::size_t max_runs = 5, double budget_s = 0.3) {
    std::vector<double> runs;
    double total = 0;
    do {
        const auto t0 = std::chrono::steady_clock::now();
        fn();
        const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        runs.push_back(s);
        total += s;
    } while (runs.size() < max_runs && total < budget_s);
    std::sort(runs.begin(), runs.end());
    const std::size_t n = runs.size();
    return n % 2 ? runs[n / 2] : 0.5 * (runs[n / 2 - 1] + runs[n / 2]);
}

}  // namespace qlift::bench::codec
