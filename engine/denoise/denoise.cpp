#include "engine/denoise/denoise.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "base/levels.hpp"
#include "base/quat.hpp"
#include "engine/denoise/rules.hpp"
#include "engine/denoise/noise.hpp"
#include "engine/transform/transform.hpp"
#include "kernels/dispatch.hpp"


namespace qlift {

ThresholdOptions default_threshold_options() noexcept {
    ThresholdOptions o;
    o.mode = ThresholdMode::soft;
    o.rule = ThresholdRule::sure;
    o.shifts = automatic_shifts;
    o.end_shifts = automatic_end_shifts;
    return o;
}
Scheme default_denoise_scheme() noexcept { return Scheme::linear; }
int default_denoise_levels(std::size_t frames) noexcept { return std::max(1, std::min(5, max_levels(frames))); }

void check_shifts(int shifts, int levels, const std::string& where) {
    if (shifts < 1 || (levels < 20 && shifts > (1 << levels)))
        throw OptionError(Option::shifts, std::to_string(shifts),
                          "must be between 1 and 2^levels = " + std::to_string(1 << std::min(levels, 20)), where);
}

void check_zero(int zero, int levels, const std::string& where) {
    if (zero < 0 || zero > levels)
        throw OptionError(Option::zero, std::to_string(zero),
                          Phrase("must be between 0 and ").add(Option::levels).add(" " + std::to_string(levels)), where);
}

namespace {

template <class A>
double rule_threshold_of(ThresholdRule rule, const A* angles, std::size_t n, double sigma_j) {
    if (n == 0 || !(sigma_j > 0)) return 0;
    switch (rule) {
    case ThresholdRule::fixed: return 0;
    case ThresholdRule::universal: return sigma_j * std::sqrt(2 * std::log(double(std::max<std::size_t>(n, 2))));
    case ThresholdRule::bayes: {
        double s2 = 0;
        for (std::size_t i = 0; i < n; ++i) s2 += double(angles[i]) * double(angles[i]);
        const double var_x = s2 / (3 * double(n)) - sigma_j * sigma_j;
        if (var_x <= 0) return std::numeric_limits<double>::infinity();
        return sigma_j * sigma_j / std::sqrt(var_x);
    }
    case ThresholdRule::sure: {
        // SURE(t) = sum_{r <= t} (r^2 - 3) + sum_{r > t} (t^2 + 3 - 4 t / r), r = theta / sigma_j,
        // over t = k / 16, k = 0 .. 128: per bin the count, the sum of r^2 and of 1/r.
        constexpr int bins = 128, per_unit = 16;
        double count[bins + 1] = {}, sum_r2[bins + 1] = {}, sum_inv[bins + 1] = {};
        const float scale = float(per_unit / sigma_j);  // r * per_unit
        for (std::size_t i = 0; i < n; ++i) {
            const float u = float(angles[i]) * scale;
            // bin k holds r in (t_(k-1), t_k]; bin `bins` holds r > t_(bins-1)
            const int fl = u >= float(bins) ? bins : int(u);
            const int k = fl + (fl < bins && float(fl) < u);
            count[k] += 1;
            sum_r2[k] += double(u) * double(u);
            sum_inv[k] += u > 0 ? 1 / double(u) : 0.0;
        }
        double total_inv = 0;
        for (int k = 0; k <= bins; ++k) {
            sum_r2[k] *= 1.0 / (per_unit * per_unit);  // back to units of sigma_j
            sum_inv[k] *= per_unit;
            total_inv += sum_inv[k];
        }
        double below_n = 0, below_r2 = 0, below_inv = 0, best = std::numeric_limits<double>::infinity();
        int best_k = 0;
        for (int k = 0; k < bins; ++k) {
            below_n += count[k], below_r2 += sum_r2[k], below_inv += sum_inv[k];
            const double t = double(k) / per_unit, above = double(n) - below_n;
            const double risk = below_r2 - 3 * below_n + above * (t * t + 3) - 4 * t * (total_inv - below_inv);
            if (risk < best) best = risk, best_k = k;
        }
        return sigma_j * double(best_k) / per_unit;
    }
    }
    return 0;
}

}  // namespace

double rule_threshold(ThresholdRule rule, std::vector<double>& angles, double sigma_j) {
    return rule_threshold_of(rule, angles.data(), angles.size(), sigma_j);
}

double rule_threshold_samples(ThresholdRule rule, const float* angles, std::size_t n, double sigma_j) {
    return rule_threshold_of(rule, angles, n, sigma_j);
}

template <class T>
QuatPlanes<T> rotation_mean(const std::vector<const QuatPlanes<T>*>& inputs, const QuatPlanes<T>& reference) {
    const std::size_t n = reference.frames(), stride = reference.stride();
    const kernels::ArchKernels<T> k = kernels::kernels_for<T>(default_arch());
    QuatPlanes<T> acc(n, reference.lanes());
    auto row = [&](const QuatPlanes<T>& p, std::size_t r) -> kernels::Row<T> {
        return const_cast<QuatPlanes<T>&>(p).row(r);  // the kernels take Row<T> for every operand
    };
    for (std::size_t r = 0; r < n; ++r) {
        for (std::size_t i = 0; i < inputs.size(); ++i) k.mean_add(row(reference, r), row(*inputs[i], r), row(acc, r), i == 0, stride);
        k.normalize(row(acc, r), stride);
    }
    return acc;
}

template <class T>
ThresholdReport threshold_denoise(QuatPlanes<T>& q, Scheme scheme, int levels, const ThresholdOptions& o, const Exec& exec) {
    // One block: pass 1 over the whole signal, passes 2 and 3 fused (engine/denoise/stream.cpp).
    ThresholdStream<T> stream(q.frames(), q.lanes(), scheme, levels, o, exec);
    stream.add_noise(q, FrameBlock{0, q.frames(), 0, q.frames()});
    stream.finish_noise();
    stream.denoise_whole(q);
    ThresholdReport report;
    report.noise = stream.noise();
    report.faults = stream.faults();
    return report;
}

#define QLIFT_INSTANTIATE(T)                                                                                    \
    template ThresholdReport threshold_denoise<T>(QuatPlanes<T>&, Scheme, int, const ThresholdOptions&, const Exec&); \
    template QuatPlanes<T> rotation_mean<T>(const std::vector<const QuatPlanes<T>*>&, const QuatPlanes<T>&);
QLIFT_INSTANTIATE(float)
QLIFT_INSTANTIATE(double)
#undef QLIFT_INSTANTIATE

}  // namespace qlift
