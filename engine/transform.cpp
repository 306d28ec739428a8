#include "engine/transform.hpp"

#include "engine/quat.hpp"
#include "kernels/levels.hpp"

namespace qlift {

int max_levels(std::size_t frames) noexcept {
    int levels = 0;
    for (std::size_t n = frames; n >= 2; n = (n + 1) / 2) ++levels;
    return levels;
}

std::size_t level_length(std::size_t frames, int level) noexcept {
    std::size_t n = frames;
    for (int j = 0; j < level; ++j) n = (n + 1) / 2;
    return n;
}

void check_levels(std::size_t frames, int levels) {
    const int allowed = max_levels(frames);
    if (levels < 1 || levels > allowed)
        throw TransformError("cannot decompose " + std::to_string(frames) + " frames into " +
                             std::to_string(levels) + " levels: " +
                             (allowed == 0 ? std::string("a level needs at least 2 frames")
                                           : "allowed 1 to " + std::to_string(allowed) +
                                                 " (each level needs at least 2 samples)"));
}

Band detail_band(std::size_t frames, int level) noexcept {
    return {std::size_t(1) << (level - 1), std::size_t(1) << level, level_length(frames, level - 1) / 2};
}

Band coarse_band(std::size_t frames, int levels) noexcept {
    return {0, std::size_t(1) << levels, level_length(frames, levels)};
}

namespace {
template <class T>
kernels::PlanesView<T> view(QuatPlanes<T>& q) noexcept {
    return {{q.plane(0), q.plane(1), q.plane(2), q.plane(3)}, q.stride(), q.frames()};
}
}  // namespace

template <class T>
void forward(QuatPlanes<T>& q, Scheme scheme, int levels) {
    check_levels(q.frames(), levels);
    kernels::forward_levels<T>(view(q), scheme, levels, 0, q.stride());
}

template <class T>
void inverse(QuatPlanes<T>& q, Scheme scheme, int levels) {
    check_levels(q.frames(), levels);
    kernels::inverse_levels<T>(view(q), scheme, levels, 0, q.stride());
}

template <class T>
void renormalize(QuatPlanes<T>& q) noexcept {
    T* w = q.plane(0);
    T* x = q.plane(1);
    T* y = q.plane(2);
    T* z = q.plane(3);
    for (std::size_t i = 0, n = q.frames() * q.stride(); i < n; ++i) {
        const Quat<T> u = normalize(Quat<T>{w[i], x[i], y[i], z[i]});
        w[i] = u.w, x[i] = u.x, y[i] = u.y, z[i] = u.z;
    }
}

template <class T>
void reset_details(QuatPlanes<T>& q, int zero) {
    for (int j = 1; j <= zero; ++j) {
        const Band b = detail_band(q.frames(), j);
        for (std::size_t k = 0; k < b.count; ++k) {
            const std::size_t r = b.first + k * b.step;
            for (std::size_t p = 0; p < 4; ++p) {
                T* row = q.plane(p) + r * q.stride();
                std::fill(row, row + q.stride(), p == 0 ? T(1) : T(0));
            }
        }
    }
}

template <class T>
void denoise(QuatPlanes<T>& q, Scheme scheme, int levels, int zero) {
    check_levels(q.frames(), levels);
    if (zero < 0 || zero > levels)
        throw TransformError("cannot reset the details of " + std::to_string(zero) + " levels of a " +
                             std::to_string(levels) + "-level decomposition (allowed 0 to " +
                             std::to_string(levels) + ")");
    forward(q, scheme, levels);
    reset_details(q, zero);
    inverse(q, scheme, levels);
}

#define QLIFT_INSTANTIATE(T)                                   \
    template void forward<T>(QuatPlanes<T>&, Scheme, int);     \
    template void inverse<T>(QuatPlanes<T>&, Scheme, int);     \
    template void reset_details<T>(QuatPlanes<T>&, int);       \
    template void renormalize<T>(QuatPlanes<T>&) noexcept;     \
    template void denoise<T>(QuatPlanes<T>&, Scheme, int, int);
QLIFT_INSTANTIATE(float)
QLIFT_INSTANTIATE(double)
#undef QLIFT_INSTANTIATE

}  // namespace qlift
