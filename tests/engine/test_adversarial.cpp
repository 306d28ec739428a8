// Perfect reconstruction on the inputs where a lifting step has to decide something: evens
// exactly and nearly 180° apart (the linear predict's hemisphere choice), q/-q flips every
// frame, spins of 90° and 180° per frame, constant signals — every scheme, every architecture
// this CPU runs, float and double, and forward on one architecture with the inverse on another.
// And the contract for edited coefficients: any unit coefficients reconstruct to finite unit
// rotations.

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "engine/transform/planes.hpp"
#include "engine/transform/transform.hpp"
#include "tests/fixtures/quat_testing.hpp"

namespace qlift {
namespace {

using testing::axis_angle;
using testing::random_rotation;
using testing::rotation_distance;

// Hamilton product in double, written here, not taken from the code under test.
Quat<double> mul(const Quat<double>& a, const Quat<double>& b) {
    return {a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z, a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
            a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x, a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w};
}

Quat<double> random_axis_turn(std::mt19937_64& rng, double angle) {
    std::normal_distribution<double> n;
    return axis_angle<double>(n(rng), n(rng), n(rng), angle);
}

/// signal[frame][lane] in double, stored as T planes (rounded to T, then renormalized in T:
/// the engine's contract is unit quaternions in T).
template <class T>
QuatPlanes<T> planes(const std::vector<std::vector<Quat<double>>>& signal) {
    const std::size_t frames = signal.size(), lanes = signal[0].size();
    std::vector<T> v(frames * lanes * 4);
    for (std::size_t f = 0; f < frames; ++f)
        for (std::size_t l = 0; l < lanes; ++l) {
            const Quat<double>& q = signal[f][l];
            T* d = &v[(f * lanes + l) * 4];
            d[0] = T(q.w), d[1] = T(q.x), d[2] = T(q.y), d[3] = T(q.z);
        }
    QuatPlanes<T> p = QuatPlanes<T>::from_interleaved(v.data(), frames, lanes);
    renormalize(p);
    return p;
}

using testing::at;  // tests/fixtures/quat_testing.hpp

struct Errors {
    double worst = 0;        // largest rotation distance
    std::size_t wrong = 0;   // samples off by more than the tolerance
};
template <class T>
Errors compare(const QuatPlanes<T>& a, const QuatPlanes<T>& b, double tol) {
    Errors e;
    for (std::size_t r = 0; r < a.frames(); ++r)
        for (std::size_t l = 0; l < a.lanes(); ++l) {
            const double d = rotation_distance(at(a, r, l), at(b, r, l));
            e.worst = std::max(e.worst, d);
            e.wrong += d > tol;
        }
    return e;
}

template <class T>
double tolerance() {
    return sizeof(T) == 8 ? 1e-12 : 2e-5;
}

// Every scheme, every level count, forward on each supported architecture and the inverse on
// each supported architecture.
template <class T>
void expect_exact(const std::vector<std::vector<Quat<double>>>& signal, const std::string& what) {
    const QuatPlanes<T> original = planes<T>(signal);
    for (Scheme scheme : {Scheme::haar, Scheme::linear})
        for (int levels = 1; levels <= std::min(6, max_levels(original.frames())); ++levels)
            for (Arch fwd : all_archs) {
                if (!arch_supported(fwd)) continue;
                QuatPlanes<T> coefficients = original.clone();
                forward(coefficients, scheme, levels, Exec{fwd, 1});
                for (Arch inv : all_archs) {
                    if (!arch_supported(inv)) continue;
                    QuatPlanes<T> q = coefficients.clone();
                    inverse(q, scheme, levels, Exec{inv, 1});
                    const Errors e = compare(q, original, tolerance<T>());
                    EXPECT_EQ(e.wrong, 0u) << what << ": " << scheme_name(scheme) << ", " << levels << " levels, "
                                           << (sizeof(T) == 4 ? "float" : "double") << ", forward " << arch_name(fwd)
                                           << ", inverse " << arch_name(inv) << ": worst " << e.worst << " rad";
                }
            }
}

#define EXPECT_EXACT_BOTH_TYPES(signal, what) \
    do {                                      \
        expect_exact<float>(signal, what);    \
        expect_exact<double>(signal, what);   \
    } while (0)

// The case that needs the recorded choice: frames e0, o, e0·(0, a), a pure 180° turn between the two evens.
TEST(Adversarial, EvensExactly180DegreesApart) {
    std::mt19937_64 rng(1);
    std::vector<std::vector<Quat<double>>> s(3, std::vector<Quat<double>>(4096));
    for (std::size_t l = 0; l < 4096; ++l) {
        const Quat<double> e0 = random_rotation<double>(rng);
        s[0][l] = e0;
        s[1][l] = random_rotation<double>(rng);
        s[2][l] = mul(e0, random_axis_turn(rng, M_PI));
    }
    EXPECT_EXACT_BOTH_TYPES(s, "e0, o, e0·(0,a)");
}

// Evens 180° - eps apart, for eps on both sides of the float and double coded bands (the
// predict's g = cos((180° - eps) / 2) = sin(eps / 2)), with odd lengths and several levels.
TEST(Adversarial, EvensNearly180DegreesApart) {
    std::mt19937_64 rng(2);
    for (double eps : {1e-12, 1e-9, 2e-9, 4e-9, 1e-7, 1e-5, 4.8e-4, 9.7e-4, 2e-3, 1e-2, 5.2e-3}) {
        std::vector<std::vector<Quat<double>>> s(9, std::vector<Quat<double>>(256));
        for (std::size_t l = 0; l < 256; ++l) {
            Quat<double> e = random_rotation<double>(rng);
            for (std::size_t f = 0; f < 9; f += 2) {
                s[f][l] = e;
                if (f + 1 < 9) s[f + 1][l] = random_rotation<double>(rng);
                e = mul(e, random_axis_turn(rng, M_PI - (l % 2 ? eps : -eps)));
            }
        }
        EXPECT_EXACT_BOTH_TYPES(s, "evens 180° -+ " + std::to_string(eps) + " rad apart");
    }
}

// Spins of 90° (evens 180° apart at level 1) and 180° per frame, about a random fixed axis, and
// about an axis that changes, optionally with q/-q flips every frame; lengths around 2^L.
TEST(Adversarial, SpinsAndSignFlips) {
    std::mt19937_64 rng(3);
    for (double step : {M_PI / 2, M_PI, M_PI / 4, 2 * M_PI / 3})
        for (bool flip : {false, true})
            for (std::size_t frames : {2, 3, 16, 17, 63, 65}) {
                std::vector<std::vector<Quat<double>>> s(frames, std::vector<Quat<double>>(32));
                for (std::size_t l = 0; l < 32; ++l) {
                    std::normal_distribution<double> n;
                    const double ax = n(rng), ay = n(rng), az = n(rng);
                    const Quat<double> start = l % 4 == 0 ? Quat<double>{1, 0, 0, 0} : random_rotation<double>(rng);
                    for (std::size_t f = 0; f < frames; ++f) {
                        const Quat<double> turn = l % 2 ? axis_angle<double>(ax, ay, az, step * double(f))
                                                        : axis_angle<double>(ax + 0.1 * double(f), ay, az, step * double(f));
                        Quat<double> q = mul(start, turn);
                        if (flip && f % 2) q = {-q.w, -q.x, -q.y, -q.z};
                        s[f][l] = q;
                    }
                }
                EXPECT_EXACT_BOTH_TYPES(s, "spin " + std::to_string(step) + " rad/frame" + (flip ? ", q/-q flips" : "") +
                                               ", " + std::to_string(frames) + " frames");
            }
}

TEST(Adversarial, ConstantSignals) {
    std::mt19937_64 rng(4);
    std::vector<std::vector<Quat<double>>> s(33, std::vector<Quat<double>>(16));
    for (std::size_t l = 0; l < 16; ++l) {
        const Quat<double> q = l == 0 ? Quat<double>{1, 0, 0, 0} : l == 1 ? Quat<double>{0, 1, 0, 0} : random_rotation<double>(rng);
        for (std::size_t f = 0; f < 33; ++f) s[f][l] = (l == 2 && f % 2) ? Quat<double>{-q.w, -q.x, -q.y, -q.z} : q;
    }
    EXPECT_EXACT_BOTH_TYPES(s, "constant");
}

// Outside the coded band the inverse restores each quaternion's sign too: a smooth signal
// whose neighbouring evens are never near 180° apart, with q/-q flips, comes back as vectors.
TEST(Adversarial, SignsAreRestoredOutsideTheCodedBand) {
    std::vector<std::vector<Quat<double>>> s(200, std::vector<Quat<double>>(8));
    for (std::size_t f = 0; f < 200; ++f)
        for (std::size_t l = 0; l < 8; ++l) {
            Quat<double> q = axis_angle<double>(1, 0.3 * double(l), 0.5, 0.02 * double(f) + 0.3 * double(l));
            if (f % 3 == 1) q = {-q.w, -q.x, -q.y, -q.z};
            s[f][l] = q;
        }
    const QuatPlanes<double> original = planes<double>(s);
    for (Scheme scheme : {Scheme::haar, Scheme::linear}) {
        QuatPlanes<double> q = original.clone();
        forward(q, scheme, 6);
        inverse(q, scheme, 6);
        double worst = 0;
        for (std::size_t r = 0; r < q.frames(); ++r)
            for (std::size_t l = 0; l < q.lanes(); ++l)
                worst = std::max(worst, testing::component_distance(at(q, r, l), at(original, r, l)));
        EXPECT_LE(worst, 1e-13) << scheme_name(scheme);
    }
}

// Edited coefficients: whatever unit quaternions the coefficients hold — random ones, the
// identity and its negative, pure quaternions (w = +0 and -0), antipodal neighbours — the inverse
// gives finite unit rotations, on every architecture.
template <class T>
void expect_finite_unit_reconstruction(Scheme scheme) {
    std::mt19937_64 rng(5);
    const std::size_t frames = 97, lanes = 40;
    std::vector<std::vector<Quat<double>>> s(frames, std::vector<Quat<double>>(lanes));
    for (std::size_t f = 0; f < frames; ++f)
        for (std::size_t l = 0; l < lanes; ++l) {
            switch (l % 5) {
            case 0: s[f][l] = random_rotation<double>(rng); break;
            case 1: s[f][l] = f % 2 ? Quat<double>{-1, 0, 0, 0} : Quat<double>{1, 0, 0, 0}; break;
            case 2: s[f][l] = random_axis_turn(rng, M_PI); break;  // w = 0 (either sign after rounding)
            case 3: s[f][l] = f % 2 ? Quat<double>{-0.0, 0, 1, 0} : Quat<double>{0.0, 1, 0, 0}; break;
            default: s[f][l] = f % 4 < 2 ? Quat<double>{0.5, 0.5, 0.5, 0.5} : Quat<double>{-0.5, 0.5, -0.5, -0.5};
            }
        }
    const QuatPlanes<T> coefficients = planes<T>(s);
    for (int levels : {1, 3, 6})
        for (Arch arch : all_archs) {
            if (!arch_supported(arch)) continue;
            QuatPlanes<T> q = coefficients.clone();
            inverse(q, scheme, levels, Exec{arch, 1});
            double worst_norm = 0;
            for (std::size_t r = 0; r < frames; ++r)
                for (std::size_t l = 0; l < lanes; ++l) {
                    const Quat<double> p = at(q, r, l);
                    const double n = std::sqrt(p.w * p.w + p.x * p.x + p.y * p.y + p.z * p.z);
                    ASSERT_TRUE(std::isfinite(n)) << "frame " << r << ", lane " << l;
                    worst_norm = std::max(worst_norm, std::abs(n - 1));
                }
            EXPECT_LE(worst_norm, sizeof(T) == 8 ? 1e-13 : 2e-6)
                << scheme_name(scheme) << ", " << levels << " levels, " << arch_name(arch);
        }
}

TEST(Adversarial, AnyUnitCoefficientsReconstructToFiniteUnitRotations) {
    for (Scheme scheme : {Scheme::haar, Scheme::linear}) {
        expect_finite_unit_reconstruction<float>(scheme);
        expect_finite_unit_reconstruction<double>(scheme);
    }
}

}  // namespace
}  // namespace qlift
