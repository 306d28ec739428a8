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

// Least-squares cubic through (t_k, v_k), k < 8, evaluated at t = 1 .. m (t in frames from the
// frame before the run); times scaled to about [-1, 1] for the normal equations' conditioning.
void cubic_fit(const std::array<double, 8>& t, const std::array<V, 8>& v, std::size_t m, std::vector<V>& out) {
    const double mid = (t[0] + t[7]) / 2, half = (t[7] - t[0]) / 2;
    double a[4][7] = {};
    for (std::size_t k = 0; k < 8; ++k) {
        const double u = (t[k] - mid) / half;
        const double p[4] = {1, u, u * u, u * u * u};
        for (int i = 0; i < 4; ++i) {
            for (int j = 0; j < 4; ++j) a[i][j] += p[i] * p[j];
            for (int c = 0; c < 3; ++c) a[i][4 + c] += p[i] * v[k][c];
        }
    }
    for (int i = 0; i < 4; ++i) {  // Gauss-Jordan; the matrix is positive definite (8 distinct times)
        const double d = a[i][i];
        for (int j = 0; j < 7; ++j) a[i][j] /= d;
        for (int r = 0; r < 4; ++r) {
            if (r == i) continue;
            const double f = a[r][i];
            for (int j = 0; j < 7; ++j) a[r][j] -= f * a[i][j];
        }
    }
    out.resize(m);
    for (std::size_t s = 1; s <= m; ++s) {
        const double u = (double(s) - mid) / half;
        for (int c = 0; c < 3; ++c) out[s - 1][c] = a[0][4 + c] + u * (a[1][4 + c] + u * (a[2][4 + c] + u * a[3][4 + c]));
    }
}

// The eighth difference's weights at distance 0 .. 4 (the spike statistic is their sum over the
// neighbours' rotation vectors in the tangent space at the frame, / 70), and its noise gain
// sqrt(sum of squares = C(16, 8)) / 70.
constexpr double kSpike[5] = {70, -56, 28, -8, 1};
const double kSpikeGain = std::sqrt(12870.0) / 70;

}  // namespace

template <class T>
void find_faults(QuatPlanes<T>& window, std::size_t begin, std::size_t frames, const std::vector<double>& sigma,
                 bool repair, std::size_t o0, std::size_t o1, std::vector<FaultRepair>* found) {
    const std::size_t rows = window.frames(), stride = window.stride();
    if (rows < 2 * 4 + 1) return;
    std::vector<double> r(rows);
    std::vector<unsigned char> mark(rows);  // 1: suspect (held, identity), 2: outlier
    std::vector<Q> x(rows);
    std::vector<V> curve;
    std::vector<double> near;
    std::vector<FaultRepair> lane_found;
    for (std::size_t l = 0; l < window.lanes(); ++l) {
        for (std::size_t i = 0; i < rows; ++i)
            x[i] = {double(window.plane(0)[i * stride + l]), double(window.plane(1)[i * stride + l]),
                    double(window.plane(2)[i * stride + l]), double(window.plane(3)[i * stride + l])};
        // The spike statistic (0 where 4 neighbours on each side are not in the window and clip).
        for (std::size_t i = 0; i < rows; ++i) {
            r[i] = 0;
            if (i < 4 || i + 4 >= rows) continue;
            V sum{0, 0, 0};
            for (std::size_t k = 1; k <= 4; ++k) {
                const V a = log_of(x[i], x[i - k]), b = log_of(x[i], x[i + k]);
                for (int c = 0; c < 3; ++c) sum[c] += kSpike[k] * (a[c] + b[c]);
            }
            r[i] = std::sqrt(sum[0] * sum[0] + sum[1] * sum[1] + sum[2] * sum[2]) / 70;
        }
        const double floor_noise = fault_k * kSpikeGain * sigma[l];
        for (std::size_t i = 0; i < rows; ++i) {
            const Q& q = x[i];
            const bool held = i > 0 && q.w == x[i - 1].w && q.x == x[i - 1].x && q.y == x[i - 1].y && q.z == x[i - 1].z;
            const bool identity = q.x == 0 && q.y == 0 && q.z == 0;
            mark[i] = held || identity ? 1 : 0;
            if (r[i] <= floor_noise) continue;
            bool peak = true;  // the largest within 4 frames (ties: the first)
            for (std::size_t k = 1; k <= 4 && peak; ++k)
                peak = !(i >= k && r[i - k] >= r[i]) && !(i + k < rows && r[i + k] > r[i]);
            if (!peak) continue;
            near.clear();
            for (std::size_t dist = 5; dist <= 12; ++dist) {
                if (i >= dist + 4) near.push_back(r[i - dist]);
                if (i + dist + 4 < rows) near.push_back(r[i + dist]);
            }
            double med = 0;
            if (!near.empty()) {
                const auto mid = near.begin() + std::ptrdiff_t(near.size() / 2);
                std::nth_element(near.begin(), mid, near.end());
                med = *mid;
            }
            if (r[i] > fault_c * med) mark[i] = 2;
        }
        // Runs: within the window, 4 anchors on each side.
        lane_found.clear();
        for (std::size_t i = 4; i + 4 < rows;) {
            if (!mark[i]) {
                ++i;
                continue;
            }
            std::size_t e = i;
            bool outlier = false;
            while (e < rows && mark[e]) outlier |= mark[e++] == 2;
            const std::size_t m = e - i;
            if (outlier && m <= fault_max_run && e + 4 <= rows && !mark[i - 1]) {
                const Q& base = x[i - 1];
                std::array<double, 8> t;
                std::array<V, 8> v;
                for (std::size_t k = 0; k < 4; ++k) {
                    t[k] = -double(3 - k);
                    v[k] = log_of(base, x[i - 4 + k]);
                    t[4 + k] = double(m + 1 + k);
                    v[4 + k] = log_of(base, x[e + k]);
                }
                cubic_fit(t, v, m, curve);
                FaultRepair f{l, begin + i, begin + e - 1, 0};
                for (std::size_t s = 0; s < m; ++s) {
                    Q y = mul(base, exp_of(curve[s]));
                    if (y.w * x[i + s].w + y.x * x[i + s].x + y.y * x[i + s].y + y.z * x[i + s].z < 0)
                        y = {-y.w, -y.x, -y.y, -y.z};
                    f.angle = std::max(f.angle, angle_between(x[i + s], y));
                    if (repair) {
                        const std::size_t at = (i + s) * stride + l;
                        window.plane(0)[at] = T(y.w);
                        window.plane(1)[at] = T(y.x);
                        window.plane(2)[at] = T(y.y);
                        window.plane(3)[at] = T(y.z);
                    }
                }
                if (found && f.first >= o0 && f.first < o1) found->push_back(f);
            }
            i = e;
        }
    }
    (void)frames;
}

template void find_faults<float>(QuatPlanes<float>&, std::size_t, std::size_t, const std::vector<double>&, bool,
                                 std::size_t, std::size_t, std::vector<FaultRepair>*);
template void find_faults<double>(QuatPlanes<double>&, std::size_t, std::size_t, const std::vector<double>&, bool,
                                  std::size_t, std::size_t, std::vector<FaultRepair>*);

}  // namespace qlift
