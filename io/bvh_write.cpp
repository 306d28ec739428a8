// BVH writing: see io/bvh_write.hpp for the contract.
//
// Euler angles. Every order (a, b, c) is reduced to X-Y-Z: with P the permutation matrix whose
// rows are the unit vectors of a, b, c, M = P R P^T is Rx(a') Ry(b') Rz(c'), and (a, b, c) =
// s (a', b', c') with s = +1 for the cyclic orders XYZ, YZX, ZXY (P is a rotation) and -1 for
// XZY, YXZ, ZYX (P is a reflection, which reverses the sense of rotation). For
// M = Rx(a) Ry(b) Rz(c):
//
//   M = [ cb cc              -cb sc              sb    ]
//       [ ca sc + sa sb cc    ca cc - sa sb sc  -sa cb ]
//       [ sa sc - ca sb cc    sa cc + ca sb sc   ca cb ]
//
// so b = atan2(M02, hypot(M00, M01)) (atan2, never asin: no domain trouble at |M02| ~ 1, full
// accuracy near +-90 degrees), c = atan2(-M01, M00), and a comes from the residual
// M Rz(c)^T = Rx(a) Ry(b): a = atan2(M20 sc + M21 cc, M10 sc + M11 cc). Taking a from the
// residual (rather than from M12, M22, which shrink with cos b) makes the triple exact for the
// c actually used, however poorly c itself is determined near gimbal lock; at lock (cos b below
// 1e-12) c is chosen (0, or the previous frame's) and a absorbs the whole rotation.
//
// Text. LF line endings: every BVH reader we know of accepts them (ours, Blender, MotionBuilder,
// the CMU tools, and any reader splitting on whitespace), they are what POSIX tools and git
// expect, and a CR left at the end of a frame line by a naive '\n' splitter is a classic cause of
// "bad number" errors, which LF-only output cannot trigger.

#include "io/bvh_write.hpp"

#include "io/archive.hpp"
#include "io/interrupt.hpp"
#include "io/quote.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <optional>
#include <random>
#include <sstream>
#include <system_error>
#include <utility>
#include <vector>

namespace qlift::io {

namespace {

namespace fs = std::filesystem;

constexpr double kDegPerRad = 180.0 / std::numbers::pi;
constexpr double kRadPerDeg = std::numbers::pi / 180.0;
/// cos(middle angle) below this counts as gimbal lock: choosing the last angle freely there
/// costs at most about pi * 1e-12 rad.
constexpr double kLockCos = 1e-12;

bool is_rotation(BvhChannel c) noexcept { return c >= BvhChannel::Xrotation && c <= BvhChannel::Zrotation; }
bool is_position(BvhChannel c) noexcept { return c <= BvhChannel::Zposition; }
std::size_t axis_of(BvhChannel c) noexcept {
    return static_cast<std::size_t>(c) - static_cast<std::size_t>(BvhChannel::Xrotation);
}

using Mat3 = std::array<std::array<double, 3>, 3>;

/// Rotation matrix of a unit quaternion (w, x, y, z).
Mat3 quat_matrix(double w, double x, double y, double z) noexcept {
    return {{{1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)},
             {2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)},
             {2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)}}};
}

/// `a` moved by a multiple of 360 to lie within 180 of `ref`.
double unwrap_near(double a, double ref) noexcept { return a + 360.0 * std::round((ref - a) / 360.0); }

double squared_distance(const std::array<double, 3>& a, const std::array<double, 3>& b, std::size_t n) noexcept {
    double d = 0;
    for (std::size_t i = 0; i < n; ++i) d += (a[i] - b[i]) * (a[i] - b[i]);
    return d;
}

// ---- skeleton checks shared by format_bvh and motion_from_clip ------------------------------

