// ACL 2.1.0 side of qlift_compression (acl_codec.hpp).

#include "bench/codec_vs_acl/acl_codec.hpp"

#include <acl/compression/compress.h>
#include <acl/compression/track_array.h>
#include <acl/compression/track_error.h>
#include <acl/compression/transform_error_metrics.h>
#include <acl/core/ansi_allocator.h>
#include <acl/decompression/decompress.h>

#include <algorithm>
#include <stdexcept>
#include <string>

#include "bench/codec_vs_acl/timing.hpp"

namespace qlift::bench::codec {
namespace {

/// Writes every track's rotation (as w, x, y, z) and translation into float arrays, as an
/// engine's pose buffer would receive them; scale is 1 in every input and is not kept.
struct PoseWriter final : public acl::track_writer {
    float* rotations = nullptr;     // [joints, 4] (x, y, z, w) as rtm stores them
    float* translations = nullptr;  // [joints, 3]
    static constexpr bool skip_all_scales() { return true; }
    void RTM_SIMD_CALL write_rotation(uint32_t track, rtm::quatf_arg0 q) { rtm::quat_store(q, rotations + 4 * track); }
    void RTM_SIMD_CALL write_translation(uint32_t track, rtm::vector4f_arg0 t) {
        rtm::vector_store3(t, translations + 3 * track);
    }
};

using Context = acl::decompression_context<acl::default_transform_decompression_settings>;

/// Sample time and rounding of frame f as acl::calculate_compression_error takes them: the
/// nearest stored sample, or interpolation when keyframes were stripped.
float sample_time(std::size_t f, float rate, float duration) {
    return std::min(float(f) / rate, duration);
}

}  // namespace

const char* acl_settings_description() {
    return "acl::get_default_compression_settings() (ACL's defaults: level automatic, rotations "
           "quatf_drop_w_variable, translations and scales vector3f_variable, loop optimization and "
           "trivial keyframe stripping on) with acl::qvvf_transform_error_metric";
}

AclRun run_acl(const Clip& clip, double precision, double shell) {
    acl::ansi_allocator allocator;
    const auto joints = static_cast<uint32_t>(clip.joints);
    const auto frames = static_cast<uint32_t>(clip.frames);
    const auto rate = static_cast<float>(clip.rate);

    acl::track_array_qvvf raw(allocator, joints);
    for (uint32_t j = 0; j < joints; ++j) {
        acl::track_desc_transformf desc;
        desc.output_index = j;
        desc.parent_index = clip.parents[j] < 0 ? acl::k_invalid_track_index : static_cast<uint32_t>(clip.parents[j]);
        desc.precision = static_cast<float>(precision);
        desc.shell_distance = static_cast<float>(shell);
        acl::track_qvvf track = acl::track_qvvf::make_reserve(desc, allocator, frames, rate);
        for (uint32_t f = 0; f < frames; ++f) {
            const double* q = &clip.rotations[(std::size_t(f) * joints + j) * 4];
            const double* t = &clip.translations[(std::size_t(f) * joints + j) * 3];
            // Clip's values are float32 already: these casts are exact.
            track[f] = rtm::qvv_set(rtm::quat_set(float(q[1]), float(q[2]), float(q[3]), float(q[0])),
                                    rtm::vector_set(float(t[0]), float(t[1]), float(t[2])), rtm::vector_set(1.0F));
        }
        raw[j] = std::move(track);
    }
    if (const acl::error_result e = raw.is_valid(); e.any())
        throw std::runtime_error(std::string("ACL refuses the raw tracks: ") + e.c_str());

    acl::qvvf_transform_error_metric metric;
    acl::compression_settings settings = acl::get_default_compression_settings();
    settings.error_metric = &metric;

    AclRun run;
    acl::compressed_tracks* compressed = nullptr;
    run.compress_s = median_seconds([&] {
        if (compressed) allocator.deallocate(compressed, compressed->get_size());
        compressed = nullptr;
        acl::output_stats stats;
        const acl::error_result e = acl::compress_track_list(allocator, raw, settings, compressed, stats);
        if (e.any()) throw std::runtime_error(std::string("ACL compression failed: ") + e.c_str());
    });
    run.bytes = compressed->get_size();
    run.stripped_keyframes = compressed->has_stripped_keyframes();
    run.looping = compressed->get_looping_policy() == acl::sample_looping_policy::wrap;

    std::vector<float> rot(std::size_t(frames) * joints * 4), trans(std::size_t(frames) * joints * 3);
    Context context;
    const acl::sample_rounding_policy rounding =
        run.stripped_keyframes ? acl::sample_rounding_policy::none : acl::sample_rounding_policy::nearest;
    const float duration = raw.get_finite_duration();
    run.decompress_s = median_seconds([&] {
        context.initialize(*compressed);
        PoseWriter writer;
        for (uint32_t f = 0; f < frames; ++f) {
            writer.rotations = rot.data() + std::size_t(f) * joints * 4;
            writer.translations = trans.data() + std::size_t(f) * joints * 3;
            context.seek(sample_time(f, rate, duration), rounding);
            context.decompress_tracks(writer);
        }
    });

    run.decoded.rotations.resize(rot.size());
    for (std::size_t i = 0; i < rot.size(); i += 4) {
        run.decoded.rotations[i] = rot[i + 3];
        run.decoded.rotations[i + 1] = rot[i];
        run.decoded.rotations[i + 2] = rot[i + 1];
        run.decoded.rotations[i + 3] = rot[i + 2];
    }
    run.decoded.translations.assign(trans.begin(), trans.end());

    context.initialize(*compressed);
    const acl::track_error own = acl::calculate_compression_error(allocator, raw, context, metric);
    run.own_max = own.error;
    run.own_joint = own.index;
    run.own_time_s = own.sample_time;

    allocator.deallocate(compressed, compressed->get_size());
    return run;
}

}  // namespace qlift::bench::codec
