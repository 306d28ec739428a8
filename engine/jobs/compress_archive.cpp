#include "engine/jobs/compress_archive.hpp"

#include <algorithm>
#include <cmath>
#include <memory>
#include <sstream>

#include <tbb/parallel_for.h>

#include "base/blocks.hpp"
#include "engine/jobs/common.hpp"
#include "engine/jobs/pipeline.hpp"
#include "io/archive.hpp"
#include "io/compression.hpp"
#include "io/bvh.hpp"
#include "io/euler.hpp"

namespace qlift::jobs {

namespace codec = io::codec;

namespace {

void check_bound(const codec::Bound& b) {
    auto positive = [](Option o, double v) {
        if (!std::isfinite(v) || v <= 0) throw OptionError(o, num(v), "is not a finite number > 0");
    };
    positive(Option::precision, b.precision_cm);
    positive(Option::shell, b.shell_cm);
    positive(Option::unit, b.unit_cm);
    if (b.kind == codec::Bound::Kind::angle) positive(Option::max_angle, b.max_angle_deg);
}

void check_block_frames(std::size_t n) {
    if (n != 0 && !codec::valid_block_frames(n, 1))
        throw OptionError(Option::block_frames, std::to_string(n), "is not a power of two from 2 to 4096 (or 0: the codec's default)");
}

// A clip read for encoding: its values as double and its skeleton.
struct ClipToEncode {
    std::size_t frames = 0, joints = 0;
    bool float64 = false;
    io::QuatArray<double> rotations;
    std::vector<double> translations;  // [frames, joints, 3], or empty: none coded
    bool coded_translations = false;   // the clip's translations dataset is the stream's
    codec::Skeleton skeleton;
    bool has_skeleton = false;  // parents and offsets (else the angle bound, without one)
    std::size_t input_bytes = 0;
};

ClipToEncode read_clip(const io::ArchiveReader& in, const std::string& clip, const io::ClipInfo& info,
                       const codec::Bound& bound) {
    const std::string at = where(in.path(), clip);
    ClipToEncode c;
    c.frames = info.frames, c.joints = info.joints;
    c.float64 = info.precision == io::Precision::f64;
    codec::Skeleton& s = c.skeleton;
    s.position_axes = position_axes(in, clip, c.joints);
    const bool have_parents = in.has_dataset(clip, "parents"), have_offsets = in.has_dataset(clip, "offsets");
    if (bound.kind == codec::Bound::Kind::shell && (!have_parents || !have_offsets))
        throw Hinted<InputError>(Phrase(at + ": dataset '" + std::string(have_parents ? "offsets" : "parents") +
                                        "' missing: the shell bound measures positions through the skeleton "
                                        "(parents and offsets); for a clip without one, bound the rotations with ")
                                     .add(Option::max_angle));
    c.has_skeleton = have_parents && have_offsets;
    std::vector<std::size_t> shape;
    if (c.has_skeleton) {
        for (std::int32_t p : in.read_dataset<std::int32_t>(clip, "parents", &shape)) s.parents.push_back(int(p));
        if (shape != std::vector<std::size_t>{c.joints})
            throw FileError(at + ", dataset 'parents': expected " + std::to_string(c.joints) + " entries (one per joint)");
        const std::vector<double> o = in.read_dataset<double>(clip, "offsets", &shape);
        if (shape != std::vector<std::size_t>{c.joints, 3})
            throw FileError(at + ", dataset 'offsets': expected shape [" + std::to_string(c.joints) + ", 3]");
        for (std::size_t j = 0; j < c.joints; ++j) s.offsets.push_back({o[j * 3], o[j * 3 + 1], o[j * 3 + 2]});
    }
    c.rotations = in.rotations<double>(clip);
    c.input_bytes = in.storage_bytes(clip, "rotations");
    if (in.has_dataset(clip, "translations")) {
        (void)in.read_rows<double>(clip, "translations", 0, 0, &shape);  // the shape only
        if (shape == std::vector<std::size_t>{c.frames, c.joints, 3}) {  // else carried through as user data
            c.translations = in.read_dataset<double>(clip, "translations");
            c.coded_translations = true;
            c.input_bytes += in.storage_bytes(clip, "translations");
            for (std::size_t i = 0; i < c.translations.size(); ++i) {
                const std::size_t j = i / 3 % c.joints, axis = i % 3;
                if (c.translations[i] != 0 && !(s.position_axes[j] >> axis & 1))
                    throw InputError(at + ", dataset 'translations': frame " + std::to_string(i / 3 / c.joints) +
                                     ", joint " + std::to_string(j) + " has " + "xyz"[axis] +
                                     " = " + num(c.translations[i]) + " but no " + std::string(1, "XYZ"[axis]) +
                                     "position channel: the stream codes only the channels' components");
            }
        }
    }
    return c;
}

}  // namespace

CompressResult compress_archive(const CompressRequest& r, CompressProgress* progress) {
    check_bound(r.bound);
    check_block_frames(r.block_frames);
    const int threads = thread_count(r.threads);
    const io::ArchiveReader in(r.in);
    const std::vector<std::string> clips = selected_clips(in, r.clips);
    check_room(r.out, {r.in}, 1.0);
    io::ArchiveWriter w(r.out, r.overwrite);
    CompressProgress none;
    CompressProgress& report = progress ? *progress : none;
    report.started(clips.size());
    CompressResult total;

    run_clips(clips, threads, [&](const std::string& clip) -> Task {
        const io::ClipInfo info = in.info(clip);
        if (info.compressed)
            // A second encoding would measure its bound against decoded values, not the original
            // capture: the error against the original could reach the sum of both bounds.
            throw InputError(where(r.in, clip) + ": compressed already (qlift-lifting stream of " +
                             size_text(double(info.compressed->stored_bytes)) +
                             "); compress the original clip, or decompress this one first");
        auto c = std::make_shared<ClipToEncode>(read_clip(in, clip, info, r.bound));
        auto bytes = std::make_shared<std::vector<std::uint8_t>>();
        auto done = std::make_shared<CompressedClipResult>();
        done->clip = clip, done->frames = c->frames, done->joints = c->joints, done->input_bytes = c->input_bytes;
        auto compute = [&r, c, bytes, done, threads, clip] {
            codec::ClipInput input;
            input.frames = c->frames, input.joints = c->joints, input.float64 = c->float64;
            input.rotations = c->rotations.data.data();
            input.translations = c->translations.empty() ? nullptr : c->translations.data();
            input.skeleton = c->has_skeleton ? &c->skeleton : nullptr;
            try {
                const codec::Encoder enc(input, r.bound, r.block_frames);
                std::vector<codec::EncodedBlock> blocks(enc.blocks());
                // Blocks are independent: encoded on any thread, joined in order (the same bytes
                // for any thread count).
                if (threads <= 1)
                    for (std::size_t b = 0; b < blocks.size(); ++b) blocks[b] = enc.encode_block(b);
                else
                    tbb::parallel_for(std::size_t(0), blocks.size(), [&](std::size_t b) { blocks[b] = enc.encode_block(b); });
                *bytes = enc.assemble(std::move(blocks), &done->stats);
            } catch (const codec::CodecError& e) {
                throw InputError(where(r.in, clip) + ": " + e.what());
            }
            c->rotations = {};
            c->translations.clear();
            c->translations.shrink_to_fit();
        };
        auto write = [&, c, bytes, done, clip] {
            std::vector<std::string> skip = {"rotations", "wavelet"};
            if (c->coded_translations) skip.push_back("translations");
            w.copy_clip_without(in, clip, skip);
            w.write_compressed(clip, *bytes, c->coded_translations);
            done->stored_bytes = bytes->size();
            bytes->clear();
            bytes->shrink_to_fit();
            ++total.clips;
            total.frames += done->frames;
            total.stored_bytes += done->stored_bytes;
            total.float32_bytes += done->frames * done->joints * 28;
            total.input_bytes += done->input_bytes;
            total.max_error_cm = std::max(total.max_error_cm, done->stats.max_error_cm);
            total.max_angle_deg = std::max(total.max_angle_deg, done->stats.max_angle_deg);
            report.clip_done(*done);
        };
        return {std::move(compute), std::move(write)};
    });
    w.commit();
    return total;
}

DecompressResult decompress_archive(const DecompressRequest& r, DecompressProgress* progress) {
    const int threads = thread_count(r.threads);
    const io::ArchiveReader in(r.in);
    const std::vector<std::string> clips = selected_clips(in, r.clips);
    // The output's size: every compressed clip at its decoded size, the rest as they are.
    double raw = 0;
    for (const auto& c : clips)
        if (const io::ClipInfo i = in.info(c); i.compressed)
            raw += double(i.frames) * double(i.joints) * (4.0 * (i.precision == io::Precision::f64 ? 8 : 4) + 24.0);
    std::error_code ec;
    const double file = double(std::filesystem::file_size(r.in, ec));
    check_room(r.out, {r.in}, 1.1 + (file > 0 ? raw / file : 0));
    io::ArchiveWriter w(r.out, r.overwrite);
    w.set_quaternion_compression(r.compression.value_or(io::kDefaultQuatCompression));
    w.set_decode_block_frames(r.block_frames);
    DecompressProgress none;
    DecompressProgress& report = progress ? *progress : none;
    report.started(clips.size());
    DecompressResult total;

    run_clips(clips, threads, [&](const std::string& clip) -> Task {
        const io::ClipInfo info = in.info(clip);
        auto done = std::make_shared<DecompressedClipResult>(DecompressedClipResult{clip, info.frames, info.joints, bool(info.compressed)});
        auto finish = [&, done] {
            ++total.clips;
            total.decoded += done->decoded;
            total.frames += done->frames;
            report.clip_done(*done);
        };
        const std::size_t block = r.block_frames ? r.block_frames : default_block_frames(info.joints * 7 * sizeof(double));
        // Not compressed: copied as it is. Longer than a block: the writer's copy decodes it block
        // by block (io/archive.hpp), bounded memory.
        if (!info.compressed || info.frames > block)
            return {[] {}, [&, clip, finish] {
                        w.copy_clip(in, clip, false);
                        finish();
                    }};
        // The stream's bytes read here, decoded on a compute thread, written in order.
        const std::shared_ptr<const codec::StreamReader> s = in.stream(clip);
        auto bytes = std::make_shared<std::vector<std::uint8_t>>(in.stream_bytes(clip, 0, s->info().stream_bytes));
        auto translations = std::make_shared<std::vector<double>>();
        auto q32 = std::make_shared<io::QuatArray<float>>();
        auto q64 = std::make_shared<io::QuatArray<double>>();
        const bool f64 = info.precision == io::Precision::f64;
        const bool coded = info.compressed->translations;
        auto compute = [&in, s, bytes, translations, q32, q64, f64, coded, clip, frames = info.frames] {
            std::vector<double>* t = coded ? translations.get() : nullptr;
            if (f64) {
                *q64 = in.decode_stream<double>(clip, *s, *bytes, 0, 0, frames, t);
                in.check_rotations(clip, *q64);
            } else {
                *q32 = in.decode_stream<float>(clip, *s, *bytes, 0, 0, frames, t);
                in.check_rotations(clip, *q32);
            }
            *bytes = {};
        };
        auto write = [&, translations, q32, q64, f64, coded, clip, info, finish] {
            w.copy_clip_without(in, clip, {"rotations", "translations", "wavelet"});
            if (f64) w.write_rotations(clip, *q64, io::Precision::f64);
            else w.write_rotations(clip, *q32, io::Precision::f32);
            if (coded) w.write_dataset(clip, "translations", translations->data(), {info.frames, info.joints, 3});
            *q32 = {}, *q64 = {}, *translations = {};
            finish();
        };
        return {std::move(compute), std::move(write)};
    });
    w.commit();
    return total;
}

}  // namespace qlift::jobs