std::optional<std::string> joint_name_problem(const std::string& name) {
    if (name.empty()) return "empty joint name";
    for (const char ch : name) {
        const auto c = static_cast<unsigned char>(ch);
        if (c < 0x20 || c == 0x7F) return "joint name " + in_quotes(name) + " contains a control character";
        if (c == '{' || c == '}') return "joint name " + in_quotes(name) + " contains a brace";
    }
    if (name.front() == ' ' || name.back() == ' ')
        return "joint name " + in_quotes(name) + " has a leading or trailing space";
    if (name.find("  ") != std::string::npos) return "joint name " + in_quotes(name) + " has two spaces in a row";
    // The reader ends a name at a keyword (so that a whole joint may sit on one line).
    static constexpr std::array<std::string_view, 6> keywords{"OFFSET", "CHANNELS", "JOINT", "End", "ROOT", "MOTION"};
    std::size_t start = 0;
    while (start <= name.size()) {
        const std::size_t end = std::min(name.find(' ', start), name.size());
        const std::string_view word(name.data() + start, end - start);
        if (std::find(keywords.begin(), keywords.end(), word) != keywords.end())
            return "joint name " + in_quotes(name) + " contains the word " + in_quotes(word) +
                   ", which a BVH reader takes for a keyword";
        start = end + 1;
    }
    return std::nullopt;
}

std::string joint_label(const std::vector<BvhJoint>& joints, std::size_t j) {
    return "joint " + in_quotes(joints[j].name) + " (index " + std::to_string(j) + ")";
}

/// Whether the joints can be written as nested BVH blocks in their own order: every parent
/// before its children and each subtree contiguous (depth-first pre-order, as read).
std::optional<std::string> hierarchy_problem(const std::vector<BvhJoint>& joints) {
    if (joints.empty()) return "no joints (BVH needs at least one ROOT)";
    std::vector<std::size_t> open;  // the ancestors of the joint being placed, root first
    for (std::size_t j = 0; j < joints.size(); ++j) {
        const int p = joints[j].parent;
        if (p == -1) {
            open.clear();
        } else {
            if (p < 0 || static_cast<std::size_t>(p) >= j)
                return joint_label(joints, j) + " has parent " + std::to_string(p) +
                       ": expected -1 (a root) or the index of an earlier joint";
            while (!open.empty() && open.back() != static_cast<std::size_t>(p)) open.pop_back();
            if (open.empty())
                return joint_label(joints, j) + " has parent " + joint_label(joints, static_cast<std::size_t>(p)) +
                       ", whose subtree ended before it: joints must be in depth-first order (each "
                       "subtree contiguous)";
        }
        open.push_back(j);
    }
    return std::nullopt;
}

std::optional<std::string> channels_problem(const std::vector<BvhJoint>& joints) {
    for (std::size_t j = 0; j < joints.size(); ++j) {
        const auto& ch = joints[j].channels;
        for (std::size_t a = 0; a < ch.size(); ++a) {
            if (static_cast<std::size_t>(ch[a]) > static_cast<std::size_t>(BvhChannel::Zrotation))
                return joint_label(joints, j) + " has an invalid channel value " +
                       std::to_string(static_cast<int>(ch[a]));
            for (std::size_t b = 0; b < a; ++b)
                if (ch[a] == ch[b])
                    return joint_label(joints, j) + " has channel " + in_quotes(channel_name(ch[a])) + " twice";
        }
    }
    return std::nullopt;
}

/// Everything format_bvh needs to produce a file that reads back as `m`.
std::optional<std::string> motion_problem(const BvhMotion& m) {
    if (auto p = hierarchy_problem(m.joints)) return p;
    if (auto p = channels_problem(m.joints)) return p;
    auto finite3 = [](const std::array<double, 3>& v) {
        return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]);
    };
    for (std::size_t j = 0; j < m.joints.size(); ++j) {
        const BvhJoint& b = m.joints[j];
        if (auto p = joint_name_problem(b.name)) return joint_label(m.joints, j) + ": " + *p;
        if (!finite3(b.offset)) return joint_label(m.joints, j) + " has a non-finite OFFSET";
        if (b.end_site && !finite3(*b.end_site)) return joint_label(m.joints, j) + " has a non-finite End Site OFFSET";
    }
    const std::size_t channels = m.channel_count();
    if (channels > 0 && m.frames > std::numeric_limits<std::size_t>::max() / channels)
        return "frames x channels overflows";
    if (m.values.size() != m.frames * channels)
        return "values has " + std::to_string(m.values.size()) + " entries, expected frames x channels = " +
               std::to_string(m.frames) + " x " + std::to_string(channels);
    if (channels == 0 && m.frames > 0) return std::to_string(m.frames) + " frames but no joint has channels";
    if (!std::isfinite(m.frame_time) || !(m.frame_time > 0))
        return "frame_time must be finite and > 0, found " + std::to_string(m.frame_time);
    for (std::size_t i = 0; i < m.values.size(); ++i)
        if (!std::isfinite(m.values[i]))
            return "non-finite value in frame " + std::to_string(i / channels + 1) + ", channel " +
                   std::to_string(i % channels + 1);
    return std::nullopt;
}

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

