// qlift_compression: qlift's clip codec (io/codec/clip_codec.hpp) and ACL 2.1.0 side by side on
// the same BVH clips, with one error metric (io/codec/shell_error.hpp) applied to both decoders'
// outputs. bench/compression is the front end (finds the files, prints the tables, draws the plot).
//
//   qlift_compression [--precision 0.001,0.01,0.1,1] [--shell 3] [--unit-for SUBSTRING=FACTOR]...
//                     [--max-frames N] [--json PATH] [--break metric|bound] FILE.bvh...
//
// Per file: units (cm per offset unit) from the path: a path containing "cmu" (any case) is a
// CMU-skeleton file, 2.54/0.45 cm per unit; any other 1; --unit-for rules come first (the last
// one given that matches wins). Both codecs get the same float32 local transforms (rotation; the
// offset with the components the joint has position channels for replaced by those channels;
// scale 1) and hierarchy, precision and shell converted into the file's unit.
//
// Per precision: qlift encode (serial) + decode of the whole clip, ACL compress + seek and
// decompress_tracks at every frame, each timed as the median of a few runs where a run is short.
// The metric on each decoder's output: per joint and frame the largest displacement of the three
// shell vertices in object space (cm): max and 99th percentile; the local rotation error
// 2 atan2(|vec(a* b)|, |w(a* b)|) (degrees): mean and max. The metric is checked against ACL's
// own acl::calculate_compression_error on ACL's output: the maxima must agree to 1%. That function
// measures with scale (has_scale = true), so with the three vertices of calculate_error, as the
// metric does (ACL's bit-rate search on a clip without scale uses calculate_error_no_scale, two
// vertices, x and y). It works in float32: where 1% of the max is below its resolution (0.001 cm
// on positions of a few metres), a difference of at most float32_spacings float32 spacings at the
// frame's largest object-space coordinate passes too, and is reported as such. qlift's max must be
// within its bound.
//
// --break (for tests/scripts/compression_test.py, which checks that the checks catch a broken rule):
// `metric` scales the metric's values on ACL's output by 1.02 (a metric 2% off ACL's own), `bound`
// has qlift encode at 4x the precision the check then holds it to (an encoder that overshoots).
//
// Output: one line per clip and precision on stderr; JSON (every clip, and the totals) to --json
// or stdout. Exit status 0; 1 when a check failed (the JSON is written all the same); 2 on bad
// arguments or an unreadable file.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <fstream>
#include <iostream>
#include <numbers>
#include <span>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "bench/codec_vs_acl/acl_codec.hpp"
#include "bench/codec_vs_acl/clip.hpp"
#include "bench/codec_vs_acl/timing.hpp"
#include "io/bvh.hpp"
#include "io/codec/clip_codec.hpp"
#include "io/codec/shell_error.hpp"

