#include "engine/jobs/block_transforms.hpp"

#include <algorithm>

#include <xsimd/xsimd.hpp>
#include <string>

#include "engine/transform/planes.hpp"
#include "base/quat.hpp"
#include "engine/transform/transform.hpp"
#include "engine/interleaved/transpose.hpp"

namespace qlift::jobs {
namespace {

// Stored rotations are unit within io::unit_tolerance; the schemes need them exactly unit.
template <class T>
QuatPlanes<T> unit_planes_of(const io::QuatArray<T>& a, const Exec& exec) {
    return qlift::unit_planes_of(a.view(), exec);
}

template <class T>
io::QuatArray<T> array_of(const QuatPlanes<T>& q, Band b, const Exec& exec) {
    return band_of(q, b, exec);
}

}  // namespace

template <class T>
io::WaveletArrays<T> decompose_block(const io::QuatArray<T>& window, const FrameBlock& b, std::size_t frames,
                                     Scheme scheme, int levels, const Exec& exec) {
    QuatPlanes<T> q = unit_planes_of(window, exec);
    forward(q, scheme, levels, exec);
    io::WaveletArrays<T> w;
    w.meta = {scheme, levels, frames};
    // The block's rows of a band of the window's in-place layout.
    auto share = [&](Band band, const BandSlice& s) {
        return array_of(q, Band{band.first + s.local * band.step, band.step, s.count}, exec);
    };
    const std::size_t m = window.frames;
    w.coarse = share(coarse_band(m, levels), block_coarse_rows(b, frames, levels));
    for (int j = 1; j <= levels; ++j) w.details.push_back(share(detail_band(m, j), block_detail_rows(b, frames, j)));
    return w;
}

template <class T>
io::QuatArray<T> reconstruct_block(const io::WaveletArrays<T>& w, const FrameBlock& b, const Exec& exec) {
    const std::size_t frames = w.meta.frames, joints = w.coarse.joints;
    QuatPlanes<T> q(frames, joints);
    const Band c = coarse_band(frames, w.meta.levels);
    q.scatter_rows(c.first, c.step, c.count, w.coarse.data.data());
    for (int j = 1; j <= w.meta.levels; ++j) {
        const Band d = detail_band(frames, j);
        q.scatter_rows(d.first, d.step, d.count, w.details[j - 1].data.data());
    }
    renormalize(q);  // coefficients are rotations; edited ones may be off unit norm
    inverse(q, w.meta.scheme, w.meta.levels, exec);
    return array_of(q, Band{b.first - b.begin, 1, b.last - b.first}, exec);
}

template <class T>
io::QuatArray<T> denoise_block(const io::QuatArray<T>& window, const FrameBlock& b, Scheme scheme, int levels, int zero,
                               const Exec& exec) {
    QuatPlanes<T> q = unit_planes_of(window, exec);
    denoise(q, scheme, levels, zero, exec);
    return array_of(q, Band{b.first - b.begin, 1, b.last - b.first}, exec);
}

namespace {
// 2 atan2(s, c) for s, c >= 0 (the rotation angle of a quaternion with |vec| = s, |w| = c) to
// about 1e-7 relative: t = min/max in [0, 1], reduced to |u| <= tan(pi/8) around pi/4, Cephes'
// single-precision atan polynomial there. A statistic, not a reconstruction: the exact atan2
// would be a large share of denoise's instructions, this is a fraction of its cost.
template <class B>
B half_turns_angle(B s, B c) noexcept {
    const B lo = xsimd::min(s, c), hi = xsimd::max(s, c);
    const B t = lo / xsimd::max(hi, B(1e-300));  // both 0: t = 0, angle 0
    const auto big = t > B(0.41421356237309503);
    const B x = xsimd::select(big, (t - B(1)) / (t + B(1)), t);
    const B z = x * x;
    const B p = ((B(8.05374449538e-2) * z - B(1.38776856032e-1)) * z + B(1.99777106478e-1)) * z - B(3.33329491539e-1);
    const B at = xsimd::select(big, B(0.78539816339744831), B(0)) + (x + x * z * p);  // atan(t)
    return B(2) * xsimd::select(s > c, B(1.5707963267948966) - at, at);
}
}  // namespace

template <class T>
io::QuatArray<T> threshold_denoise_clip(const io::QuatArray<T>& clip, Scheme scheme, int levels,
                                        const ThresholdOptions& options, const Exec& exec, double& noise) {
    QuatPlanes<T> q = unit_planes_of(clip, exec);
    const ThresholdReport r = threshold_denoise(q, scheme, levels, options, exec);
    noise = 0;
    for (double s : r.noise) noise += s;
    if (!r.noise.empty()) noise /= double(r.noise.size());
    return array_of(q, Band{0, 1, clip.frames}, exec);
}

template <class T>
void threshold_noise_pass(ThresholdStream<T>& stream, const io::QuatArray<T>& window, const FrameBlock& b,
                          const Exec& exec) {
    stream.add_noise(unit_planes_of(window, exec), b);
}

template <class T>
void threshold_details_pass(ThresholdStream<T>& stream, const io::QuatArray<T>& window, const FrameBlock& b,
                            const Exec& exec) {
    stream.add_details(unit_planes_of(window, exec), b);
}

template <class T>
io::QuatArray<T> threshold_denoise_block(const ThresholdStream<T>& stream, const io::QuatArray<T>& window,
                                         const FrameBlock& b, const Exec& exec) {
    const QuatPlanes<T> out = stream.denoise(unit_planes_of(window, exec), b);
    return array_of(out, Band{0, 1, b.last - b.first}, exec);
}

template <class T>
Change rotation_change(const io::QuatArray<T>& a, const io::QuatArray<T>& b, std::size_t a_first) {
    Change c;
    const std::size_t n = b.frames * b.joints;
    // angle_between's formula on batches of the baseline architecture with a cheaper atan
    // (half_turns_angle), the rest one by one (exact). The mean is summed per batch lane.
    using B = xsimd::batch<double>;
    constexpr std::size_t W = B::size;
    B sum(0.0), top(0.0);
    std::size_t i = 0;
    for (; i + W <= n; i += W) {
        alignas(64) double pa[4][W], pb[4][W];
        const T* p = &a.data[4 * (a_first * a.joints + i)];
        const T* r = &b.data[4 * i];
        for (std::size_t k = 0; k < W; ++k)
            for (int c4 = 0; c4 < 4; ++c4) pa[c4][k] = double(p[4 * k + std::size_t(c4)]), pb[c4][k] = double(r[4 * k + std::size_t(c4)]);
        const Quat<B> qa{B::load_aligned(pa[0]), B::load_aligned(pa[1]), B::load_aligned(pa[2]), B::load_aligned(pa[3])};
        const Quat<B> qb{B::load_aligned(pb[0]), B::load_aligned(pb[1]), B::load_aligned(pb[2]), B::load_aligned(pb[3])};
        const Quat<B> rel = conj_mul(qa, qb);  // as angle_between
        const B d = half_turns_angle(xsimd::sqrt(rel.x * rel.x + rel.y * rel.y + rel.z * rel.z), xsimd::abs(rel.w));
        sum += d;
        top = xsimd::max(top, d);
    }
    alignas(64) double sums[W], tops[W];
    sum.store_aligned(sums);
    top.store_aligned(tops);
    for (std::size_t k = 0; k < W; ++k) c.mean += sums[k], c.max = std::max(c.max, tops[k]);
    for (; i < n; ++i) {
        const T* p = &a.data[4 * (a_first * a.joints + i)];
        const T* r = &b.data[4 * i];
        const Quat<double> qa{p[0], p[1], p[2], p[3]}, qb{r[0], r[1], r[2], r[3]};
        const double d = angle_between(qa, qb);
        c.mean += d;
        c.max = std::max(c.max, d);
    }
    if (n) c.mean /= double(n);
    return c;
}

#define QLIFT_INSTANTIATE(T)                                                                                  \
    template io::WaveletArrays<T> decompose_block<T>(const io::QuatArray<T>&, const FrameBlock&, std::size_t, Scheme, \
                                                     int, const Exec&);                                            \
    template io::QuatArray<T> reconstruct_block<T>(const io::WaveletArrays<T>&, const FrameBlock&, const Exec&);     \
    template io::QuatArray<T> denoise_block<T>(const io::QuatArray<T>&, const FrameBlock&, Scheme, int, int,          \
                                               const Exec&);                                                       \
    template io::QuatArray<T> threshold_denoise_clip<T>(const io::QuatArray<T>&, Scheme, int, const ThresholdOptions&,   \
                                                        const Exec&, double&);                                     \
    template void threshold_noise_pass<T>(ThresholdStream<T>&, const io::QuatArray<T>&, const FrameBlock&, const Exec&); \
    template void threshold_details_pass<T>(ThresholdStream<T>&, const io::QuatArray<T>&, const FrameBlock&,            \
                                            const Exec&);                                                             \
    template io::QuatArray<T> threshold_denoise_block<T>(const ThresholdStream<T>&, const io::QuatArray<T>&,           \
                                                         const FrameBlock&, const Exec&);                             \
    template Change rotation_change<T>(const io::QuatArray<T>&, const io::QuatArray<T>&, std::size_t);
QLIFT_INSTANTIATE(float)
QLIFT_INSTANTIATE(double)
#undef QLIFT_INSTANTIATE

}  // namespace qlift::jobs
