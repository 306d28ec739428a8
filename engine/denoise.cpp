#include "engine/denoise.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "base/levels.hpp"
#include "base/quat.hpp"
#include "engine/lane_blocks.hpp"
#include "engine/noise.hpp"
#include "engine/transform.hpp"
#include "kernels/dispatch.hpp"

#include <tbb/info.h>
#include <tbb/parallel_for.h>

namespace qlift {

ThresholdOptions default_threshold_options() noexcept {
    ThresholdOptions o;
    o.mode = ThresholdMode::soft;
    o.rule = ThresholdRule::sure;
    o.shifts = 3;
    return o;
}
Scheme default_denoise_scheme() noexcept { return Scheme::linear; }
int default_denoise_levels(std::size_t frames) noexcept { return std::max(1, std::min(5, max_levels(frames))); }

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

namespace {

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

// The rotation an end of a lane is point-reflected through (engine/denoise.hpp, step 1): the value at the end
// of a straight line (in the tangent space at the end frame x_0) fitted by least squares to the K
// frames nearest the end, for the largest K of 32, 16, 8 whose residuals are no more than noise
// (their variance per axis at most 1.5 sigma^2); none when no K is, or sigma = 0: that end is then
// mirrored (x_-i = x_i). So a noisy end frame is replaced by a local linear estimate wherever the
// motion is straight enough over K frames, without the bias a mirror gives a moving end; a curved
// or still end is mirrored (measured: point reflection through x_0 itself there keeps x_0's noise
// and makes the ends of 1 clip in 3 worse than the input).
template <class T>
std::optional<Quat<T>> end_anchor(const QuatPlanes<T>& e, std::size_t end_row, bool forward_dir, std::size_t avail,
                                  std::size_t lane, double sigma) {
    const Quat<T> x0t = get(e, end_row, lane);
    if (!(sigma > 0)) return std::nullopt;
    const Quat<double> x0{double(x0t.w), double(x0t.x), double(x0t.y), double(x0t.z)};
    double u[32][3];
    const std::size_t most = std::min<std::size_t>(32, avail);
    for (std::size_t i = 0; i < most; ++i) {
        const Quat<T> xt = get(e, forward_dir ? end_row + i : end_row - i, lane);
        const Quat<double> r = shortest_arc(conj_mul(x0, Quat<double>{double(xt.w), double(xt.x), double(xt.y), double(xt.z)}));
        const Quat<double> l = log(r);  // half the rotation vector
        u[i][0] = 2 * l.x, u[i][1] = 2 * l.y, u[i][2] = 2 * l.z;
    }
    for (std::size_t k : {32u, 16u, 8u}) {
        if (k > most) continue;
        // Least squares u = a + b i, i = 0 .. k-1, per axis.
        const double kd = double(k), si = kd * (kd - 1) / 2, sii = (kd - 1) * kd * (2 * kd - 1) / 6;
        const double det = kd * sii - si * si;
        double a[3], ssr = 0;
        for (int c = 0; c < 3; ++c) {
            double su = 0, siu = 0;
            for (std::size_t i = 0; i < k; ++i) su += u[i][c], siu += double(i) * u[i][c];
            a[c] = (sii * su - si * siu) / det;
            const double b = (kd * siu - si * su) / det;
            for (std::size_t i = 0; i < k; ++i) {
                const double r = u[i][c] - a[c] - b * double(i);
                ssr += r * r;
            }
        }
        if (ssr / (3 * (kd - 2)) <= 1.5 * sigma * sigma) {
            const Quat<double> c = x0 * exp(Quat<double>{0, a[0] / 2, a[1] / 2, a[2] / 2});
            return Quat<T>{T(c.w), T(c.x), T(c.y), T(c.z)};
        }
    }
    return std::nullopt;
}

// Rows [0, left) and [left + n, left + n + right) of e from its rows [left, left + n) (the input),
// by the extension.
template <class T>
void extend_in_place(QuatPlanes<T>& e, std::size_t n, std::size_t left, std::size_t right, std::size_t lanes,
                     const double* sigma) {
    for (std::size_t l = 0; l < lanes; ++l) {
        const std::optional<Quat<T>> a0 = end_anchor(e, left, true, n, l, sigma[l]),
                                     a1 = end_anchor(e, left + n - 1, false, n, l, sigma[l]);
        auto put = [&](std::size_t r, const std::optional<Quat<T>>& anchor, std::size_t mirror) {
            const Quat<T> b = get(e, mirror, l);
            set_quat(e, r, l, anchor ? normalize(*anchor * conj(b) * *anchor) : b);
        };
        for (std::size_t r = 0; r < left; ++r) put(r, a0, 2 * left - r);
        for (std::size_t i = 1; i <= right; ++i) put(left + n - 1 + i, a1, left + n - 1 - i);
    }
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

// Detail angles of rows [rr.begin, rr.end) of a band, lane-major: out[l * count + k]. The angle
// 2 asin(|v|) (= 2 atan2(|v|, |w|) for a unit quaternion) by its series to s^5, within 0.1% up to
// 90 degrees (the rules look at angles of a few noise sigmas; above, the estimate matters little).
// At most this many details per lane and level feed a rule, evenly spaced over the range (a
// rule's threshold from 1024 details is as good as from all; this bounds its cost on long clips).
constexpr std::size_t kRuleSamples = 1024;
std::size_t rule_samples(const RowRange& rr) { return std::min(rr.end - rr.begin, kRuleSamples); }

template <class T>
void detail_angles(const QuatPlanes<T>& w, const Band& b, const RowRange& rr, std::vector<float>& out) {
    const std::size_t all = rr.end - rr.begin, count = rule_samples(rr), lanes = w.lanes(), stride = w.stride();
    out.resize(count * lanes);
    std::vector<float> row(lanes);
    for (std::size_t k = 0; k < count; ++k) {
        const std::size_t r = (b.first + (rr.begin + k * all / count) * b.step) * stride;
        const T* x = w.plane(1) + r;
        const T* y = w.plane(2) + r;
        const T* z = w.plane(3) + r;
        for (std::size_t l = 0; l < lanes; ++l) {
            const float s2 = std::min(1.0f, float(x[l]) * float(x[l]) + float(y[l]) * float(y[l]) + float(z[l]) * float(z[l]));
            row[l] = 2 * std::sqrt(s2) * (1 + s2 * (1.0f / 6 + s2 * (3.0f / 40)));
        }
        for (std::size_t l = 0; l < lanes; ++l) out[l * count + k] = row[l];
    }
}

}  // namespace

template <class T>
QuatPlanes<T> rotation_mean(const std::vector<const QuatPlanes<T>*>& inputs, const QuatPlanes<T>& reference) {
    const std::size_t n = reference.frames(), stride = reference.stride();
    const kernels::ArchKernels<T> k = kernels::kernels_for<T>(default_arch());
    QuatPlanes<T> acc(n, reference.lanes());
    auto row = [&](const QuatPlanes<T>& p, std::size_t r) -> kernels::Row<T> {
        auto* m = const_cast<QuatPlanes<T>*>(&p);
        return {m->plane(0) + r * stride, m->plane(1) + r * stride, m->plane(2) + r * stride, m->plane(3) + r * stride};
    };
    for (std::size_t r = 0; r < n; ++r) {
        for (std::size_t i = 0; i < inputs.size(); ++i) k.mean_add(row(reference, r), row(*inputs[i], r), row(acc, r), i == 0, stride);
        k.normalize(row(acc, r), stride);
    }
    return acc;
}

namespace {

// Per lane, sigma from the input's finest details: the pairs (2k, 2k+1) (Haar) or triples
// (2k, 2k+1, 2k+2) (linear) of the input, through the scheme's own row kernels on scratch rows,
// so that every lane's estimate is the one a decomposition from frame 0 gives. Then each lane's
// estimate is capped by the first quartile of the lanes' (positive) estimates: a capture's joints
// share their noise, and a fast joint's finest details also hold motion, which would inflate its
// own estimate (measured: running at 30 Hz); a smaller sigma only means gentler thresholds.
template <class T>
std::vector<double> lane_noise(const QuatPlanes<T>& q, Scheme scheme, const kernels::ArchKernels<T>& k) {
    const std::size_t n = q.frames(), lanes = q.lanes(), stride = q.stride();
    // At most 2048 frame pairs per lane, evenly spaced (the median's relative error from 2048 of
    // them is about 1.5%).
    const std::size_t all_pairs = scheme == Scheme::haar ? n / 2 : (n - 1) / 2;
    const std::size_t pairs = std::min<std::size_t>(all_pairs, 2048);
    // Lane blocks of 64 floats (32 doubles): the block's angles, lane-major, stay in cache.
    const std::size_t block = 4 * lane_pad<T>;
    QuatPlanes<T> scratch(2, block);
    auto at = [](const QuatPlanes<T>& p, std::size_t r, std::size_t lane0) -> kernels::Row<T> {
        const std::size_t i = r * p.stride() + lane0;
        auto* m = const_cast<QuatPlanes<T>*>(&p);
        return {m->plane(0) + i, m->plane(1) + i, m->plane(2) + i, m->plane(3) + i};
    };
    std::vector<float> angles(pairs * block);
    std::vector<double> sigma(lanes, 0.0), one;
    for (std::size_t lane0 = 0; lane0 < lanes; lane0 += block) {
        const std::size_t width = std::min(block, stride - lane0), used = std::min(block, lanes - lane0);
        for (std::size_t i = 0; i < pairs; ++i) {
            const std::size_t kk = i * all_pairs / pairs;  // the pair (2kk, 2kk + 1)
            for (std::size_t p = 0; p < 4; ++p) {
                const T* src = q.plane(p) + 2 * kk * stride + lane0;
                std::copy(src, src + width, scratch.plane(p));
                std::copy(src + stride, src + stride + width, scratch.plane(p) + scratch.stride());
            }
            if (scheme == Scheme::haar)
                k.row(kernels::RowOp::haar_forward, at(scratch, 0, 0), at(scratch, 1, 0), at(scratch, 1, 0), width);
            else
                k.row(kernels::RowOp::linear_predict, at(q, 2 * kk, lane0), at(q, 2 * kk + 2, lane0), at(scratch, 1, 0), width);
            const T* x = scratch.plane(1) + scratch.stride();
            const T* y = scratch.plane(2) + scratch.stride();
            const T* z = scratch.plane(3) + scratch.stride();
            for (std::size_t l = 0; l < used; ++l) {
                const float s2 = std::min(1.0f, float(x[l]) * float(x[l]) + float(y[l]) * float(y[l]) + float(z[l]) * float(z[l]));
                angles[l * pairs + i] = 2 * std::sqrt(s2) * (1 + s2 * (1.0f / 6 + s2 * (3.0f / 40)));
            }
        }
        for (std::size_t l = 0; l < used; ++l) {
            one.assign(angles.begin() + std::ptrdiff_t(l * pairs), angles.begin() + std::ptrdiff_t((l + 1) * pairs));
            sigma[lane0 + l] = noise_from_finest(scheme, one);
        }
    }
    std::vector<double> positive;
    for (double v : sigma)
        if (v > 0) positive.push_back(v);
    if (!positive.empty()) {
        const std::size_t qi = positive.size() / 4;
        std::nth_element(positive.begin(), positive.begin() + std::ptrdiff_t(qi), positive.end());
        for (double& v : sigma) v = std::min(v, positive[qi]);
    }
    return sigma;
}

// The ends' safeguard (engine/denoise.hpp, step 6): the first and the last result frame y of
// each lane is moved toward the input frame x by the positive-part James-Stein factor of its
// residual d = 2 log(y^-1 x) (3 coordinates, noise sigma^2 each, plus the result's own error):
// y -> y exp(f d / 2), f = max(0, 1 - sigma^2 / |d|^2). For a y independent of x's noise this is
// no worse than x in expected squared error (Stein; (p - 2) sigma^2 with p = 3 is the constant of
// least risk), and where the one-sided end estimate is biased (a fast or turning motion at the
// end: |d|^2 well above 3 sigma^2) it returns almost to x. Only the end frames: applied to the 4
// frames nearest each end it raised the mean error by 3% at 5 degrees (interior frames are not
// biased, and Stein moves them toward the noise too); a larger constant (2 sigma^2) or a group
// factor over 2 to 4 frames left 12 to 44 of 664 clip x sigma cases' ends worse than the input
// in bench/quality, a line fit to the residuals 66 (measured; README "Denoising"). Not for a fixed
// --tau: that is the user's threshold, kept exact (tau = infinity is the paper's zeroing).
template <class T>
void guard_ends(QuatPlanes<T>& result, const QuatPlanes<T>& input, std::size_t input_row0, std::size_t n,
                std::size_t lanes, const double* sigma) {
    auto q64 = [](const Quat<T>& a) { return Quat<double>{double(a.w), double(a.x), double(a.y), double(a.z)}; };
    for (std::size_t l = 0; l < lanes; ++l) {
        const double s2 = sigma[l] * sigma[l];
        if (!(s2 > 0)) continue;
        for (std::size_t r : {std::size_t(0), n - 1}) {
            if (r == 0 && n == 1) continue;
            const Quat<double> y = q64(get(result, r, l)), x = q64(get(input, input_row0 + r, l));
            const Quat<double> h = log(shortest_arc(conj_mul(y, x)));  // half the rotation vector d / 2
            const double d2 = 4 * (h.x * h.x + h.y * h.y + h.z * h.z);
            const double f = d2 > 0 ? std::max(0.0, 1 - s2 / d2) : 0.0;
            if (!(f > 0)) continue;
            const Quat<double> z = normalize(y * exp(Quat<double>{0, f * h.x, f * h.y, f * h.z}));
            set_quat(result, r, l, Quat<T>{T(z.w), T(z.x), T(z.y), T(z.z)});
        }
    }
}

// One worker's buffers, for lane blocks of `block` lanes, reused from block to block.
template <class T>
struct Workspace {
    QuatPlanes<T> ext, w, sum, taus;
    std::vector<float> angles;
};

// Lanes [lane0, lane0 + used) of q denoised in place (one lane block; independent of the others).
template <class T>
void denoise_lanes(QuatPlanes<T>& q, std::size_t lane0, std::size_t used, Scheme scheme, int levels,
                   const ThresholdOptions& o, const Exec& exec, const kernels::ArchKernels<T>& k,
                   const std::vector<double>& sigma, Workspace<T>& ws) {
    const std::size_t n = q.frames(), stride = q.stride();
    const kernels::ThresholdKind kind =
        o.mode == ThresholdMode::hard ? kernels::ThresholdKind::hard : kernels::ThresholdKind::soft;
    // Every shift's window has m frames: frames [s, s + m) of the input extended by `pad` frames
    // before and `right` after; frame 0 is the window's row pad - s.
    const std::size_t shifts = std::size_t(o.shifts);
    const std::size_t pad = std::min<std::size_t>(n - 1, std::size_t(2) << levels);
    const std::size_t right = std::min<std::size_t>(n - 1, pad + shifts - 1);
    const std::size_t m = pad + n + right - (shifts - 1);
    QuatPlanes<T>&ext = ws.ext, &w = ws.w, &sum = ws.sum, &taus = ws.taus;
    const std::size_t bs = w.stride();
    for (std::size_t r = 0; r < n; ++r)
        for (std::size_t p = 0; p < 4; ++p)
            std::copy(q.plane(p) + r * stride + lane0, q.plane(p) + r * stride + lane0 + used, ext.plane(p) + (pad + r) * bs);
    extend_in_place(ext, n, pad, right, used, sigma.data() + lane0);

    auto set_tau = [&](int j, std::size_t l, double tau) {
        const std::size_t i = std::size_t(j - 1) * taus.stride() + l;
        const bool all = !(tau < 3.141592653589793);
        taus.plane(0)[i] = all ? T(0) : T(std::cos(tau / 2));
        taus.plane(1)[i] = all ? T(1) : T(std::sin(tau / 2));
    };
    auto row = [&](QuatPlanes<T>& p, std::size_t r) -> kernels::Row<T> {
        const std::size_t i = r * p.stride();
        return {p.plane(0) + i, p.plane(1) + i, p.plane(2) + i, p.plane(3) + i};
    };
    for (std::size_t s = 0; s < shifts; ++s) {
        for (std::size_t p = 0; p < 4; ++p) std::copy(ext.plane(p) + s * bs, ext.plane(p) + (s + m) * bs, w.plane(p));
        forward(w, scheme, levels, exec);
        if (s == 0)  // the thresholds, from shift 0's details, for every shift
            for (int j = 1; j <= levels; ++j) {
                if (o.rule == ThresholdRule::fixed) {
                    for (std::size_t l = 0; l < used; ++l) set_tau(j, l, o.tau);
                    continue;
                }
                const RowRange rr = interior_rows(n, pad, 0, m, j);
                detail_angles(w, detail_band(m, j), rr, ws.angles);
                const std::size_t count = rule_samples(rr);
                const double gain = detail_gain(scheme, j);
                for (std::size_t l = 0; l < used; ++l)
                    set_tau(j, l, o.scale * rule_threshold_of(o.rule, ws.angles.data() + l * count, count, sigma[lane0 + l] * gain));
            }
        for (int j = 1; j <= levels; ++j) {
            const Band b = detail_band(m, j);
            const T* c = taus.plane(0) + std::size_t(j - 1) * taus.stride();
            const T* sn = taus.plane(1) + std::size_t(j - 1) * taus.stride();
            for (std::size_t r = 0; r < b.count; ++r) k.threshold(kind, row(w, b.first + r * b.step), c, sn, bs);
        }
        inverse(w, scheme, levels, exec);
        const std::size_t first = pad - s;  // the window's row of frame 0
        if (shifts == 1) {
            for (std::size_t p = 0; p < 4; ++p) std::copy(w.plane(p) + first * bs, w.plane(p) + (first + n) * bs, sum.plane(p));
            break;
        }
        // Sign-aligned to the input frame, summed in shift order.
        for (std::size_t r = 0; r < n; ++r) k.mean_add(row(ext, pad + r), row(w, first + r), row(sum, r), s == 0, bs);
    }
    // Normalized (the rotation mean), the ends guarded, written back.
    if (shifts > 1)
        for (std::size_t r = 0; r < n; ++r) k.normalize(row(sum, r), bs);
    if (o.rule != ThresholdRule::fixed) guard_ends(sum, ext, pad, n, used, sigma.data() + lane0);  // a rule's ends
    for (std::size_t r = 0; r < n; ++r) {
        for (std::size_t p = 0; p < 4; ++p)
            std::copy(sum.plane(p) + r * bs, sum.plane(p) + r * bs + used, q.plane(p) + r * stride + lane0);
    }
}

}  // namespace

template <class T>
ThresholdReport threshold_denoise(QuatPlanes<T>& q, Scheme scheme, int levels, const ThresholdOptions& o, const Exec& exec) {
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
    ThresholdReport report;
    report.noise = lane_noise(q, scheme, k);
    // Lane blocks of 64 floats (32 doubles) in small buffers that stay warm, reused from block to
    // block; each block is independent of the others, so any thread count gives the same bits.
    const std::size_t block = 4 * lane_pad<T>, blocks = (lanes + block - 1) / block;
    const std::size_t shifts = std::size_t(o.shifts);
    const std::size_t pad = std::min<std::size_t>(n - 1, std::size_t(2) << levels);
    const std::size_t right = std::min<std::size_t>(n - 1, pad + shifts - 1);
    const std::size_t m = pad + n + right - (shifts - 1);
    const Exec one{arch, 1};
    auto run = [&](std::size_t b0, std::size_t b1) {
        Workspace<T> ws{QuatPlanes<T>(pad + n + right, block), QuatPlanes<T>(m, block), QuatPlanes<T>(n, block),
                        QuatPlanes<T>(std::size_t(levels), block), {}};
        for (std::size_t b = b0; b < b1; ++b) {
            const std::size_t lane0 = b * block;
            denoise_lanes(q, lane0, std::min(block, lanes - lane0), scheme, levels, o, one, k, report.noise, ws);
        }
    };
    const int threads = std::min<int>(exec.threads > 0 ? exec.threads : tbb::info::default_concurrency(), int(blocks));
    if (threads <= 1) {
        run(0, blocks);
    } else {
        // One contiguous group of blocks per thread, each with its own workspace, in the engine's
        // kept arena (one made per call can lose its worker: engine/transform.cpp). The caller's
        // writes before every task, every task's before the caller's reads after the join:
        // ordered by oneTBB, announced to ThreadSanitizer (engine/thread_order.hpp).
        const std::size_t groups = std::size_t(threads);
        auto task = [&](std::size_t g0, std::size_t g1) { run(blocks * g0 / groups, blocks * g1 / groups); };
        run_in_arena(threads, [&] { parallel_blocks(groups, task); });
    }
    return report;
}

#define QLIFT_INSTANTIATE(T)                                                                                    \
    template ThresholdReport threshold_denoise<T>(QuatPlanes<T>&, Scheme, int, const ThresholdOptions&, const Exec&); \
    template QuatPlanes<T> rotation_mean<T>(const std::vector<const QuatPlanes<T>*>&, const QuatPlanes<T>&);
QLIFT_INSTANTIATE(float)
QLIFT_INSTANTIATE(double)
#undef QLIFT_INSTANTIATE

}  // namespace qlift