namespace {

using namespace qlift::bench::codec;
namespace codec = qlift::io::codec;

constexpr double cmu_unit_cm = 2.54 / 0.45;
constexpr double raw_bytes_per_joint_frame = 28;  // 4 + 3 float32
constexpr double rotation_bytes_per_joint_frame = 16;
constexpr double agreement = 0.01;  // the metric's max against ACL's own, relative
/// ACL measures in float32: beyond 1%, a difference of at most this many float32 spacings at the
/// frame's largest object-space coordinate is below what ACL's own measurement resolves.
constexpr double float32_spacings = 2;

struct UnitRule {
    std::string substring;
    double factor;
};

std::string lower(std::string s) {
    for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return s;
}

double unit_for(const std::string& path, const std::vector<UnitRule>& rules) {
    for (auto r = rules.rbegin(); r != rules.rend(); ++r)
        if (path.find(r->substring) != std::string::npos) return r->factor;
    return lower(path).find("cmu") != std::string::npos ? cmu_unit_cm : 1.0;
}

double f32(double v) { return static_cast<double>(static_cast<float>(v)); }

Clip load_clip(const std::string& path, double unit_cm, std::size_t max_frames) {
    const qlift::io::BvhMotion m = qlift::io::read_bvh(path);
    Clip c;
    c.path = path;
    c.joints = m.joints.size();
    c.frames = max_frames ? std::min(m.frames, max_frames) : m.frames;
    c.rate = 1.0 / m.frame_time;
    c.unit_cm = unit_cm;
    for (const auto& j : m.joints) {
        c.parents.push_back(j.parent);
        c.offsets.push_back({f32(j.offset[0]), f32(j.offset[1]), f32(j.offset[2])});
        c.position_axes.push_back(qlift::io::position_axes(j.channels));
    }
    c.rotations.resize(c.frames * c.joints * 4);
    qlift::io::bvh_rotations(m, 0, c.frames, nullptr, c.rotations.data());
    for (double& v : c.rotations) v = f32(v);
    c.translations.resize(c.frames * c.joints * 3);
    qlift::io::bvh_translations(m, 0, c.frames, c.translations.data());
    for (std::size_t f = 0; f < c.frames; ++f)
        for (std::size_t j = 0; j < c.joints; ++j)
            for (int k = 0; k < 3; ++k) {
                double& t = c.translations[(f * c.joints + j) * 3 + k];
                t = c.position_axes[j] >> k & 1 ? f32(t) : c.offsets[j][k];
            }
    return c;
}

/// The metric's view of a clip: every joint's local translation is given in full (Clip and
/// Decoded hold full local translations), so every axis counts as a position channel.
codec::Skeleton full_translation_skeleton(const Clip& c) {
    return {c.parents, c.offsets, std::vector<std::uint8_t>(c.joints, 7)};
}

/// The spacing of float32 values at the largest object-space vertex coordinate of the original
/// clip's frame at `time_s` (the frame ACL's own measurement names), in cm: the resolution of
/// ACL's float32 object-space transforms there, whose rounding reaches every joint below.
double float32_spacing_cm(const Clip& c, double time_s, double shell_cm) {
    if (c.frames == 0) return 0;
    const auto f = std::min(c.frames - 1, static_cast<std::size_t>(std::max(0.0, std::round(time_s * c.rate))));
    const codec::Skeleton s = full_translation_skeleton(c);
    codec::ObjectPose pose;
    codec::object_pose(s, &c.rotations[f * c.joints * 4], &c.translations[f * c.joints * 3], pose);
    double largest = 0;
    for (std::size_t j = 0; j < c.joints; ++j)
        for (int axis = 0; axis < 3; ++axis)
            for (int r = 0; r < 3; ++r)
                largest = std::max(largest, std::fabs(pose.p[3 * j + r] + shell_cm / c.unit_cm * pose.m[9 * j + 3 * r + axis]));
    const auto v = static_cast<float>(largest);
    return double(std::nextafter(v, INFINITY) - v) * c.unit_cm;
}

struct Measured {
    double max_cm = 0, p99_cm = 0, rot_mean_deg = 0, rot_max_deg = 0, rot_sum_deg = 0;
    /// The max over the x and y vertices only: what ACL's bit-rate search measures on a clip
    /// without scale (calculate_error_no_scale); information, not the metric.
    double max_xy_cm = 0;
    std::vector<float> errors_cm;  ///< per joint-frame
};

/// The largest displacement of joint j's x and y shell vertices between poses a and b.
double xy_vertex_error(const codec::ObjectPose& a, const codec::ObjectPose& b, std::size_t j, double shell) {
    double worst = 0;
    for (int axis = 0; axis < 2; ++axis) {
        double d2 = 0;
        for (int r = 0; r < 3; ++r) {
            const double d = (a.p[3 * j + r] - b.p[3 * j + r]) + shell * (a.m[9 * j + 3 * r + axis] - b.m[9 * j + 3 * r + axis]);
            d2 += d * d;
        }
        worst = std::max(worst, d2);
    }
    return std::sqrt(worst);
}

double percentile(std::vector<float> v, double p) {
    if (v.empty()) return 0;
    const auto k = static_cast<std::size_t>(std::ceil(p * double(v.size()))) - 1;
    std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(k), v.end());
    return v[k];
}

