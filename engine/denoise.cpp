#include "engine/denoise.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "base/levels.hpp"
#include "base/quat.hpp"
#include "engine/noise.hpp"
#include "engine/transform.hpp"
#include "kernels/dispatch.hpp"

namespace qlift {

std::string_view threshold_mode_name(ThresholdMode m) noexcept { return m == ThresholdMode::hard ? "hard" : "soft"; }
std::string_view threshold_rule_name(ThresholdRule r) noexcept {
    switch (r) {
    case ThresholdRule::fixed: return "fixed";
    case ThresholdRule::universal: return "universal";
    case ThresholdRule::sure: return "sure";
    case ThresholdRule::bayes: return "bayes";
    }
    return "?";
}
std::optional<ThresholdMode> parse_threshold_mode(std::string_view s) noexcept {
    for (ThresholdMode m : {ThresholdMode::hard, ThresholdMode::soft})
        if (s == threshold_mode_name(m)) return m;
    return std::nullopt;
}
std::optional<ThresholdRule> parse_threshold_rule(std::string_view s) noexcept {
    for (ThresholdRule r : {ThresholdRule::universal, ThresholdRule::sure, ThresholdRule::bayes})
        if (s == threshold_rule_name(r)) return r;
    return std::nullopt;
}

DenoiseOptions default_denoise_options() noexcept {
    DenoiseOptions o;
    o.mode = ThresholdMode::soft;
    o.rule = ThresholdRule::sure;
    o.shifts = 4;
    return o;
}
Scheme default_denoise_scheme() noexcept { return Scheme::linear; }
int default_denoise_levels(std::size_t frames) noexcept { return std::max(1, std::min(5, max_levels(frames))); }

double rule_threshold(ThresholdRule rule, std::vector<double>& angles, double sigma_j) {
    const std::size_t n = angles.size();
    if (n == 0 || !(sigma_j > 0)) return 0;
    switch (rule) {
    case ThresholdRule::fixed: return 0;
    case ThresholdRule::universal: return sigma_j * std::sqrt(2 * std::log(double(std::max<std::size_t>(n, 2))));
    case ThresholdRule::bayes: {
        double s2 = 0;
        for (double a : angles) s2 += a * a;
        const double var_x = s2 / (3 * double(n)) - sigma_j * sigma_j;
        if (var_x <= 0) return std::numeric_limits<double>::infinity();
        return sigma_j * sigma_j / std::sqrt(var_x);
    }
    case ThresholdRule::sure: {
        // SURE(t) = sum_{r <= t} (r^2 - 3) + sum_{r > t} (t^2 + 3 - 4 t / r), r = theta / sigma_j,
        // over t = k / 16, k = 0 .. 128: per bin the count, the sum of r^2 and of 1/r.
        constexpr int bins = 128, per_unit = 16;
        double count[bins + 1] = {}, sum_r2[bins + 1] = {}, sum_inv[bins + 1] = {};
        double total_inv = 0;
        for (double a : angles) {
            const double r = a / sigma_j;
            // bin k holds r in (t_(k-1), t_k]; bin `bins` holds r > t_(bins-1)
            const double kf = std::ceil(r * per_unit);
            const int k = kf >= bins ? bins : int(kf);
            count[k] += 1;
            sum_r2[k] += r * r;
            const double inv = r > 0 ? 1 / r : 0;
            sum_inv[k] += inv;
            total_inv += inv;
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

namespace {

template <class T>
Quat<double> quat_at(const QuatPlanes<T>& q, std::size_t row, std::size_t lane) {
    const std::size_t i = row * q.stride() + lane;
    return {double(q.plane(0)[i]), double(q.plane(1)[i]), double(q.plane(2)[i]), double(q.plane(3)[i])};
}

template <class T>
void set_quat(QuatPlanes<T>& q, std::size_t row, std::size_t lane, const Quat<T>& v) {
    const std::size_t i = row * q.stride() + lane;
    q.plane(0)[i] = v.w, q.plane(1)[i] = v.x, q.plane(2)[i] = v.y, q.plane(3)[i] = v.z;
}

template <class T>
Quat<T> get(const QuatPlanes<T>& q, std::size_t row, std::size_t lane) {
    const std::size_t i = row * q.stride() + lane;
    return {q.plane(0)[i], q.plane(1)[i], q.plane(2)[i], q.plane(3)[i]};
}

// The extended signal's frames [first, n + 2P): frame t of it is the input's t - P, point-reflected
// through the end frames outside [0, n).
template <class T>
QuatPlanes<T> extended_window(const QuatPlanes<T>& q, std::size_t pad, std::size_t first) {
    const std::size_t n = q.frames(), lanes = q.lanes(), m = n + 2 * pad - first;
    QuatPlanes<T> w(m, lanes);
    for (std::size_t r = 0; r < m; ++r) {
        const std::size_t t = r + first;  // index in the extended signal
        for (std::size_t l = 0; l < lanes; ++l) {
            Quat<T> v;
            if (t < pad) {
                const Quat<T> a = get(q, 0, l), b = get(q, pad - t, l);
                v = normalize(a * conj(b) * a);
            } else if (t >= pad + n) {
                const Quat<T> a = get(q, n - 1, l), b = get(q, n - 1 - (t - pad - n + 1), l);
                v = normalize(a * conj(b) * a);
            } else {
                v = get(q, t - pad, l);
            }
            set_quat(w, r, l, v);
        }
    }
    return w;
}

// Rows of level j's details (their index k in the band) whose frames lie within the original
// signal: the band's row k covers window rows [k 2^j, (k + 1) 2^j) of a window starting at extended
// frame `first`.
struct RowRange {
    std::size_t begin, end;
};
RowRange interior_rows(std::size_t n, std::size_t pad, std::size_t first, std::size_t window_frames, int level) {
    const std::size_t span = std::size_t(1) << level, count = detail_length(window_frames, level);
    const std::size_t lo = pad - first, hi = pad + n - first;  // window rows of the original frames
    std::size_t b = (lo + span - 1) / span, e = hi / span;
    e = std::min(e, count);
    if (b >= e) b = 0, e = count;  // a short signal: use every row
    return {b, e};
}

double detail_angle(const Quat<double>& d) {
    const double v = std::sqrt(d.x * d.x + d.y * d.y + d.z * d.z);
    return 2 * std::atan2(v, std::abs(d.w));
}

}  // namespace

template <class T>
QuatPlanes<T> rotation_mean(const std::vector<const QuatPlanes<T>*>& inputs, const QuatPlanes<T>& reference) {
    const std::size_t n = reference.frames(), lanes = reference.lanes();
    QuatPlanes<T> acc(n, lanes);
    for (std::size_t r = 0; r < n; ++r)
        for (std::size_t l = 0; l < lanes; ++l) {
            const Quat<T> ref = get(reference, r, l);
            Quat<T> s{0, 0, 0, 0};
            for (const QuatPlanes<T>* in : inputs) s = s + align_to(ref, get(*in, r, l));
            set_quat(acc, r, l, normalize(s));
        }
    return acc;
}

template <class T>
DenoiseReport threshold_denoise(QuatPlanes<T>& q, Scheme scheme, int levels, const DenoiseOptions& o, const Exec& exec) {
    const std::size_t n = q.frames(), lanes = q.lanes();
    check_levels(n, levels);
    const std::size_t max_shifts = std::size_t(1) << std::min(levels, 20);
    if (o.shifts < 1 || std::size_t(o.shifts) > max_shifts)
        throw TransformError("cannot average " + std::to_string(o.shifts) + " shifts of a " + std::to_string(levels) +
                             "-level decomposition (allowed 1 to " + std::to_string(max_shifts) + ")");
    if (!(o.tau >= 0)) throw TransformError("a threshold must be >= 0 degrees");
    const Arch arch = exec.arch ? *exec.arch : default_arch();
    if (!arch_supported(arch))
        throw TransformError("architecture " + std::string(arch_name(arch)) + " is not supported by this CPU");
    const kernels::ArchKernels<T> k = kernels::kernels_for<T>(arch);
    const kernels::ThresholdKind kind =
        o.mode == ThresholdMode::hard ? kernels::ThresholdKind::hard : kernels::ThresholdKind::soft;

    const std::size_t pad = std::min<std::size_t>(n - 1, std::size_t(2) << levels);
    // Per level j (row j - 1): cos(tau/2) in plane 0, sin(tau/2) in plane 1, per lane.
    QuatPlanes<T> taus(std::size_t(levels), lanes);
    DenoiseReport report;
    report.noise.assign(lanes, 0.0);
    auto set_tau = [&](int j, std::size_t l, double tau) {
        const std::size_t i = std::size_t(j - 1) * taus.stride() + l;
        const bool all = !(tau < 3.141592653589793);
        taus.plane(0)[i] = all ? T(0) : T(std::cos(tau / 2));
        taus.plane(1)[i] = all ? T(1) : T(std::sin(tau / 2));
    };

    std::vector<QuatPlanes<T>> results;
    results.reserve(std::size_t(o.shifts));
    std::vector<double> angles;
    for (int s = 0; s < o.shifts; ++s) {
        QuatPlanes<T> w = extended_window(q, pad, std::size_t(s));
        const std::size_t m = w.frames();
        forward(w, scheme, levels, exec);
        if (s == 0) {
            for (std::size_t l = 0; l < lanes; ++l) {
                double sigma = 0;
                for (int j = 1; j <= levels; ++j) {
                    const Band b = detail_band(m, j);
                    const RowRange rr = interior_rows(n, pad, 0, m, j);
                    angles.clear();
                    for (std::size_t r = rr.begin; r < rr.end; ++r)
                        angles.push_back(detail_angle(quat_at(w, b.first + r * b.step, l)));
                    if (j == 1) {
                        sigma = noise_from_finest(scheme, angles);
                        report.noise[l] = sigma;
                    }
                    double tau = o.tau;
                    if (o.rule != ThresholdRule::fixed)
                        tau = o.scale * rule_threshold(o.rule, angles, sigma * detail_gain(scheme, j));
                    set_tau(j, l, tau);
                }
            }
        }
        for (int j = 1; j <= levels; ++j) {
            const Band b = detail_band(m, j);
            const T* c = taus.plane(0) + std::size_t(j - 1) * taus.stride();
            const T* sn = taus.plane(1) + std::size_t(j - 1) * taus.stride();
            for (std::size_t r = 0; r < b.count; ++r) {
                const std::size_t row = (b.first + r * b.step) * w.stride();
                k.threshold(kind, {w.plane(0) + row, w.plane(1) + row, w.plane(2) + row, w.plane(3) + row}, c, sn,
                            w.stride());
            }
        }
        inverse(w, scheme, levels, exec);
        // Keep the original frames' rows only.
        QuatPlanes<T> out(n, lanes);
        for (std::size_t p = 0; p < 4; ++p)
            std::copy(w.plane(p) + (pad - std::size_t(s)) * w.stride(), w.plane(p) + (pad - std::size_t(s) + n) * w.stride(),
                      out.plane(p));
        results.push_back(std::move(out));
    }
    if (o.shifts == 1) {
        q = std::move(results[0]);
        return report;
    }
    std::vector<const QuatPlanes<T>*> ptrs;
    for (const auto& r : results) ptrs.push_back(&r);
    q = rotation_mean(ptrs, q);
    return report;
}

#define QLIFT_INSTANTIATE(T)                                                                                    \
    template DenoiseReport threshold_denoise<T>(QuatPlanes<T>&, Scheme, int, const DenoiseOptions&, const Exec&); \
    template QuatPlanes<T> rotation_mean<T>(const std::vector<const QuatPlanes<T>*>&, const QuatPlanes<T>&);
QLIFT_INSTANTIATE(float)
QLIFT_INSTANTIATE(double)
#undef QLIFT_INSTANTIATE

}  // namespace qlift
