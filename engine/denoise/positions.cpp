#include "engine/denoise/positions.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <vector>

#include "base/levels.hpp"

namespace qlift {
namespace {

// Shifts averaged (cycle spinning): the thresholds' artefacts move with the dyadic grid, and their
// mean over shifts is smoother (chosen by bench/quality's position cases).
constexpr std::size_t kPositionShifts = 8;

// One level of the lifting on the m samples x[k * step] (k < m).
void forward_level(double* x, std::size_t m, std::size_t step, Scheme scheme) {
    const std::size_t odds = m / 2, evens = (m + 1) / 2;
    auto e = [&](std::size_t i) -> double& { return x[2 * i * step]; };
    auto o = [&](std::size_t i) -> double& { return x[(2 * i + 1) * step]; };
    if (scheme == Scheme::haar) {
        for (std::size_t i = 0; i < odds; ++i) {
            o(i) = o(i) - e(i);
            e(i) = e(i) + o(i) / 2;
        }
        return;
    }
    for (std::size_t i = 0; i < odds; ++i) o(i) = o(i) - (e(i) + (i + 1 < evens ? e(i + 1) : e(i))) / 2;
    for (std::size_t i = 0; i < evens; ++i) {
        const double before = i == 0 ? o(0) : o(i - 1), after = i < odds ? o(i) : o(i - 1);
        e(i) = e(i) + (before + after) / 4;
    }
}

void inverse_level(double* x, std::size_t m, std::size_t step, Scheme scheme) {
    const std::size_t odds = m / 2, evens = (m + 1) / 2;
    auto e = [&](std::size_t i) -> double& { return x[2 * i * step]; };
    auto o = [&](std::size_t i) -> double& { return x[(2 * i + 1) * step]; };
    if (scheme == Scheme::haar) {
        for (std::size_t i = 0; i < odds; ++i) {
            e(i) = e(i) - o(i) / 2;
            o(i) = o(i) + e(i);
        }
        return;
    }
    for (std::size_t i = 0; i < evens; ++i) {
        const double before = i == 0 ? o(0) : o(i - 1), after = i < odds ? o(i) : o(i - 1);
        e(i) = e(i) - (before + after) / 4;
    }
    for (std::size_t i = 0; i < odds; ++i) o(i) = o(i) + (e(i) + (i + 1 < evens ? e(i + 1) : e(i))) / 2;
}

// Level j's detail rows of an n-sample signal: (2k + 1) 2^(j - 1), k < floor(n_(j-1) / 2).
std::size_t detail_count(std::size_t n, int j) { return detail_length(n, j); }
std::size_t detail_row(int j, std::size_t k) { return ((2 * k + 1) << (j - 1)); }

// The threshold of one axis's level-j details (|d| in `mags`, reordered) by the rule.
double position_threshold(ThresholdRule rule, std::vector<double>& mags, double sigma_j) {
    const std::size_t n = mags.size();
    if (n == 0 || !(sigma_j > 0)) return 0;
    switch (rule) {
    case ThresholdRule::universal: return sigma_j * std::sqrt(2 * std::log(double(std::max<std::size_t>(n, 2))));
    case ThresholdRule::bayes: {
        double s2 = 0;
        for (double m : mags) s2 += m * m;
        const double var_x = s2 / double(n) - sigma_j * sigma_j;
        if (var_x <= 0) return std::numeric_limits<double>::infinity();
        return sigma_j * sigma_j / std::sqrt(var_x);
    }
    case ThresholdRule::fixed:  // a tau in degrees means nothing in length units: SURE
    case ThresholdRule::sure: break;
    }
    // SURE(t) = n - 2 #{r <= t} + sum min(r^2, t^2), r = |d| / sigma_j, over t = 0 and the r up to
    // the universal threshold.
    std::sort(mags.begin(), mags.end());
    const double cap = std::sqrt(2 * std::log(double(std::max<std::size_t>(n, 2))));
    double below_r2 = 0, best = double(n), best_t = 0;  // t = 0: SURE = n
    for (std::size_t i = 0; i < n; ++i) {
        const double r = mags[i] / sigma_j;
        if (r > cap) break;
        below_r2 += r * r;
        const double risk = double(n) - 2 * double(i + 1) + below_r2 + double(n - i - 1) * r * r;
        if (risk < best) best = risk, best_t = r;
    }
    return sigma_j * best_t;
}

double shrink(double d, double tau, ThresholdMode mode) {
    const double a = std::abs(d);
    if (mode == ThresholdMode::hard) return a < tau ? 0.0 : d;
    return a <= tau ? 0.0 : std::copysign(a - tau, d);
}

}  // namespace

void lift_forward_r1(double* x, std::size_t n, std::size_t stride, Scheme scheme, int levels) {
    for (int j = 1; j <= levels; ++j)
        forward_level(x, level_length(n, j - 1), stride << (j - 1), scheme);
}

void lift_inverse_r1(double* x, std::size_t n, std::size_t stride, Scheme scheme, int levels) {
    for (int j = levels; j >= 1; --j)
        inverse_level(x, level_length(n, j - 1), stride << (j - 1), scheme);
}

double position_detail_gain(Scheme scheme, int level) {
    // The analysis filter of an interior detail, from impulses (the transform is linear); beyond
    // level 8 each level's gain is the last one's over sqrt(2) (a coarse sample averages twice as
    // many samples per level).
    const int measured = std::min(level, 8);
    const std::size_t n = std::size_t(16) << measured, k = detail_count(n, measured) / 2, row = detail_row(measured, k);
    const std::size_t reach = std::size_t(4) << measured;
    auto gain_at = [&](int j, std::size_t r) {
        double sum = 0;
        std::vector<double> x(n);
        for (std::size_t p = r > reach ? r - reach : 0; p < std::min(n, r + reach); ++p) {
            std::fill(x.begin(), x.end(), 0.0);
            x[p] = 1;
            lift_forward_r1(x.data(), n, 1, scheme, j);
            sum += x[r] * x[r];
        }
        return std::sqrt(sum);
    };
    double g = gain_at(measured, row);
    if (level > measured) g *= std::pow(0.5, 0.5 * double(level - measured));
    return g;
}

void denoise_positions(double* xyz, std::size_t n, std::size_t stride, std::uint8_t axes, Scheme scheme, int levels,
                       ThresholdMode mode, ThresholdRule rule, double noise[3]) {
    std::vector<double> gains(std::size_t(levels) + 1);
    for (int j = 1; j <= levels; ++j) gains[std::size_t(j)] = position_detail_gain(scheme, j);
    std::array<std::vector<double>, 3> taus;  // per axis, per level (index j - 1)
    std::vector<double> x(n), mags;
    for (int a = 0; a < 3; ++a) {
        noise[a] = 0;
        if (!(axes >> a & 1)) continue;
        for (std::size_t f = 0; f < n; ++f) x[f] = xyz[f * stride + std::size_t(a)];
        lift_forward_r1(x.data(), n, 1, scheme, levels);
        mags.clear();
        for (std::size_t k = 0; k < detail_count(n, 1); ++k) mags.push_back(std::abs(x[detail_row(1, k)]));
        double sigma = 0;
        if (!mags.empty()) {
            std::nth_element(mags.begin(), mags.begin() + std::ptrdiff_t(mags.size() / 2), mags.end());
            sigma = mags[mags.size() / 2] / 0.6745 / gains[1];
        }
        noise[a] = sigma;
        for (int j = 1; j <= levels; ++j) {
            mags.clear();
            for (std::size_t k = 0; k < detail_count(n, j); ++k) mags.push_back(std::abs(x[detail_row(j, k)]));
            taus[std::size_t(a)].push_back(position_threshold(rule, mags, sigma * gains[std::size_t(j)]));
        }
    }
    // The denoiser with these thresholds of samples [first, n) of one axis, in place.
    auto denoised_from = [&](double* s, std::size_t first, int a) {
        const std::size_t m = n - first;
        const int lv = std::min(levels, max_levels(m));
        lift_forward_r1(s + first, m, 1, scheme, lv);
        for (int j = 1; j <= lv; ++j) {
            const double tau = taus[std::size_t(a)][std::size_t(j - 1)];
            for (std::size_t k = 0; k < detail_count(m, j); ++k) {
                double& d = s[first + detail_row(j, k)];
                d = shrink(d, tau, mode);
            }
        }
        lift_inverse_r1(s + first, m, 1, scheme, lv);
    };
    // Cycle spinning: the signals without their first k frames, k < kPositionShifts, denoised and
    // averaged per frame over the shifts that hold it (frame f: min(f + 1, shifts) of them).
    const std::size_t shifts = std::min<std::size_t>(kPositionShifts, n > 2 ? n - 2 : 1);
    auto spin = [&](std::vector<double>& s, int a) {
        std::vector<double> sum(n, 0.0), one;
        for (std::size_t k = 0; k < shifts; ++k) {
            one = s;
            denoised_from(one.data(), k, a);
            for (std::size_t f = k; f < n; ++f) sum[f] += one[f];
        }
        for (std::size_t f = 0; f < n; ++f) s[f] = sum[f] / double(std::min(f + 1, shifts));
    };
    std::array<std::vector<double>, 3> in, out;
    double s2 = 0;
    int active = 0;
    for (int a = 0; a < 3; ++a) {
        if (!(axes >> a & 1) || !(noise[a] > 0)) continue;  // no noise seen: the axis stays bit for bit
        in[std::size_t(a)].resize(n);
        for (std::size_t f = 0; f < n; ++f) in[std::size_t(a)][f] = xyz[f * stride + std::size_t(a)];
        out[std::size_t(a)] = in[std::size_t(a)];
        spin(out[std::size_t(a)], a);
        s2 += noise[a] * noise[a], ++active;
    }
    if (active == 0) return;
    s2 /= active;
    // The ends (engine/denoise/ends.hpp, end_guard, in R^3): y -> y + f (x - y), f = max(0, 1 - (1 -
    // a) sigma^2 / |x - y|^2), a the end frame's own weight measured by denoising again with x moved
    // by sigma / 16 along x - y.
    for (std::size_t end : {std::size_t(0), n - 1}) {
        double d[3] = {0, 0, 0}, d2 = 0;
        for (int a = 0; a < 3; ++a)
            if (!in[std::size_t(a)].empty()) d[a] = in[std::size_t(a)][end] - out[std::size_t(a)][end], d2 += d[a] * d[a];
        if (!(d2 > 0)) continue;
        const double dn = std::sqrt(d2), delta = std::sqrt(s2) / 16;
        double response = 0;
        for (int a = 0; a < 3; ++a) {
            if (in[std::size_t(a)].empty()) continue;
            std::vector<double> probe = in[std::size_t(a)];
            probe[end] += delta * d[a] / dn;
            spin(probe, a);
            response += (probe[end] - out[std::size_t(a)][end]) * d[a] / dn;
        }
        const double weight = std::clamp(response / delta, 0.0, 1.0);
        const double f = std::max(0.0, 1 - (1 - weight) * s2 / d2);
        for (int a = 0; a < 3; ++a)
            if (!in[std::size_t(a)].empty()) out[std::size_t(a)][end] += f * d[a];
    }
    for (int a = 0; a < 3; ++a)
        if (!out[std::size_t(a)].empty())
            for (std::size_t f = 0; f < n; ++f) xyz[f * stride + std::size_t(a)] = out[std::size_t(a)][f];
}

}  // namespace qlift
