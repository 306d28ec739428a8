// The clip codec (io/codec/clip_codec.hpp): stream layout, the closed-loop block coder, and the
// decoder. Compiled with -ffp-contract=off (CMakeLists.txt): every value the decoder computes is
// the same IEEE double on every architecture, and the encoder runs the decoder's own arithmetic.
//
// Stream (little-endian):
//   prefix   magic "QLCS", version u32, header bytes u32, CRC-32 of the header after the prefix
//   header   frames u64, joints u32, block_frames u32, blocks u32, flags u8 (bit 0: float64),
//            bound kind u8, 2 bytes 0, precision_cm, shell_cm, unit_cm, max_angle_deg (f64),
//            then per joint its lever (f32: the step unit, below), its one child's direction
//            (3 x i8, zero: none) and its position axes (u8), then
//            per block its payload bytes u32, CRC-32 u32 and step scale index u8
//   blocks   the payloads, in block order
//
// Steps. A joint's rotation residual (the vector part of conj(prediction) * q, |v| = sin(angle/2))
// is quantized per component with step scale(index + shift) * precision / (lever * sqrt(3)) (the
// lever: the larger of the shell and the joint's longest child bone, in the clip's unit; for a
// joint with one child the components are taken along that bone and across it, and the one along
// it, a turn that moves no child, has the shell as its lever; for the angle bound, half the
// largest angle / sqrt(3)); translations with step scale(index + shift) * 2 * precision / sqrt(3).
// scale(k) = 2^(4 - k/4): the index is chosen per block (rate control: the fewest bytes), the
// shift per frame (the fewest quarter octaves finer that keep the bound on every joint of the
// frame). docs/compression.md explains the method.

#include "io/codec/clip_codec.hpp"

#include <libdeflate.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>

#include "base/unit_norm.hpp"
#include "io/codec/range_coder.hpp"
#include "io/codec/shell_error.hpp"

