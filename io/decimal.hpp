#pragma once
// Decimal text to double, as std::from_chars reads it (chars_format::general, round to nearest),
// with a fast path for the numbers BVH files are made of: "-12.345678", at most 19 digits.
// Such a number is m / 10^k with k <= 19; when m <= 2^53, both m and 10^k are exact doubles
// (powers of ten are up to 10^22), so their one IEEE division is the correctly rounded value:
// the bits from_chars returns (Clinger's fast path). Everything else goes to from_chars.

#include <charconv>
#include <cstdint>
#include <system_error>

namespace qlift::io {

namespace detail {
inline constexpr double kExactPowersOf10[20] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,  1e8,  1e9,
                                                1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16, 1e17, 1e18, 1e19};

/// [-]digits[.digits] at `first`, converted exactly, and where it ends; nullptr when the text
/// does not start with that form or the number is beyond the fast path.
inline const char* read_plain_decimal(const char* first, const char* last, double& value) noexcept {
    const char* p = first;
    const bool negative = p != last && *p == '-';
    if (negative) ++p;
    // At most 19 digits in all (they cannot overflow 64 bits); a longer number is left to
    // from_chars as soon as its 20th digit is seen.
    std::uint64_t m = 0;
    int digits = 0, fraction = 0;
    const char* const integer = p;
    for (; p != last && static_cast<unsigned char>(*p - '0') < 10; ++p) {
        if (++digits > 19) return nullptr;
        m = m * 10 + unsigned(*p - '0');
    }
    if (p == integer) return nullptr;
    if (p != last && *p == '.') {
        const char* const after_point = ++p;
        for (; p != last && static_cast<unsigned char>(*p - '0') < 10; ++p) {
            if (digits + ++fraction > 19) return nullptr;
            m = m * 10 + unsigned(*p - '0');
        }
        if (p == after_point) return nullptr;  // "1.": left to from_chars
    }
    if (m > (std::uint64_t(1) << 53)) return nullptr;  // not an exact double
    const double v = double(m) / kExactPowersOf10[fraction];
    value = negative ? -v : v;
    return p;
}
}  // namespace detail

/// std::from_chars(first, last, value) for double, bit for bit, and faster on plain decimals.
/// The fast path is taken only when the number ends at `last` or before a character that cannot
/// continue it (not an exponent, not a digit): otherwise from_chars decides.
inline std::from_chars_result read_double(const char* first, const char* last, double& value) noexcept {
    double v;
    if (const char* end = detail::read_plain_decimal(first, last, v)) {
        if (end == last || (*end != 'e' && *end != 'E')) {
            value = v;
            return {end, std::errc{}};
        }
    }
    return std::from_chars(first, last, value);
}

}  // namespace qlift::io
