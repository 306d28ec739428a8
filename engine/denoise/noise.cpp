#include "engine/denoise/noise.hpp"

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
// integers: a histogram of the top 11 bits over every value, then the values in the k-th one's bin
// (and in the (k-1)-th's when `below`: both are wanted for an even count's median) copied out, and
// two histograms of the next 11 and 10 bits over those alone. false when a value is negative or
// not finite. out_below: the (k-1)-th smallest (k >= 1).
//
// select_bits: the low 21 bits of the k-th smallest of values that share their top 11 bits.
std::uint32_t select_bits(std::vector<std::uint32_t>& u, std::size_t k) {
    constexpr int shift[2] = {10, 0}, width[2] = {11, 10};
    std::uint32_t prefix = 0, mask = 0;
    for (int p = 0; p < 2; ++p) {
        std::array<std::uint32_t, 2048> count{};
        const std::uint32_t digit = (1u << width[p]) - 1;
        for (std::uint32_t v : u)
            if ((v & mask) == prefix) ++count[(v >> shift[p]) & digit];
        std::uint32_t b = 0;
        for (; count[b] <= k; ++b) k -= count[b];
        prefix |= b << shift[p], mask |= digit << shift[p];
    }
    return prefix;
}

bool kth_nonnegative(std::span<const float> a, std::size_t k, float& out, float* out_below) {
    std::array<std::uint32_t, 2048> count{};
    std::uint32_t bad = 0;
    for (float v : a) {
        const std::uint32_t u = __builtin_bit_cast(std::uint32_t, v);
        bad |= u >= 0x7f800000u;  // inf, NaN, or the sign bit
        ++count[(u >> 21) & 2047];
    }
    if (bad) return false;
    auto bin_of = [&](std::size_t r, std::size_t& rest) {
        std::uint32_t b = 0;
        for (; count[b] <= r; ++b) r -= count[b];
        rest = r;
        return b;
    };
    std::size_t rest = 0, rest_below = 0;
    const std::uint32_t b = bin_of(k, rest);
    const std::uint32_t b_below = out_below ? bin_of(k - 1, rest_below) : b;
    // The one or two bins' values (their order does not matter).
    std::vector<std::uint32_t> in_b(count[b]), in_below(b_below == b ? 0 : count[b_below]);
    std::size_t nb = 0, nl = 0;
    std::uint32_t* pb = in_b.data();
    std::uint32_t* pl = in_below.data();
    for (float v : a) {
        const std::uint32_t u = __builtin_bit_cast(std::uint32_t, v), top = u >> 21;
        if (top == b) pb[nb++] = u;
        else if (top == b_below && pl) pl[nl++] = u;
    }
    out = __builtin_bit_cast(float, (b << 21) | select_bits(in_b, rest));
    if (out_below)
        *out_below = __builtin_bit_cast(float, (b_below << 21) | select_bits(b_below == b ? in_b : in_below, rest_below));
    return true;
}

}  // namespace

double noise_from_finest(Scheme scheme, std::span<const float> angles) {
    if (angles.empty()) return 0;
    const std::size_t mid = angles.size() / 2;
    const bool even = angles.size() % 2 == 0;
    float m = 0, below = 0;
    if (!kth_nonnegative(angles, mid, m, even ? &below : nullptr)) {
        std::vector<double> copy(angles.begin(), angles.end());
        return noise_from_finest(scheme, copy);
    }
    // An even count: the mean of the two middle values (the largest of the lower half is the
    // (mid - 1)-th smallest).
    const double med = even ? (double(m) + double(below)) / 2 : double(m);
    return med / (chi3_median * detail_gain(scheme, 1));
}

}  // namespace qlift
