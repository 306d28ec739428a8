// libFuzzer target: bytes -> the clip codec's StreamReader and decoder (io/codec/clip_codec.hpp).
//
// Each input is decoded as it is (the checksums then refuse nearly every mutation) and, where that
// fails, again with its checksums recomputed where the layout lets them be found, so that
// arbitrary header fields and block payloads reach the range decoder. The only expected rejection is
// qlift::io::codec::CodecError; anything else escaping is a finding, as are sanitizer reports,
// time-outs and allocations past -malloc_limit_mb. Decoded values must be finite and the
// rotations unit within 0.001 (a violation aborts).

#include "io/codec/clip_codec.hpp"
#include "base/unit_norm.hpp"

#include <libdeflate.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

namespace {

namespace codec = qlift::io::codec;

[[noreturn]] void violated(const char* what) {
    std::fprintf(stderr, "fuzz_codec: contract violated: %s\n", what);
    std::abort();
}

std::uint32_t u32(const std::uint8_t* p) {
    std::uint32_t v;
    std::memcpy(&v, p, 4);
    return v;
}

// Recomputes the header's and each block's CRC-32 (stream layout: io/codec/clip_codec.cpp) where
// the header's length and block table fit in the bytes; false where they do not.
bool fix_checksums(std::vector<std::uint8_t>& s) {
    if (s.size() < codec::prefix_bytes + 20) return false;
    const std::size_t n = u32(&s[8]);
    if (n < codec::prefix_bytes + 20 || n > s.size()) return false;
    const std::size_t blocks = u32(&s[codec::prefix_bytes + 16]);
    if (blocks == 0 || blocks * 9 > n - codec::prefix_bytes) return false;
    std::size_t at = n;
    for (std::size_t b = 0; b < blocks; ++b) {
        std::uint8_t* entry = &s[n - (blocks - b) * 9];
        const std::size_t size = u32(entry);
        if (size > s.size() - at) break;
        const std::uint32_t crc = libdeflate_crc32(0, &s[at], size);
        std::memcpy(entry + 4, &crc, 4);
        at += size;
    }
    const std::uint32_t crc = libdeflate_crc32(0, &s[codec::prefix_bytes], n - codec::prefix_bytes);
    std::memcpy(&s[12], &crc, 4);
    return true;
}

bool decode(const std::vector<std::uint8_t>& s) {
    try {
        const codec::StreamReader r(s);
        const auto& info = r.info();
        // Decoding costs a block's frames times its joints whatever the range: the header of a
        // larger block is checked, its payload left (a mutation of a seed stays small).
        if (info.block_frames * info.joints > 512) return true;
        // A bounded range: at most 2^12 joint-frames of output, from the start, and the last frame.
        const std::size_t count = std::max<std::size_t>(1, std::min(info.frames, (std::size_t(1) << 12) / info.joints));
        for (auto [first, n] : {std::pair{std::size_t(0), count}, std::pair{info.frames - 1, std::size_t(1)}}) {
            const auto [begin, end] = r.bytes_for(first, n);
            if (end > s.size() || begin > end) continue;
            std::vector<float> q(n * info.joints * 4);
            std::vector<double> t(n * info.joints * 3);
            r.decode<float>({s.data() + begin, s.size() - begin}, begin, first, n, q.data(), t.data());
            for (std::size_t i = 0; i < q.size(); i += 4) {
                const double n2 = double(q[i]) * q[i] + double(q[i + 1]) * q[i + 1] + double(q[i + 2]) * q[i + 2] +
                                  double(q[i + 3]) * q[i + 3];
                if (!(std::abs(std::sqrt(n2) - 1) <= qlift::unit_tolerance)) violated("a decoded rotation is not unit");
            }
            for (double v : t)
                if (!std::isfinite(v)) violated("a decoded translation is not finite");
        }
    } catch (const codec::CodecError&) {
        return false;
    }
    return true;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    std::vector<std::uint8_t> s(data, data + size);
    if (!decode(s) && fix_checksums(s)) decode(s);
    return 0;
}
