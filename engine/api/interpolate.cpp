// slerp, squad, bezier over arrays (engine/api/qlift.hpp): base/quat.hpp's formulas, element by element.

#include "base/quat.hpp"
#include "engine/api/qlift.hpp"

namespace qlift {
namespace {

template <class T>
Quat<T> at(const T* p, std::size_t i) noexcept {
    return {p[4 * i], p[4 * i + 1], p[4 * i + 2], p[4 * i + 3]};
}
template <class T>
void put(T* p, std::size_t i, const Quat<T>& q) noexcept {
    p[4 * i] = q.w, p[4 * i + 1] = q.x, p[4 * i + 2] = q.y, p[4 * i + 3] = q.z;
}

}  // namespace

template <class T>
void slerp(std::size_t n, const T* a, const T* b, const T* t, T* out) noexcept {
    for (std::size_t i = 0; i < n; ++i) put(out, i, qlift::slerp(at(a, i), at(b, i), t[i]));
}

template <class T>
void squad(std::size_t n, const T* q0, const T* q1, const T* s0, const T* s1, const T* t, T* out) noexcept {
    for (std::size_t i = 0; i < n; ++i) put(out, i, qlift::squad(at(q0, i), at(q1, i), at(s0, i), at(s1, i), t[i]));
}

template <class T>
void bezier(std::size_t n, const T* q0, const T* q1, const T* s0, const T* s1, const T* t, T* out) noexcept {
    for (std::size_t i = 0; i < n; ++i) put(out, i, qlift::bezier(at(q0, i), at(q1, i), at(s0, i), at(s1, i), t[i]));
}

template <class T>
void squad_controls(std::size_t n, const T* q, T* out) noexcept {
    for (std::size_t i = 0; i < n; ++i)
        put(out, i, i == 0 || i + 1 == n ? at(q, i) : squad_control(at(q, i - 1), at(q, i), at(q, i + 1)));
}

#define QLIFT_INSTANTIATE(T)                                                                               \
    template void slerp<T>(std::size_t, const T*, const T*, const T*, T*) noexcept;                        \
    template void squad<T>(std::size_t, const T*, const T*, const T*, const T*, const T*, T*) noexcept;    \
    template void bezier<T>(std::size_t, const T*, const T*, const T*, const T*, const T*, T*) noexcept;   \
    template void squad_controls<T>(std::size_t, const T*, T*) noexcept;
QLIFT_INSTANTIATE(float)
QLIFT_INSTANTIATE(double)
#undef QLIFT_INSTANTIATE

}  // namespace qlift
