// BVH text and files: see io/bvh_write.hpp for the contract. The Euler angles are in
// io/euler.cpp, the archive schema (write_bvh_clip, motion_from_clip) in io/bvh_clip.cpp.
//
// Text. LF line endings: every BVH reader we know of accepts them (ours, Blender, MotionBuilder,
// the CMU tools, and any reader splitting on whitespace), they are what POSIX tools and git
// expect, and a CR left at the end of a frame line by a naive '\n' splitter is a classic cause of
// "bad number" errors, which LF-only output cannot trigger.

#include "io/bvh_write.hpp"

#include "io/atomic_file.hpp"
#include "io/bvh_checks.hpp"
#include "io/euler.hpp"
#include "io/interrupt.hpp"

#include <fcntl.h>
#include <signal.h>
#include <stdio.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstring>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <sstream>
#include <system_error>
#include <utility>
#include <vector>

namespace qlift::io {

namespace {

namespace fs = std::filesystem;

using detail::motion_problem;

// ---- number formatting ---------------------------------------------------------------------

/// Fixed notation, shortest text that reads back as exactly `v`.
void append_exact(std::string& out, double v) {
    char buf[512];  // the longest fixed-notation double (a subnormal) needs about 330
    const auto r = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::fixed);
    if (r.ec != std::errc{}) throw std::logic_error("format_bvh: cannot format a number");
    out.append(buf, r.ptr);
}

/// Fixed notation with `decimals` decimals; a negative value that rounds to zero is written
/// without its sign.
void append_fixed(std::string& out, double v, int decimals) {
    char buf[512];
    const auto r = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::fixed, decimals);
    if (r.ec != std::errc{}) throw std::logic_error("format_bvh: cannot format a number");
    const char* begin = buf;
    const char* end = r.ptr;
    if (*begin == '-' && std::all_of(begin + 1, end, [](char c) { return c == '0' || c == '.'; })) ++begin;
    out.append(begin, end);
}

/// The fewest decimals, at least 6 (as the common exporters write), that give back `t`
/// exactly, or to within one unit in the last place if that takes at most 12 significant
/// digits. The second case is a decimal read from a file and inverted twice (frame_rate =
/// 1 / t in the archive, then t = 1 / frame_rate): 1 / (1 / t) is within one ulp of t, so
/// 0.0083333 prints as 0.0083333 again rather than as 0.008333300000000001.
void append_frame_time(std::string& out, double t) {
    const double ulp = std::nextafter(t, std::numeric_limits<double>::infinity()) - t;
    for (int decimals = 6; decimals <= 40; ++decimals) {
        char buf[512];
        const auto r = std::to_chars(buf, buf + sizeof buf, t, std::chars_format::fixed, decimals);
        if (r.ec != std::errc{}) break;
        double back = 0;
        const auto p = std::from_chars(buf, r.ptr, back);
        if (p.ec != std::errc{}) break;
        const char* end = r.ptr;
        const char* first = std::find_if(static_cast<const char*>(buf), end, [](char c) { return c >= '1' && c <= '9'; });
        const auto significant = std::count_if(first, end, [](char c) { return c >= '0' && c <= '9'; });
        if (back == t || (std::abs(back - t) <= ulp && significant <= 12)) {
            out.append(buf, r.ptr);
            return;
        }
    }
    append_exact(out, t);
}

/// Indentation is for people; BVH readers go by the braces. Tabs up to depth 32 show any real
/// skeleton (fewer than 100 levels, mostly fewer than 20) as it is, and capping them keeps the
/// text linear in the joints: full indentation of a 10,000-deep chain alone is 300 MB.
constexpr std::size_t kMaxIndent = 32;
void indent(std::string& out, std::size_t depth) { out.append(std::min(depth, kMaxIndent), '\t'); }

void append_offset(std::string& out, std::size_t depth, const std::array<double, 3>& v) {
    indent(out, depth);
    out += "OFFSET";
    for (const double x : v) {
        out += ' ';
        append_exact(out, x);
    }
    out += '\n';
}

// ---- writing a file ------------------------------------------------------------------------

std::string errno_text(int err) { return std::generic_category().message(err); }

}  // namespace

// ---- text ----------------------------------------------------------------------------------------

std::string format_bvh(const BvhMotion& m) {
    std::string out = format_bvh_header(m, m.frames);
    out.reserve(out.size() + m.values.size() * 11);
    out += format_bvh_frames(m);
    return out;
}

