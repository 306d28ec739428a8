#include "engine/jobs/block_transforms.hpp"

#include <algorithm>

#include <string>

#include "engine/transform/planes.hpp"
#include "base/quat.hpp"
#include "engine/transform/transform.hpp"
#include "engine/interleaved/transpose.hpp"
#include "kernels/dispatch.hpp"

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

template <class T>
io::QuatArray<T> edit_block(const io::QuatArray<T>& window, const FrameBlock& b, std::size_t frames, Scheme scheme,
                            int levels, const LevelGains<T>& gains, const std::vector<bool>& kept, const Exec& exec,
                            std::size_t& clamped, const CoarseGains* coarse) {
    const std::size_t J = window.joints, own = b.first - b.begin;
    clamped = 0;
    io::QuatArray<T> out;
    if (std::find(kept.begin(), kept.end(), false) == kept.end()) {  // nothing to change: the input
        out.frames = b.last - b.first, out.joints = J;
        out.data.assign(window.data.begin() + std::ptrdiff_t(own * J * 4),
                        window.data.begin() + std::ptrdiff_t((own + out.frames) * J * 4));
        return out;
    }
    QuatPlanes<T> q = unit_planes_of(window, exec);
    // Only the block's own rows of each band count (block_detail_rows: as decompose_block shares them).
    std::vector<std::pair<std::size_t, std::size_t>> counted;
    for (int j = 1; j <= levels; ++j) {
        const BandSlice s = block_detail_rows(b, frames, j);
        counted.emplace_back(s.local, s.local + s.count);
    }
    const BandSlice c = block_coarse_rows(b, frames, levels);
    const std::pair<std::size_t, std::size_t> coarse_counted{c.local, c.local + c.count};
    clamped = edit(q, scheme, levels, gains, exec, &counted, coarse, &coarse_counted);
    out = array_of(q, Band{own, 1, b.last - b.first}, exec);
    for (std::size_t f = 0; f < out.frames; ++f)
        for (std::size_t l = 0; l < J; ++l)
            if (kept[l])
                std::copy_n(window.data.data() + ((own + f) * J + l) * 4, 4, out.data.data() + (f * J + l) * 4);
    return out;
}

template <class T>
void add_to_mean(MeanOrientation<T>& mean, const io::QuatArray<T>& window, const FrameBlock& b, const Exec& exec) {
    mean.add(unit_planes_of(window, exec), b.first - b.begin, b.last - b.begin);
}

template <class T>
io::QuatArray<T> threshold_denoise_clip(const io::QuatArray<T>& clip, Scheme scheme, int levels,
                                        const ThresholdOptions& options, const Exec& exec, double& noise,
                                        std::vector<FaultRepair>* faults) {
    QuatPlanes<T> q = unit_planes_of(clip, exec);
    ThresholdReport r = threshold_denoise(q, scheme, levels, options, exec);
    if (faults) *faults = std::move(r.faults);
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
                                         const FrameBlock& b, const Exec& exec, std::vector<FaultRepair>* faults) {
    const QuatPlanes<T> in = unit_planes_of(window, exec);
    if (faults) *faults = stream.faults(in, b);
    const QuatPlanes<T> out = stream.denoise(in, b);
    return array_of(out, Band{0, 1, b.last - b.first}, exec);
}

template <class T>
Change rotation_change(const io::QuatArray<T>& a, const io::QuatArray<T>& b, std::size_t a_first, const Exec& exec) {
    Change c;
    const std::size_t n = b.frames * b.joints;
    // A statistic, not a reconstruction: angle_between's formula with a cheaper atan (the kernels'
    // rotation_change, kernels/angles.hpp), summed in double.
    kernels::kernels_for<T>(exec.arch.value_or(default_arch()))
        .rotation_change(a.data.data() + 4 * a_first * a.joints, b.data.data(), n, c.mean, c.max);
    if (n) c.mean /= double(n);
    return c;
}

#define QLIFT_INSTANTIATE(T)                                                                                  \
    template io::WaveletArrays<T> decompose_block<T>(const io::QuatArray<T>&, const FrameBlock&, std::size_t, Scheme, \
                                                     int, const Exec&);                                            \
    template io::QuatArray<T> reconstruct_block<T>(const io::WaveletArrays<T>&, const FrameBlock&, const Exec&);     \
    template io::QuatArray<T> edit_block<T>(const io::QuatArray<T>&, const FrameBlock&, std::size_t, Scheme, int,   \
                                            const LevelGains<T>&, const std::vector<bool>&, const Exec&, std::size_t&, \
                                            const CoarseGains*);                                                           \
    template void add_to_mean<T>(MeanOrientation<T>&, const io::QuatArray<T>&, const FrameBlock&, const Exec&);      \
    template io::QuatArray<T> denoise_block<T>(const io::QuatArray<T>&, const FrameBlock&, Scheme, int, int,          \
                                               const Exec&);                                                       \
    template io::QuatArray<T> threshold_denoise_clip<T>(const io::QuatArray<T>&, Scheme, int, const ThresholdOptions&,   \
                                                        const Exec&, double&, std::vector<FaultRepair>*);                                     \
    template void threshold_noise_pass<T>(ThresholdStream<T>&, const io::QuatArray<T>&, const FrameBlock&, const Exec&); \
    template void threshold_details_pass<T>(ThresholdStream<T>&, const io::QuatArray<T>&, const FrameBlock&,            \
                                            const Exec&);                                                             \
    template io::QuatArray<T> threshold_denoise_block<T>(const ThresholdStream<T>&, const io::QuatArray<T>&,           \
                                                         const FrameBlock&, const Exec&, std::vector<FaultRepair>*);                             \
    template Change rotation_change<T>(const io::QuatArray<T>&, const io::QuatArray<T>&, std::size_t, const Exec&);
QLIFT_INSTANTIATE(float)
QLIFT_INSTANTIATE(double)
#undef QLIFT_INSTANTIATE

}  // namespace qlift::jobs
