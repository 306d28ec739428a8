#pragma once
// The interleaved test signal of the benchmarks that start from arrays (bench/api_roundtrip.cpp,
// bench/decompose_parts.cpp): [frames, lanes, 4] float unit quaternions in the library's array
// memory (allocate_array_memory: the kept, huge-page-advised blocks a module's arrays use).

#include <cmath>
#include <cstddef>
#include <map>
#include <memory>
#include <utility>

#include "engine/api/qlift.hpp"

namespace qlift::bench {

struct ArrayFreer {
    void operator()(float* p) const noexcept { free_array_memory(p); }
};
using ArrayBuffer = std::unique_ptr<float[], ArrayFreer>;
inline ArrayBuffer array_buffer(std::size_t floats) {
    return ArrayBuffer(static_cast<float*>(allocate_array_memory(floats * sizeof(float))));
}

/// A smooth unit signal per lane (rotations about a wandering axis), deterministic, renormalized
/// in double after the rounding to float.
inline ArrayBuffer wandering_signal(std::size_t frames, std::size_t lanes) {
    ArrayBuffer b = array_buffer(frames * lanes * 4);
    for (std::size_t f = 0; f < frames; ++f)
        for (std::size_t l = 0; l < lanes; ++l) {
            const double t = double(f) / 120, a = 0.3 + 0.001 * double(l);
            const double ax = std::cos(a * t + double(l)), ay = std::sin(1.3 * a * t), az = 0.7;
            const double n = std::sqrt(ax * ax + ay * ay + az * az), h = 0.5 * std::sin(2 * a * t + 0.1 * double(l));
            float* q = &b[(f * lanes + l) * 4];
            q[0] = float(std::cos(h)), q[1] = float(std::sin(h) * ax / n), q[2] = float(std::sin(h) * ay / n),
            q[3] = float(std::sin(h) * az / n);
            const double m = std::sqrt(double(q[0]) * q[0] + double(q[1]) * q[1] + double(q[2]) * q[2] + double(q[3]) * q[3]);
            for (int k = 0; k < 4; ++k) q[k] = float(q[k] / m);
        }
    return b;
}

/// wandering_signal(frames, lanes) made once per process (benchmark setup runs on one thread), as
/// a view of [frames, lanes] quaternions.
inline QuatView<const float> wandering_input(std::size_t frames, std::size_t lanes) {
    static std::map<std::pair<std::size_t, std::size_t>, ArrayBuffer> made;
    auto it = made.find({frames, lanes});
    if (it == made.end()) it = made.emplace(std::pair{frames, lanes}, wandering_signal(frames, lanes)).first;
    return QuatView<const float>::contiguous(it->second.get(), frames, lanes);
}

}  // namespace qlift::bench