namespace qlift::io::codec {
namespace {

constexpr std::uint32_t magic = 0x53434C51u;  // "QLCS"
constexpr std::size_t usual_block_frames = 256;
constexpr std::size_t max_block_frames = 4096;
// A block's frames times joints: what one block's decoder holds (about 80 bytes each).
constexpr std::size_t max_block_values = std::size_t(1) << 20;
constexpr std::size_t max_frames = std::size_t(1) << 40;
constexpr std::size_t max_joints = 65535;
constexpr int max_shift = 64;      // finest refinement (quarter octaves) before a frame is stored verbatim
constexpr int max_scale_index = 63;
constexpr int int_bits = 48;       // quantized magnitudes stay below 2^int_bits
constexpr int levels_ctx = 14;     // 0: a block's first frame; 1..12 bisection depth; 13: the last frame
constexpr int activity_ctx = 6;
constexpr int near_ctx = 4;
constexpr std::size_t fixed_header_bytes = 8 + 4 + 4 + 4 + 1 + 1 + 2 + 4 * 8;
constexpr std::size_t max_header_bytes = std::size_t(1) << 28;  // a reader never allocates more for one

// 2^(-k/4) for k = 0..3, then scaled by powers of two: the same doubles everywhere.
constexpr double quarter_octave[4] = {1.0, 0x1.ae89f995ad3adp-1, 0x1.6a09e667f3bcdp-1, 0x1.306fe0a31b715p-1};
constexpr int unit_scale_index = 16;  // scale 1: the steps the bound gives one joint alone
constexpr int scale_count = 128;  // every index + shift a stream can name (max_scale_index + max_shift + 1 fits)
double scale_by_ldexp(int index) { return std::ldexp(quarter_octave[index & 3], unit_scale_index / 4 - (index >> 2)); }
struct ScaleTable {
    double v[scale_count];
    ScaleTable() {
        for (int i = 0; i < scale_count; ++i) v[i] = scale_by_ldexp(i);
    }
};
const ScaleTable scale_table;
double scale_of(int index) { return index < scale_count ? scale_table.v[index] : scale_by_ldexp(index); }

std::uint32_t crc32(const std::uint8_t* p, std::size_t n) { return libdeflate_crc32(0, p, n); }

// ---- little-endian fields -----------------------------------------------------------------
template <class U>
void put(std::vector<std::uint8_t>& out, U v) {
    static_assert(std::is_trivially_copyable_v<U>);
    std::uint8_t b[sizeof(U)];
    std::memcpy(b, &v, sizeof(U));
    if constexpr (std::endian::native == std::endian::big) std::reverse(b, b + sizeof(U));
    out.insert(out.end(), b, b + sizeof(U));
}
template <class U>
U get(const std::uint8_t* p) {
    std::uint8_t b[sizeof(U)];
    std::memcpy(b, p, sizeof(U));
    if constexpr (std::endian::native == std::endian::big) std::reverse(b, b + sizeof(U));
    U v;
    std::memcpy(&v, b, sizeof(U));
    return v;
}

struct Q {
    double w, x, y, z;
};
Q mul(const Q& a, const Q& b) {
    return {a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z, a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
            a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x, a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w};
}
Q conj_mul(const Q& a, const Q& b) { return mul({a.w, -a.x, -a.y, -a.z}, b); }
double dot(const Q& a, const Q& b) { return a.w * b.w + a.x * b.x + a.y * b.y + a.z * b.z; }
Q normalized(const Q& q) {
    const double n = std::sqrt(dot(q, q));
    return {q.w / n, q.x / n, q.y / n, q.z / n};
}
Q neg(const Q& q) { return {-q.w, -q.x, -q.y, -q.z}; }

// Vectors, for the encoder's targets.
struct V3 {
    double x, y, z;
};
V3 add(const V3& a, const V3& b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
V3 sub(const V3& a, const V3& b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
V3 rotate(const Q& q, const V3& v) {  // q v q*, q unit
    const Q r = mul(mul(q, {0, v.x, v.y, v.z}), {q.w, -q.x, -q.y, -q.z});
    return {r.x, r.y, r.z};
}
// The shortest-arc rotation turning direction a into direction b (identity if either is 0).
Q arc(const V3& a, const V3& b) {
    const double na = std::sqrt(a.x * a.x + a.y * a.y + a.z * a.z), nb = std::sqrt(b.x * b.x + b.y * b.y + b.z * b.z);
    if (!(na > 0 && nb > 0)) return {1, 0, 0, 0};
    const V3 u{a.x / na, a.y / na, a.z / na}, v{b.x / nb, b.y / nb, b.z / nb};
    const double c = u.x * v.x + u.y * v.y + u.z * v.z;
    if (c < 0.5) return {1, 0, 0, 0};  // far apart: no correction (only a gross error gets here)
    return normalized({1 + c, u.y * v.z - u.z * v.y, u.z * v.x - u.x * v.z, u.x * v.y - u.y * v.x});
}

// The robust angle between two rotations, 2 atan2(|vec(a* b)|, |w(a* b)|) (encoder side only).
double angle_between(const Q& a, const Q& b) {
    const Q d = conj_mul(a, b);
    return 2 * std::atan2(std::sqrt(d.x * d.x + d.y * d.y + d.z * d.z), std::abs(d.w));
}

// A decoded residual rotation: vector part v (step multiples), w >= 0 completing the unit norm
// (0 where |v| > 1: only arbitrary bytes get there, and the product is normalized anyway).
Q residual(double vx, double vy, double vz) {
    const double s = 1 - (vx * vx + vy * vy + vz * vz);
    return {s > 0 ? std::sqrt(s) : 0.0, vx, vy, vz};
}

// What the header stores per joint: its lever (float32, in the clip's unit) and the direction of
// its one child's bone (int8 components; zero: none, or several children).
struct JointCode {
    float lever = 1;
    std::int8_t axis[3] = {0, 0, 0};
};

// A joint's quantization: three orthonormal directions and a step unit along each (before the
// scale), from the header's fields: one function for the encoder and the decoder.
struct JointSteps {
    double basis[3][3];
    double h[3];
};
struct Steps {
    std::vector<JointSteps> rotation;
    double translation = 0;
};

V3 unit_vector(double x, double y, double z) {
    const double n = std::sqrt(x * x + y * y + z * z);
    return {x / n, y / n, z / n};
}
V3 cross(const V3& a, const V3& b) { return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x}; }

Steps steps_of(const StreamInfo& info, const std::vector<JointCode>& joints) {
    Steps s;
    const double unit = info.bound.unit_cm;
    const double sqrt3 = std::sqrt(3.0);
    s.translation = 2 * (info.bound.precision_cm / unit) / sqrt3;
    s.rotation.resize(info.joints);
    for (std::size_t j = 0; j < info.joints; ++j) {
        JointSteps& js = s.rotation[j];
        const JointCode& code = joints[j];
        double swing, twist;
        if (info.bound.kind == Bound::Kind::shell) {
            // A rotation error of angle e at a joint moves a point at distance L by at most e L; a
            // vector-part error d gives e <= 2 asin(d) ~ 2 d, and a per-component step h gives
            // d <= h sqrt(3) / 2: h = precision / (L sqrt(3)) keeps e L within the precision. A
            // turn about the bone to the joint's one child moves no child, only the joint's own
            // vertices, at the shell: its lever is the shell.
            const double p = info.bound.precision_cm / unit;
            swing = p / (double(code.lever) * sqrt3);
            twist = p / ((info.bound.shell_cm / unit) * sqrt3);
        } else {
            swing = twist = info.bound.max_angle_deg * (3.14159265358979323846 / 360) / sqrt3;
        }
        const bool along = code.axis[0] != 0 || code.axis[1] != 0 || code.axis[2] != 0;
        if (!along || !(twist > swing)) {
            const double id[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
            std::memcpy(js.basis, id, sizeof id);
            js.h[0] = js.h[1] = js.h[2] = swing;
            continue;
        }
        const V3 u = unit_vector(code.axis[0], code.axis[1], code.axis[2]);
        // The coordinate axis least along u, crossed with u: a second direction; the third
        // completes the right-handed frame.
        const double ax = std::abs(u.x), ay = std::abs(u.y), az = std::abs(u.z);
        const V3 k = ax <= ay && ax <= az ? V3{1, 0, 0} : ay <= az ? V3{0, 1, 0} : V3{0, 0, 1};
        const V3 c = cross(u, k);
        const V3 e1 = unit_vector(c.x, c.y, c.z);
        const V3 e2 = cross(u, e1);
        const V3 rows[3] = {u, e1, e2};
        for (int r = 0; r < 3; ++r) js.basis[r][0] = rows[r].x, js.basis[r][1] = rows[r].y, js.basis[r][2] = rows[r].z;
        js.h[0] = twist;
        js.h[1] = js.h[2] = swing;
    }
    return s;
}

// ---- the adaptive models of one block -----------------------------------------------------
// A block starts with every model fresh. Resetting is O(1): each model carries the number of
// the block it was last made fresh for, and is cleared when first used in a newer one.
struct Models {
    using Int = IntModel<int_bits>;
    static constexpr std::size_t rot_count = std::size_t(levels_ctx) * activity_ctx * near_ctx * 3;
    static constexpr std::size_t trans_count = std::size_t(levels_ctx) * activity_ctx * 3;
    Int ints[rot_count + trans_count];
    std::uint32_t epoch_of[rot_count + trans_count] = {};
    std::uint32_t epoch = 0;
    Bit shift[max_shift + 2];

    void reset() {
        if (++epoch == 0) {  // wrapped: clear every stamp once
            std::memset(epoch_of, 0, sizeof epoch_of);
            epoch = 1;
        }
        std::memset(static_cast<void*>(shift), 0, sizeof shift);
    }
    [[gnu::always_inline]] Int& get(std::size_t i) {
        if (epoch_of[i] != epoch) {
            std::memset(static_cast<void*>(&ints[i]), 0, sizeof(Int));  // fresh (range_coder.hpp: Bit)
            epoch_of[i] = epoch;
        }
        return ints[i];
    }
    Int& rot(int level, int activity, int near, int c) {
        return get(((std::size_t(level) * activity_ctx + std::size_t(activity)) * near_ctx + std::size_t(near)) * 3 + std::size_t(c));
    }
    Int& trans(int level, int activity, int c) {
        return get(rot_count + (std::size_t(level) * activity_ctx + std::size_t(activity)) * 3 + std::size_t(c));
    }
};

// Models are large (about 150 KB) and made fresh in O(1): a block coder takes them from a
// per-thread pool and gives them back, instead of allocating and clearing them for every block.
class ModelsLease {
public:
    ModelsLease() {
        auto& pool = free_models();
        if (pool.empty()) {
            m_ = std::make_unique<Models>();
        } else {
            m_ = std::move(pool.back());
            pool.pop_back();
        }
    }
    ~ModelsLease() {
        auto& pool = free_models();
        if (m_ && pool.size() < 8) pool.push_back(std::move(m_));
    }
    ModelsLease(const ModelsLease&) = delete;
    ModelsLease& operator=(const ModelsLease&) = delete;
    Models* operator->() const noexcept { return m_.get(); }

private:
    static std::vector<std::unique_ptr<Models>>& free_models() {
        thread_local std::vector<std::unique_ptr<Models>> pool;
        return pool;
    }
    std::unique_ptr<Models> m_;
};

int activity_of(std::int64_t a) {
    const std::uint64_t m = std::uint64_t(a);
    return m == 0 ? 0 : m == 1 ? 1 : m == 2 ? 2 : m <= 4 ? 3 : m <= 8 ? 4 : 5;
}
std::int64_t mag(std::int64_t v) { return v < 0 ? -v : v; }

// The frame plan of a block: which frames it codes, in order, with their neighbours.
struct Slot {
    std::size_t frame;        // clip frame
    std::size_t a, b;         // the frames it lies between (a = b: a block's first or last frame)
    int sources;              // 0: predicted as the identity (zero); else from src[0 .. sources)
    std::size_t src[4];       // decoded frames it is predicted from
    double weight[4];         // their weights (sum 1)
    int level;                // model context
    enum Kind { first, last, between } kind;
};

// Frames of block `block`: its first frame, then (the last block) the clip's last frame, then
// by bisection every frame between the first and the end anchor (the next block's first frame, or
// the clip's last), coarse to fine. A midpoint m of (a, b) is predicted by the cubic four-point
// rule (-1, 9, 9, -1) / 16 from a - h, a, b, b + h (h = b - a) where both outer frames are
// decoded already, by the quadratic three-point rules (-1, 6, 3) / 8 and (3, 6, -1) / 8 where one
// is, else by the linear scheme's chord (the slerp midpoint; the chord at m's fraction where the
// span is odd).
std::vector<Slot> plan_block(std::size_t frames, std::size_t block_frames, std::size_t block) {
    std::vector<Slot> plan;
    const std::size_t s = block * block_frames;
    const bool last_block = s + block_frames >= frames;
    const std::size_t e = last_block ? frames - 1 : s + block_frames;
    std::vector<bool> known(e - s + 1, false);
    known[0] = known[e - s] = true;  // the first frame, and the end anchor (decoded before any midpoint)
    plan.push_back({s, s, s, 0, {}, {}, 0, Slot::first});
    if (last_block && e > s) plan.push_back({e, s, s, 1, {s}, {1.0}, levels_ctx - 1, Slot::last});
    auto decoded = [&](std::size_t lo, std::size_t h, bool down) {  // lo - h (down) or lo + h, if decoded
        if (down) return lo >= s + h && known[lo - h - s];
        return lo + h <= e && known[lo + h - s];
    };
    std::vector<std::pair<std::size_t, std::size_t>> spans{{s, e}}, next;
    for (int level = 1; !spans.empty(); ++level) {
        next.clear();
        for (auto [a, b] : spans) {
            if (b - a < 2) continue;
            const std::size_t m = a + (b - a) / 2;
            const std::size_t h = b - a;
            Slot slot{m, a, b, 2, {a, b}, {double(b - m) / double(h), double(m - a) / double(h)},
                      std::min(level, levels_ctx - 2), Slot::between};
            if (h % 2 == 0) {
                const bool left = decoded(a, h, true), right = decoded(b, h, false);
                if (left && right) slot = {m, a, b, 4, {a - h, a, b, b + h}, {-1.0 / 16, 9.0 / 16, 9.0 / 16, -1.0 / 16}, slot.level, Slot::between};
                else if (left) slot = {m, a, b, 3, {a - h, a, b}, {-1.0 / 8, 6.0 / 8, 3.0 / 8}, slot.level, Slot::between};
                else if (right) slot = {m, a, b, 3, {a, b, b + h}, {3.0 / 8, 6.0 / 8, -1.0 / 8}, slot.level, Slot::between};
            }
            plan.push_back(slot);
            next.push_back({a, m});
            next.push_back({m, b});
        }
        for (const auto& [a, b] : spans)
            if (b - a >= 2) known[a + (b - a) / 2 - s] = true;
        spans.swap(next);
    }
    return plan;
}

// Where decoded frames of a block live: frames [s, e] of the clip as doubles.
struct Window {
    std::size_t s = 0, joints = 0;
    std::vector<double> rot, trans;  // [(e - s + 1), joints, 4 | 3]
    std::vector<std::uint32_t> mags;  // [(e - s + 1), joints, 6]: |integer| coded for the frame (0: none)
    double* q(std::size_t f) { return &rot[(f - s) * joints * 4]; }
    std::uint32_t* m(std::size_t f) { return &mags[(f - s) * joints * 6]; }
    double* t(std::size_t f) { return &trans[(f - s) * joints * 3]; }
};

// A joint's local translation (io/codec/shell_error.hpp) as a V3.
V3 local_vector(const Skeleton& s, std::size_t j, const double* trans) {
    const std::array<double, 3> t = local_translation(s, j, trans);
    return {t[0], t[1], t[2]};
}

template <class T>
double rounded(double v) {
    return double(T(v));
}

}  // namespace

// ---- encoder --------------------------------------------------------------------------------

bool valid_block_frames(std::size_t block_frames, std::size_t joints) noexcept {
    return std::has_single_bit(block_frames) && block_frames >= 2 && block_frames <= max_block_frames &&
           joints <= max_block_values / block_frames;
}
std::size_t default_block_frames(std::size_t joints) noexcept {
    return std::max<std::size_t>(2, std::min(usual_block_frames, std::bit_floor(max_block_values / std::max<std::size_t>(joints, 1))));
}

struct Encoder::Impl {
    ClipInput clip;
    Skeleton skeleton;  // the metric's (shell bound)
    StreamInfo info;
    std::vector<JointCode> joint_codes;
    Steps steps;
    double bound_units = 0;  // shell: precision in the clip's unit; angle: radians
    double trans_bound = 0;  // largest translation component error (angle bound), clip unit
    double shell_units = 0;
    std::vector<int> only_child;  // per joint: its one child, -1 for none or several
};

namespace {

[[noreturn]] void refuse(const std::string& what) { throw CodecError(what); }

void check_input(const ClipInput& c, const Bound& b) {
    if (c.frames == 0 || c.frames > max_frames) refuse("a clip needs 1 to 2^40 frames, got " + std::to_string(c.frames));
    if (c.joints == 0 || c.joints > max_joints) refuse("a clip needs 1 to 65535 joints, got " + std::to_string(c.joints));
    if (!c.rotations) refuse("no rotations given");
    auto positive = [](double v) { return std::isfinite(v) && v > 0; };
    if (!positive(b.precision_cm)) refuse("the precision must be a finite number > 0 cm");
    if (!positive(b.unit_cm)) refuse("the unit must be a finite number > 0 cm");
    if (b.kind == Bound::Kind::shell && !positive(b.shell_cm)) refuse("the shell distance must be a finite number > 0 cm");
    if (b.kind == Bound::Kind::angle && !(positive(b.max_angle_deg) && b.max_angle_deg <= 90))
        refuse("the largest angle must be a number in (0, 90] degrees");
    const std::size_t n = c.frames * c.joints;
    for (std::size_t i = 0; i < n; ++i) {
        const double* q = c.rotations + 4 * i;
        const double n2 = q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3];
        if (!std::isfinite(n2) || std::abs(std::sqrt(n2) - 1) > unit_tolerance)
            refuse("frame " + std::to_string(i / c.joints) + ", joint " + std::to_string(i % c.joints) +
                   ": a rotation must be finite and unit within 0.001");
    }
    if (c.translations)
        for (std::size_t i = 0; i < 3 * n; ++i)
            if (!std::isfinite(c.translations[i]) || std::abs(c.translations[i]) > 1e12)
                refuse("frame " + std::to_string(i / (3 * c.joints)) + ", joint " +
                       std::to_string(i / 3 % c.joints) + ": a translation must be finite and within 1e12");
}

}  // namespace

Encoder::Encoder(const ClipInput& clip, const Bound& bound, std::size_t block_frames) : impl_(std::make_unique<Impl>()) {
    check_input(clip, bound);
    Impl& m = *impl_;
    m.clip = clip;
    const std::size_t J = clip.joints;
    if (clip.skeleton) {
        const Skeleton& s = *clip.skeleton;
        if (s.parents.size() != J || s.offsets.size() != J || s.position_axes.size() != J)
            refuse("the skeleton has " + std::to_string(s.parents.size()) + " joints, the rotations " + std::to_string(J));
        for (std::size_t j = 0; j < J; ++j) {
            if (s.parents[j] < -1 || s.parents[j] >= int(j))
                refuse("joint " + std::to_string(j) + ": its parent must come before it (got " + std::to_string(s.parents[j]) + ")");
            if (s.position_axes[j] > 7) refuse("joint " + std::to_string(j) + ": position axes must be bits 0-2");
            for (double o : s.offsets[j])
                if (!std::isfinite(o) || std::abs(o) > 1e12) refuse("joint " + std::to_string(j) + ": offsets must be finite");
        }
        m.skeleton = s;
    } else {
        if (bound.kind == Bound::Kind::shell) refuse("the shell bound needs a skeleton (parents and offsets)");
        m.skeleton.parents.assign(J, -1);
        m.skeleton.offsets.assign(J, {0, 0, 0});
        m.skeleton.position_axes.assign(J, clip.translations ? 7 : 0);
    }
    if (!clip.translations)
        std::fill(m.skeleton.position_axes.begin(), m.skeleton.position_axes.end(), std::uint8_t(0));

    StreamInfo& info = m.info;
    info.frames = clip.frames;
    info.joints = J;
    info.block_frames = block_frames ? block_frames : codec::default_block_frames(J);
    if (!valid_block_frames(info.block_frames, J))
        refuse("block_frames must be a power of two in 2 .. 4096, times the joints at most 2^20");
    info.blocks = (clip.frames + info.block_frames - 1) / info.block_frames;
    info.float64 = clip.float64;
    info.bound = bound;
    info.position_axes = m.skeleton.position_axes;

    // Levers. The encoder quantizes each joint towards the local rotation that gives back its
    // original object-space orientation under its parent as decoded (encode_frame), so an
    // orientation error does not travel down the hierarchy: joint a's error e moves its own
    // vertices by at most e * shell and each child (and, rigidly, the child's subtree) by at most
    // e * the child's bone. The lever is the larger of the shell and the longest child bone (each
    // bone at its longest over the clip).
    std::vector<double> levers(J, 1.0);
    m.joint_codes.assign(J, JointCode{});
    if (bound.kind == Bound::Kind::shell) {
        std::vector<double> bone(J, 0.0);
        for (std::size_t j = 0; j < J; ++j) {
            const auto& s = m.skeleton;
            double longest = 0;
            const bool moves = s.position_axes[j] != 0;
            for (std::size_t f = 0; f < (moves ? clip.frames : 1); ++f) {
                double d2 = 0;
                for (int c = 0; c < 3; ++c) {
                    const double v = (s.position_axes[j] >> c & 1) ? clip.translations[(f * J + j) * 3 + c] : s.offsets[j][c];
                    d2 += v * v;
                }
                longest = std::max(longest, d2);
            }
            bone[j] = std::sqrt(longest);
        }
        bool any_bone = false;
        for (std::size_t j = 0; j < J; ++j) any_bone |= m.skeleton.parents[j] >= 0 && bone[j] > 0;
        if (J > 1 && !any_bone) refuse("every bone of the skeleton has zero length: the shell bound needs one (or use a bound on angles)");
        const double shell = bound.shell_cm / bound.unit_cm;
        for (std::size_t j = 0; j < J; ++j) levers[j] = shell;
        m.only_child.assign(J, -1);
        std::vector<int> children(J, 0);
        for (std::size_t j = 0; j < J; ++j) {
            const int p = m.skeleton.parents[j];
            if (p < 0 || bone[j] == 0) continue;
            ++children[std::size_t(p)];
            m.only_child[std::size_t(p)] = children[std::size_t(p)] == 1 ? int(j) : -1;
        }
        for (std::size_t j = 0; j < J; ++j)
            if (children[j] != 1) m.only_child[j] = -1;
        for (std::size_t j = 0; j < J; ++j) {
            const int p = m.skeleton.parents[j];
            if (p >= 0) levers[std::size_t(p)] = std::max(levers[std::size_t(p)], bone[j]);
        }
        m.shell_units = shell;
        // The check keeps a margin for the rounding of any other evaluation of the metric (a few
        // ulps of the skeleton's extent per joint of a chain) and a millionth of the bound.
        double extent = shell;
        for (std::size_t j = 0; j < J; ++j) extent += bone[j];
        const double p = bound.precision_cm / bound.unit_cm;
        m.bound_units = p - (p * 1e-6 + extent * 1e-14);
    } else {
        m.bound_units = bound.max_angle_deg * (3.14159265358979323846 / 180);
        m.trans_bound = bound.precision_cm / bound.unit_cm;
    }
    // The header's joint fields: levers as float32 (rounded up, so the steps stay within the
    // bound's), and the direction of a joint's one child's offset in int8 components.
    for (std::size_t j = 0; j < J; ++j) {
        float l = float(levers[j]);
        if (double(l) < levers[j]) l = std::nextafter(l, std::numeric_limits<float>::infinity());
        m.joint_codes[j].lever = l;
        const int c = bound.kind == Bound::Kind::shell ? m.only_child[j] : -1;
        if (c < 0) continue;
        const auto& o = m.skeleton.offsets[std::size_t(c)];
        const double n = std::sqrt(o[0] * o[0] + o[1] * o[1] + o[2] * o[2]);
        if (!(n > 0)) continue;
        for (int k = 0; k < 3; ++k) m.joint_codes[j].axis[k] = std::int8_t(std::lround(127 * o[k] / n));
    }
    m.steps = steps_of(info, m.joint_codes);
}

Encoder::~Encoder() = default;
Encoder::Encoder(Encoder&&) noexcept = default;
std::size_t Encoder::blocks() const noexcept { return impl_->info.blocks; }

namespace {

// The state shared by the encoder's and the decoder's block coder: the plan, the models, the
// decoded window, the activity of the previous sample of each level and joint.
struct BlockState {
    std::vector<Slot> plan;
    Window win;
    std::vector<std::int64_t> activity;  // [levels_ctx][joints][6]: the last magnitude coded
    ModelsLease models;
    std::vector<Q> orient, orient_dec, pred, input;  // encoder's scratch
    std::vector<V3> pos_dec, bone;
    std::vector<double> pred_t;
    int shift_hint = 0;
    double max_tan_half = 0;  // encoder's statistics
    void reset(std::size_t joints) {
        activity.assign(std::size_t(levels_ctx) * joints * 6, 0);
        shift_hint = 0;
        max_tan_half = 0;
        models->reset();
    }
    std::int64_t& act(int level, std::size_t j, int c) { return activity[(std::size_t(level) * win.joints + j) * 6 + c]; }
};

// A slot's rows in the window, found once per frame: the frames it is predicted from, the
// magnitudes its contexts read and write, the activity of its level.
struct SlotRows {
    int sources = 0;
    const double* q[4] = {};
    const double* t[4] = {};
    double weight[4] = {};
    bool between = false;
    const std::uint32_t* ma = nullptr;  // magnitudes of the frames it lies between (between only)
    const std::uint32_t* mb = nullptr;
    std::uint32_t* mf = nullptr;        // its own
    std::int64_t* act = nullptr;        // [joints][6] of its level
    int level = 0;
};
SlotRows rows_of(BlockState& st, const Slot& s) {
    SlotRows r;
    r.sources = s.sources;
    for (int i = 0; i < s.sources; ++i) {
        r.q[i] = st.win.q(s.src[i]);
        r.t[i] = st.win.t(s.src[i]);
        r.weight[i] = s.weight[i];
    }
    r.between = s.kind == Slot::between;
    if (r.between) {
        r.ma = st.win.m(s.a);
        r.mb = st.win.m(s.b);
        r.mf = st.win.m(s.frame);
    }
    r.act = &st.act(s.level, 0, 0);
    r.level = s.level;
    return r;
}

// The prediction of a slot's joint j from the window (identity / zero for a block's first frame,
// the first frame for the clip's last frame).
Q predicted_rotation(const SlotRows& s, std::size_t j) {
    if (s.sources == 0) return {1, 0, 0, 0};
    const double* a = s.q[0] + 4 * j;
    const Q qa{a[0], a[1], a[2], a[3]};
    if (s.sources == 1) return normalized(qa);
    // Every source in the hemisphere of the first, then the weighted sum, normalized. A sum too
    // short to have a direction (only arbitrary rotations 90 degrees or more apart get there)
    // falls back to the first source.
    // (The first source is in its own hemisphere: qa . qa < 0 never holds, not even for NaN.)
    const double k0 = s.weight[0];
    Q sum{0 + k0 * qa.w, 0 + k0 * qa.x, 0 + k0 * qa.y, 0 + k0 * qa.z};
    for (int i = 1; i < s.sources; ++i) {
        const double* b = s.q[i] + 4 * j;
        Q qb{b[0], b[1], b[2], b[3]};
        if (dot(qa, qb) < 0) qb = neg(qb);
        const double k = s.weight[i];
        sum = {sum.w + k * qb.w, sum.x + k * qb.x, sum.y + k * qb.y, sum.z + k * qb.z};
    }
    if (!(dot(sum, sum) >= 0.25)) return normalized(qa);
    return normalized(sum);
}
double predicted_translation(const SlotRows& s, std::size_t j, int c) {
    double sum = 0;
    for (int i = 0; i < s.sources; ++i) sum += s.weight[i] * s.t[i][3 * j + c];
    return sum;
}

// The decoded value of a rotation from its prediction and quantized residual, as the output
// precision holds it.
template <class T>
void decoded_rotation(const Q& pred, const std::int64_t* n, const JointSteps& js, double scale, double* out) {
    double v[3] = {0, 0, 0};
    for (int k = 0; k < 3; ++k) {
        const double a = double(n[k]) * (scale * js.h[k]);
        for (int c = 0; c < 3; ++c) v[c] += a * js.basis[k][c];
    }
    const Q r = residual(v[0], v[1], v[2]);
    const Q q = normalized(mul(pred, r));
    out[0] = rounded<T>(q.w);
    out[1] = rounded<T>(q.x);
    out[2] = rounded<T>(q.y);
    out[3] = rounded<T>(q.z);
}

// The model integer c (0-2 rotation, 3-5 translation) of joint j of a slot is coded with: its
// level, the magnitude of the joint's last integer c at that level (activity), and the larger
// magnitude of integer c at the two frames the slot lies between (where they were coded by
// bisection: the local motion at the coarser level).
int near_of(std::uint32_t m) { return m == 0 ? 0 : m <= 2 ? 1 : m <= 8 ? 2 : 3; }
[[gnu::always_inline]] inline IntModel<int_bits>& model_for(BlockState& st, const SlotRows& r, std::size_t j, int c) {
    const std::size_t i = 6 * j + std::size_t(c);
    const std::int64_t a = r.act[i];
    const std::uint32_t near = r.between ? std::max(r.ma[i], r.mb[i]) : 0;
    return c < 3 ? st.models->rot(r.level, activity_of(a), near_of(near), c) : st.models->trans(r.level, activity_of(a), c - 3);
}
[[gnu::always_inline]] inline void record(const SlotRows& r, std::size_t j, int c, std::int64_t n) {
    const std::size_t i = 6 * j + std::size_t(c);
    r.act[i] = mag(n);
    if (r.between) r.mf[i] = std::uint32_t(std::min<std::int64_t>(mag(n), 1 << 30));
}

// Makes the window of block `block`'s first frame alone (a block's end anchor is the next
// block's first frame, which is coded with fresh models and predicted from nothing).
void open_first(const StreamInfo& info, std::size_t block, BlockState& st) {
    const std::size_t s = block * info.block_frames;
    st.plan = {Slot{s, s, s, 0, {}, {}, 0, Slot::first}};
    st.win.s = s;
    st.win.joints = info.joints;
    st.win.rot.assign(info.joints * 4, 0.0);
    st.win.trans.assign(info.joints * 3, 0.0);
    st.win.mags.assign(info.joints * 6, 0);
    st.reset(info.joints);
}

// Makes the window of block `block`: frames [s, e], e the end anchor. The plan is kept when it
// is already the block's (the encoder's rate control codes a block several times). Decoded
// values are not cleared: the plan writes every frame before any prediction reads it. The
// magnitudes are, since the context of a midpoint reads those of the frames it lies between,
// and a block's first frame and its end anchor have none.
void open_block(const StreamInfo& info, std::size_t block, BlockState& st) {
    const std::size_t s = block * info.block_frames;
    const std::size_t e = std::min(info.frames - 1, s + info.block_frames);
    if (st.plan.empty() || st.plan.front().frame != s || st.win.joints != info.joints)
        st.plan = plan_block(info.frames, info.block_frames, block);
    st.win.s = s;
    st.win.joints = info.joints;
    st.win.rot.resize((e - s + 1) * info.joints * 4);
    st.win.trans.resize((e - s + 1) * info.joints * 3);
    st.win.mags.assign((e - s + 1) * info.joints * 6, 0);
    st.reset(info.joints);
}

}  // namespace


namespace {

// Codes one frame of a block (slot) with steps scaled by `scale`: quantizes it, decodes it as
// the decoder will (into the window), checks the bound on what was decoded and redoes the frame
// with finer steps until it holds (or stores it verbatim). rc may be a scratch coder.
template <class T>
void encode_frame(const Encoder::Impl& m, const Slot& slot, int scale_index, BlockState& st, RangeEncoder& rc,
                  EncodeStats& stats, const ObjectPose& original, ObjectPose& decoded, std::vector<std::int64_t>& n) {
    const std::size_t J = m.info.joints;
    const auto& axes = m.info.position_axes;
    const bool shell = m.info.bound.kind == Bound::Kind::shell;
    const std::size_t f = slot.frame;
    const double* q_in = m.clip.rotations + f * J * 4;
    const double* t_in = m.clip.translations ? m.clip.translations + f * J * 3 : nullptr;
    double* q_out = st.win.q(f);
    double* t_out = st.win.t(f);
    n.resize(J * 6);
    std::vector<Q>& orient = st.orient;          // original object-space orientations
    std::vector<Q>& orient_dec = st.orient_dec;  // decoded ones
    std::vector<V3>& pos_dec = st.pos_dec;       // decoded object-space positions
    orient.resize(J);
    orient_dec.resize(J);
    pos_dec.resize(J);
    // What does not depend on the steps, once for every shift tried: the predictions and the
    // normalized input.
    std::vector<Q>& pred_of = st.pred;
    std::vector<Q>& input = st.input;
    std::vector<double>& pred_t = st.pred_t;
    pred_of.resize(J);
    input.resize(J);
    pred_t.assign(J * 3, 0.0);
    const SlotRows rows = rows_of(st, slot);
    for (std::size_t j = 0; j < J; ++j) {
        pred_of[j] = predicted_rotation(rows, j);
        input[j] = normalized({q_in[4 * j], q_in[4 * j + 1], q_in[4 * j + 2], q_in[4 * j + 3]});
        for (int c = 0; c < 3; ++c)
            if (axes[j] >> c & 1) pred_t[3 * j + c] = predicted_translation(rows, j, c);
    }
    std::vector<V3>& bone = st.bone;  // shell: a joint's one child's original bone in object space
    if (shell) {
        decoded.m.resize(J * 9);
        decoded.p.resize(J * 3);
        bone.resize(J);
        for (std::size_t j = 0; j < J; ++j) {
            const int p = m.skeleton.parents[j];
            orient[j] = p < 0 ? input[j] : mul(orient[std::size_t(p)], input[j]);
            const int c = m.only_child[j];
            if (c >= 0) bone[j] = rotate(orient[j], local_vector(m.skeleton, std::size_t(c), t_in));
        }
    }
    // The search for the coarsest steps that keep the bound starts a little below the previous
    // frame's (the encoder's choice only: the decoder reads the shift as coded).
    int shift = std::max(0, st.shift_hint - 2);
    bool exact = false;
    double worst = 0;  // the frame's largest error as checked (shell: vertex; angle: translation)
    for (;; ++shift) {
        if (shift > max_shift) {
            exact = true;
            break;
        }
        bool representable = true;
        // The bound is checked joint by joint as each is decided (its ancestors' are by then):
        // a shift that fails stops at the first joint it fails on.
        bool holds = true;
        worst = 0;
        for (std::size_t j = 0; j < J && representable && holds; ++j) {
            const double ht = scale_of(scale_index + shift) * m.steps.translation;
            for (int c = 0; c < 3; ++c) {
                n[6 * j + 3 + c] = 0;
                t_out[3 * j + c] = 0;
                if (!(axes[j] >> c & 1)) continue;
                const double p = pred_t[3 * j + c];
                const double k = std::nearbyint((t_in[3 * j + c] - p) / ht);
                if (!(std::abs(k) < 0x1p46)) representable = false;
                n[6 * j + 3 + c] = representable ? std::int64_t(k) : 0;
                t_out[3 * j + c] = p + double(n[6 * j + 3 + c]) * ht;
            }
            const Q pred = pred_of[j];
            Q q = input[j];
            const int p = shell ? m.skeleton.parents[j] : -1;
            if (shell) {
                // The target: the local rotation that restores the joint's original object-space
                // orientation under its parent as decoded, conj(decoded O_p) * O_p * q; for a
                // joint with one child, turned further so that the child's decoded position
                // comes back to its original place (cancelling the position error the joint
                // inherited: perpendicular to the bone, by the shortest arc).
                const Q& o = orient[j];
                const V3 local = local_vector(m.skeleton, j, t_out);
                pos_dec[j] = p < 0 ? local : add(pos_dec[std::size_t(p)], rotate(orient_dec[std::size_t(p)], local));
                Q target = o;
                const int c = m.only_child[j];
                if (c >= 0) {
                    const V3 drift = sub(pos_dec[j], {original.p[3 * j], original.p[3 * j + 1], original.p[3 * j + 2]});
                    target = mul(arc(bone[j], sub(bone[j], drift)), o);
                }
                q = p < 0 ? target : normalized(conj_mul(orient_dec[std::size_t(p)], target));
            }
            if (dot(pred, q) < 0) q = neg(q);
            const Q r = conj_mul(pred, q);
            const double scale = scale_of(scale_index + shift);
            const JointSteps& js = m.steps.rotation[j];
            for (int k = 0; k < 3; ++k) {
                const double along = r.x * js.basis[k][0] + r.y * js.basis[k][1] + r.z * js.basis[k][2];
                // Rounded a little towards zero (0.45 instead of 0.5: measured 1% fewer bytes; the
                // check still holds every frame to the bound).
                const double x = along / (scale * js.h[k]);
                const double i = std::copysign(std::floor(std::abs(x) + 0.45), x);
                if (!(std::abs(i) < 0x1p46)) representable = false;
                n[6 * j + k] = representable ? std::int64_t(i) : 0;
            }
            decoded_rotation<T>(pred, &n[6 * j], js, scale, q_out + 4 * j);
            if (!representable) break;
            if (shell) {
                const Q d = normalized({q_out[4 * j], q_out[4 * j + 1], q_out[4 * j + 2], q_out[4 * j + 3]});
                orient_dec[j] = p < 0 ? d : mul(orient_dec[std::size_t(p)], d);
                // The bound on this joint, as decoded.
                object_pose_of(m.skeleton, j, q_out, t_out, decoded);
                const double e = vertex_error(original, decoded, j, m.shell_units);
                worst = std::max(worst, e);
                holds = e <= m.bound_units;
            } else {
                const Q a{q_in[4 * j], q_in[4 * j + 1], q_in[4 * j + 2], q_in[4 * j + 3]};
                const Q b{q_out[4 * j], q_out[4 * j + 1], q_out[4 * j + 2], q_out[4 * j + 3]};
                holds = angle_between(normalized(a), normalized(b)) <= m.bound_units;
                for (int c = 0; c < 3 && holds; ++c)
                    if (axes[j] >> c & 1) {
                        const double e = std::abs(t_out[3 * j + c] - t_in[3 * j + c]);
                        worst = std::max(worst, e);
                        holds = e <= m.trans_bound;
                    }
            }
        }
        if (representable && holds) break;
    }
    // The frame's shift in unary (max_shift + 1: verbatim), then its integers or its values.
    st.shift_hint = exact ? 0 : shift;
    const int code = exact ? max_shift + 1 : shift;
    for (int i = 0; i < code; ++i) rc.bit(st.models->shift[i], 1);
    if (code < max_shift + 1) rc.bit(st.models->shift[code], 0);
    if (exact) {
        for (std::size_t j = 0; j < J; ++j) {
            for (int c = 0; c < 4; ++c) {
                const T v = T(q_in[4 * j + c]);
                if constexpr (sizeof(T) == 4) rc.direct(std::bit_cast<std::uint32_t>(v), 32);
                else rc.direct(std::bit_cast<std::uint64_t>(v), 64);
                q_out[4 * j + c] = double(v);
            }
            for (int c = 0; c < 3; ++c) {
                t_out[3 * j + c] = 0;
                if (!(axes[j] >> c & 1)) continue;
                rc.direct(std::bit_cast<std::uint64_t>(t_in[3 * j + c]), 64);
                t_out[3 * j + c] = t_in[3 * j + c];
            }
        }
        ++stats.exact_frames;
    } else {
        if (shift > 0) ++stats.refined_frames;
        for (std::size_t j = 0; j < J; ++j)
            for (int c = 0; c < 6; ++c) {
                if (c >= 3 && !(axes[j] >> (c - 3) & 1)) continue;
                model_for(st, rows, j, c).encode(rc, n[6 * j + c]);
                record(rows, j, c, n[6 * j + c]);
            }
    }
    // What the decoder will output, measured: the largest error the check saw, and the largest
    // local rotation error as tan(angle / 2) = |vec(a* b)| / |w(a* b)| (2 atan of it once a block).
    if (!exact) stats.max_error_cm = std::max(stats.max_error_cm, worst * m.info.bound.unit_cm);
    for (std::size_t j = 0; j < J && !exact; ++j) {
        const Q a{q_in[4 * j], q_in[4 * j + 1], q_in[4 * j + 2], q_in[4 * j + 3]};
        const Q b{q_out[4 * j], q_out[4 * j + 1], q_out[4 * j + 2], q_out[4 * j + 3]};
        const Q d = conj_mul(a, b);
        const double v = std::sqrt(d.x * d.x + d.y * d.y + d.z * d.z), w = std::abs(d.w);
        st.max_tan_half = std::max(st.max_tan_half, w > 0 ? v / w : std::numeric_limits<double>::infinity());
    }
}

// The scale a block's first frame is coded with: fixed, so that the previous block (whose end
// anchor it is) knows its decoded value without knowing this block's rate control.
constexpr int first_frame_scale_index = unit_scale_index + 4;

// The original object-space poses of a block's frames (shell bound), made once for every rate
// control try.
class OriginalPoses {
public:
    OriginalPoses(const Encoder::Impl& m, std::size_t first, std::size_t count)
        : m_(m), first_(first), poses_(count), made_(count, false) {}
    const ObjectPose& at(std::size_t f) {
        const std::size_t i = f - first_;
        if (!made_[i] && m_.info.bound.kind == Bound::Kind::shell) {
            const std::size_t J = m_.info.joints;
            object_pose(m_.skeleton, m_.clip.rotations + f * J * 4, m_.clip.translations ? m_.clip.translations + f * J * 3 : nullptr,
                        poses_[i]);
            made_[i] = true;
        }
        return poses_[i];
    }

private:
    const Encoder::Impl& m_;
    std::size_t first_;
    std::vector<ObjectPose> poses_;
    std::vector<bool> made_;
};

template <class T>
std::vector<std::uint8_t> encode_block_with(const Encoder::Impl& m, std::size_t block, int scale_index, BlockState& st,
                                            const BlockState* anchor, OriginalPoses& originals, EncodeStats& stats) {
    const std::size_t J = m.info.joints;
    open_block(m.info, block, st);
    if (anchor) {
        const std::size_t e = anchor->win.s;
        std::copy_n(anchor->win.rot.data(), J * 4, st.win.q(e));
        std::copy_n(anchor->win.trans.data(), J * 3, st.win.t(e));
    }
    ObjectPose decoded;
    std::vector<std::int64_t> n;
    std::vector<std::uint8_t> out;
    RangeEncoder rc(out);
    for (const Slot& slot : st.plan)
        encode_frame<T>(m, slot, slot.kind == Slot::first ? first_frame_scale_index : scale_index, st, rc, stats,
                        originals.at(slot.frame), decoded, n);
    stats.max_angle_deg = 2 * std::atan(st.max_tan_half) * (180 / 3.14159265358979323846);
    rc.finish();
    return out;
}

template <class T>
EncodedBlock encode_block_best(const Encoder::Impl& m, std::size_t block) {
    BlockState st, next;
    // The end anchor, as the next block's decoder gives it: that block's first frame, coded with
    // fresh models at a fixed scale, so the same for every try below.
    const bool anchored = block + 1 < m.info.blocks;
    if (anchored) {
        open_first(m.info, block + 1, next);
        std::vector<std::uint8_t> scratch;
        RangeEncoder rc(scratch);
        EncodeStats ignored;
        OriginalPoses anchor_pose(m, next.plan[0].frame, 1);
        ObjectPose decoded;
        std::vector<std::int64_t> n;
        encode_frame<T>(m, next.plan[0], first_frame_scale_index, next, rc, ignored, anchor_pose.at(next.plan[0].frame), decoded, n);
    }
    const std::size_t s = block * m.info.block_frames;
    OriginalPoses originals(m, s, std::min(m.info.frames - 1, s + m.info.block_frames) - s + 1);
    // Rate control: the scale index with the fewest bytes, by a descent from the bound's own
    // steps (unit_scale_index) towards coarser or finer ones, whichever gains; each try a full
    // closed-loop encode of the block.
    auto attempt = [&](int index, EncodeStats& stats) {
        return encode_block_with<T>(m, block, index, st, anchored ? &next : nullptr, originals, stats);
    };
    EncodedBlock best;
    int best_index = unit_scale_index;
    best.bytes = attempt(best_index, best.stats);
    for (int direction : {-1, 1}) {
        bool moved = false;
        for (int index = best_index + direction; index >= 0 && index <= max_scale_index; index += direction) {
            EncodeStats stats;
            auto bytes = attempt(index, stats);
            if (bytes.size() >= best.bytes.size()) break;
            best.bytes = std::move(bytes);
            best.stats = stats;
            best_index = index;
            moved = true;
        }
        if (moved) break;
    }
    best.bytes.push_back(std::uint8_t(best_index));  // carried to assemble(), not into the payload
    return best;
}

}  // namespace

EncodedBlock Encoder::encode_block(std::size_t block) const {
    if (block >= impl_->info.blocks) refuse("block " + std::to_string(block) + " of " + std::to_string(impl_->info.blocks));
    return impl_->info.float64 ? encode_block_best<double>(*impl_, block) : encode_block_best<float>(*impl_, block);
}

std::vector<std::uint8_t> Encoder::assemble(std::vector<EncodedBlock>&& blocks, EncodeStats* stats) const {
    const Impl& m = *impl_;
    const StreamInfo& info = m.info;
    if (blocks.size() != info.blocks) refuse("assemble needs every block");
    std::vector<std::uint8_t> h;
    put<std::uint64_t>(h, info.frames);
    put<std::uint32_t>(h, std::uint32_t(info.joints));
    put<std::uint32_t>(h, std::uint32_t(info.block_frames));
    put<std::uint32_t>(h, std::uint32_t(info.blocks));
    put<std::uint8_t>(h, info.float64 ? 1 : 0);
    put<std::uint8_t>(h, info.bound.kind == Bound::Kind::shell ? 0 : 1);
    put<std::uint16_t>(h, 0);
    put<double>(h, info.bound.precision_cm);
    put<double>(h, info.bound.shell_cm);
    put<double>(h, info.bound.unit_cm);
    put<double>(h, info.bound.max_angle_deg);
    for (std::size_t j = 0; j < info.joints; ++j) {
        put<float>(h, m.joint_codes[j].lever);
        for (int k = 0; k < 3; ++k) put<std::int8_t>(h, m.joint_codes[j].axis[k]);
        put<std::uint8_t>(h, info.position_axes[j]);
    }
    EncodeStats total;
    for (auto& b : blocks) {
        if (b.bytes.empty()) refuse("an empty block");
        const std::uint8_t index = b.bytes.back();
        b.bytes.pop_back();
        if (b.bytes.size() > 0xFFFFFFFFu) refuse("a block over 4 GiB");
        put<std::uint32_t>(h, std::uint32_t(b.bytes.size()));
        put<std::uint32_t>(h, crc32(b.bytes.data(), b.bytes.size()));
        put<std::uint8_t>(h, index);
        total.max_error_cm = std::max(total.max_error_cm, b.stats.max_error_cm);
        total.max_angle_deg = std::max(total.max_angle_deg, b.stats.max_angle_deg);
        total.refined_frames += b.stats.refined_frames;
        total.exact_frames += b.stats.exact_frames;
    }
    std::vector<std::uint8_t> out;
    put<std::uint32_t>(out, magic);
    put<std::uint32_t>(out, stream_version);
    put<std::uint32_t>(out, std::uint32_t(prefix_bytes + h.size()));
    put<std::uint32_t>(out, crc32(h.data(), h.size()));
    out.insert(out.end(), h.begin(), h.end());
    for (const auto& b : blocks) out.insert(out.end(), b.bytes.begin(), b.bytes.end());
    if (stats) *stats = total;
    return out;
}

std::vector<std::uint8_t> encode(const ClipInput& clip, const Bound& bound, EncodeStats* stats) {
    Encoder e(clip, bound);
    std::vector<EncodedBlock> blocks;
    blocks.reserve(e.blocks());
    for (std::size_t b = 0; b < e.blocks(); ++b) blocks.push_back(e.encode_block(b));
    return e.assemble(std::move(blocks), stats);
}

// ---- decoder --------------------------------------------------------------------------------

std::size_t header_size(std::span<const std::uint8_t> prefix) {
    if (prefix.size() < prefix_bytes) refuse("a stream of " + std::to_string(prefix.size()) + " bytes is shorter than its prefix");
    if (get<std::uint32_t>(prefix.data()) != magic) refuse("not a qlift clip stream (no 'QLCS' at its start)");
    const auto version = get<std::uint32_t>(prefix.data() + 4);
    if (version != stream_version)
        refuse("stream version " + std::to_string(version) + " (this qlift reads version " + std::to_string(stream_version) + ")");
    const std::size_t n = get<std::uint32_t>(prefix.data() + 8);
    // The smallest header: one joint, one block; the largest: max_joints, max_frames / 2.
    constexpr std::size_t fixed = prefix_bytes + fixed_header_bytes;
    if (n < fixed + 9 + 9 || n > max_header_bytes)
        refuse("a stream header of " + std::to_string(n) + " bytes is out of bounds");
    return n;
}

StreamReader::StreamReader(std::span<const std::uint8_t> header) {
    const std::size_t n = header_size(header);
    if (header.size() < n) refuse("the stream ends inside its header (" + std::to_string(header.size()) + " of " + std::to_string(n) + " bytes)");
    const std::uint8_t* p = header.data();
    if (crc32(p + prefix_bytes, n - prefix_bytes) != get<std::uint32_t>(p + 12)) refuse("the stream header's checksum does not match");
    std::size_t at = prefix_bytes;
    auto take = [&](std::size_t k) {
        if (at + k > n) refuse("the stream header is shorter than its fields");
        const std::uint8_t* q = p + at;
        at += k;
        return q;
    };
    StreamInfo& info = info_;
    info.frames = get<std::uint64_t>(take(8));
    info.joints = get<std::uint32_t>(take(4));
    info.block_frames = get<std::uint32_t>(take(4));
    info.blocks = get<std::uint32_t>(take(4));
    const std::uint8_t flags = *take(1);
    const std::uint8_t kind = *take(1);
    take(2);
    info.bound.precision_cm = get<double>(take(8));
    info.bound.shell_cm = get<double>(take(8));
    info.bound.unit_cm = get<double>(take(8));
    info.bound.max_angle_deg = get<double>(take(8));
    if (info.frames == 0 || info.frames > max_frames) refuse("the stream's frame count " + std::to_string(info.frames) + " is out of bounds");
    if (info.joints == 0 || info.joints > max_joints) refuse("the stream's joint count " + std::to_string(info.joints) + " is out of bounds");
    if (!valid_block_frames(info.block_frames, info.joints))
        refuse("the stream's block length " + std::to_string(info.block_frames) +
               " is not a power of two in 2 .. 4096 with at most 2^20 values a block");
    if (info.blocks != (info.frames + info.block_frames - 1) / info.block_frames) refuse("the stream's block count does not match its frames");
    if (flags > 1 || kind > 1) refuse("the stream's flags are unknown");
    info.float64 = flags & 1;
    info.bound.kind = kind == 0 ? Bound::Kind::shell : Bound::Kind::angle;
    auto sane = [](double v) { return std::isfinite(v) && v >= 1e-12 && v <= 1e12; };
    if (!sane(info.bound.precision_cm) || !sane(info.bound.unit_cm) ||
        (info.bound.kind == Bound::Kind::shell ? !sane(info.bound.shell_cm)
                                               : !(info.bound.max_angle_deg > 0 && info.bound.max_angle_deg <= 90)))
        refuse("the stream's bound is out of bounds");
    if (n != prefix_bytes + fixed_header_bytes + info.joints * 8 + info.blocks * 9) refuse("the stream header's length does not match its fields");
    levers_.resize(info.joints);
    axes_.resize(3 * info.joints);
    info.position_axes.resize(info.joints);
    for (std::size_t j = 0; j < info.joints; ++j) {
        levers_[j] = get<float>(take(4));
        if (!sane(levers_[j])) refuse("joint " + std::to_string(j) + "'s lever in the stream is out of bounds");
        for (int k = 0; k < 3; ++k) axes_[3 * j + std::size_t(k)] = get<std::int8_t>(take(1));
        info.position_axes[j] = *take(1);
        if (info.position_axes[j] > 7) refuse("joint " + std::to_string(j) + "'s position axes in the stream are out of bounds");
    }
    block_offsets_.resize(info.blocks + 1);
    block_crcs_.resize(info.blocks);
    block_scales_.resize(info.blocks);
    block_offsets_[0] = n;
    for (std::size_t b = 0; b < info.blocks; ++b) {
        const std::uint32_t size = get<std::uint32_t>(take(4));
        block_crcs_[b] = get<std::uint32_t>(take(4));
        const std::uint8_t index = *take(1);
        if (index > max_scale_index || size < 5) refuse("block " + std::to_string(b) + "'s fields in the stream are out of bounds");
        block_scales_[b] = index;
        block_offsets_[b + 1] = block_offsets_[b] + size;
    }
    info.header_bytes = n;
    info.stream_bytes = block_offsets_[info.blocks];
}

std::pair<std::size_t, std::size_t> StreamReader::bytes_for(std::size_t first, std::size_t count) const {
    if (count == 0 || first >= info_.frames || count > info_.frames - first)
        refuse("frames " + std::to_string(first) + " + " + std::to_string(count) + " of " + std::to_string(info_.frames));
    const std::size_t b0 = first / info_.block_frames;
    const std::size_t b1 = (first + count - 1) / info_.block_frames;
    return {block_offsets_[b0], block_offsets_[std::min(b1 + 2, info_.blocks)]};
}

namespace {

struct DecodeContext {
    const StreamInfo& info;
    const Steps& steps;
};

template <class T>
void decode_frame(const DecodeContext& d, const Slot& slot, int scale_index, BlockState& st, RangeDecoder& rc,
                  std::vector<std::int64_t>& n) {
    const std::size_t J = d.info.joints;
    const auto& axes = d.info.position_axes;
    double* q_out = st.win.q(slot.frame);
    double* t_out = st.win.t(slot.frame);
    int shift = 0;
    while (shift < max_shift + 1 && rc.bit(st.models->shift[shift])) ++shift;
    if (shift == max_shift + 1) {
        for (std::size_t j = 0; j < J; ++j) {
            double n2 = 0;
            for (int c = 0; c < 4; ++c) {
                double v;
                if constexpr (sizeof(T) == 4) v = std::bit_cast<float>(std::uint32_t(rc.direct(32)));
                else v = std::bit_cast<double>(rc.direct(64));
                q_out[4 * j + c] = v;
                n2 += v * v;
            }
            if (!(std::abs(std::sqrt(n2) - 1) <= unit_tolerance)) refuse("a verbatim rotation in the stream is not unit within 0.001");
            for (int c = 0; c < 3; ++c) {
                t_out[3 * j + c] = 0;
                if (!(axes[j] >> c & 1)) continue;
                const double v = std::bit_cast<double>(rc.direct(64));
                if (!std::isfinite(v)) refuse("a verbatim translation in the stream is not finite");
                t_out[3 * j + c] = v;
            }
        }
        return;
    }
    n.resize(J * 6);
    const SlotRows rows = rows_of(st, slot);
    for (std::size_t j = 0; j < J; ++j) {
        std::int64_t* nj = &n[6 * j];
        for (int c = 0; c < 3; ++c) {
            nj[c] = model_for(st, rows, j, c).decode(rc);
            record(rows, j, c, nj[c]);
        }
        nj[3] = nj[4] = nj[5] = 0;
        if (axes[j] == 0) continue;
        for (int c = 3; c < 6; ++c) {
            if (!(axes[j] >> (c - 3) & 1)) continue;
            nj[c] = model_for(st, rows, j, c).decode(rc);
            record(rows, j, c, nj[c]);
        }
    }
    const double ht = scale_of(scale_index + shift) * d.steps.translation;
    for (std::size_t j = 0; j < J; ++j) {
        const Q pred = predicted_rotation(rows, j);
        decoded_rotation<T>(pred, &n[6 * j], d.steps.rotation[j], scale_of(scale_index + shift), q_out + 4 * j);
        for (int c = 0; c < 3; ++c) {
            t_out[3 * j + c] = 0;
            if (!(axes[j] >> c & 1)) continue;
            t_out[3 * j + c] = predicted_translation(rows, j, c) + double(n[6 * j + 3 + c]) * ht;
        }
    }
}

}  // namespace

template <class S, class T>
void StreamReader::decode_as(std::span<const std::uint8_t> bytes, std::size_t begin, std::size_t first, std::size_t count,
                             T* rotations, double* translations) const {
    const auto [need_begin, need_end] = bytes_for(first, count);
    if (begin > need_begin || bytes.size() < need_end - begin)
        refuse("the stream ends early: frames " + std::to_string(first) + " + " + std::to_string(count) + " need bytes " +
               std::to_string(need_begin) + " to " + std::to_string(need_end));
    const StreamInfo& info = info_;
    const std::size_t J = info.joints;
    std::vector<JointCode> codes(J);
    for (std::size_t j = 0; j < J; ++j) {
        codes[j].lever = levers_[j];
        for (int k = 0; k < 3; ++k) codes[j].axis[k] = axes_[3 * j + std::size_t(k)];
    }
    const Steps steps = steps_of(info, codes);
    const DecodeContext d{info, steps};
    auto payload = [&](std::size_t b) {
        const std::uint8_t* p = bytes.data() + (block_offsets_[b] - begin);
        const std::size_t size = block_offsets_[b + 1] - block_offsets_[b];
        if (crc32(p, size) != block_crcs_[b]) refuse("block " + std::to_string(b) + " of the stream fails its checksum");
        return std::pair{p, size};
    };
    BlockState st, next;
    std::vector<std::int64_t> n;
    const std::size_t b0 = first / info.block_frames, b1 = (first + count - 1) / info.block_frames;
    for (std::size_t b = b0; b <= b1; ++b) {
        const auto [p, size] = payload(b);  // checked before anything is allocated
        if (b + 1 < info.blocks) {
            const auto [p_next, size_next] = payload(b + 1);
            open_block(info, b, st);
            open_first(info, b + 1, next);
            RangeDecoder rc(p_next, size_next);
            decode_frame<S>(d, next.plan[0], first_frame_scale_index, next, rc, n);
            if (rc.overrun()) refuse("block " + std::to_string(b + 1) + " of the stream is truncated");
            const std::size_t e = next.win.s;
            std::copy_n(next.win.q(e), J * 4, st.win.q(e));
            std::copy_n(next.win.t(e), J * 3, st.win.t(e));
        } else {
            open_block(info, b, st);
        }
        RangeDecoder rc(p, size);
        for (const Slot& slot : st.plan)
            decode_frame<S>(d, slot, slot.kind == Slot::first ? first_frame_scale_index : int(block_scales_[b]), st, rc, n);
        if (rc.overrun()) refuse("block " + std::to_string(b) + " of the stream is truncated");
        const std::size_t s = b * info.block_frames;
        const std::size_t from = std::max(s, first), to = std::min({s + info.block_frames, info.frames, first + count});
        for (std::size_t f = from; f < to; ++f) {
            const double* q = st.win.q(f);
            T* out = rotations + (f - first) * J * 4;
            for (std::size_t i = 0; i < J * 4; ++i) out[i] = T(q[i]);
            if (translations) std::copy_n(st.win.t(f), J * 3, translations + (f - first) * J * 3);
        }
    }
}

template <class T>
void StreamReader::decode(std::span<const std::uint8_t> bytes, std::size_t begin, std::size_t first, std::size_t count,
                          T* rotations, double* translations) const {
    // The decoder's state is the stream's precision whatever the output's.
    if (info_.float64) decode_as<double>(bytes, begin, first, count, rotations, translations);
    else decode_as<float>(bytes, begin, first, count, rotations, translations);
}

template void StreamReader::decode<float>(std::span<const std::uint8_t>, std::size_t, std::size_t, std::size_t, float*, double*) const;
template void StreamReader::decode<double>(std::span<const std::uint8_t>, std::size_t, std::size_t, std::size_t, double*, double*) const;

template <class T>
void decode(std::span<const std::uint8_t> stream, T* rotations, double* translations) {
    const StreamReader r(stream);
    if (stream.size() < r.info().stream_bytes)
        refuse("the stream ends early (" + std::to_string(stream.size()) + " of " + std::to_string(r.info().stream_bytes) + " bytes)");
    r.decode<T>(stream, 0, 0, r.info().frames, rotations, translations);
}
template void decode<float>(std::span<const std::uint8_t>, float*, double*);
template void decode<double>(std::span<const std::uint8_t>, double*, double*);

}  // namespace qlift::io::codec
