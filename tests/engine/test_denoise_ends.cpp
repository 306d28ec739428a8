// The ends of a threshold denoise (engine/denoise/denoise.cpp, guard_ends): on motions whose ends a
// one-sided estimate gets wrong (a fast turn starting at the very end) the first and last frames
// are no worse than the noisy input, and on a motion whose ends are easy (a slow straight turn)
// they stay well below the input's error. Errors against the clean signal, the angle
// 2 atan2(|vec(a^-1 b)|, |w|), averaged over many lanes of independent noise.

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "engine/denoise/denoise.hpp"
#include "engine/transform/transform.hpp"
#include "tests/fixtures/quat_testing.hpp"

namespace qlift {
namespace {

constexpr double deg = 3.14159265358979323846 / 180;

using testing::at;
using testing::put;

struct EndErrors {
    double denoised, noisy;  // mean over lanes of frames 0 and n-1
    double denoised2, noisy2;  // mean squared
};

// angle(f) of the rotation about a per-lane axis at frame f; noise sigma per axis (radians).
template <class F>
EndErrors end_errors(std::size_t frames, std::size_t lanes, double sigma, const F& angle, std::uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> g(0.0, sigma);
    QuatPlanes<float> clean(frames, lanes), noisy(frames, lanes);
    for (std::size_t l = 0; l < lanes; ++l) {
        const Quat<double> base = testing::random_rotation<double>(rng);
        for (std::size_t f = 0; f < frames; ++f) {
            const Quat<double> c = base * testing::axis_angle<double>(1, double(l % 5) - 2, 0.5, angle(f));
            const double nx = g(rng), ny = g(rng), nz = g(rng), t = std::sqrt(nx * nx + ny * ny + nz * nz);
            put(clean, f, l, c);
            put(noisy, f, l, c * testing::axis_angle<double>(nx, ny, nz, t));
        }
    }
    renormalize(clean), renormalize(noisy);
    QuatPlanes<float> out = noisy.clone();
    threshold_denoise(out, default_denoise_scheme(), default_denoise_levels(frames), default_threshold_options());
    EndErrors e{0, 0, 0, 0};
    for (std::size_t l = 0; l < lanes; ++l)
        for (std::size_t f : {std::size_t(0), frames - 1}) {
            const double a = testing::rotation_distance(at(out, f, l), at(clean, f, l));
            const double b = testing::rotation_distance(at(noisy, f, l), at(clean, f, l));
            e.denoised += a, e.noisy += b, e.denoised2 += a * a, e.noisy2 += b * b;
        }
    e.denoised /= double(2 * lanes), e.noisy /= double(2 * lanes);
    e.denoised2 /= double(2 * lanes), e.noisy2 /= double(2 * lanes);
    return e;
}

TEST(DenoiseEnds, FastTurnsAtTheEndsAreNoWorseThanTheInput) {
    // Still in the middle; from 6 frames before each end a turn accelerating to 60 degrees at the
    // end, which the extension (a mirror or a line) cannot follow.
    const std::size_t frames = 256;
    for (double sigma : {0.5 * deg, 2 * deg}) {
        const auto angle = [&](std::size_t f) {
            const double a = std::max(0.0, 6.0 - double(f)), b = std::max(0.0, double(f) - double(frames - 7));
            return 60 * deg / 36 * (a * a - b * b);
        };
        const EndErrors e = end_errors(frames, 256, sigma, angle, 11);
        // The one-sided estimate is hopeless here (60 degrees in 6 frames): the guard returns to
        // within a hair of the input (its expected gain, sigma^4 / |x - z|^2, is tiny), so the
        // comparison is the Monte Carlo noise of 512 end frames: allowed 1% (measured +0.06%).
        EXPECT_LE(e.denoised, 1.01 * e.noisy) << "sigma " << sigma / deg << " deg: " << e.denoised / deg << " vs "
                                        << e.noisy / deg << " deg; rms " << std::sqrt(e.denoised2) / deg << " vs "
                                        << std::sqrt(e.noisy2) / deg;
    }
}

TEST(DenoiseEnds, NoWorseThanTheInputForAnyEndSpeed) {
    // The guard's mechanism (engine/denoise/stream.cpp, guard_end): James-Stein toward the end's
    // leave-one-out estimate, its own weight measured, is no worse than the input in expected
    // squared error whatever the motion at the end. Here an end turn that accelerates over the last
    // 4, 8 or 16 frames to 5 ... 90 degrees, the ends of 30 Hz running and turning clips (where
    // the guard without the measured weight was worse than the input), at 0.5 and 2 degrees of noise.
    const std::size_t frames = 192;
    for (double sigma : {0.5 * deg, 2 * deg})
        for (double width : {4.0, 8.0, 16.0})
            for (double total : {5 * deg, 20 * deg, 90 * deg}) {
                const auto angle = [&](std::size_t f) {
                    const double a = std::max(0.0, width - double(f)), b = std::max(0.0, double(f) - double(frames - 1 - width));
                    return total / (width * width) * (a * a + b * b);
                };
                const EndErrors e = end_errors(frames, 128, sigma, angle, 21);
                EXPECT_LE(e.denoised2, 1.05 * e.noisy2)
                    << "sigma " << sigma / deg << " deg, " << total / deg << " deg over " << width << " frames: rms "
                    << std::sqrt(e.denoised2) / deg << " vs " << std::sqrt(e.noisy2) / deg << " deg";
            }
}

TEST(DenoiseEnds, StraightEndsStayDenoised) {
    // A slow straight turn (0.2 degrees a frame): the ends keep most of the denoising.
    const std::size_t frames = 256;
    const EndErrors e = end_errors(frames, 256, 1 * deg, [](std::size_t f) { return 0.2 * deg * double(f); }, 12);
    EXPECT_LT(e.denoised, 0.8 * e.noisy) << e.denoised / deg << " vs " << e.noisy / deg << " deg";
}

}  // namespace
}  // namespace qlift