void indent(std::string& out, std::size_t depth) { out.append(depth, '\t'); }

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

/// The temporary beside the destination: removed on destruction unless released, and
/// registered with io/interrupt.hpp meanwhile so that SIGINT/SIGTERM/SIGHUP remove it too.
struct TempFile {
    fs::path path;
    int fd = -1;

    TempFile() = default;
    TempFile(const TempFile&) = delete;
    TempFile& operator=(const TempFile&) = delete;
    ~TempFile() {
        if (fd >= 0) ::close(fd);
        if (!path.empty()) {
            ::unlink(path.c_str());
            unregister_temporary(path);  // after the unlink: no window without either
        }
    }
    void adopt(fs::path p, int descriptor) {
        path = std::move(p);
        fd = descriptor;
        register_temporary(path);
    }
    /// After the rename: nothing left to remove.
    void release() noexcept {
        unregister_temporary(path);
        path.clear();
    }
};

}  // namespace

// ---- Euler angles ------------------------------------------------------------------------------

std::array<double, 3> euler_from_quat(const std::array<double, 4>& q, std::span<const BvhChannel> axes,
                                      const std::array<double, 3>* previous) {
    const std::size_t n = axes.size();
    if (n > 3) throw std::invalid_argument("euler_from_quat: " + std::to_string(n) + " rotation axes, at most 3");
    std::array<std::size_t, 3> ax{};
    for (std::size_t i = 0; i < n; ++i) {
        if (!is_rotation(axes[i]))
            throw std::invalid_argument("euler_from_quat: " + in_quotes(channel_name(axes[i])) +
                                        " is not a rotation channel");
        ax[i] = axis_of(axes[i]);
        for (std::size_t k = 0; k < i; ++k)
            if (ax[k] == ax[i])
                throw std::invalid_argument("euler_from_quat: axis " + in_quotes(channel_name(axes[i])) + " repeated");
    }
    const double norm = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    if (!std::isfinite(norm) || norm == 0)
        throw std::invalid_argument("euler_from_quat: the quaternion is not finite and nonzero");
    if (previous != nullptr && !(std::isfinite((*previous)[0]) && std::isfinite((*previous)[1]) &&
                                 std::isfinite((*previous)[2])))
        throw std::invalid_argument("euler_from_quat: previous angles are not finite");
    const double w = q[0] / norm, x = q[1] / norm, y = q[2] / norm, z = q[3] / norm;

    std::array<double, 3> out{0, 0, 0};
    if (n == 0) return out;
    if (n == 1) {
        // The twist about the axis; w >= 0 keeps it in [-180, 180].
        double v = std::array<double, 3>{x, y, z}[ax[0]];
        double s = w;
        if (s < 0) {
            s = -s;
            v = -v;
        }
        out[0] = 2 * std::atan2(v, s) * kDegPerRad;
        if (previous != nullptr) out[0] = unwrap_near(out[0], (*previous)[0]);
        return out;
    }

    const std::size_t i = ax[0], j = ax[1], k = n == 3 ? ax[2] : 3 - ax[0] - ax[1];
    const std::array<std::size_t, 3> p{i, j, k};
    const double sign = (j == (i + 1) % 3) ? 1.0 : -1.0;  // cyclic order: P is a proper rotation
    const Mat3 r = quat_matrix(w, x, y, z);
    Mat3 m{};
    for (std::size_t row = 0; row < 3; ++row)
        for (std::size_t col = 0; col < 3; ++col) m[row][col] = r[p[row]][p[col]];

    const double cos_b = std::hypot(m[0][0], m[0][1]);
    const double b = std::atan2(m[0][2], cos_b);
    double c = 0;
    if (cos_b >= kLockCos) {
        c = std::atan2(-m[0][1], m[0][0]);
    } else if (n == 3 && previous != nullptr) {
        c = sign * (*previous)[2] * kRadPerDeg;  // any c is exact at lock: keep the curve flat
    }
    // With two axes c stays 0 at lock: Ra * Rb itself.
    const double sc = std::sin(c), cc = std::cos(c);
    double a = std::atan2(m[2][0] * sc + m[2][1] * cc, m[1][0] * sc + m[1][1] * cc);
    double b2 = b;
    if (n == 2 && std::abs(c) > std::numbers::pi / 2) {
        // Ra(a) Rb(b) with |b| > 90 comes out as (a - 180, 180 - b, +-180): use the other
        // solution (a + 180, 180 - b, c - 180), whose c is near 0, before dropping c.
        a += a > 0 ? -std::numbers::pi : std::numbers::pi;
        b2 = (b >= 0 ? std::numbers::pi : -std::numbers::pi) - b;
    }

    out = {sign * a * kDegPerRad, sign * b2 * kDegPerRad, n == 3 ? sign * c * kDegPerRad : 0.0};
    if (previous == nullptr) return out;

    const std::array<double, 3>& prev = *previous;
    auto unwrapped = [&](std::array<double, 3> v) {
        for (std::size_t t = 0; t < n; ++t) v[t] = unwrap_near(v[t], prev[t]);
        return v;
    };
    std::array<double, 3> best = unwrapped(out);
    if (n == 3) {
        // Ra(a + 180) Rb(180 - b) Rc(c + 180) is the same rotation.
        const std::array<double, 3> other = unwrapped({out[0] + 180.0, 180.0 - out[1], out[2] + 180.0});
        if (squared_distance(other, prev, 3) < squared_distance(best, prev, 3)) best = other;
    }
    return best;
}

