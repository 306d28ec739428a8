#pragma once
// An adaptive binary range coder (the carry-less-cache design of LZMA's coder: 32-bit range,
// 64-bit low, probabilities of 12 bits adapted by a shift) and the binarization of signed
// integers the clip codec codes with it. Header-only; used by io/codec/clip_codec.cpp alone.
//
// The decoder never reads outside its bytes: past the end it reads zeros and remembers it, and
// the caller refuses the block (overrun()). Every loop is bounded by the model's sizes, so
// arbitrary bytes decode to bounded integers in bounded time.

#include <bit>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace qlift::io::codec {

inline constexpr int prob_bits = 12;
inline constexpr std::uint32_t prob_one = 1u << prob_bits;
inline constexpr int adapt_shift = 4;
inline constexpr std::uint32_t range_top = 1u << 24;

/// The probability that the next bit is 0, in 1/prob_one, adapted after each bit. Stored as
/// p xor prob_one / 2, so that all-zero bytes are a fresh model (p = 1/2): models reset by memset.
struct Bit {
    std::uint16_t stored = 0;
    std::uint32_t p() const noexcept { return stored ^ (prob_one / 2); }
    void set(std::uint32_t p) noexcept { stored = std::uint16_t(p ^ (prob_one / 2)); }
};

class RangeEncoder {
public:
    explicit RangeEncoder(std::vector<std::uint8_t>& out) : out_(out) {}
    void bit(Bit& b, unsigned value) {
        const std::uint32_t p = b.p();
        const std::uint32_t bound = (range_ >> prob_bits) * p;
        if (value == 0) {
            range_ = bound;
            b.set(p + ((prob_one - p) >> adapt_shift));
        } else {
            low_ += bound;
            range_ -= bound;
            b.set(p - (p >> adapt_shift));
        }
        normalize();
    }
    /// The low `count` bits of value (count <= 32), most significant first, at probability 1/2.
    void direct(std::uint64_t value, int count) {
        while (count-- > 0) {
            range_ >>= 1;
            if ((value >> count) & 1) low_ += range_;
            normalize();
        }
    }
    /// Flushes the coder: every bit coded so far is in out.
    void finish() {
        for (int i = 0; i < 5; ++i) shift_low();
    }

private:
    void normalize() {
        while (range_ < range_top) {
            range_ <<= 8;
            shift_low();
        }
    }
    void shift_low() {
        if (std::uint32_t(low_) < 0xFF000000u || (low_ >> 32) != 0) {
            const auto carry = std::uint8_t(low_ >> 32);
            std::uint8_t byte = cache_;
            do {
                out_.push_back(std::uint8_t(byte + carry));
                byte = 0xFF;
            } while (--pending_ != 0);
            cache_ = std::uint8_t(low_ >> 24);
        }
        ++pending_;
        low_ = (low_ & 0x00FFFFFFu) << 8;
    }

    std::vector<std::uint8_t>& out_;
    std::uint64_t low_ = 0;
    std::uint32_t range_ = 0xFFFFFFFFu;
    std::uint8_t cache_ = 0;
    std::uint64_t pending_ = 1;
};

class RangeDecoder {
public:
    RangeDecoder(const std::uint8_t* data, std::size_t size) : p_(data), end_(data + size) {
        for (int i = 0; i < 5; ++i) code_ = (code_ << 8) | next();
    }
    unsigned bit(Bit& b) {
        const std::uint32_t p = b.p();
        const std::uint32_t bound = (range_ >> prob_bits) * p;
        unsigned value;
        if (code_ < bound) {
            range_ = bound;
            b.set(p + ((prob_one - p) >> adapt_shift));
            value = 0;
        } else {
            code_ -= bound;
            range_ -= bound;
            b.set(p - (p >> adapt_shift));
            value = 1;
        }
        normalize();
        return value;
    }
    std::uint64_t direct(int count) {
        std::uint64_t value = 0;
        while (count-- > 0) {
            range_ >>= 1;
            unsigned b = 0;
            if (code_ >= range_) {
                code_ -= range_;
                b = 1;
            }
            value = (value << 1) | b;
            normalize();
        }
        return value;
    }
    /// Whether decoding needed bytes beyond the end (the block is corrupt or truncated).
    bool overrun() const noexcept { return overrun_; }

private:
    void normalize() {
        while (range_ < range_top) {
            range_ <<= 8;
            code_ = (code_ << 8) | next();
        }
    }
    std::uint32_t next() {
        if (p_ < end_) return *p_++;
        overrun_ = true;
        return 0;
    }

    const std::uint8_t* p_;
    const std::uint8_t* end_;
    std::uint32_t range_ = 0xFFFFFFFFu;
    std::uint32_t code_ = 0;
    bool overrun_ = false;
};

/// Adaptive models of a signed integer of magnitude below 2^max_bits: a zero flag, a sign, the
/// bit length of the magnitude in unary (its first modelled_bits positions each with a model, the
/// rest sharing one), the highest bit below the leading one modelled for lengths up to
/// modelled_bits, every other bit at probability 1/2.
template <int max_bits, int modelled_bits = 24>
struct IntModel {
    Bit zero, sign;
    Bit length[modelled_bits + 1];
    Bit high[modelled_bits + 1];

    static constexpr int at(int i) noexcept { return i < modelled_bits ? i : modelled_bits; }

    void encode(RangeEncoder& rc, std::int64_t n) {
        rc.bit(zero, n != 0);
        if (n == 0) return;
        rc.bit(sign, n < 0);
        const std::uint64_t m = std::uint64_t(n < 0 ? -n : n);
        const int bits = int(std::bit_width(m));  // 1 .. max_bits
        for (int i = 1; i < bits; ++i) rc.bit(length[at(i - 1)], 1);
        if (bits < max_bits) rc.bit(length[at(bits - 1)], 0);
        if (bits >= 2) {
            if (bits <= modelled_bits) {
                rc.bit(high[bits - 1], (m >> (bits - 2)) & 1);
                rc.direct(m, bits - 2);
            } else {
                rc.direct(m, bits - 1);
            }
        }
    }
    std::int64_t decode(RangeDecoder& rc) {
        if (!rc.bit(zero)) return 0;
        const bool negative = rc.bit(sign);
        int bits = 1;
        while (bits < max_bits && rc.bit(length[at(bits - 1)])) ++bits;
        std::uint64_t m = 1;
        if (bits >= 2) {
            if (bits <= modelled_bits) {
                m = (m << 1) | rc.bit(high[bits - 1]);
                m = (m << (bits - 2)) | rc.direct(bits - 2);
            } else {
                m = (m << (bits - 1)) | rc.direct(bits - 1);
            }
        }
        return negative ? -std::int64_t(m) : std::int64_t(m);
    }
};

}  // namespace qlift::io::codec