double rotation_error_deg(const double* a, const double* b) {
    // a* b, (w, x, y, z)
    const double w = a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3];
    const double x = a[0] * b[1] - a[1] * b[0] - a[2] * b[3] + a[3] * b[2];
    const double y = a[0] * b[2] + a[1] * b[3] - a[2] * b[0] - a[3] * b[1];
    const double z = a[0] * b[3] - a[1] * b[2] + a[2] * b[1] - a[3] * b[0];
    return 2 * std::atan2(std::sqrt(x * x + y * y + z * z), std::fabs(w)) * (180.0 / std::numbers::pi);
}

Measured measure(const Clip& c, double shell_cm, const Decoded& d, double scale = 1) {
    Measured m;
    const codec::Skeleton s = full_translation_skeleton(c);
    std::vector<double> out(c.frames * c.joints);
    codec::shell_errors(s, shell_cm / c.unit_cm, c.frames, c.rotations.data(), c.translations.data(),
                        d.rotations.data(), d.translations.data(), out.data());
    m.errors_cm.resize(out.size());
    for (std::size_t i = 0; i < out.size(); ++i) {
        const double e = out[i] * c.unit_cm * scale;
        m.errors_cm[i] = static_cast<float>(e);
        m.max_cm = std::max(m.max_cm, e);
        const double r = rotation_error_deg(&c.rotations[4 * i], &d.rotations[4 * i]);
        m.rot_sum_deg += r;
        m.rot_max_deg = std::max(m.rot_max_deg, r);
    }
    codec::ObjectPose pa, pb;
    for (std::size_t f = 0; f < c.frames; ++f) {
        codec::object_pose(s, &c.rotations[f * c.joints * 4], &c.translations[f * c.joints * 3], pa);
        codec::object_pose(s, &d.rotations[f * c.joints * 4], &d.translations[f * c.joints * 3], pb);
        for (std::size_t j = 0; j < c.joints; ++j)
            m.max_xy_cm = std::max(m.max_xy_cm, xy_vertex_error(pa, pb, j, shell_cm / c.unit_cm) * c.unit_cm);
    }
    m.p99_cm = percentile(m.errors_cm, 0.99);
    m.rot_mean_deg = out.empty() ? 0 : m.rot_sum_deg / double(out.size());
    return m;
}

struct CodecRun {
    std::size_t bytes = 0;
    double compress_s = 0, decompress_s = 0;
    Measured m;
};

CodecRun run_qlift(const Clip& c, double precision_cm, double shell_cm, codec::EncodeStats& stats) {
    const codec::Skeleton skeleton{c.parents, c.offsets, c.position_axes};
    codec::ClipInput in;
    in.frames = c.frames;
    in.joints = c.joints;
    in.float64 = false;
    in.rotations = c.rotations.data();
    in.translations = c.translations.data();
    in.skeleton = &skeleton;
    codec::Bound bound;
    bound.kind = codec::Bound::Kind::shell;
    bound.precision_cm = precision_cm;
    bound.shell_cm = shell_cm;
    bound.unit_cm = c.unit_cm;

    CodecRun r;
    std::vector<std::uint8_t> stream;
    r.compress_s = median_seconds([&] { stream = codec::encode(in, bound, &stats); });
    r.bytes = stream.size();
    std::vector<float> rot(c.frames * c.joints * 4);
    std::vector<double> trans(c.frames * c.joints * 3);
    r.decompress_s = median_seconds([&] { codec::decode<float>(stream, rot.data(), trans.data()); });

    Decoded d;
    d.rotations.assign(rot.begin(), rot.end());
    d.translations = std::move(trans);
    for (std::size_t f = 0; f < c.frames; ++f)
        for (std::size_t j = 0; j < c.joints; ++j)
            for (int k = 0; k < 3; ++k)
                if (!(c.position_axes[j] >> k & 1)) d.translations[(f * c.joints + j) * 3 + k] = c.offsets[j][k];
    r.m = measure(c, shell_cm, d);
    return r;
}

