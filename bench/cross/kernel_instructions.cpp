// The program bench/cross-instructions counts under qemu-user: `iterations` multi-level round
// trips (forward then inverse, 6 levels, window 16) of one architecture's kernels
// (kernels/dispatch.hpp) over a fixed signal of `lanes` x `frames` unit quaternions. Nothing is
// timed here: the script counts the instructions the emulator executes, and the difference
// between two runs with different iteration counts is the kernels' own work.
//
//   kernel_instructions ARCH float|double haar|linear ITERATIONS [LANES FRAMES]
//
// Prints the sum of every component of the result, so that the work cannot be optimized away.

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <optional>
#include <string>
#include <vector>

#include "base/arch.hpp"
#include "base/scheme.hpp"
#include "kernels/cpu.hpp"
#include "kernels/dispatch.hpp"

namespace {

template <class T>
int run(qlift::Arch arch, qlift::Scheme scheme, int iterations, std::size_t lanes, std::size_t frames) {
    namespace k = qlift::kernels;
    const std::size_t stride = (lanes + 15) / 16 * 16;  // a multiple of every vector, 64-byte rows
    T* planes = static_cast<T*>(std::aligned_alloc(64, 4 * frames * stride * sizeof(T)));
    std::uint64_t s = 12345;
    auto next = [&] {  // xorshift64*, uniform in [-1, 1)
        s ^= s >> 12, s ^= s << 25, s ^= s >> 27;
        return double((s * 2685821657736338717ull) >> 11) * 0x1p-52 - 1.0;
    };
    for (std::size_t f = 0; f < frames; ++f)
        for (std::size_t l = 0; l < stride; ++l) {
            double q[4] = {next(), next(), next(), next()};
            const double n = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
            for (std::size_t c = 0; c < 4; ++c) planes[(c * frames + f) * stride + l] = T(q[c] / n);
        }
    const k::PlanesView<T> v{{planes, planes + frames * stride, planes + 2 * frames * stride, planes + 3 * frames * stride},
                             stride, frames};
    const k::ArchKernels<T> kernels = k::kernels_for<T>(arch);
    for (int i = 0; i < iterations; ++i) kernels.levels(k::Direction::round_trip, v, scheme, 6, 0, stride, 16, nullptr);
    double sum = 0;
    for (std::size_t i = 0; i < 4 * frames * stride; ++i) sum += double(planes[i]);
    std::printf("%.17g\n", sum);
    std::free(planes);
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    if (argc != 5 && argc != 7) {
        std::fprintf(stderr, "usage: kernel_instructions ARCH float|double haar|linear ITERATIONS [LANES FRAMES]\n");
        return 2;
    }
    const std::string arch_name = argv[1], type = argv[2], scheme_name = argv[3];
    const std::optional<qlift::Arch> arch = qlift::parse_arch(arch_name);
    if (!arch || !qlift::arch_supported(*arch)) {
        std::fprintf(stderr, "kernel_instructions: no architecture '%s' here\n", arch_name.c_str());
        return 2;
    }
    const qlift::Scheme scheme = scheme_name == "linear" ? qlift::Scheme::linear : qlift::Scheme::haar;
    const int iterations = std::atoi(argv[4]);
    const std::size_t lanes = argc == 7 ? std::strtoul(argv[5], nullptr, 10) : 32;
    const std::size_t frames = argc == 7 ? std::strtoul(argv[6], nullptr, 10) : 64;
    return type == "double" ? run<double>(*arch, scheme, iterations, lanes, frames)
                            : run<float>(*arch, scheme, iterations, lanes, frames);
}
