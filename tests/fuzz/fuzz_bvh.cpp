// libFuzzer target: BVH text -> parse_bvh -> bvh_rotations / bvh_translations.
//
// The only expected rejection is qlift::io::BvhError. Anything else escaping (std::invalid_argument,
// std::bad_alloc, std::length_error, ...) is a finding: libFuzzer reports an uncaught exception as
// a crash ("deadly signal" after std::terminate). So are ASan/UBSan reports, leaks, time-outs and
// allocations past -malloc_limit_mb. On success the results are checked against the documented
// contract (io/bvh.hpp) and a violation aborts, so it is a finding too.

#include "io/bvh.hpp"
#include "base/quote.hpp"

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>

namespace {

[[noreturn]] void violated(const char* what) {
    std::fprintf(stderr, "fuzz_bvh: contract violated: %s\n", what);
    std::abort();
}

std::size_t count_lines(std::string_view text) {
    std::size_t n = 1;
    for (char c : text) n += c == '\n';
    return n;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    // libFuzzer's buffer is exactly `size` bytes on the heap, so ASan flags any read past the end.
    const std::string_view text(reinterpret_cast<const char*>(data), size);
    const std::string source = "fuzz.bvh";
    qlift::io::BvhMotion m;
    try {
        m = qlift::io::parse_bvh(text, source);
    } catch (const qlift::io::BvhError& e) {
        if (e.file() != source) violated("BvhError names another file");
        if (e.line() < 1 || e.line() > count_lines(text)) violated("BvhError line outside the text");
        // Hostile input never reaches the terminal raw: one short line of printable text.
        const std::string_view what = e.what();
        if (what.size() > 1024) violated("BvhError message longer than 1024 bytes (a token not cut)");
        for (const char ch : what)
            if (const auto c = static_cast<unsigned char>(ch); c < 0x20 || c == 0x7F)
                violated("BvhError message with a control character (a token not escaped)");
        if (!qlift::is_valid_utf8(what)) violated("BvhError message not UTF-8");
        return 0;
    }

    // A parsed motion: check what io/bvh.hpp promises.
    const std::size_t joints = m.joints.size();
    if (joints == 0) violated("parsed a motion without joints");
    for (std::size_t j = 0; j < joints; ++j) {
        const auto& b = m.joints[j];
        if (b.parent < -1 || b.parent >= static_cast<int>(j)) violated("parent is not an earlier joint");
        if (b.name.empty()) violated("empty joint name");
        if (!qlift::is_valid_utf8(b.name)) violated("joint name not UTF-8");
        for (const char ch : b.name)
            if (const auto c = static_cast<unsigned char>(ch); c < 0x20 || c == 0x7F) violated("control character in a joint name");
        for (std::size_t k = 0; k < j; ++k)
            if (m.joints[k].name == b.name) violated("two joints of one name");
        if (b.channels.size() > 6) violated("more than 6 channels");
        for (double v : b.offset)
            if (!std::isfinite(v)) violated("non-finite offset");
    }
    if (!(m.frame_time > 0) || !std::isfinite(m.frame_time)) violated("frame_time not finite and > 0");
    const std::size_t channels = m.channel_count();
    if (m.values.size() != m.frames * channels) violated("values.size() != frames * channels");
    for (double v : m.values)
        if (!std::isfinite(v)) violated("non-finite motion value");

    const std::vector<double> q = qlift::io::bvh_rotations(m);
    if (q.size() != m.frames * joints * 4) violated("bvh_rotations size");
    for (std::size_t i = 0; i < q.size(); i += 4) {
        const double n2 = q[i] * q[i] + q[i + 1] * q[i + 1] + q[i + 2] * q[i + 2] + q[i + 3] * q[i + 3];
        if (!(std::abs(n2 - 1.0) < 1e-9)) violated("bvh_rotations: quaternion not unit or not finite");
        if (i >= joints * 4) {  // hemisphere continuity with the previous frame, same joint
            const std::size_t p = i - joints * 4;
            const double dot = q[i] * q[p] + q[i + 1] * q[p + 1] + q[i + 2] * q[p + 2] + q[i + 3] * q[p + 3];
            if (dot < 0) violated("bvh_rotations: sign not continuous with the previous frame");
        }
    }
    const std::vector<double> t = qlift::io::bvh_translations(m);
    if (t.size() != m.frames * joints * 3) violated("bvh_translations size");
    for (double v : t)
        if (!std::isfinite(v)) violated("bvh_translations: non-finite value");
    return 0;
}
