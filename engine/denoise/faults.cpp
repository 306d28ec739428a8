// Fault detection and repair (faults.hpp; docs/method.md "Faults"). Scalar and in double: the same
// result on every architecture and for any thread count (lanes are independent).
#include "engine/denoise/faults.hpp"

#include <algorithm>
#include <array>
#include <cmath>

namespace qlift {
namespace {

struct Q {
    double w, x, y, z;
};

Q conj_mul(const Q& a, const Q& b) {  // a^-1 b for unit a
    return {a.w * b.w + a.x * b.x + a.y * b.y + a.z * b.z, a.w * b.x - a.x * b.w - a.y * b.z + a.z * b.y,
            a.w * b.y + a.x * b.z - a.y * b.w - a.z * b.x, a.w * b.z - a.x * b.y + a.y * b.x - a.z * b.w};
}

Q mul(const Q& a, const Q& b) {
    return {a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z, a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
            a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x, a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w};
}

using V = std::array<double, 3>;

V log_of(const Q& a, const Q& b) {  // the rotation vector of a^-1 b
    Q d = conj_mul(a, b);
    if (d.w < 0) d = {-d.w, -d.x, -d.y, -d.z};
    const double n = std::sqrt(d.x * d.x + d.y * d.y + d.z * d.z);
    if (n == 0) return {0, 0, 0};
    const double f = 2 * std::atan2(n, d.w) / n;
    return {f * d.x, f * d.y, f * d.z};
}

Q exp_of(const V& v) {
    const double t = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    if (t == 0) return {1, 0, 0, 0};
    const double s = std::sin(t / 2) / t;
    return {std::cos(t / 2), s * v[0], s * v[1], s * v[2]};
}

double angle_between(const Q& a, const Q& b) {
    const Q d = conj_mul(a, b);
    return 2 * std::atan2(std::sqrt(d.x * d.x + d.y * d.y + d.z * d.z), std::abs(d.w));
}

// Least-squares cubic through (t_k, v_k), k < 8 (t in frames from the run's base frame, increasing),
// per axis; times scaled to about [-1, 1] for the normal equations' conditioning. `inv` is the
// inverse of the normal matrix: lev(t) = p(t)' inv p(t) is the variance of the curve at t in units
// of the anchors' per-axis noise variance (the leverage at an anchor).
struct Cubic {
    double mid, half, c[4][3], inv[4][4];
    V at(double t) const {
        const double u = (t - mid) / half;
        V v;
        for (int a = 0; a < 3; ++a) v[a] = c[0][a] + u * (c[1][a] + u * (c[2][a] + u * c[3][a]));
        return v;
    }
    double lev(double t) const {
        const double u = (t - mid) / half;
        const double p[4] = {1, u, u * u, u * u * u};
        double h = 0;
        for (int i = 0; i < 4; ++i)
            for (int j = 0; j < 4; ++j) h += p[i] * inv[i][j] * p[j];
        return h;
    }
};

Cubic cubic_fit(const std::array<double, 8>& t, const std::array<V, 8>& v, unsigned skip = 0) {
    Cubic f;
    f.mid = (t[0] + t[7]) / 2, f.half = (t[7] - t[0]) / 2;
    double a[4][11] = {};
    for (std::size_t k = 0; k < 8; ++k) {
        if (skip >> k & 1) continue;
        const double u = (t[k] - f.mid) / f.half;
        const double p[4] = {1, u, u * u, u * u * u};
        for (int i = 0; i < 4; ++i) {
            for (int j = 0; j < 4; ++j) a[i][j] += p[i] * p[j];
            for (int c = 0; c < 3; ++c) a[i][4 + c] += p[i] * v[k][c];
        }
    }
    for (int i = 0; i < 4; ++i) a[i][7 + i] = 1;
    for (int i = 0; i < 4; ++i) {  // Gauss-Jordan; the matrix is positive definite (8 distinct times)
        const double d = a[i][i];
        for (int j = 0; j < 11; ++j) a[i][j] /= d;
        for (int r = 0; r < 4; ++r) {
            if (r == i) continue;
            const double g = a[r][i];
            for (int j = 0; j < 11; ++j) a[r][j] -= g * a[i][j];
        }
    }
    for (int i = 0; i < 4; ++i) {
        for (int c = 0; c < 3; ++c) f.c[i][c] = a[i][4 + c];
        for (int j = 0; j < 4; ++j) f.inv[i][j] = a[i][7 + j];
    }
    return f;
}

double dist2(const V& a, const V& b) {
    return (a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) + (a[2] - b[2]) * (a[2] - b[2]);
}

// The eighth difference's weights at distance 0 .. 4 (the spike statistic is their sum over the
// neighbours' rotation vectors in the tangent space at the frame, / 70), and its noise gain
// sqrt(sum of squares = C(16, 8)) / 70.
constexpr double kSpike[5] = {70, -56, 28, -8, 1};
const double kSpikeGain = std::sqrt(12870.0) / 70;

struct Scratch {
    std::vector<V> pair;
    std::vector<double> r, near;
    std::vector<unsigned char> mark, out;
    std::vector<std::size_t> dropped;
};

bool same_q(const Q& a, const Q& b) { return a.w == b.w && a.x == b.x && a.y == b.y && a.z == b.z; }

// The anchors of the frames [i, e): the nearest 4 frames on each side within fault_reach for which
// `free` holds; where the edge lies within those frames on one side, the other side gives the
// rest, within fault_edge_reach. In frame order; false without 8, or without one on each
// side (a change at the first or last frame cannot be told from a change of pose).
template <class Usable>
bool gather_anchors(std::size_t rows, std::size_t i, std::size_t e, const Usable& free, std::array<std::size_t, 8>& at) {
    std::size_t left[8], right[8], nl = 0, nr = 0;
    for (std::size_t k = i; k-- > 0 && i - k <= fault_reach && nl < 4;)
        if (free(k)) left[nl++] = k;
    for (std::size_t k = e; k < rows && k - e < fault_reach && nr < 4; ++k)
        if (free(k)) right[nr++] = k;
    if (nl < 4 && i < fault_reach) {
        nr = 0;
        for (std::size_t k = e; k < rows && k - e < fault_edge_reach && nl + nr < 8; ++k)
            if (free(k)) right[nr++] = k;
    } else if (nr < 4 && e + fault_reach > rows) {
        nl = 0;
        for (std::size_t k = i; k-- > 0 && i - k <= fault_edge_reach && nl + nr < 8;)
            if (free(k)) left[nl++] = k;
    }
    if (nl + nr != 8 || nl == 0 || nr == 0) return false;
    for (std::size_t k = 0; k < nl; ++k) at[k] = left[nl - 1 - k];
    for (std::size_t k = 0; k < nr; ++k) at[nl + k] = right[k];
    return true;
}

// Tests the run [i, e) of x against the least-squares cubic through its anchors (tangent space at
// the frame before the run, or after it at the start). An anchor that stands out of the curve
// through the other seven as a fault would (its residual over that curve's deviation at it,
// sqrt(1 - leverage), above fault_a times max(sigma, the seven's misfit) per axis) is no anchor:
// it is appended to `dropped` and the next frame out takes its place (at most fault_drops times),
// unless it is next to the run and off the curve the way the run is (one excursion over 2 frames
// or more: motion, such as a toe's push-off at 30 Hz).
// The run is a fault when a frame of it lies off the curve by more than fault_a times max(sigma,
// the anchors' misfit) per axis: a run holding held or identity frames (which noise never makes)
// as it is, any other over the curve's own deviation there (sqrt(1 + leverage): an excursion must
// stand out of what the curve can tell); then y holds the curve at its frames. Anchors are frames
// for which `usable` holds.
template <class Usable>
bool test_run(const std::vector<Q>& x, const std::vector<unsigned char>& mark, const Usable& usable, double sigma,
              std::size_t i, std::size_t e, std::vector<Q>& y, std::vector<std::size_t>* dropped) {
    const std::size_t b = i > 0 ? i - 1 : e;
    if (b >= x.size()) return false;
    const Q& base = x[b];
    bool held_run = false;
    for (std::size_t k = i; k < e; ++k) held_run |= mark[k] == 1;
    std::size_t out_of[fault_drops], n_out = 0;
    const auto free = [&](std::size_t k) { return usable(k) && std::find(out_of, out_of + n_out, k) == out_of + n_out; };
    for (;;) {
        std::array<std::size_t, 8> at;
        if (!gather_anchors(x.size(), i, e, free, at)) return false;
        std::array<double, 8> t;
        std::array<V, 8> v;
        for (std::size_t k = 0; k < 8; ++k) t[k] = double(at[k]) - double(b), v[k] = log_of(base, x[at[k]]);
        const Cubic fit = cubic_fit(t, v);
        double ssr = 0, worst = 0;
        std::size_t w = 0;
        // The run's largest deviation from the curve, for the direction test below.
        V dev{0, 0, 0};
        double dev2 = 0;
        for (std::size_t k = i; k < e; ++k) {
            const V f = fit.at(double(k) - double(b)), o = log_of(base, x[k]);
            const double d = dist2(o, f);
            if (d > dev2) dev2 = d, dev = {o[0] - f[0], o[1] - f[1], o[2] - f[2]};
        }
        for (std::size_t k = 0; k < 8; ++k) {
            const V f = fit.at(t[k]);
            const double d2 = dist2(v[k], f);
            ssr += d2;
            const double loo = d2 / (1 - fit.lev(t[k]));  // leverage < 1: 8 distinct times, 4 coefficients
            // A next neighbour of the run off the curve the way the run is, is one excursion with it
            // over 2 frames or more: motion, never dropped.
            bool along = false;
            if (at[k] + 1 == i || at[k] == e) {
                const double c = (v[k][0] - f[0]) * dev[0] + (v[k][1] - f[1]) * dev[1] + (v[k][2] - f[2]) * dev[2];
                along = c > 0.5 * std::sqrt(d2 * dev2);  // within 60 degrees of the run's direction
            }
            if (loo > worst && !along) worst = loo, w = k;
        }
        if (n_out < fault_drops) {
            // The seven's residual sum of squares is ssr - loo (the leave-one-out identity).
            const double others = std::sqrt(std::max(ssr - worst, 0.0) / (3 * (7 - 4)));
            if (std::sqrt(worst / 3) > fault_a * std::max(sigma, others)) {
                out_of[n_out++] = at[w];
                if (dropped) dropped->push_back(at[w]);
                continue;
            }
        }
        const double misfit = std::sqrt(ssr / (3 * (8 - 4)));
        double out = 0;
        for (std::size_t k = i; k < e; ++k) {
            const double tk = double(k) - double(b);
            out = std::max(out, dist2(log_of(base, x[k]), fit.at(tk)) / (held_run ? 1.0 : 1 + fit.lev(tk)));
        }
        if (!(std::sqrt(out / 3) > fault_a * std::max(sigma, misfit))) return false;
        for (std::size_t k = i; k < e; ++k) y[k] = mul(base, exp_of(fit.at(double(k) - double(b))));
        return true;
    }
}

// The median of the statistic over the frames 5 to 12 away from frame i that have it (0 if none).
double local_median(const std::vector<double>& r, std::size_t i, std::vector<double>& near) {
    const std::size_t rows = r.size();
    near.clear();
    for (std::size_t dist = 5; dist <= 12; ++dist) {
        if (i >= dist + 4) near.push_back(r[i - dist]);
        if (i + dist + 4 < rows) near.push_back(r[i + dist]);
    }
    if (near.empty()) return 0;
    const auto mid = near.begin() + std::ptrdiff_t(near.size() / 2);
    std::nth_element(near.begin(), mid, near.end());
    return *mid;
}

// One pass over a lane's frames x (in the tangent-space statistic's terms of faults.hpp): the
// faults' frames of x replaced in y (y = x elsewhere). The held and identity suspects are the
// input's (`held`: no longer visible once a pass has repaired them).
void repair_pass(const std::vector<Q>& x, const std::vector<unsigned char>& held, double sigma, std::vector<Q>& y,
                 Scratch& w) {
    const std::size_t rows = x.size();
    y = x;
    std::vector<double>& r = w.r;
    std::vector<unsigned char>& mark = w.mark;
    r.assign(rows, 0.0);
    mark.assign(rows, 0);
    // The spike statistic (0 where 4 neighbours on each side are not in the window and clip). Each
    // pair's relative rotation once: log(x_{i+k}^-1 x_i) = -log(x_i^-1 x_{i+k}).
    std::vector<V>& pair = w.pair;  // [4 i + k - 1] = log(x_i^-1 x_{i+k}), k = 1 .. 4
    pair.assign(4 * rows, V{0, 0, 0});
    for (std::size_t i = 0; i < rows; ++i)
        for (std::size_t k = 1; k <= 4 && i + k < rows; ++k) pair[4 * i + k - 1] = log_of(x[i], x[i + k]);
    for (std::size_t i = 4; i + 4 < rows; ++i) {
        V sum{0, 0, 0};
        for (std::size_t k = 1; k <= 4; ++k) {
            const V& a = pair[4 * (i - k) + k - 1];
            const V& b = pair[4 * i + k - 1];
            for (int c = 0; c < 3; ++c) sum[c] += kSpike[k] * (b[c] - a[c]);
        }
        r[i] = std::sqrt(sum[0] * sum[0] + sum[1] * sum[1] + sum[2] * sum[2]) / 70;
    }
    const double floor_noise = fault_k * kSpikeGain * sigma;
    for (std::size_t i = 0; i < rows; ++i) {
        mark[i] = held[i];
        if (r[i] <= floor_noise) continue;
        bool peak = true;  // the largest within 4 frames (ties: the first)
        for (std::size_t k = 1; k <= 4 && peak; ++k)
            peak = !(i >= k && r[i - k] >= r[i]) && !(i + k < rows && r[i + k] > r[i]);
        if (!peak) continue;
        if (!mark[i]) mark[i] = 3;  // a candidate: never an anchor
        if (r[i] > fault_c * local_median(r, i, w.near)) mark[i] = 2;
        else if (mark[i] == 3) mark[i] = 4;
    }
    // Runs of outliers (2) and suspects (1), each tested against its anchors; then the anchors those
    // tests dropped (a spike beside a larger one), each run of them tested the same way, with no
    // dropped frame as an anchor. A test reads x and the marks,
    // fixed for the pass, so the order of the runs does not matter.
    const auto in_run = [&](std::size_t k) { return mark[k] == 1 || mark[k] == 2; };
    const auto unmarked = [&](std::size_t k) { return !mark[k]; };
    std::vector<std::size_t>& dropped = w.dropped;
    dropped.clear();
    for (std::size_t i = 0; i < rows;) {
        if (!in_run(i)) {
            ++i;
            continue;
        }
        std::size_t e = i;
        bool outlier = false;
        while (e < rows && in_run(e)) outlier |= mark[e++] == 2;
        // Held or identity frames need no outlier where two or more repeat: the test decides.
        if ((outlier || e - i >= 2) && e - i <= fault_max_run) test_run(x, mark, unmarked, sigma, i, e, y, &dropped);
        i = e;
    }
    std::vector<unsigned char>& out = w.out;
    out.assign(rows, 0);
    for (std::size_t k : dropped) out[k] = !in_run(k) && same_q(x[k], y[k]);
    const auto usable = [&](std::size_t k) { return !mark[k] && !out[k]; };
    for (std::size_t i = 0; i < rows;) {
        if (!out[i]) {
            ++i;
            continue;
        }
        std::size_t e = i;
        while (e < rows && out[e]) ++e;
        if (e - i <= fault_max_run) test_run(x, mark, usable, sigma, i, e, y, nullptr);
        i = e;
    }
}

}  // namespace

template <class T>
void find_faults(QuatPlanes<T>& window, std::size_t begin, std::size_t frames, const std::vector<double>& sigma,
                 bool repair, std::size_t o0, std::size_t o1, std::vector<FaultRepair>* found) {
    const std::size_t rows = window.frames(), stride = window.stride();
    if (rows < 2 * 4 + 1) return;
    Scratch w;
    std::vector<Q> x0(rows), a, b;
    std::vector<unsigned char> held(rows);
    for (std::size_t l = 0; l < window.lanes(); ++l) {
        for (std::size_t i = 0; i < rows; ++i)
            x0[i] = {double(window.plane(0)[i * stride + l]), double(window.plane(1)[i * stride + l]),
                     double(window.plane(2)[i * stride + l]), double(window.plane(3)[i * stride + l])};
        for (std::size_t i = 0; i < rows; ++i) {
            const Q& q = x0[i];
            const Q& p = x0[i > 0 ? i - 1 : 0];
            held[i] = (i > 0 && q.w == p.w && q.x == p.x && q.y == p.y && q.z == p.z) || (q.x == 0 && q.y == 0 && q.z == 0);
        }
        repair_pass(x0, held, sigma[l], a, w);
        const auto same = [](const std::vector<Q>& p, const std::vector<Q>& q) {
            for (std::size_t i = 0; i < p.size(); ++i)
                if (p[i].w != q[i].w || p[i].x != q[i].x || p[i].y != q[i].y || p[i].z != q[i].z) return false;
            return true;
        };
        // Every pass has the input's suspects (a repaired held run lies on its curve: left as it is), so
        // a pass that changed nothing is the last: the next would see the same frames.
        for (int pass = 1; pass < fault_passes && !same(a, x0); ++pass) {
            repair_pass(a, held, sigma[l], b, w);
            std::swap(a, b);
        }
        // The faults: maximal runs of changed frames.
        for (std::size_t i = 0; i < rows;) {
            const auto changed = [&](std::size_t k) {
                return a[k].w != x0[k].w || a[k].x != x0[k].x || a[k].y != x0[k].y || a[k].z != x0[k].z;
            };
            if (!changed(i)) {
                ++i;
                continue;
            }
            FaultRepair f{l, begin + i, 0, 0};
            for (; i < rows && changed(i); ++i) {
                Q y = a[i];
                if (y.w * x0[i].w + y.x * x0[i].x + y.y * x0[i].y + y.z * x0[i].z < 0) y = {-y.w, -y.x, -y.y, -y.z};
                f.angle = std::max(f.angle, angle_between(x0[i], y));
                if (repair) {
                    const std::size_t at = i * stride + l;
                    window.plane(0)[at] = T(y.w);
                    window.plane(1)[at] = T(y.x);
                    window.plane(2)[at] = T(y.y);
                    window.plane(3)[at] = T(y.z);
                }
            }
            f.last = begin + i - 1;
            if (found && f.first >= o0 && f.first < o1) found->push_back(f);
        }
    }
    (void)frames;
}

template void find_faults<float>(QuatPlanes<float>&, std::size_t, std::size_t, const std::vector<double>&, bool,
                                 std::size_t, std::size_t, std::vector<FaultRepair>*);
template void find_faults<double>(QuatPlanes<double>&, std::size_t, std::size_t, const std::vector<double>&, bool,
                                  std::size_t, std::size_t, std::vector<FaultRepair>*);

}  // namespace qlift