std::string format_bvh_header(const BvhMotion& m, std::size_t frames) {
    if (auto p = motion_problem(m)) throw std::invalid_argument("format_bvh: " + *p);
    std::string out;
    out.reserve(4096);
    out += "HIERARCHY\n";

    std::vector<std::size_t> open;  // joints whose block is open, root first
    auto close_top = [&] {
        const std::size_t t = open.back();
        const std::size_t depth = open.size() - 1;
        if (const auto& es = m.joints[t].end_site) {
            indent(out, depth + 1);
            out += "End Site\n";
            indent(out, depth + 1);
            out += "{\n";
            append_offset(out, depth + 2, *es);
            indent(out, depth + 1);
            out += "}\n";
        }
        indent(out, depth);
        out += "}\n";
        open.pop_back();
    };
    for (std::size_t j = 0; j < m.joints.size(); ++j) {
        const BvhJoint& b = m.joints[j];
        // Validated: the parent is open (or this is a root and everything closes).
        while (!open.empty() && (b.parent < 0 || open.back() != static_cast<std::size_t>(b.parent))) close_top();
        const std::size_t depth = open.size();
        indent(out, depth);
        out += b.parent < 0 ? "ROOT " : "JOINT ";
        out += b.name;
        out += '\n';
        indent(out, depth);
        out += "{\n";
        append_offset(out, depth + 1, b.offset);
        indent(out, depth + 1);
        out += "CHANNELS ";
        out += std::to_string(b.channels.size());
        for (const BvhChannel c : b.channels) {
            out += ' ';
            out += channel_name(c);
        }
        out += '\n';
        open.push_back(j);
    }
    while (!open.empty()) close_top();

    out += "MOTION\nFrames: ";
    out += std::to_string(frames);
    out += "\nFrame Time: ";
    append_frame_time(out, m.frame_time);
    out += '\n';
    return out;
}

std::string format_bvh_frames(const BvhMotion& m) {
    if (auto p = motion_problem(m)) throw std::invalid_argument("format_bvh: " + *p);
    const std::size_t channels = m.channel_count();
    std::string out;
    out.reserve(m.values.size() * 11);
    std::vector<bool> rotation(channels);
    for (std::size_t k = 0; const BvhJoint& b : m.joints)
        for (const BvhChannel c : b.channels) rotation[k++] = is_rotation_channel(c);
    for (std::size_t f = 0; f < m.frames; ++f) {
        const double* row = m.values.data() + f * channels;
        for (std::size_t k = 0; k < channels; ++k) {
            if (k > 0) out += ' ';
            if (rotation[k])
                append_fixed(out, row[k], 6);
            else
                append_exact(out, row[k]);
        }
        out += '\n';
    }
    return out;
}

void write_bvh(const std::filesystem::path& path, const BvhMotion& m, bool overwrite) {
    write_bvh_text(path, format_bvh(m), overwrite);  // invalid motions fail before any file is touched
}

void write_bvh_text(const std::filesystem::path& path, std::string_view text, bool overwrite) {
    bool given = false;
    write_bvh_pieces(
        path,
        [&](std::string& piece) {
            if (given) return false;
            piece.assign(text);
            return given = true;
        },
        overwrite);
}

void write_bvh_pieces(const std::filesystem::path& path, const std::function<bool(std::string& piece)>& next,
                      bool overwrite) {
    // One atomic-output helper for every writer (io/atomic_file.hpp); its errors are this
    // writer's, with the same "<file>: <what failed>" text.
    try {
        AtomicFile out(path, overwrite);
        const int fd = out.create();
        for (std::string text; next(text);) {
            for (std::size_t done = 0; done < text.size();) {
                const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
                if (n < 0) {
                    const int err = errno;
                    if (err == EINTR) continue;
                    std::string what = path.string();  // piecewise: a false -Wrestrict in GCC 12
                    what += ": cannot write the temporary file '";
                    what += out.temp().string();
                    what += "' (" + errno_text(err) + ")";
                    throw BvhWriteError(what);
                }
                done += static_cast<std::size_t>(n);
            }
        }
        out.commit();
    } catch (const OptionHint&) {  // a line in pieces: kept whole
        throw;
    } catch (const AtomicFileError& e) {
        throw BvhWriteError(e.what());
    }
}

}  // namespace qlift::io
