// kernels/interleave.hpp: every architecture's rows (the scalar reference included) against a
// direct formula written here — the copies bit for bit, the norm flags exactly — on random unit
// quaternions and on adversarial ones (NaN, infinities, zeros, norms a few epsilon either side of
// the 16-epsilon and the slack thresholds), for lengths around the vector widths and unaligned
// starts.

#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "kernels/cpu.hpp"
#include "kernels/interleave.hpp"

namespace qlift {
namespace {

// The flags of one quaternion, directly: | ((w w + x x) + y y) + z z - 1 | against 16 eps and slack.
template <class T>
unsigned flags_of(const T* q, T slack) {
    volatile T s = q[0] * q[0];  // volatile: each step rounded in T, as the kernels' order is
    s = s + q[1] * q[1];
    s = s + q[2] * q[2];
    s = s + q[3] * q[3];
    const T dev = std::fabs(s - T(1));
    return unsigned(!(dev <= 16 * std::numeric_limits<T>::epsilon())) | unsigned(!(dev <= slack)) << 1;
}

// n quaternions, interleaved: random unit ones, then the adversarial kinds at random places.
template <class T>
std::vector<T> inputs(std::size_t n, unsigned seed, bool adversarial) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> g;
    std::vector<T> v(4 * n);
    for (std::size_t i = 0; i < n; ++i) {
        double c[4], s = 0;
        for (double& x : c) x = g(rng), s += x * x;
        for (int k = 0; k < 4; ++k) v[4 * i + k] = T(c[k] / std::sqrt(s));
    }
    if (!adversarial || n == 0) return v;
    const T eps = std::numeric_limits<T>::epsilon();
    std::uniform_int_distribution<std::size_t> at(0, n - 1);
    std::uniform_int_distribution<int> k(-40, 40), comp(0, 3);
    for (std::size_t m = 0; m < 1 + n / 8; ++m) {
        T* q = &v[4 * at(rng)];
        switch (m % 7) {
        case 0: q[comp(rng)] = std::numeric_limits<T>::quiet_NaN(); break;
        case 1: q[comp(rng)] = std::numeric_limits<T>::infinity(); break;
        case 2: q[0] = q[1] = q[2] = q[3] = T(0); break;
        case 3:  // |q|^2 - 1 about k eps: across the 16 eps threshold
            q[0] = T(1) + T(k(rng)) * eps / 2, q[1] = q[2] = q[3] = T(0);
            break;
        case 4: {  // |q|^2 - 1 about the slack, give or take some ulps
            const T w = std::sqrt(T(1) + T(1e-3));
            q[0] = w + T(k(rng)) * eps, q[1] = q[2] = q[3] = T(0);
            break;
        }
        case 5: q[comp(rng)] = -T(0); break;
        default:  // a unit quaternion scaled by 1 +- a few eps
            for (int c = 0; c < 4; ++c) q[c] *= T(1) + T(k(rng) % 5) * eps;
        }
    }
    return v;
}

template <class T>
struct Planes {
    std::vector<T> w, x, y, z;
    explicit Planes(std::size_t n) : w(n + 1), x(n + 1), y(n + 1), z(n + 1) {}
    kernels::Row<T> row(std::size_t o) { return {w.data() + o, x.data() + o, y.data() + o, z.data() + o}; }
};

template <class T>
bool same_bits(const T* a, const T* b, std::size_t n) {
    return n == 0 || std::memcmp(a, b, n * sizeof(T)) == 0;  // memcmp's pointers may not be null, even for 0 bytes
}

template <class T>
void check_all() {
    const T slack = T(1e-3);
    for (Arch arch : all_archs) {
        if (!arch_supported(arch)) continue;
        const kernels::InterleaveKernels<T> k = kernels::interleave_kernels_for<T>(arch);
        SCOPED_TRACE(std::string(arch_name(arch)));
        for (std::size_t n : {0, 1, 3, 7, 8, 15, 16, 17, 31, 33, 63, 64, 65, 100, 1000})
            for (bool adversarial : {false, true})
                for (std::size_t o : {0, 1}) {  // o: unaligned starts of every array
                    SCOPED_TRACE("n " + std::to_string(n) + (adversarial ? " adversarial" : "") + " offset " +
                                 std::to_string(o));
                    const std::vector<T> in = inputs<T>(n + o, unsigned(n * 7 + o), adversarial);
                    const T* src = in.data() + 4 * o;
                    unsigned want = 0;
                    for (std::size_t i = 0; i < n; ++i) want |= flags_of(src + 4 * i, slack);

                    // load: deinterleaved, the flags of what was read
                    Planes<T> p(n + o);
                    EXPECT_EQ(k.load(src, p.row(o), n, slack), want);
                    for (std::size_t i = 0; i < n; ++i) {
                        const T got[4] = {p.w[o + i], p.x[o + i], p.y[o + i], p.z[o + i]};
                        ASSERT_TRUE(same_bits(got, src + 4 * i, 4)) << "load, quaternion " << i;
                    }
                    // flags of the planes
                    EXPECT_EQ(k.flags(p.row(o), n, slack), want);
                    // copy: planes to planes, with the flags
                    Planes<T> c(n + o);
                    EXPECT_EQ(k.copy(p.row(o), c.row(o), n, slack), want);
                    EXPECT_TRUE(same_bits(c.w.data() + o, p.w.data() + o, n) && same_bits(c.x.data() + o, p.x.data() + o, n) &&
                                same_bits(c.y.data() + o, p.y.data() + o, n) && same_bits(c.z.data() + o, p.z.data() + o, n));
                    // store: interleaved again, the element after the end untouched
                    std::vector<T> out(4 * (n + o) + 1, T(7));
                    k.store(p.row(o), out.data() + 4 * o, n);
                    EXPECT_TRUE(same_bits(out.data() + 4 * o, src, 4 * n));
                    EXPECT_EQ(out.back(), T(7));
                    if (o) {
                        EXPECT_EQ(out[0], T(7));
                    }
                }
    }
}

TEST(Interleave, FloatRowsAreTheDirectFormulasOnEveryArchitecture) { check_all<float>(); }
TEST(Interleave, DoubleRowsAreTheDirectFormulasOnEveryArchitecture) { check_all<double>(); }

// Right at the threshold: |q|^2 - 1 = 15 eps passes, 17 eps is flagged (hand-computed: w = 1,
// x = sqrt(m eps), so that 1 + x^2 rounds to 1 + m eps).
TEST(Interleave, SixteenEpsilonThreshold) {
    using T = double;
    const T eps = std::numeric_limits<T>::epsilon();
    for (Arch arch : all_archs) {
        if (!arch_supported(arch)) continue;
        const kernels::InterleaveKernels<T> k = kernels::interleave_kernels_for<T>(arch);
        for (int m : {15, 16, 17}) {
            const T q[4] = {T(1), std::sqrt(T(m) * eps), T(0), T(0)};
            T w, x, y, z;
            const unsigned f = k.load(q, {&w, &x, &y, &z}, 1, T(1e-3));
            EXPECT_EQ(f, flags_of(q, T(1e-3))) << arch_name(arch) << " m " << m;
            if (m != 16) {
                EXPECT_EQ(f, m < 16 ? 0u : 1u) << arch_name(arch) << " m " << m;
            }
        }
    }
}

}  // namespace
}  // namespace qlift
