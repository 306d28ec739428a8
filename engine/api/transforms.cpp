// decompose / reconstruct / denoise over strided views (engine/api/qlift.hpp): check the contract,
// transpose into the engine's planes, transform, gather the bands back out.

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <string>

#include "engine/api/detail/errors.hpp"
#include "engine/api/detail/denoise_options.hpp"
#include "engine/api/detail/unit_check.hpp"
#include "engine/denoise/denoise.hpp"
#include "engine/interleaved/transpose.hpp"
#include "engine/interleaved/fused.hpp"
#include "engine/transform/planes.hpp"
#include "engine/api/qlift.hpp"
#include "engine/transform/transform.hpp"

namespace qlift {
namespace {

// |n - 1| <= tol  <=>  -2 tol + tol^2 <= n^2 - 1 <= 2 tol + tol^2: squared norms this close to 1
// pass without a square root; the rest are decided as io/archive_schema.hpp decides them.
constexpr double kInside = 2 * unit_tolerance - unit_tolerance * unit_tolerance - 1e-9;

// The levels a denoising of `frames` frames uses, after validate() and the checks against them.
int checked_denoise_levels(std::size_t frames, const DenoiseOptions& o) {
    o.validate();
    const int levels = o.levels == 0 ? default_denoise_levels(frames) : o.levels;
    check_levels(frames, levels);
    if (o.method == DenoiseMethod::zero) check_zero(o.zero, levels);
    else if (o.method == DenoiseMethod::threshold) check_shifts(o.shifts, levels);
    return levels;
}

template <class T>
bool same_view(QuatView<const T> a, QuatView<T> b) noexcept {
    return a.data == b.data && a.frames == b.frames && a.joints == b.joints && a.frame_stride == b.frame_stride &&
           a.joint_stride == b.joint_stride && a.component_stride == b.component_stride;
}

void check_nonempty(std::size_t frames, std::size_t joints, const char* what) {
    if (frames == 0 || joints == 0)
        throw InputError(std::string(what) + " has shape [" + std::to_string(frames) + ", " + std::to_string(joints) +
                         ", 4]; expected at least one frame and one joint");
}

template <class T>
void check_band(const char* name, int level, QuatView<const T> v, std::size_t rows, std::size_t joints,
                const DecompositionView<T>& d) {
    const std::string what = level ? std::string(name) + "_" + std::to_string(level) : std::string(name);
    if (v.frames != rows || v.joints != joints)
        throw InputError(what + " has shape [" + std::to_string(v.frames) + ", " + std::to_string(v.joints) +
                         ", 4]; expected [" + std::to_string(rows) + ", " + std::to_string(joints) + ", 4] for " +
                         std::string(scheme_name(d.scheme)) + ", " + std::to_string(d.levels) + " levels of " +
                         std::to_string(d.frames) + " frames");
}

// The bands of q's decomposition into out (shapes checked): the transpose, renormalization and
// first look at the norms fused into the forward, each detail written out as it becomes final;
// the exact check from the first doubtful frame on (it throws or counts). Bands overlapping the
// input are written only after the transform has read all of it.
template <class T>
void decompose_into(QuatView<const T> q, const DecompositionSpan<T>& out, const DecomposeOptions& o) {
    bool overlap = views_overlap<T>(q, out.coarse);
    for (const auto& v : out.details) overlap = overlap || views_overlap<T>(q, v);
    std::size_t first = 0;
    if (!overlap) {
        forward_of_view(q, o.scheme, o.levels, o.exec, first, &out);
        if (first < q.frames) check_unit_from(q, o.renormalize, "", first);
        return;
    }
    QuatPlanes<T> p = forward_of_view(q, o.scheme, o.levels, o.exec, first);
    if (first < q.frames) check_unit_from(q, o.renormalize, "", first);
    gather_band(p, coarse_band(q.frames, o.levels), out.coarse, o.exec);
    for (int j = 1; j <= o.levels; ++j) gather_band(p, detail_band(q.frames, j), out.details[std::size_t(j - 1)], o.exec);
}

}  // namespace

void DenoiseOptions::validate() const {
    if (method != DenoiseMethod::automatic && method != DenoiseMethod::threshold && method != DenoiseMethod::zero)
        throw InputError("unknown denoising method");
    if (levels < 0 || levels > 64)
        throw OptionError(Option::levels, api::num(levels), "is out of range; expected 1 to 64 (0: the default)");
    if (method == DenoiseMethod::zero && levels == 0) throw InputError("levels is required with method zero");
    // With the levels given, zero and shifts are checked against them before any clip is read
    // (a clip then fails only if it is too short for those levels).
    if (method == DenoiseMethod::zero) check_zero(zero, levels);
    if (faults && *faults != FaultMode::off && *faults != FaultMode::detect && *faults != FaultMode::repair)
        throw InputError("unknown faults mode");
    if (method == DenoiseMethod::zero && faults && *faults != FaultMode::off)
        throw InputError("faults detect or repair need a threshold method (not zero)");
    if (method != DenoiseMethod::threshold) return;
    if (levels > 0) check_shifts(shifts, levels);
    if (mode != ThresholdMode::hard && mode != ThresholdMode::soft) throw InputError("unknown threshold mode");
    if (rule != ThresholdRule::fixed && rule != ThresholdRule::universal && rule != ThresholdRule::sure &&
        rule != ThresholdRule::bayes)
        throw InputError("unknown threshold rule");
    if (rule == ThresholdRule::fixed && !(std::isfinite(tau) && tau >= 0))
        throw OptionError(Option::tau, api::num(tau), "is not a threshold (expected radians >= 0)");
}

// The one mapping of the methods onto the engine's thresholds: automatic is
// default_threshold_options(); threshold takes the options' mode, rule, tau and shifts.
ThresholdOptions threshold_options_of(const DenoiseOptions& o) {
    ThresholdOptions t = default_threshold_options();
    t.faults = o.faults.value_or(o.method == DenoiseMethod::automatic ? FaultMode::repair : FaultMode::off);
    if (o.method == DenoiseMethod::automatic) return t;
    t.mode = o.mode;
    t.rule = o.rule;
    t.tau = o.rule == ThresholdRule::fixed ? o.tau : 0;
    t.shifts = o.shifts;
    return t;
}

DenoiseOptions automatic_denoise_options() noexcept {
    const ThresholdOptions t = default_threshold_options();
    DenoiseOptions o;
    o.method = DenoiseMethod::threshold;
    o.scheme = default_denoise_scheme();
    o.mode = t.mode;
    o.rule = t.rule;
    o.tau = t.tau;
    o.shifts = t.shifts;
    o.faults = FaultMode::repair;
    return o;
}

void check_levels_or_throw(std::size_t frames, int levels) {
    api::translated([&] { check_levels(frames, levels); });
}

// The exact check (io/archive_schema.hpp's rule and messages), from frame `from` on.
template <class T>
std::size_t check_unit_from(QuatView<const T> q, bool renormalize, const std::string& what, std::size_t from) {
    std::size_t off = 0;
    for (std::size_t f = from; f < q.frames; ++f)
        for (std::size_t j = 0; j < q.joints; ++j) {
            const T w = q(f, j, 0), x = q(f, j, 1), y = q(f, j, 2), z = q(f, j, 3);
            const double n2 = double(w) * double(w) + double(x) * double(x) + double(y) * double(y) + double(z) * double(z);
            if (std::abs(n2 - 1.0) <= kInside) continue;  // NaN falls through
            const T c[4] = {w, x, y, z};
            for (int k = 0; k < 4; ++k)
                if (!std::isfinite(c[k]))
                    throw InputError(what + non_finite_refusal("frame " + std::to_string(f) + ", joint " + std::to_string(j), k, c[k]));
            const double norm = std::sqrt(n2);
            if (std::abs(norm - 1.0) <= unit_tolerance) continue;
            if (renormalize && norm >= renormalize_floor) {
                ++off;
                continue;
            }
            throw Hinted<InputError>(off_unit_refusal(
                what + "quaternion at frame " + std::to_string(f) + ", joint " + std::to_string(j), norm, renormalize));
        }
    return off;
}

namespace {

// The first frame holding a quaternion whose squared norm is not clearly within the tolerance
// (q.frames if none): a parallel scan, so that valid input costs one quick pass.
template <class T>
std::size_t first_doubtful_frame(QuatView<const T> q, const Exec& exec) {
    std::atomic<std::size_t> first{q.frames};
    parallel_rows(q.frames, q.joints * 4 * sizeof(T), exec, [&](std::size_t f0, std::size_t f1) {
        for (std::size_t f = f0; f < f1 && f < first.load(std::memory_order_relaxed); ++f)
            for (std::size_t j = 0; j < q.joints; ++j) {
                const double w = q(f, j, 0), x = q(f, j, 1), y = q(f, j, 2), z = q(f, j, 3);
                if (!(std::abs(w * w + x * x + y * y + z * z - 1.0) <= kInside)) {  // NaN too
                    for (std::size_t seen = first.load(); f < seen && !first.compare_exchange_weak(seen, f);) {
                    }
                    return;
                }
            }
    });
    return first.load();
}

}  // namespace

template <class T>
std::size_t check_unit_exec(QuatView<const T> q, bool renormalize, const std::string& what, const Exec& exec) {
    return check_unit_from(q, renormalize, what, first_doubtful_frame(q, exec));
}

template <class T>
std::size_t check_unit(QuatView<const T> q, bool renormalize, const std::string& what) {
    return check_unit_exec(q, renormalize, what, Exec{});
}

template <class T>
Decomposition<T> decompose(QuatView<const T> q, const DecomposeOptions& o) {
    return api::translated([&] {
        check_nonempty(q.frames, q.joints, "the rotations array");
        check_levels(q.frames, o.levels);
        Decomposition<T> d{o.scheme, o.levels, q.frames, q.joints, {}, {}};
        const auto band = [&](std::size_t rows) { return QuatArray<T>{rows, q.joints, std::vector<T>(rows * q.joints * 4)}; };
        d.coarse = band(level_length(q.frames, o.levels));
        for (int j = 1; j <= o.levels; ++j) d.details.push_back(band(detail_length(q.frames, j)));
        DecompositionSpan<T> out{d.coarse.view(), {}};
        for (auto& a : d.details) out.details.push_back(a.view());
        decompose_into(q, out, o);
        return d;
    });
}

template <class T>
void decompose(QuatView<const T> q, const DecompositionSpan<T>& out, const DecomposeOptions& o) {
    api::translated([&] {
        check_nonempty(q.frames, q.joints, "the rotations array");
        check_levels(q.frames, o.levels);
        const DecompositionView<T> shape{o.scheme, o.levels, q.frames, q.joints, {}, {}};
        if (out.details.size() != std::size_t(o.levels))
            throw InputError("the output has " + std::to_string(out.details.size()) + " detail arrays; expected " +
                             std::to_string(o.levels) + " (one per level, finest first)");
        check_band("coarse", 0, QuatView<const T>(out.coarse), level_length(q.frames, o.levels), q.joints, shape);
        for (int j = 1; j <= o.levels; ++j)
            check_band("detail", j, QuatView<const T>(out.details[std::size_t(j - 1)]), detail_length(q.frames, j),
                       q.joints, shape);
        decompose_into(q, out, o);
    });
}

template <class T>
void check_decomposition(const DecompositionView<T>& d) {
    api::translated([&] {
        check_nonempty(d.frames, d.joints, "the decomposition");
        check_levels(d.frames, d.levels);
        if (d.details.size() != std::size_t(d.levels))
            throw InputError("the decomposition has " + std::to_string(d.details.size()) + " detail arrays; expected " +
                             std::to_string(d.levels) + " (one per level, finest first)");
        check_band("coarse", 0, d.coarse, level_length(d.frames, d.levels), d.joints, d);
        for (int j = 1; j <= d.levels; ++j)
            check_band("detail", j, d.details[std::size_t(j - 1)], detail_length(d.frames, j), d.joints, d);
    });
}

template <class T>
void reconstruct(const DecompositionView<T>& d, QuatView<T> out, const ReconstructOptions& o) {
    check_decomposition(d);
    api::translated([&] {
        if (out.frames != d.frames || out.joints != d.joints)
            throw InputError("the output has shape [" + std::to_string(out.frames) + ", " + std::to_string(out.joints) +
                             ", 4]; expected [" + std::to_string(d.frames) + ", " + std::to_string(d.joints) + ", 4]");
        // The bands into the planes (renormalized: coefficients are rotations, edited ones may be
        // off unit norm) and a first look at their norms fused into the inverse, the rows written
        // out as they become final; then the exact check of each band from its first doubtful row
        // (it throws or counts: on a throw, out's contents are unspecified).
        std::vector<std::size_t> first;
        inverse_of_bands(d, out, o.exec, first);
        if (first[0] < d.coarse.frames) check_unit_from(d.coarse, o.renormalize, "coarse: ", first[0]);
        for (int j = 1; j <= d.levels; ++j)
            if (first[std::size_t(j)] < d.details[std::size_t(j - 1)].frames)
                check_unit_from(d.details[std::size_t(j - 1)], o.renormalize, "detail_" + std::to_string(j) + ": ",
                                first[std::size_t(j)]);
    });
}

template <class T>
QuatArray<T> reconstruct(const DecompositionView<T>& d, const ReconstructOptions& o) {
    QuatArray<T> a{d.frames, d.joints, {}};
    check_decomposition(d);  // before the output is allocated: its size is the shapes'
    api::translated([&] { a.data.resize(d.frames * d.joints * 4); });
    reconstruct(d, a.view(), o);
    return a;
}

template <class T>
void denoise(QuatView<const T> q, QuatView<T> out, const DenoiseOptions& o, DenoiseReport* report) {
    api::translated([&] {
        check_nonempty(q.frames, q.joints, "the rotations array");
        const int levels = checked_denoise_levels(q.frames, o);
        if (out.frames != q.frames || out.joints != q.joints)
            throw InputError("the output has shape [" + std::to_string(out.frames) + ", " + std::to_string(out.joints) +
                             ", 4]; expected [" + std::to_string(q.frames) + ", " + std::to_string(q.joints) + ", 4]");
        DenoiseReport r{o.scheme, levels, {}, 0, {}};
        std::size_t first = 0;
        const bool overlap = views_overlap<T>(q, out);
        if (o.method == DenoiseMethod::zero && (!overlap || same_view(q, out))) {
            // One wavefront: the transpose in (with its renormalization and a first look at the
            // norms), forward, zeroing, inverse, transpose out; then the exact check from the
            // first doubtful frame (it throws or counts). Into q itself: checked first, so that
            // a throw leaves q as it was.
            if (overlap) check_unit_exec(q, o.renormalize, "", o.exec);
            zero_denoise_of_view(q, out, o.scheme, levels, o.zero, o.exec, first);
            if (first < q.frames) check_unit_from(q, o.renormalize, "", first);
            if (report) *report = std::move(r);
            return;
        }
        // One pass: the transpose, its renormalization and a first look at the norms; the exact
        // check from the first doubtful frame on (it throws or counts).
        QuatPlanes<T> p = unit_planes_checked(q, o.exec, first);
        if (first < q.frames) check_unit_from(q, o.renormalize, "", first);
        if (o.method == DenoiseMethod::zero) {
            qlift::denoise(p, o.scheme, levels, o.zero, o.exec);
        } else {
            ThresholdReport t = threshold_denoise(p, o.scheme, levels, threshold_options_of(o), o.exec);
            r.noise = std::move(t.noise);
            r.faults = std::move(t.faults);
            for (double s : r.noise) r.mean_noise += s;  // summed as the archive job sums (bitwise its figure)
            if (!r.noise.empty()) r.mean_noise /= double(r.noise.size());
        }
        write_planes(p, out, o.exec);
        if (report) *report = std::move(r);
    });
}

template <class T>
void denoise_in_buffer(QuatView<const T> q, T* buffer, const DenoiseOptions& o, DenoiseReport* report) {
    const QuatView<T> out = QuatView<T>::contiguous(buffer, q.frames, q.joints);
    const std::size_t room = result_buffer_elements<T>(q.frames, q.joints);
    if (o.method != DenoiseMethod::zero || o.exec.threads != 1 ||
        views_overlap<T>(q, QuatView<const T>::contiguous(buffer, room / 4, 1))) {
        denoise(q, out, o, report);
        return;
    }
    api::translated([&] {
        check_nonempty(q.frames, q.joints, "the rotations array");
        const int levels = checked_denoise_levels(q.frames, o);
        // The wavefront in the buffer; then the exact check from the first doubtful frame.
        std::size_t first = 0;
        zero_denoise_in_buffer(q, buffer, o.scheme, levels, o.zero, o.exec, first);
        if (first < q.frames) check_unit_from(q, o.renormalize, "", first);
        if (report) *report = DenoiseReport{o.scheme, levels, {}, 0, {}};
    });
}

template <class T>
QuatArray<T> denoise(QuatView<const T> q, const DenoiseOptions& o, DenoiseReport* report) {
    QuatArray<T> a{q.frames, q.joints, {}};
    api::translated([&] { a.data.resize(q.frames * q.joints * 4); });
    denoise(q, a.view(), o, report);
    return a;
}

void EditOptions::validate() const {
    if (levels < 0 || levels > 64)
        throw OptionError(Option::levels, std::to_string(levels), "is out of range; expected 1 to 64 (0: the last level given a gain)");
    if (levels == 0 && gains.empty() && coarse_gain != 1) {
        char g[32];
        std::snprintf(g, sizeof g, "%g", coarse_gain);
        throw OptionError(Option::coarse_gain, g, Phrase("needs ").add(Option::levels)
                                                       .add(" (the level whose coarse signal it scales) when no level is given a gain"));
    }
    if (levels == 0 && gains.empty())
        throw OptionError(Option::gains, "(none)", Phrase("give no level to edit: give a gain for some level, or ").add(Option::levels));
    check_gains(gains, levels);
    check_coarse_gain(coarse_gain);
}

template <class T>
QuatArray<T> edit(QuatView<const T> q, const EditOptions& o, EditReport* report) {
    QuatArray<T> a{q.frames, q.joints, {}};
    api::translated([&] {
        check_nonempty(q.frames, q.joints, "the rotations array");
        o.validate();
        const int levels = o.levels == 0 ? int(o.gains.size()) : o.levels;
        check_levels(q.frames, levels);
        std::vector<bool> kept(q.joints, true);
        LevelGains<T> gains(std::size_t(levels), q.joints);
        std::vector<bool> selected(q.joints, o.joints.empty());
        for (std::size_t j : o.joints) {
            if (j >= q.joints)
                throw OptionError(Option::joints, std::to_string(j),
                                  "is not a joint of the rotations array (joints 0 to " + std::to_string(q.joints - 1) + ")");
            selected[j] = true;
        }
        for (std::size_t j = 0; j < o.gains.size() && j < std::size_t(levels); ++j)
            for (std::size_t l = 0; l < q.joints; ++l)
                if (selected[l] && o.gains[j] != 1) gains.plane(0)[j * gains.stride() + l] = T(o.gains[j]), kept[l] = false;
        CoarseGains coarse{std::vector<double>(q.joints, 1.0), {}};
        for (std::size_t l = 0; l < q.joints; ++l)
            if (selected[l] && o.coarse_gain != 1) coarse.gain[l] = o.coarse_gain, kept[l] = false;
        a.data.resize(q.frames * q.joints * 4);
        std::size_t first = 0;
        QuatPlanes<T> p = unit_planes_checked(q, o.exec, first);
        if (first < q.frames) check_unit_from(q, o.renormalize, "", first);
        EditReport r{o.scheme, levels, 0};
        if (o.coarse_gain != 1) {  // the reference: the clip's mean orientation per joint, as the archive job finds it
            MeanOrientation<T> mean(q.joints);
            mean.add(p, 0, q.frames);
            coarse.reference = mean.mean();
        }
        if (std::find(kept.begin(), kept.end(), false) != kept.end())
            r.clamped = qlift::edit(p, o.scheme, levels, gains, o.exec, nullptr, o.coarse_gain != 1 ? &coarse : nullptr);
        write_planes(p, a.view(), o.exec);
        for (std::size_t f = 0; f < q.frames; ++f)
            for (std::size_t l = 0; l < q.joints; ++l)
                if (kept[l])
                    for (std::size_t c = 0; c < 4; ++c)
                        a.data[(f * q.joints + l) * 4 + c] =
                            q.data[std::ptrdiff_t(f) * q.frame_stride + std::ptrdiff_t(l) * q.joint_stride + std::ptrdiff_t(c) * q.component_stride];
        if (report) *report = r;
    });
    return a;
}

#define QLIFT_INSTANTIATE(T)                                                                                 \
    template QuatArray<T> edit<T>(QuatView<const T>, const EditOptions&, EditReport*);                      \
    template std::size_t check_unit<T>(QuatView<const T>, bool, const std::string&);                         \
    template std::size_t check_unit_from<T>(QuatView<const T>, bool, const std::string&, std::size_t);       \
    template std::size_t check_unit_exec<T>(QuatView<const T>, bool, const std::string&, const Exec&);      \
    template Decomposition<T> decompose<T>(QuatView<const T>, const DecomposeOptions&);                      \
    template void decompose<T>(QuatView<const T>, const DecompositionSpan<T>&, const DecomposeOptions&);     \
    template QuatArray<T> reconstruct<T>(const DecompositionView<T>&, const ReconstructOptions&);            \
    template void reconstruct<T>(const DecompositionView<T>&, QuatView<T>, const ReconstructOptions&);       \
    template void check_decomposition<T>(const DecompositionView<T>&);                                         \
    template QuatArray<T> denoise<T>(QuatView<const T>, const DenoiseOptions&, DenoiseReport*);              \
    template void denoise<T>(QuatView<const T>, QuatView<T>, const DenoiseOptions&, DenoiseReport*);           \
    template void denoise_in_buffer<T>(QuatView<const T>, T*, const DenoiseOptions&, DenoiseReport*);
QLIFT_INSTANTIATE(float)
QLIFT_INSTANTIATE(double)
#undef QLIFT_INSTANTIATE

}  // namespace qlift
