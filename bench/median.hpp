#pragma once
// The median of a sample (the middle two's mean for an even count; -1 for none): the figure the
// suite's tables and counters report of repeated timings.

#include <algorithm>
#include <vector>

namespace qlift::bench {

inline double median(std::vector<double> v) {
    if (v.empty()) return -1;
    std::sort(v.begin(), v.end());
    const std::size_t n = v.size();
    return n % 2 ? v[n / 2] : (v[n / 2 - 1] + v[n / 2]) / 2;
}

}  // namespace qlift::bench