void set_motion_values(BvhMotion& m, std::span<const double> rotations, std::span<const double> translations) {
    std::vector<std::array<double, 3>> angles;
    set_motion_values(m, rotations, translations, angles);
}

void set_motion_values(BvhMotion& m, std::span<const double> rotations, std::span<const double> translations,
                       std::vector<std::array<double, 3>>& continued) {
    if (auto p = channels_problem(m.joints)) throw std::invalid_argument("set_motion_values: " + *p);
    const std::size_t joints = m.joints.size();
    const std::size_t frames = m.frames;
    bool any_rotation = false, any_position = false;
    for (const BvhJoint& b : m.joints)
        for (const BvhChannel c : b.channels) (is_rotation(c) ? any_rotation : any_position) = true;
    auto check_size = [&](std::span<const double> s, std::size_t per, bool needed, const char* what) {
        const std::size_t expected = frames * joints * per;
        if ((needed || !s.empty()) && s.size() != expected)
            throw std::invalid_argument(std::string("set_motion_values: ") + what + " has " +
                                        std::to_string(s.size()) + " values, expected frames x joints x " +
                                        std::to_string(per) + " = " + std::to_string(expected));
    };
    check_size(rotations, 4, any_rotation, "rotations");
    check_size(translations, 3, any_position, "translations");

    const std::size_t channels = m.channel_count();
    std::vector<std::vector<BvhChannel>> axes(joints);
    std::vector<std::size_t> first_channel(joints);
    for (std::size_t j = 0, at = 0; j < joints; ++j) {
        first_channel[j] = at;
        at += m.joints[j].channels.size();
        for (const BvhChannel c : m.joints[j].channels)
            if (is_rotation(c)) axes[j].push_back(c);
    }
    m.values.assign(frames * channels, 0.0);
    const bool continuing = continued.size() == joints;
    std::vector<std::array<double, 3>> previous = continuing ? continued : std::vector<std::array<double, 3>>(joints);
    for (std::size_t f = 0; f < frames; ++f) {
        double* row = m.values.data() + f * channels;
        for (std::size_t j = 0; j < joints; ++j) {
            std::array<double, 3> angles{};
            if (!axes[j].empty()) {
                const double* q = rotations.data() + (f * joints + j) * 4;
                angles = euler_from_quat({q[0], q[1], q[2], q[3]}, axes[j], f > 0 || continuing ? &previous[j] : nullptr);
                previous[j] = angles;
            }
            std::size_t r = 0;
            double* out = row + first_channel[j];
            for (const BvhChannel c : m.joints[j].channels) {
                if (is_rotation(c))
                    *out++ = angles[r++];
                else
                    *out++ = translations[(f * joints + j) * 3 + static_cast<std::size_t>(c)];
            }
        }
    }
    if (frames > 0) continued = std::move(previous);
}

// ---- from an archive clip ------------------------------------------------------------------------