// ---- totals -----------------------------------------------------------------------------
struct Total {
    double raw = 0, raw16 = 0, bytes = 0, compress_s = 0, decompress_s = 0, max_cm = 0, rot_sum = 0, rot_max = 0;
    double joint_frames = 0, max_xy_cm = 0;
    std::vector<float> errors;
    void add(const Clip& c, const CodecRun& r) {
        const double jf = double(c.frames * c.joints);
        joint_frames += jf;
        raw += jf * raw_bytes_per_joint_frame;
        raw16 += jf * rotation_bytes_per_joint_frame;
        bytes += double(r.bytes);
        compress_s += r.compress_s;
        decompress_s += r.decompress_s;
        max_cm = std::max(max_cm, r.m.max_cm);
        max_xy_cm = std::max(max_xy_cm, r.m.max_xy_cm);
        rot_sum += r.m.rot_sum_deg;
        rot_max = std::max(rot_max, r.m.rot_max_deg);
        errors.insert(errors.end(), r.m.errors_cm.begin(), r.m.errors_cm.end());
    }
};

// ---- JSON -------------------------------------------------------------------------------
std::string json_string(const std::string& s) {
    std::string o = "\"";
    for (const unsigned char ch : s) {
        if (ch == '"' || ch == '\\') {
            o += '\\';
            o += char(ch);
        } else if (ch < 0x20) {
            char buf[8];
            std::snprintf(buf, sizeof buf, "\\u%04x", ch);
            o += buf;
        } else {
            o += char(ch);
        }
    }
    return o + "\"";
}

std::string num(double v) {
    if (!std::isfinite(v)) return "null";
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.10g", v);
    return buf;
}

std::string codec_json(double raw, double raw16, double bytes, double compress_s, double decompress_s, double max_cm,
                       double p99_cm, double rot_mean, double rot_max) {
    std::ostringstream o;
    o << "{\"bytes\": " << num(bytes) << ", \"ratio\": " << num(raw / bytes) << ", \"ratio_rotations\": "
      << num(raw16 / bytes) << ", \"max_cm\": " << num(max_cm) << ", \"p99_cm\": " << num(p99_cm)
      << ", \"rotation_mean_deg\": " << num(rot_mean) << ", \"rotation_max_deg\": " << num(rot_max)
      << ", \"compress_s\": " << num(compress_s) << ", \"decompress_s\": " << num(decompress_s)
      << ", \"compress_mb_s\": " << num(raw / compress_s / 1e6) << ", \"decompress_mb_s\": "
      << num(raw / decompress_s / 1e6);
    return o.str();  // the caller closes it (it may add fields)
}

std::string codec_json(const Clip& c, const CodecRun& r) {
    const double jf = double(c.frames * c.joints);
    return codec_json(jf * raw_bytes_per_joint_frame, jf * rotation_bytes_per_joint_frame, double(r.bytes),
                      r.compress_s, r.decompress_s, r.m.max_cm, r.m.p99_cm, r.m.rot_mean_deg, r.m.rot_max_deg);
}

std::string codec_json(const Total& t) {
    return codec_json(t.raw, t.raw16, t.bytes, t.compress_s, t.decompress_s, t.max_cm, percentile(t.errors, 0.99),
                      t.joint_frames ? t.rot_sum / t.joint_frames : 0, t.rot_max);
}

std::vector<double> parse_list(const std::string& s) {
    std::vector<double> v;
    std::stringstream in(s);
    std::string item;
    while (std::getline(in, item, ',')) {
        char* end = nullptr;
        const double p = std::strtod(item.c_str(), &end);
        if (item.empty() || *end || !(p > 0) || !std::isfinite(p))
            throw std::invalid_argument("a precision must be a number > 0 (cm), got '" + item + "'");
        v.push_back(p);
    }
    if (v.empty()) throw std::invalid_argument("no precision given");
    return v;
}

double parse_positive(const std::string& what, const std::string& s) {
    char* end = nullptr;
    const double v = std::strtod(s.c_str(), &end);
    if (s.empty() || *end || !(v > 0) || !std::isfinite(v))
        throw std::invalid_argument(what + " must be a number > 0, got '" + s + "'");
    return v;
}

int usage(const char* what) {
    std::fprintf(stderr,
                 "qlift_compression: %s\nusage: qlift_compression [--precision 0.001,0.01,0.1,1] [--shell CM] "
                 "[--unit-for SUBSTRING=FACTOR]... [--max-frames N] [--json PATH] [--break metric|bound] FILE.bvh...\n",
                 what);
    return 2;
}

}  // namespace

