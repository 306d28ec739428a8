#include "io/fletcher32.hpp"

namespace qlift::io {

std::uint32_t fletcher32(const unsigned char* data, std::size_t size) noexcept {
    std::size_t words = size / 2;
    std::uint32_t sum1 = 0, sum2 = 0;
    // 360 words keep both sums below 2^32 before they are folded (HDF5 folds at the same points;
    // the folded result is the same wherever the folds fall, as long as nothing overflows).
    while (words > 0) {
        std::size_t n = words > 360 ? 360 : words;
        words -= n;
        do {
            sum1 += (std::uint32_t(data[0]) << 8) | std::uint32_t(data[1]);
            sum2 += sum1;
            data += 2;
        } while (--n);
        sum1 = (sum1 & 0xffff) + (sum1 >> 16);
        sum2 = (sum2 & 0xffff) + (sum2 >> 16);
    }
    if (size % 2) {
        sum1 += std::uint32_t(data[0]) << 8;
        sum2 += sum1;
        sum1 = (sum1 & 0xffff) + (sum1 >> 16);
        sum2 = (sum2 & 0xffff) + (sum2 >> 16);
    }
    sum1 = (sum1 & 0xffff) + (sum1 >> 16);
    sum2 = (sum2 & 0xffff) + (sum2 >> 16);
    return (sum2 << 16) | sum1;
}

void append_fletcher32(unsigned char* data, std::size_t size) noexcept {
    const std::uint32_t c = fletcher32(data, size);
    for (int i = 0; i < 4; ++i) data[size + std::size_t(i)] = static_cast<unsigned char>(c >> (8 * i));
}

bool chunk_checksum_ok(const unsigned char* data, std::size_t size) noexcept {
    if (size < kFletcher32Bytes) return false;
    const std::size_t n = size - kFletcher32Bytes;
    std::uint32_t stored = 0;
    for (int i = 0; i < 4; ++i) stored |= std::uint32_t(data[n + std::size_t(i)]) << (8 * i);
    const std::uint32_t c = fletcher32(data, n);
    // The form with the middle bytes swapped, which HDF5 accepts too.
    const std::uint32_t reversed = (c & 0xff0000ffu) | ((c >> 8) & 0x0000ff00u) | ((c << 8) & 0x00ff0000u);
    return stored == c || stored == reversed;
}

}  // namespace qlift::io