void write_bvh_clip(ArchiveWriter& w, const std::string& name, const BvhMotion& m, Precision precision,
                    std::size_t block_frames) {
    const std::size_t joints = m.joints.size();
    w.create_clip(name, 1.0 / m.frame_time);
    if (block_frames == 0) block_frames = std::max<std::size_t>(1, (std::size_t(64) << 20) / (joints * 7 * sizeof(double)));
    w.create_rows_dataset(name, "rotations", {m.frames, joints, 4}, precision);
    w.create_rows_dataset(name, "translations", {m.frames, joints, 3}, Precision::f64);
    {
        const std::size_t rows = std::min(block_frames, m.frames);
        std::vector<double> rotations(rows * joints * 4), translations(rows * joints * 3), previous(joints * 4);
        for (std::size_t first = 0; first < m.frames; first += rows) {
            const std::size_t count = std::min(rows, m.frames - first);
            bvh_rotations(m, first, count, first > 0 ? previous.data() : nullptr, rotations.data());
            std::copy_n(rotations.data() + (count - 1) * joints * 4, joints * 4, previous.data());
            w.write_rows(name, "rotations", first, rotations.data(), count);
            bvh_translations(m, first, count, translations.data());
            w.write_rows(name, "translations", first, translations.data(), count);
        }
    }
    std::vector<std::string> joint_names, channels;
    std::vector<std::int32_t> parents, end_site_joints;
    std::vector<double> offsets, end_site_offsets;
    for (std::size_t j = 0; j < joints; ++j) {
        const BvhJoint& b = m.joints[j];
        joint_names.push_back(b.name);
        parents.push_back(b.parent);
        offsets.insert(offsets.end(), b.offset.begin(), b.offset.end());
        std::string list;
        for (auto c : b.channels) {
            if (!list.empty()) list += ' ';
            list += channel_name(c);
        }
        channels.push_back(list);
        if (b.end_site) {
            end_site_joints.push_back(std::int32_t(j));
            end_site_offsets.insert(end_site_offsets.end(), b.end_site->begin(), b.end_site->end());
        }
    }
    w.write_strings(name, "joint_names", joint_names);
    w.write_dataset(name, "parents", parents.data(), {joints});
    w.write_dataset(name, "offsets", offsets.data(), {joints, 3});
    w.write_strings(name, "channels", channels);
    w.write_dataset(name, "end_site_joints", end_site_joints.data(), {end_site_joints.size()});
    w.write_dataset(name, "end_site_offsets", end_site_offsets.data(), {end_site_joints.size(), 3});
}

BvhMotion motion_from_clip(const ArchiveReader& archive, const std::string& clip) {
    std::vector<std::array<double, 3>> angles;
    return motion_from_clip(archive, clip, 0, archive.info(clip).frames, angles);
}

