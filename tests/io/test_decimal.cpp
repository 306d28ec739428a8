// io/decimal.hpp: read_double must be std::from_chars bit for bit (value, end, error) on any
// text, its fast path included: the reference is the standard library's own conversion.

#include "io/decimal.hpp"

#include <gtest/gtest.h>

#include <bit>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

namespace {

using qlift::io::read_double;

struct Outcome {
    std::ptrdiff_t end;
    std::errc ec;
    std::uint64_t bits;
};

Outcome outcome(const std::string& s, bool mine) {
    double v = -12345.678;  // left as it is on failure, by both
    const auto r = mine ? read_double(s.data(), s.data() + s.size(), v) : std::from_chars(s.data(), s.data() + s.size(), v);
    return {r.ptr - s.data(), r.ec, std::bit_cast<std::uint64_t>(v)};
}

void expect_same(const std::string& s) {
    const Outcome want = outcome(s, false), got = outcome(s, true);
    EXPECT_EQ(got.end, want.end) << '"' << s << '"';
    EXPECT_EQ(got.ec, want.ec) << '"' << s << '"';
    EXPECT_EQ(got.bits, want.bits) << '"' << s << '"';
}

TEST(Decimal, HandPickedEdgesMatchFromChars) {
    for (const char* s :
         {"0", "-0", "0.0", "-0.000", "1", "-1", "12.5", "1.", "-1.", ".5", "-.5", "-", "", ".", "+1", "1e5",
          "1.5e-3", "2.5E2", "1.5e", "1.5e+", "3x", "3.25 4", "3.25\t", "1.2.3", "inf", "-nan", "0x10",
          "9007199254740992", "9007199254740993", "9007199254740992.5", "0.1", "0.3", "123456789012345678",
          "1234567890123456789", "12345678901234567890", "0.0000000000000000000001", "0.00000000000000000000001",
          "1.0000000000000000000000", "4503599627370497.5", "179.99999999999999", "-179.999999", "00001.25000",
          "1e400", "1e-400", "-0e0"})
        expect_same(s);
}

// Random texts of the shapes a BVH file holds and some it should not, each followed by what
// may come after a number in a frame line (or by something that continues it). Their lengths
// vary, so numbers are read both 8 bytes at a time and, near the end of the text, digit by digit.
TEST(Decimal, RandomTextsMatchFromChars) {
    std::mt19937_64 rng(20261217);
    // Bytes next to the digits ('/' and ':'..'?'), and high bytes, test the 8-byte digit scan.
    const std::vector<std::string> tails{"", " ", "\t", "\r", "x", "e", "e7", "E-2", ".", ".5", "+", "-1", "/", ":",
                                         ";", "?", "\x7f", "\xff", "\xfa" "7", "0123456789"};
    auto digits = [&](int n) {
        std::string d;
        for (int i = 0; i < n; ++i) d += char('0' + rng() % 10);
        return d;
    };
    for (int i = 0; i < 400000; ++i) {
        std::string s = rng() % 2 ? "-" : "";
        s += digits(int(rng() % 21));
        if (rng() % 4 != 0) {
            s += '.';
            s += digits(int(rng() % 26));
        }
        s += tails[rng() % tails.size()];
        expect_same(s);
        if (HasFailure()) return;
    }
}

// Doubles printed as exporters print them: fixed with 2..9 decimals, and round-trip %.17g.
TEST(Decimal, PrintedDoublesMatchFromChars) {
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> angle(-720.0, 720.0);
    char buffer[64];
    for (int i = 0; i < 200000; ++i) {
        const double a = i % 3 == 0 ? angle(rng) : i % 3 == 1 ? angle(rng) * 1e-6 : std::bit_cast<double>(rng());
        std::snprintf(buffer, sizeof buffer, "%.*f", int(2 + rng() % 8), a);
        expect_same(buffer);
        std::snprintf(buffer, sizeof buffer, "%.17g", a);
        expect_same(buffer);
        if (HasFailure()) return;
    }
}

}  // namespace
