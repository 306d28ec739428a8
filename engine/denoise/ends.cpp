#include "engine/denoise/ends.hpp"

#include <algorithm>
#include <cmath>

namespace qlift {

// The value at the end of a straight line (in the tangent space at the end frame x_0) fitted by
// least squares to the K frames nearest the end, for the largest K of 32, 16, 8 whose residuals are
// no more than noise (their variance per axis at most 1.5 sigma^2); none when no K is, or sigma = 0:
// that end is then mirrored (x_-i = x_i). So a noisy end frame is replaced by a local linear estimate
// wherever the motion is straight enough over K frames, without the bias a mirror gives a moving
// end; a curved or still end is mirrored (measured: point reflection through x_0 itself there keeps
// x_0's noise and makes the ends of 1 clip in 3 worse than the input).
bool line_anchor(const Quat<double>* frames, std::size_t count, double sigma, Quat<double>& anchor) {
    if (!(sigma > 0)) return false;
    const Quat<double> x0 = frames[0];
    double u[32][3];
    const std::size_t most = std::min<std::size_t>(32, count);
    for (std::size_t i = 0; i < most; ++i) {
        const Quat<double> r = shortest_arc(conj_mul(x0, frames[i]));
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
            anchor = x0 * exp(Quat<double>{0, a[0] / 2, a[1] / 2, a[2] / 2});
            return true;
        }
    }
    return false;
}

// The ends' safeguard (engine/denoise/denoise.hpp, step 6). A linear smoother's result is y = a x + (1 - a) z,
// a the end frame's own weight and z what the other frames say, independent of x's noise; the
// positive-part James-Stein estimator toward z, x - min(1 - a, sigma^2 / |x - z|^2) (x - z), is no
// worse than x in expected squared error for any motion (Stein; p = 3 axes, (p - 2) sigma^2 the
// constant of least risk; the cap at 1 - a keeps y where y and x agree within the noise). With
// d = 2 log(y^-1 x) = (1 - a)(x - z) it is y exp(f d / 2), f = max(0, 1 - (1 - a) sigma^2 / |d|^2).
// The weight a = e.(dy/dx)e along e = d / |d| is measured: the caller denoises the lane's end again
// with x turned by delta = sigma / 16 about e (end_probe); a is clamped to [0, 1]. A fast or turning
// end, where the details the thresholds keep make y follow x (a near 1), so returns almost to x.
bool end_probe(const Quat<double>& y, const Quat<double>& x, double sigma, EndProbe& p, Quat<double>& turned) {
    const Quat<double> h = log(shortest_arc(conj_mul(y, x)));  // d / 2
    p.d2 = 4 * (h.x * h.x + h.y * h.y + h.z * h.z);
    p.delta = sigma / 16;
    if (!(p.d2 > 0) || !(p.delta > 0)) {
        p.delta = 0;
        return false;
    }
    const double dn = std::sqrt(p.d2);
    p.e[0] = 2 * h.x / dn, p.e[1] = 2 * h.y / dn, p.e[2] = 2 * h.z / dn;
    turned = normalize(x * exp(Quat<double>{0, p.delta * p.e[0] / 2, p.delta * p.e[1] / 2, p.delta * p.e[2] / 2}));
    return true;
}

bool end_guard(const Quat<double>& y, const Quat<double>& yp, const EndProbe& p, double sigma, Quat<double>& z) {
    if (!(p.delta > 0)) return false;
    const Quat<double> g = log(shortest_arc(conj_mul(y, yp)));  // the change / 2
    const double a = std::clamp(2 * (g.x * p.e[0] + g.y * p.e[1] + g.z * p.e[2]) / p.delta, 0.0, 1.0);
    const double s2 = sigma * sigma;
    const double f = std::max(0.0, 1 - (1 - a) * s2 / p.d2);
    if (!(f > 0)) return false;
    const double dn = std::sqrt(p.d2) / 2;  // |d| / 2
    z = normalize(y * exp(Quat<double>{0, f * dn * p.e[0], f * dn * p.e[1], f * dn * p.e[2]}));
    return true;
}

}  // namespace qlift
