#include "engine/noise.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <mutex>
#include <vector>

namespace qlift {
namespace {

// One level of the linearized scheme on a real signal (one axis of the rotation vectors), in the
// in-place layout: evens at 0, 2, ..., odds (-> details) at 1, 3, ... Boundary: the last even is
// repeated, like the schemes' own rule; the gains are read away from the ends anyway.
void linear_level(std::vector<double>& x, std::size_t step) {
    const std::size_t n = x.size() / step;
    auto at = [&](std::size_t k) -> double& { return x[k * step]; };
    for (std::size_t k = 1; k < n; k += 2) at(k) -= (at(k - 1) + (k + 1 < n ? at(k + 1) : at(k - 1))) / 2;
    for (std::size_t k = 0; k < n; k += 2) {
        const double dl = k >= 1 ? at(k - 1) : (k + 1 < n ? at(k + 1) : 0);
        const double dr = k + 1 < n ? at(k + 1) : dl;
        at(k) += (dl + dr) / 4;
    }
}

void haar_level(std::vector<double>& x, std::size_t step) {
    const std::size_t n = x.size() / step;
    for (std::size_t k = 0; k + 1 < n; k += 2) {
        const double e = x[k * step], o = x[(k + 1) * step];
        x[k * step] = (e + o) / 2;
        x[(k + 1) * step] = (o - e) / 2;
    }
}

double compute_gain(Scheme scheme, int level) {
    // The detail of `level` at the middle of a signal of 8 * 2^level samples, as a linear function of
    // the samples: its coefficients are the impulse responses (their support: under 3 * 2^level
    // samples); the gain is their norm.
    const std::size_t n = std::size_t(8) << level, row = (n / 2) | (std::size_t(1) << (level - 1));
    double sum = 0;
    std::vector<double> x(n);
    for (std::size_t i = 0; i < n; ++i) {
        std::fill(x.begin(), x.end(), 0.0);
        x[i] = 1;
        for (int j = 1; j <= level; ++j) {
            const std::size_t step = std::size_t(1) << (j - 1);
            std::vector<double> sub(n / step);
            for (std::size_t k = 0; k < sub.size(); ++k) sub[k] = x[k * step];
            if (scheme == Scheme::haar) haar_level(sub, 1);
            else linear_level(sub, 1);
            for (std::size_t k = 0; k < sub.size(); ++k) x[k * step] = sub[k];
        }
        sum += x[row] * x[row];
    }
    return std::sqrt(sum);
}

constexpr int exact_levels = 8;  // beyond, each level scales the gain by 1/sqrt(2) (their limit)

}  // namespace

double detail_gain(Scheme scheme, int level) {
    static std::mutex guard;
    static std::array<std::array<double, exact_levels + 1>, 2> cache{};
    const int s = scheme == Scheme::haar ? 0 : 1;
    const int j = std::clamp(level, 1, exact_levels);
    double g;
    {
        const std::lock_guard<std::mutex> lock(guard);
        if (cache[s][j] == 0) cache[s][j] = compute_gain(scheme, j);
        g = cache[s][j];
    }
    for (int k = exact_levels; k < level; ++k) g *= std::sqrt(0.5);
    return g;
}

double noise_from_finest(Scheme scheme, std::span<double> angles) {
    if (angles.empty()) return 0;
    const std::size_t mid = angles.size() / 2;
    std::nth_element(angles.begin(), angles.begin() + mid, angles.end());
    double m = angles[mid];
    if (angles.size() % 2 == 0) m = (m + *std::max_element(angles.begin(), angles.begin() + mid)) / 2;
    return m / (chi3_median * detail_gain(scheme, 1));
}

namespace {

// The k-th smallest (from 0) of finite non-negative floats, whose bit patterns order as unsigned
// integers: three passes of a histogram of the next 11, 11 and 10 bits among the values that share
// the bits found so far. false when a value is negative or not finite.
bool kth_nonnegative(std::span<const float> a, std::size_t k, float& out) {
    constexpr int shift[3] = {21, 10, 0}, width[3] = {11, 11, 10};
    std::uint32_t prefix = 0, mask = 0;
    for (int p = 0; p < 3; ++p) {
        std::array<std::uint32_t, 2048> count{};
        const std::uint32_t digit = (1u << width[p]) - 1;
        std::uint32_t bad = 0;
        for (float v : a) {
            const std::uint32_t u = __builtin_bit_cast(std::uint32_t, v);
            bad |= u >= 0x7f800000u;  // inf, NaN, or the sign bit
            if ((u & mask) == prefix) ++count[(u >> shift[p]) & digit];
        }
        if (bad) return false;
        std::uint32_t b = 0;
        for (; count[b] <= k; ++b) k -= count[b];
        prefix |= b << shift[p], mask |= digit << shift[p];
    }
    out = __builtin_bit_cast(float, prefix);
    return true;
}

}  // namespace

double noise_from_finest(Scheme scheme, std::span<const float> angles) {
    if (angles.empty()) return 0;
    const std::size_t mid = angles.size() / 2;
    float m = 0;
    if (!kth_nonnegative(angles, mid, m)) {
        std::vector<double> copy(angles.begin(), angles.end());
        return noise_from_finest(scheme, copy);
    }
    double med = m;
    if (angles.size() % 2 == 0) {
        // The largest of the lower half: the largest value below m if `mid` values are, else m.
        std::size_t below = 0;
        float most = 0;
        for (float v : angles)
            if (v < m) ++below, most = std::max(most, v);
        med = (med + double(below == mid ? most : m)) / 2;
    }
    return med / (chi3_median * detail_gain(scheme, 1));
}

}  // namespace qlift
