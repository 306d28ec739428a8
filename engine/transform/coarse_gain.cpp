#include "engine/transform/coarse_gain.hpp"

#include <cmath>

#include "base/edit_gain.hpp"
#include "engine/transform/transform.hpp"

namespace qlift {

template <class T>
void MeanOrientation<T>::add(const QuatPlanes<T>& q, std::size_t r0, std::size_t r1) {
    const T* w = q.plane(0);
    const T* x = q.plane(1);
    const T* y = q.plane(2);
    const T* z = q.plane(3);
    const std::size_t s = q.stride();
    for (std::size_t r = r0; r < r1; ++r) {
        for (std::size_t l = 0; l < sum_.size(); ++l) {
            const std::size_t i = r * s + l;
            const Quat<double> v{double(w[i]), double(x[i]), double(y[i]), double(z[i])};
            if (!started_) first_[l] = v;
            Quat<double>& t = sum_[l];
            if (dot(v, first_[l]) < 0) t = t - v;
            else t = t + v;
        }
        started_ = true;
    }
}

template <class T>
std::vector<Quat<double>> MeanOrientation<T>::mean() const {
    std::vector<Quat<double>> m(sum_.size(), identity<double>());
    if (!started_) return m;
    for (std::size_t l = 0; l < sum_.size(); ++l) {
        const double n = std::sqrt(norm2(sum_[l]));
        m[l] = n > 0 ? sum_[l] * (1 / n) : normalize(first_[l]);
    }
    return m;
}

template <class T>
std::size_t scale_coarse(QuatPlanes<T>& q, int levels, const CoarseGains& c, std::pair<std::size_t, std::size_t> counted) {
    const Band b = coarse_band(q.frames(), levels);
    T* p[4] = {q.plane(0), q.plane(1), q.plane(2), q.plane(3)};
    const std::size_t s = q.stride();
    std::size_t clamped = 0;
    for (std::size_t l = 0; l < q.lanes(); ++l) {
        const double g = c.gain[l];
        if (g == 1) continue;
        const Quat<double>& m = c.reference[l];
        for (std::size_t k = 0; k < b.count; ++k) {
            const std::size_t i = (b.first + k * b.step) * s + l;
            const Quat<double> v{double(p[0][i]), double(p[1][i]), double(p[2][i]), double(p[3][i])};
            bool over = false;
            const Quat<double> r = m * scale_angle(conj_mul(m, v), g, over);
            if (over && k >= counted.first && k < counted.second) ++clamped;
            p[0][i] = T(r.w), p[1][i] = T(r.x), p[2][i] = T(r.y), p[3][i] = T(r.z);
        }
    }
    return clamped;
}

template class MeanOrientation<float>;
template class MeanOrientation<double>;
template std::size_t scale_coarse<float>(QuatPlanes<float>&, int, const CoarseGains&, std::pair<std::size_t, std::size_t>);
template std::size_t scale_coarse<double>(QuatPlanes<double>&, int, const CoarseGains&, std::pair<std::size_t, std::size_t>);

}  // namespace qlift
