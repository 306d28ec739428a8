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

// ---- a set of files ---------------------------------------------------------------------------

// One set at a time (its staging folder is in io/interrupt.hpp's cleanup registry).
std::atomic<bool> set_alive{false};

/// Removes the staging folders ".<name>.tmp-<pid>-<hex>" in `parent` that processes no longer
/// alive left behind (killed by SIGKILL, or crashed): the same rule as io/atomic_file.hpp's
/// temporaries. Those of live processes (another export running) are kept.
void remove_stale_staging(const fs::path& parent, const std::string& name) noexcept {
    std::string prefix = ".";
    prefix += name;
    prefix += ".tmp-";
    std::error_code ec;
    for (auto it = fs::directory_iterator(parent, ec); !ec && it != fs::directory_iterator(); it.increment(ec)) {
        const std::string entry = it->path().filename().string();
        if (entry.compare(0, prefix.size(), prefix) != 0) continue;
        std::size_t i = prefix.size();
        long long pid = 0;
        while (i < entry.size() && i - prefix.size() < 10 && entry[i] >= '0' && entry[i] <= '9') pid = pid * 10 + (entry[i++] - '0');
        if (i == prefix.size() || i + 1 >= entry.size() || entry[i] != '-') continue;
        if (!std::all_of(entry.begin() + static_cast<std::ptrdiff_t>(i) + 1, entry.end(),
                         [](char c) { return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'f'); }))
            continue;
        if (pid <= 0 || pid > 0x7fffffff || pid == ::getpid()) continue;
        // ESRCH: no such process. EPERM (another user's live process) and success keep it.
        if (::kill(static_cast<pid_t>(pid), 0) == 0 || errno != ESRCH) continue;
        std::error_code sec;
        if (!fs::is_directory(fs::symlink_status(it->path(), sec))) continue;  // never follow a link
        fs::remove_all(it->path(), sec);
    }
}

std::string random_suffix() {
    std::random_device rd;
    std::mt19937_64 rng((std::uint64_t{rd()} << 32) ^ rd() ^ static_cast<std::uint64_t>(::getpid()));
    std::ostringstream o;
    o << ".tmp-" << ::getpid() << '-' << std::hex << rng();
    return o.str();
}

}  // namespace

BvhFileSet::BvhFileSet(const std::filesystem::path& out_dir, bool overwrite) : out_(out_dir), overwrite_(overwrite) {
    const std::string shown = out_.string();
    auto fail = [&](const std::string& what) { throw BvhWriteError(shown + ": " + what); };
    if (set_alive.exchange(true)) throw std::logic_error("BvhFileSet: one set at a time");
    try {
        if (out_.filename().empty() && out_.has_parent_path()) out_ = out_.parent_path();  // "a/out/" is "a/out"
        std::error_code ec;
        const fs::file_status st = fs::status(out_, ec);
        fresh_ = !fs::exists(st);
        if (!fresh_ && !fs::is_directory(st)) fail("exists and is not a folder");
        const fs::path name = out_.filename();
        if (fresh_ && (name.empty() || name == "." || name == "..")) fail("not a folder name");
        const fs::path parent = out_.has_parent_path() ? out_.parent_path() : fs::path(".");
        if (fresh_) {
            remove_stale_staging(parent, name.string());
            fs::create_directories(parent, ec);
            if (ec) fail("cannot create the folder '" + parent.string() + "' (" + ec.message() + ")");
        }
        const fs::path where = fresh_ ? parent : out_;
        for (int attempt = 0; staging_.empty(); ++attempt) {
            std::string leaf = fresh_ ? name.string() : std::string("qlift-export");
            leaf.insert(0, 1, '.');  // piecewise: "." + s trips a false -Wrestrict in GCC 12
            leaf += random_suffix();
            const fs::path candidate = where / leaf;
            if (candidate.native().size() >= 4096) fail("the path is too long");
            if (::mkdir(candidate.c_str(), 0777) == 0) {
                staging_ = candidate;
            } else if (errno != EEXIST || attempt >= 8) {
                const int err = errno;
                fail("cannot create the folder '" + candidate.string() + "' (" + errno_text(err) + ")");
            }
        }
        // A signal's cleanup (the executable's handlers, io/interrupt.hpp) removes the folder and
        // its files; the library installs no handler of its own.
        register_temporary_folder(staging_, out_);
    } catch (...) {
        if (!staging_.empty()) {
            unregister_temporary(staging_);
            ::rmdir(staging_.c_str());
        }
        set_alive.store(false);
        throw;
    }
}

BvhFileSet::~BvhFileSet() {
    if (!committed_) {
        std::error_code ec;
        fs::remove_all(staging_, ec);
    }
    unregister_temporary(staging_);
    set_alive.store(false);
}

void BvhFileSet::commit() {
    const std::string shown = out_.string();
    auto fail = [&](const std::string& what) { throw BvhWriteError(shown + ": " + what); };
    if (committed_) return;
    auto sync_folder = [](const fs::path& dir) {
        const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
        if (dfd >= 0) {
            ::fsync(dfd);
            ::close(dfd);
        }
    };
    sync_folder(staging_);
    if (fresh_) {
        // One step, and never onto a folder that appeared meanwhile (plain rename() would
        // replace an empty one).
        if (::renameat2(AT_FDCWD, staging_.c_str(), AT_FDCWD, out_.c_str(), RENAME_NOREPLACE) == 0) {
            committed_ = true;
            sync_folder(out_.has_parent_path() && !out_.filename().empty() ? out_.parent_path() : fs::path("."));
            return;
        }
        const int err = errno;
        if (err != EEXIST && err != ENOTEMPTY && err != EINVAL && err != ENOSYS)
            fail("cannot rename the folder '" + staging_.string() + "' to it (" + errno_text(err) + ")");
        std::error_code ec;
        if (err == EINVAL || err == ENOSYS) {  // no RENAME_NOREPLACE here: check, then rename
            if (!fs::exists(out_, ec)) {
                fs::rename(staging_, out_, ec);
                if (ec) fail("cannot rename the folder '" + staging_.string() + "' to it (" + ec.message() + ")");
                committed_ = true;
                return;
            }
        }
        if (!fs::is_directory(out_, ec)) fail("appeared meanwhile and is not a folder");
        // It appeared meanwhile: move the files in, as for an existing folder.
    }
    std::vector<fs::path> files;
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(staging_, ec)) files.push_back(e.path());
    if (ec) fail("cannot list the folder '" + staging_.string() + "' (" + ec.message() + ")");
    std::sort(files.begin(), files.end());
    for (const fs::path& f : files) {
        const fs::path dest = out_ / f.filename();
        if (overwrite_) {
            fs::rename(f, dest, ec);
            if (ec) fail("cannot move '" + f.string() + "' to '" + dest.string() + "' (" + ec.message() + ")");
        } else {
            // link() fails with EEXIST if the destination appeared meanwhile: no clobbering.
            if (::link(f.c_str(), dest.c_str()) != 0) {
                const int err = errno;
                if (err == EEXIST) throw OutputExists(dest, true);  // it appeared meanwhile
                fail("cannot link '" + f.string() + "' to '" + dest.string() + "' (" + errno_text(err) + ")");
            }
            ::unlink(f.c_str());
        }
    }
    sync_folder(out_);
    committed_ = true;
    fs::remove_all(staging_, ec);
}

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
