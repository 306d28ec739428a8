#include "engine/api/clip_codec.hpp"

#include <cmath>
#include <cstdlib>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "base/errors.hpp"
#include "engine/api/detail/codec_bound.hpp"
#include "engine/parallel/exec.hpp"
#include "io/bvh.hpp"
#include "io/codec/clip_codec.hpp"

namespace qlift {
namespace {

std::uint8_t position_axes(const std::vector<std::string>& names) {
    std::vector<io::BvhChannel> channels;
    for (const auto& c : names) {
        const auto ch = io::parse_channel_name(c);
        if (!ch) throw InputError("channels: unknown channel '" + c + "' (expected Xposition, ..., Zrotation)");
        channels.push_back(*ch);
    }
    return io::position_axes(channels);
}

}  // namespace

std::optional<double> unit_cm(std::string_view name) {
    if (name == "cm") return 1.0;
    if (name == "mm") return 0.1;
    if (name == "m") return 100.0;
    if (name == "in") return 2.54;
    const std::string s(name);
    char* end = nullptr;
    const double v = std::strtod(s.c_str(), &end);
    if (s.empty() || end == s.c_str() || *end != '\0' || !std::isfinite(v) || v <= 0) return std::nullopt;
    return v;
}

std::vector<std::uint8_t> compress_clip(const ClipToCompress& clip, const ClipBound& bound, int threads,
                                        ClipCodecStats* stats, std::size_t block_frames) {
    check_threads(threads);
    io::codec::Skeleton skeleton;
    const bool with_skeleton = clip.offsets && clip.parents;
    if (!with_skeleton && !(bound.max_angle_deg > 0))
        throw InputError("the shell bound needs the clip's offsets and parents (or bound each local rotation by a largest angle instead)");
    if (!clip.channels.empty() && clip.channels.size() != clip.joints)
        throw InputError("channels: " + std::to_string(clip.channels.size()) + " joints' lists for " +
                         std::to_string(clip.joints) + " joints");
    if (with_skeleton) {
        for (std::size_t j = 0; j < clip.joints; ++j) {
            skeleton.parents.push_back(clip.parents[j]);
            skeleton.offsets.push_back({clip.offsets[3 * j], clip.offsets[3 * j + 1], clip.offsets[3 * j + 2]});
            skeleton.position_axes.push_back(clip.channels.empty() ? 7 : position_axes(clip.channels[j]));
        }
    }
    io::codec::ClipInput in{clip.frames, clip.joints, clip.float64, clip.rotations, clip.translations,
                            with_skeleton ? &skeleton : nullptr};
    try {
        const io::codec::Encoder encoder(in, api::codec_bound(bound), block_frames);
        std::vector<io::codec::EncodedBlock> blocks(encoder.blocks());
        auto run = [&] {
            tbb::parallel_for(tbb::blocked_range<std::size_t>(0, blocks.size(), 1), [&](const auto& r) {
                for (std::size_t b = r.begin(); b < r.end(); ++b) blocks[b] = encoder.encode_block(b);
            });
        };
        if (threads == 1) {
            for (std::size_t b = 0; b < blocks.size(); ++b) blocks[b] = encoder.encode_block(b);
        } else if (threads > 1) {
            tbb::task_arena(threads).execute(run);
        } else {
            run();
        }
        io::codec::EncodeStats s;
        auto bytes = encoder.assemble(std::move(blocks), &s);
        if (stats) *stats = {s.max_error_cm, s.max_angle_deg, s.refined_frames, s.exact_frames};
        return bytes;
    } catch (const io::codec::CodecError& e) {
        throw InputError(std::string("compress: ") + e.what());
    }
}

DecompressedClip decompress_clip(std::span<const std::uint8_t> stream) {
    try {
        const io::codec::StreamReader r(stream);
        const auto& info = r.info();
        if (stream.size() != info.stream_bytes)
            throw io::codec::CodecError("the stream has " + std::to_string(stream.size()) + " bytes, its header says " +
                                        std::to_string(info.stream_bytes));
        DecompressedClip d;
        d.frames = info.frames;
        d.joints = info.joints;
        d.float64 = info.float64;
        d.bound = api::clip_bound(info.bound);
        d.rotations.resize(info.frames * info.joints * 4);
        d.translations.resize(info.frames * info.joints * 3);
        r.decode<double>(stream, 0, 0, info.frames, d.rotations.data(), d.translations.data());
        return d;
    } catch (const io::codec::CodecError& e) {
        throw InputError(std::string("decompress: ") + e.what());
    }
}

}  // namespace qlift
