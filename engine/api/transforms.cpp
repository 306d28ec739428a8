// decompose / reconstruct / denoise over strided views (engine/qlift.hpp): check the contract,
// transpose into the engine's planes, transform, gather the bands back out.

#include <algorithm>
#include <cmath>
#include <string>

#include "engine/api/errors.hpp"
#include "engine/api/planes_io.hpp"
#include "engine/planes.hpp"
#include "engine/qlift.hpp"
#include "engine/transform.hpp"

namespace qlift {
namespace {

constexpr const char* kComponent[] = {"w", "x", "y", "z"};
// |n - 1| <= tol  <=>  -2 tol + tol^2 <= n^2 - 1 <= 2 tol + tol^2: squared norms this close to 1
// pass without a square root; the rest are decided as io/archive_schema.hpp decides them.
constexpr double kInside = 2 * unit_tolerance - unit_tolerance * unit_tolerance - 1e-9;

template <class T>
void check_levels_and_zero(std::size_t frames, const DenoiseOptions& o) {
    check_levels(frames, o.levels);
    if (o.method != DenoiseMethod::zero) throw InputError("unknown denoising method");
    if (o.zero < 0 || o.zero > o.levels)
        throw InputError("zero: cannot reset the details of " + std::to_string(o.zero) + " levels of a " +
                         std::to_string(o.levels) + "-level decomposition (allowed 0 to " + std::to_string(o.levels) +
                         ")");
}

void check_nonempty(std::size_t frames, std::size_t joints, const char* what) {
    if (frames == 0 || joints == 0)
        throw InputError(std::string(what) + " has shape [" + std::to_string(frames) + ", " + std::to_string(joints) +
                         ", 4]; expected at least one frame and one joint");
}

template <class T>
void check_band(const char* name, int level, QuatView<const T> v, std::size_t rows, std::size_t joints,
                const DecompositionView<T>& d) {
    const std::string what = level ? std::string(name) + "_" + std::to_string(level) : std::string(name);
    if (v.frames != rows || v.joints != joints)
        throw InputError(what + " has shape [" + std::to_string(v.frames) + ", " + std::to_string(v.joints) +
                         ", 4]; expected [" + std::to_string(rows) + ", " + std::to_string(joints) + ", 4] for " +
                         std::string(scheme_name(d.scheme)) + ", " + std::to_string(d.levels) + " levels of " +
                         std::to_string(d.frames) + " frames");
}

}  // namespace

template <class T>
std::size_t check_unit(QuatView<const T> q, bool renormalize, const std::string& what) {
    std::size_t off = 0;
    for (std::size_t f = 0; f < q.frames; ++f)
        for (std::size_t j = 0; j < q.joints; ++j) {
            const T w = q(f, j, 0), x = q(f, j, 1), y = q(f, j, 2), z = q(f, j, 3);
            const double n2 = double(w) * double(w) + double(x) * double(x) + double(y) * double(y) + double(z) * double(z);
            if (std::abs(n2 - 1.0) <= kInside) continue;  // NaN falls through
            const T c[4] = {w, x, y, z};
            for (int k = 0; k < 4; ++k)
                if (!std::isfinite(c[k]))
                    throw InputError(what + "non-finite value at frame " + std::to_string(f) + ", joint " +
                                     std::to_string(j) + " (" + kComponent[k] + " = " + api::num(c[k]) + ")");
            const double norm = std::sqrt(n2);
            if (std::abs(norm - 1.0) <= unit_tolerance) continue;
            if (renormalize && norm >= 1e-6) {
                ++off;
                continue;
            }
            throw InputError(what + "quaternion at frame " + std::to_string(f) + ", joint " + std::to_string(j) +
                             " has norm " + api::num(norm) +
                             (renormalize ? std::string(" (too small to renormalize)")
                                          : " (expected 1 within " + api::num(unit_tolerance) +
                                                (norm >= 1e-6 ? "; renormalize accepts it" : "") + ")"));
        }
    return off;
}

template <class T>
Decomposition<T> decompose(QuatView<const T> q, const DecomposeOptions& o) {
    return api::translated([&] {
        check_nonempty(q.frames, q.joints, "the rotations array");
        check_levels(q.frames, o.levels);
        check_unit(q, o.renormalize);
        QuatPlanes<T> p = api::planes_of(q, o.exec);
        renormalize(p);
        forward(p, o.scheme, o.levels, o.exec);
        Decomposition<T> d{o.scheme, o.levels, q.frames, q.joints, {}, {}};
        d.coarse = api::band_of(p, coarse_band(q.frames, o.levels), o.exec);
        d.details.reserve(std::size_t(o.levels));
        for (int j = 1; j <= o.levels; ++j) d.details.push_back(api::band_of(p, detail_band(q.frames, j), o.exec));
        return d;
    });
}

template <class T>
void reconstruct(const DecompositionView<T>& d, QuatView<T> out, const ReconstructOptions& o) {
    api::translated([&] {
        check_nonempty(d.frames, d.joints, "the decomposition");
        check_levels(d.frames, d.levels);
        if (d.details.size() != std::size_t(d.levels))
            throw InputError("the decomposition has " + std::to_string(d.details.size()) + " detail arrays; expected " +
                             std::to_string(d.levels) + " (one per level, finest first)");
        check_band("coarse", 0, d.coarse, level_length(d.frames, d.levels), d.joints, d);
        for (int j = 1; j <= d.levels; ++j)
            check_band("detail", j, d.details[std::size_t(j - 1)], detail_length(d.frames, j), d.joints, d);
        if (out.frames != d.frames || out.joints != d.joints)
            throw InputError("the output has shape [" + std::to_string(out.frames) + ", " + std::to_string(out.joints) +
                             ", 4]; expected [" + std::to_string(d.frames) + ", " + std::to_string(d.joints) + ", 4]");
        check_unit(d.coarse, o.renormalize, "coarse: ");
        for (int j = 1; j <= d.levels; ++j)
            check_unit(d.details[std::size_t(j - 1)], o.renormalize, "detail_" + std::to_string(j) + ": ");
        QuatPlanes<T> p(d.frames, d.joints);
        api::scatter_band(p, coarse_band(d.frames, d.levels), d.coarse, o.exec);
        for (int j = 1; j <= d.levels; ++j)
            api::scatter_band(p, detail_band(d.frames, j), d.details[std::size_t(j - 1)], o.exec);
        renormalize(p);  // coefficients are rotations; edited ones may be off unit norm
        inverse(p, d.scheme, d.levels, o.exec);
        api::write_planes(p, out, o.exec);
    });
}

template <class T>
QuatArray<T> reconstruct(const DecompositionView<T>& d, const ReconstructOptions& o) {
    QuatArray<T> a{d.frames, d.joints, {}};
    api::translated([&] { a.data.resize(d.frames * d.joints * 4); });
    reconstruct(d, a.view(), o);
    return a;
}

template <class T>
void denoise(QuatView<const T> q, QuatView<T> out, const DenoiseOptions& o) {
    api::translated([&] {
        check_nonempty(q.frames, q.joints, "the rotations array");
        check_levels_and_zero<T>(q.frames, o);
        if (out.frames != q.frames || out.joints != q.joints)
            throw InputError("the output has shape [" + std::to_string(out.frames) + ", " + std::to_string(out.joints) +
                             ", 4]; expected [" + std::to_string(q.frames) + ", " + std::to_string(q.joints) + ", 4]");
        check_unit(q, o.renormalize);
        QuatPlanes<T> p = api::planes_of(q, o.exec);
        renormalize(p);
        qlift::denoise(p, o.scheme, o.levels, o.zero, o.exec);
        api::write_planes(p, out, o.exec);
    });
}

template <class T>
QuatArray<T> denoise(QuatView<const T> q, const DenoiseOptions& o) {
    QuatArray<T> a{q.frames, q.joints, {}};
    api::translated([&] { a.data.resize(q.frames * q.joints * 4); });
    denoise(q, a.view(), o);
    return a;
}

#define QLIFT_INSTANTIATE(T)                                                                                 \
    template std::size_t check_unit<T>(QuatView<const T>, bool, const std::string&);                         \
    template Decomposition<T> decompose<T>(QuatView<const T>, const DecomposeOptions&);                      \
    template QuatArray<T> reconstruct<T>(const DecompositionView<T>&, const ReconstructOptions&);            \
    template void reconstruct<T>(const DecompositionView<T>&, QuatView<T>, const ReconstructOptions&);       \
    template QuatArray<T> denoise<T>(QuatView<const T>, const DenoiseOptions&);                              \
    template void denoise<T>(QuatView<const T>, QuatView<T>, const DenoiseOptions&);
QLIFT_INSTANTIATE(float)
QLIFT_INSTANTIATE(double)
#undef QLIFT_INSTANTIATE

}  // namespace qlift
