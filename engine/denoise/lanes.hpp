#pragma once
// A lane block's data for the threshold denoiser's passes (engine/denoise/stream.cpp, internal to it):
// the rule samples' and noise pairs' bounds and angles, the lane-major sample tiles, the block's
// input frames (a window of the input and the kept first and last frames), the line anchors, the
// worker's reusable buffers and where the results go.

#include <algorithm>
#include <cstddef>
#include <cstring>
#include <memory>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include "base/levels.hpp"
#include "base/quat.hpp"
#include "engine/denoise/ends.hpp"
#include "engine/transform/planes.hpp"
#include "kernels/dispatch.hpp"

namespace qlift::denoise_detail {

// At most this many details per lane and level feed a rule, evenly spaced over the original
// frames' rows (a rule's threshold from 1024 details is as good as from all; this bounds its cost
// and memory on long clips); at most this many finest-detail angles per lane feed the noise median
// (its relative error from 2048 of them is about 1.5%).
constexpr std::size_t kRuleSamples = 1024;
constexpr std::size_t kNoisePairs = 2048;

// Rows of level j's details (their index k in the band) whose frames lie within the original
// signal: row k covers S_0 rows [k 2^j, (k + 1) 2^j).
struct RowRange {
    std::size_t begin, end;
};
inline RowRange interior_rows(std::size_t n, std::size_t pad, std::size_t m, int level) {
    const std::size_t span = std::size_t(1) << level, count = detail_length(m, level);
    std::size_t b = (pad + span - 1) / span, e = std::min((pad + n) / span, count);
    if (b >= e) b = 0, e = count;  // a short signal: use every row
    return {b, e};
}

// The rotation angles 2 asin(|v|) (= 2 atan2(|v|, |w|) for a unit quaternion) of `used` details
// (vector planes x, y, z from lane 0; readable up to angle_width(used) lanes) into out[0, used)
// (writable up to angle_width(used)), by the angles kernel (kernels/angles.hpp; float: double rows
// are converted first, into `tmp`).
inline std::size_t angle_width(std::size_t used) noexcept { return (used + 15) / 16 * 16; }
template <class T>
void detail_angles(const kernels::ArchKernels<T>& k, const T* x, const T* y, const T* z, std::size_t used, float* out,
                   std::vector<float>& tmp) {
    const std::size_t w = angle_width(used);
    if constexpr (std::is_same_v<T, float>) {
        (void)tmp;
        k.angles(x, y, z, out, w);
    } else {
        tmp.resize(3 * w);
        for (std::size_t l = 0; l < w; ++l) tmp[l] = float(x[l]), tmp[w + l] = float(y[l]), tmp[2 * w + l] = float(z[l]);
        k.angles(tmp.data(), tmp.data() + w, tmp.data() + 2 * w, out, w);
    }
}

// Per-lane values of a run of indices k into a lane-major array (dst[lane * count + k]), buffered
// `depth` indices at a time so that each lane's stretch is written in one piece: written one index
// at a time, every value touched its own cache line (lanes are `count` floats apart).
class LaneMajorTile {
public:
    static constexpr std::size_t depth = 16;
    LaneMajorTile(float* dst, std::size_t count, std::size_t used, std::size_t width)
        : dst_(dst), count_(count), used_(used), width_(width), buf_(depth * width) {}
    ~LaneMajorTile() { flush(); }
    LaneMajorTile(const LaneMajorTile&) = delete;
    LaneMajorTile& operator=(const LaneMajorTile&) = delete;
    /// Where index k's values go (lanes [0, used)); flushes first when k does not extend the run.
    float* slot(std::size_t k) {
        if (n_ > 0 && (k != k0_ + n_ || n_ == depth)) flush();
        if (n_ == 0) k0_ = k;
        return buf_.data() + width_ * n_++;
    }
    void flush() noexcept {
        for (std::size_t l = 0; l < used_; ++l)
            for (std::size_t q = 0; q < n_; ++q) dst_[l * count_ + k0_ + q] = buf_[q * width_ + l];
        n_ = 0;
    }

private:
    float* dst_;
    std::size_t count_, used_, width_;
    std::vector<float> buf_;
    std::size_t k0_ = 0, n_ = 0;
};

// Input frames [first, first + count) of one lane block: plane pointers at its first lane.
template <class T>
struct Frames {
    const T* p[4] = {nullptr, nullptr, nullptr, nullptr};
    std::size_t stride = 0, first = 0, count = 0;
    bool has(std::size_t f) const noexcept { return f >= first && f - first < count; }
};
template <class T>
Frames<T> frames_of(const QuatPlanes<T>& q, std::size_t first, std::size_t lane0) {
    const kernels::Row<const T> r = q.row(0, lane0);
    return {{r.w, r.x, r.y, r.z}, q.stride(), first, q.frames()};
}

// What one lane block reads: a window of the input, and the signal's first and last frames.
template <class T>
struct Input {
    Frames<T> src, head, tail;
    const Frames<T>& of(std::size_t f) const {
        if (src.has(f)) return src;
        if (head.has(f)) return head;
        if (tail.has(f)) return tail;
        throw std::logic_error("threshold denoise: frame " + std::to_string(f) + " is outside the block's window");
    }
    Quat<T> get(std::size_t f, std::size_t l) const {
        const Frames<T>& r = of(f);
        const std::size_t i = (f - r.first) * r.stride + l;
        return {r.p[0][i], r.p[1][i], r.p[2][i], r.p[3][i]};
    }
    kernels::Row<const T> row(std::size_t f) const {
        const Frames<T>& r = of(f);
        return kernels::row_at(r.p, r.stride, f - r.first);
    }
};

template <class T>
struct Anchor {
    Quat<T> q[2];
    bool has[2] = {false, false};
};

template <class T>
void set_quat(QuatPlanes<T>& q, std::size_t row, std::size_t lane, const Quat<T>& v) {
    const std::size_t i = row * q.stride() + lane;
    q.plane(0)[i] = v.w, q.plane(1)[i] = v.x, q.plane(2)[i] = v.y, q.plane(3)[i] = v.z;
}
template <class T>
Quat<T> get_quat(const QuatPlanes<T>& q, std::size_t row, std::size_t lane) {
    const std::size_t i = row * q.stride() + lane;
    return {q.plane(0)[i], q.plane(1)[i], q.plane(2)[i], q.plane(3)[i]};
}
template <class T>
kernels::Row<T> row_of(QuatPlanes<T>& p, std::size_t r) {
    return p.row(r);
}
template <class T>
Quat<double> q64(const Quat<T>& a) {
    return {double(a.w), double(a.x), double(a.y), double(a.z)};
}

// The line anchors of a lane's two ends (engine/denoise/ends.hpp, line_anchor); only end `only`
// (0 or 1) when it is given.
template <class T>
Anchor<T> anchors_of(const Input<T>& in, std::size_t n, std::size_t lane, double sigma, int only = -1) {
    Anchor<T> a;
    if (!(sigma > 0)) return a;
    Quat<double> frames[32];
    const std::size_t most = std::min<std::size_t>(32, n);
    for (int e = 0; e < 2; ++e) {
        if (only >= 0 && e != only) continue;
        for (std::size_t i = 0; i < most; ++i) frames[i] = q64(in.get(e == 0 ? i : n - 1 - i, lane));
        Quat<double> c;
        a.has[e] = line_anchor(frames, most, sigma, c);
        if (a.has[e]) a.q[e] = Quat<T>{T(c.w), T(c.x), T(c.y), T(c.z)};
    }
    return a;
}

// At most this many shifts go through the level drivers together (their windows side by side in
// one buffer, one wavefront); more shifts run in groups of this many, their rotation mean summed
// in a block of its own.
constexpr std::size_t kGroup = 4;

// One worker's buffers, reused from lane block to lane block (grown as needed).
template <class T>
struct Workspace {
    // A group of shifts' windows side by side (shift s in lanes (s - g0) * block): one buffer per group
    // size, so that the ends' runs (more shifts, few rows) do not make the main pass's buffer be
    // allocated afresh for every lane block (fresh pages: the kernel clears them).
    QuatPlanes<T> bufs[kGroup];
    QuatPlanes<T>* buf = nullptr;  // the current run's, one of bufs
    QuatPlanes<T> sum, row;         // the rotation mean over groups (more than kGroup shifts), one frame's mean
    QuatPlanes<T> ramp;             // the ends' ramps: the first `shifts` shifts' sums (State::ramp_row)
    QuatPlanes<T> pert, ext;        // ext: the extension's rows, left (pad) then right
    unsigned ext_sides = 0;         // ext's sides computed for the current lane block (1 left, 2 right)
    std::unique_ptr<Workspace> fd;  // the end guard's own runs
    std::vector<Anchor<T>> anchors;
    std::vector<std::vector<float>> samples;  // one piece: the block's rule samples (State::samples' layout)
};
template <class T>
void ensure(QuatPlanes<T>& p, std::size_t rows, std::size_t lanes) {
    if (p.frames() < rows || p.lanes() != lanes) p = QuatPlanes<T>(rows, lanes, rows_unset);
}

// Where a lane block's results go: row r holds output frame o0 + r, lane 0 the block's first lane.
template <class T>
struct Sink {
    T* p[4] = {nullptr, nullptr, nullptr, nullptr};
    std::size_t stride = 0;
    kernels::Row<T> row(std::size_t r) const noexcept {
        return kernels::row_at(p, stride, r);
    }
};
template <class T>
Sink<T> sink_of(QuatPlanes<T>& q, std::size_t row0, std::size_t lane0) {
    const kernels::Row<T> r = q.row(row0, lane0);
    return {{r.w, r.x, r.y, r.z}, q.stride()};
}

enum class Pass {
    details,  // shift 0's forward transform only, its rule samples gathered
    apply,    // every shift with the thresholds found
    fused,    // both: shift 0's samples gathered, the lanes' thresholds set, then every shift
};

}  // namespace qlift::denoise_detail