int main(int argc, char** argv) {
    std::vector<double> precisions{0.001, 0.01, 0.1, 1};
    double shell_cm = 3;
    std::vector<UnitRule> rules;
    std::size_t max_frames = 0;
    std::string json_path, broken;
    std::vector<std::string> files;
    try {
        for (int i = 1; i < argc; ++i) {
            const std::string a = argv[i];
            auto value = [&]() -> std::string {
                if (i + 1 >= argc) throw std::invalid_argument(a + " needs a value");
                return argv[++i];
            };
            if (a == "--precision") {
                precisions = parse_list(value());
            } else if (a == "--shell") {
                shell_cm = parse_positive("--shell", value());
            } else if (a == "--unit-for") {
                const std::string v = value();
                const auto eq = v.rfind('=');
                if (eq == std::string::npos || eq == 0)
                    throw std::invalid_argument("--unit-for takes SUBSTRING=FACTOR, got '" + v + "'");
                rules.push_back({v.substr(0, eq), parse_positive("--unit-for's factor", v.substr(eq + 1))});
            } else if (a == "--max-frames") {
                max_frames = static_cast<std::size_t>(parse_positive("--max-frames", value()));
            } else if (a == "--json") {
                json_path = value();
            } else if (a == "--break") {
                broken = value();
                if (broken != "metric" && broken != "bound")
                    throw std::invalid_argument("--break takes metric or bound, got '" + broken + "'");
            } else if (a == "-h" || a == "--help") {
                usage("the codec benchmark");
                return 0;
            } else if (!a.empty() && a[0] == '-') {
                throw std::invalid_argument("unknown option " + a);
            } else {
                files.push_back(a);
            }
        }
    } catch (const std::exception& e) {
        return usage(e.what());
    }
    if (files.empty()) return usage("no BVH file given");

    std::vector<Total> qlift_total(precisions.size()), acl_total(precisions.size());
    std::vector<double> worst_agreement(precisions.size(), 0);
    std::vector<std::size_t> float32_only(precisions.size(), 0);
    std::ostringstream clips_json;
    bool ok = true;
    for (std::size_t fi = 0; fi < files.size(); ++fi) {
        Clip clip;
        try {
            clip = load_clip(files[fi], unit_for(files[fi], rules), max_frames);
        } catch (const std::exception& e) {
            std::fprintf(stderr, "qlift_compression: %s\n", e.what());
            return 2;
        }
        const double jf = double(clip.frames * clip.joints);
        clips_json << (fi ? ",\n" : "") << "  {\"file\": " << json_string(clip.path) << ", \"frames\": " << clip.frames
                   << ", \"joints\": " << clip.joints << ", \"rate\": " << num(clip.rate)
                   << ", \"unit_cm\": " << num(clip.unit_cm) << ", \"raw_bytes\": " << num(jf * raw_bytes_per_joint_frame)
                   << ", \"raw_rotation_bytes\": " << num(jf * rotation_bytes_per_joint_frame) << ", \"runs\": [";
        for (std::size_t pi = 0; pi < precisions.size(); ++pi) {
            const double p = precisions[pi];
            codec::EncodeStats stats;
            CodecRun q, a;
            AclRun acl;
            try {
                q = run_qlift(clip, broken == "bound" ? 4 * p : p, shell_cm, stats);
                acl = run_acl(clip, p / clip.unit_cm, shell_cm / clip.unit_cm);
            } catch (const std::exception& e) {
                std::fprintf(stderr, "qlift_compression: %s at %g cm: %s\n", clip.path.c_str(), p, e.what());
                return 2;
            }
            a.bytes = acl.bytes;
            a.compress_s = acl.compress_s;
            a.decompress_s = acl.decompress_s;
            a.m = measure(clip, shell_cm, acl.decoded, broken == "metric" ? 1.02 : 1.0);
            const double own_cm = acl.own_max * clip.unit_cm;
            const double diff = std::fabs(a.m.max_cm - own_cm) / std::max(own_cm, 1e-12);
            const bool agrees = diff <= agreement || (own_cm < 1e-9 && a.m.max_cm < 1e-9);
            const double spacing_cm = float32_spacing_cm(clip, acl.own_time_s, shell_cm);
            const double ulps = std::fabs(a.m.max_cm - own_cm) / std::max(spacing_cm, 1e-30);
            const bool within_float32 = !agrees && ulps <= float32_spacings;
            const bool within = q.m.max_cm <= p * (1 + 1e-9);
            ok = ok && (agrees || within_float32) && within;
            worst_agreement[pi] = std::max(worst_agreement[pi], diff);
            float32_only[pi] += within_float32;
            qlift_total[pi].add(clip, q);
            acl_total[pi].add(clip, a);

            std::fprintf(stderr,
                         "%s  %g cm: qlift %zu B (%.1f:1) max %.4g cm%s | ACL %zu B (%.1f:1) max %.4g cm | metric on "
                         "ACL's output %.6g cm vs ACL's own %.6g cm (%.3f%%)%s\n",
                         clip.path.c_str(), p, q.bytes, jf * raw_bytes_per_joint_frame / double(q.bytes), q.m.max_cm,
                         within ? "" : " OVER ITS BOUND", a.bytes, jf * raw_bytes_per_joint_frame / double(a.bytes),
                         a.m.max_cm, a.m.max_cm, own_cm, 100 * diff, agrees ? " ok" : within_float32 ? " beyond 1% but ok: within ACL's float32 resolution" : " DISAGREE");
            clips_json << (pi ? ", " : "") << "\n    {\"precision_cm\": " << num(p) << ",\n     \"qlift\": "
                       << codec_json(clip, q) << ", \"within_bound\": " << (within ? "true" : "false")
                       << ", \"encoder_max_cm\": " << num(stats.max_error_cm) << ", \"refined_frames\": "
                       << stats.refined_frames << ", \"exact_frames\": " << stats.exact_frames << "},\n     \"acl\": "
                       << codec_json(clip, a) << ", \"max_xy_cm\": " << num(a.m.max_xy_cm) << ", \"own_max_cm\": " << num(own_cm) << ", \"own_joint\": "
                       << acl.own_joint << ", \"own_time_s\": " << num(acl.own_time_s)
                       << ", \"metric_vs_own\": " << num(diff) << ", \"agrees\": " << (agrees ? "true" : "false")
                       << ", \"float32_spacing_cm\": " << num(spacing_cm) << ", \"metric_vs_own_spacings\": " << num(ulps)
                       << ", \"agrees_within_float32\": " << (within_float32 ? "true" : "false")
                       << ", \"stripped_keyframes\": " << (acl.stripped_keyframes ? "true" : "false")
                       << ", \"looping\": " << (acl.looping ? "true" : "false") << "}}";
        }
        clips_json << "]}";
    }

    std::ostringstream o;
    o << "{\"shell_cm\": " << num(shell_cm) << ", \"agreement\": " << num(agreement)
      << ", \"acl_settings\": " << json_string(acl_settings_description()) << ", \"ok\": " << (ok ? "true" : "false")
      << ", \"broken_on_purpose\": " << (broken.empty() ? "null" : json_string(broken))
      << ",\n \"totals\": [";
    for (std::size_t pi = 0; pi < precisions.size(); ++pi)
        o << (pi ? "," : "") << "\n  {\"precision_cm\": " << num(precisions[pi]) << ", \"qlift\": "
          << codec_json(qlift_total[pi]) << "}, \"acl\": " << codec_json(acl_total[pi])
          << ", \"max_xy_cm\": " << num(acl_total[pi].max_xy_cm) << ", \"worst_metric_vs_own\": " << num(worst_agreement[pi])
          << ", \"clips_within_float32_only\": " << float32_only[pi] << "}}";
    o << "],\n \"clips\": [\n" << clips_json.str() << "]}\n";
    if (json_path.empty()) {
        std::cout << o.str();
    } else {
        std::ofstream f(json_path);
        f << o.str();
        if (!f.flush()) {
            std::fprintf(stderr, "qlift_compression: cannot write %s\n", json_path.c_str());
            return 2;
        }
    }
    return ok ? 0 : 1;
}