BvhMotion motion_from_clip(const ArchiveReader& archive, const std::string& clip, std::size_t first, std::size_t count,
                           std::vector<std::array<double, 3>>& angles) {
    const ClipInfo info = archive.info(clip);  // validates rotations and frame_rate
    const std::string file = archive.path().string();
    const std::string at_clip = file + ": clip '" + clip + "'";
    auto at = [&](const std::string& dataset) { return at_clip + ", dataset '" + dataset + "'"; };
    auto require = [&](const char* dataset) {
        if (!archive.has_dataset(clip, dataset))
            throw ArchiveError(at_clip + ": dataset '" + dataset + "' missing: export needs a clip imported from BVH");
    };
    auto expect_shape = [&](const char* dataset, const std::vector<std::size_t>& got,
                            const std::vector<std::size_t>& want, const std::string& why) {
        if (got == want) return;
        auto str = [](const std::vector<std::size_t>& s) {
            std::string o = "[";
            for (std::size_t i = 0; i < s.size(); ++i) o += (i ? ", " : "") + std::to_string(s[i]);
            return o + "]";
        };
        throw ArchiveError(at(dataset) + ": expected shape " + str(want) + " (" + why + "), found " + str(got));
    };
    auto check_finite = [&](const char* dataset, const std::vector<double>& v) {
        for (std::size_t i = 0; i < v.size(); ++i)
            if (!std::isfinite(v[i]))
                throw ArchiveError(at(dataset) + ": non-finite value at index " + std::to_string(i));
    };
    const std::size_t joints = info.joints, frames = info.frames;
    const std::string joints_why = std::to_string(joints) + " joints, as rotations";

    for (const char* d : {"joint_names", "parents", "offsets", "channels"}) require(d);
    const std::vector<std::string> names = archive.read_strings(clip, "joint_names");
    if (names.size() != joints)
        throw ArchiveError(at("joint_names") + ": expected " + std::to_string(joints) + " names (" + joints_why +
                           "), found " + std::to_string(names.size()));
    std::vector<std::size_t> shape;
    const std::vector<std::int32_t> parents = archive.read_dataset<std::int32_t>(clip, "parents", &shape);
    expect_shape("parents", shape, {joints}, joints_why);
    const std::vector<double> offsets = archive.read_dataset<double>(clip, "offsets", &shape);
    expect_shape("offsets", shape, {joints, 3}, joints_why);
    check_finite("offsets", offsets);
    const std::vector<std::string> channel_lists = archive.read_strings(clip, "channels");
    if (channel_lists.size() != joints)
        throw ArchiveError(at("channels") + ": expected " + std::to_string(joints) + " channel lists (" + joints_why +
                           "), found " + std::to_string(channel_lists.size()));

    if (first > frames || count > frames - first)
        throw ArchiveError(at("rotations") + ": frames " + std::to_string(first) + " to " + std::to_string(first + count) +
                           " asked for, the clip has " + std::to_string(frames));
    BvhMotion m;
    m.frames = count;
    m.frame_time = 1.0 / info.frame_rate;
    m.joints.resize(joints);
    bool any_position = false;
    for (std::size_t j = 0; j < joints; ++j) {
        BvhJoint& b = m.joints[j];
        b.name = names[j];
        b.parent = parents[j];
        b.offset = {offsets[j * 3], offsets[j * 3 + 1], offsets[j * 3 + 2]};
        std::istringstream words(channel_lists[j]);
        std::string word;
        while (words >> word) {
            const auto c = parse_channel_name(word);
            if (!c)
                throw ArchiveError(at("channels") + ": joint " + in_quotes(b.name) + " (index " + std::to_string(j) +
                                   "): unknown channel " + in_quotes(word) +
                                   " (expected Xposition|Yposition|Zposition|Xrotation|Yrotation|Zrotation)");
            if (std::find(b.channels.begin(), b.channels.end(), *c) != b.channels.end())
                throw ArchiveError(at("channels") + ": joint " + in_quotes(b.name) + " (index " + std::to_string(j) +
                                   "): channel " + in_quotes(word) + " twice");
            b.channels.push_back(*c);
            any_position = any_position || is_position(*c);
        }
    }

    const bool has_es_joints = archive.has_dataset(clip, "end_site_joints");
    const bool has_es_offsets = archive.has_dataset(clip, "end_site_offsets");
    if (has_es_joints != has_es_offsets)
        throw ArchiveError(at_clip + ": dataset '" + (has_es_joints ? "end_site_offsets" : "end_site_joints") +
                           "' missing (end_site_joints and end_site_offsets go together)");
    if (has_es_joints) {
        const std::vector<std::int32_t> es = archive.read_dataset<std::int32_t>(clip, "end_site_joints", &shape);
        if (shape.size() != 1)
            expect_shape("end_site_joints", shape, {es.size()}, "one joint index per End Site");
        const std::vector<double> eo = archive.read_dataset<double>(clip, "end_site_offsets", &shape);
        expect_shape("end_site_offsets", shape, {es.size(), 3}, "one offset per entry of end_site_joints");
        check_finite("end_site_offsets", eo);
        for (std::size_t e = 0; e < es.size(); ++e) {
            if (es[e] < 0 || static_cast<std::size_t>(es[e]) >= joints)
                throw ArchiveError(at("end_site_joints") + ": entry " + std::to_string(e) + " is " +
                                   std::to_string(es[e]) + ", expected a joint index 0.." + std::to_string(joints - 1));
            BvhJoint& b = m.joints[static_cast<std::size_t>(es[e])];
            if (b.end_site)
                throw ArchiveError(at("end_site_joints") + ": joint " + in_quotes(b.name) + " (index " +
                                   std::to_string(es[e]) + ") has a second End Site");
            b.end_site = std::array<double, 3>{eo[e * 3], eo[e * 3 + 1], eo[e * 3 + 2]};
        }
    }

    if (auto p = hierarchy_problem(m.joints)) throw ArchiveError(at("parents") + ": " + *p);
    for (std::size_t j = 0; j < joints; ++j)
        if (auto p = joint_name_problem(m.joints[j].name))
            throw ArchiveError(at("joint_names") + ": index " + std::to_string(j) + ": " + *p);

    std::vector<double> translations;
    if (any_position) {
        require("translations");
        archive.read_rows<double>(clip, "translations", 0, 0, &shape);
        expect_shape("translations", shape, {frames, joints, 3}, "frames and joints as rotations");
        translations = archive.read_rows<double>(clip, "translations", first, count);
        check_finite("translations", translations);
    }
    QuatArray<double> rotations = archive.rotation_frames<double>(clip, first, count);
    archive.check_rotations(clip, rotations, nullptr, first);
    set_motion_values(m, rotations.data, translations, angles);
    return m;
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
        for (const BvhChannel c : b.channels) rotation[k++] = is_rotation(c);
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
    const std::string file = path.string();
    auto fail = [&](const std::string& what) -> void { throw BvhWriteError(file + ": " + what); };

    const fs::path name = path.filename();
    if (name.empty() || name == "." || name == "..") fail("not a file name");
    std::error_code ec;
    const fs::file_status st = fs::status(path, ec);
    if (fs::exists(st)) {
        if (fs::is_directory(st)) fail("is a directory");
        if (!overwrite) fail("exists (use --force to overwrite)");
    }
    const fs::path dir = path.has_parent_path() ? path.parent_path() : fs::path(".");
    if (!fs::is_directory(dir, ec)) fail("folder '" + dir.string() + "' does not exist");

    TempFile tmp;
    std::random_device rd;
    std::mt19937_64 rng((std::uint64_t{rd()} << 32) ^ rd() ^ static_cast<std::uint64_t>(::getpid()));
    for (int attempt = 0; tmp.fd < 0; ++attempt) {
        std::ostringstream tmp_name;
        tmp_name << '.' << name.string() << ".tmp-" << ::getpid() << '-' << std::hex << rng();
        const fs::path candidate = dir / tmp_name.str();
        const int fd = ::open(candidate.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
        const int err = errno;
        if (fd >= 0) {
            tmp.adopt(candidate, fd);
        } else if (err != EEXIST || attempt >= 8) {
            fail("cannot create the temporary file '" + candidate.string() + "' (" + errno_text(err) + ")");
        }
    }

    for (std::string text; next(text);) {
        for (std::size_t done = 0; done < text.size();) {
            const ssize_t n = ::write(tmp.fd, text.data() + done, text.size() - done);
            if (n < 0) {
                const int err = errno;
                if (err == EINTR) continue;
                fail("cannot write the temporary file '" + tmp.path.string() + "' (" + errno_text(err) + ")");
            }
            done += static_cast<std::size_t>(n);
        }
    }
    // Durable before the rename makes it visible.
    if (::fsync(tmp.fd) != 0) {
        const int err = errno;
        fail("cannot sync the temporary file '" + tmp.path.string() + "' (" + errno_text(err) + ")");
    }
    if (::close(std::exchange(tmp.fd, -1)) != 0) {
        const int err = errno;
        fail("cannot close the temporary file '" + tmp.path.string() + "' (" + errno_text(err) + ")");
    }

    bool placed = false;
    if (!overwrite) {
        // link() fails with EEXIST if the destination appeared meanwhile: no clobbering.
        const int err = ::link(tmp.path.c_str(), path.c_str()) == 0 ? 0 : errno;
        if (err == 0) {
            placed = true;  // the temporary's own name is unlinked by TempFile
        } else if (err == EEXIST) {
            fail("exists (use --force to overwrite)");
        } else if (err != EPERM && err != ENOTSUP && err != EOPNOTSUPP && err != EMLINK && err != ENOSYS) {
            fail("cannot link the temporary file '" + tmp.path.string() + "' to it (" + errno_text(err) + ")");
        } else if (fs::exists(path, ec)) {  // no hard links on this file system: check, then rename
            fail("exists (use --force to overwrite)");
        }
    }
    if (!placed) {
        fs::rename(tmp.path, path, ec);
        if (ec) fail("cannot rename the temporary file '" + tmp.path.string() + "' onto it (" + ec.message() + ")");
        tmp.release();
    }

    // Persist the directory entry (best effort).
    const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (dfd >= 0) {
        ::fsync(dfd);
        ::close(dfd);
    }
}

}  // namespace qlift::io
