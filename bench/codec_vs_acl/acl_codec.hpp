#pragma once
// ACL 2.1.0 on a Clip (acl_codec.cpp, the only file that includes ACL): compress with
// acl::get_default_compression_settings() and its qvvf_transform_error_metric, decompress every
// frame, and ACL's own error measurement on its output.

#include <cstddef>

#include "bench/codec_vs_acl/clip.hpp"

namespace qlift::bench::codec {

struct AclRun {
    std::size_t bytes = 0;       ///< compressed_tracks::get_size()
    double compress_s = 0;       ///< median wall time of compress_track_list
    double decompress_s = 0;     ///< median wall time of seek + decompress_tracks over every frame
    Decoded decoded;             ///< every frame as decompressed
    double own_max = 0;          ///< acl::calculate_compression_error's error (the clip's unit)
    std::size_t own_joint = 0;   ///< the joint it names
    double own_time_s = 0;       ///< the sample time it names
    bool stripped_keyframes = false, looping = false;
};

/// ACL's one-line description of the settings used.
const char* acl_settings_description();

/// precision and shell in the clip's unit (ACL's track descriptions take them so).
/// Throws std::runtime_error when ACL refuses the input.
AclRun run_acl(const Clip& clip, double precision, double shell);

}  // namespace qlift::bench::codec
