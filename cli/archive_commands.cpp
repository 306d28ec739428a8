// qlift info, decompose, reconstruct, denoise: clip by clip, read and written in order on one
// thread (HDF5 is not thread-safe), transformed in parallel, a few clips in memory at a time.

#include <memory>

#include "cli/commands.hpp"
#include "cli/pipeline.hpp"
#include "engine/transform.hpp"
#include "io/chunks.hpp"

namespace qlift::cli {
namespace {

// Engine errors carry no file or clip: name them.
template <class F>
void in_clip(const fs::path& file, const std::string& clip, F&& f) {
    try {
        f();
    } catch (const TransformError& e) {
        throw UserError(where(file, clip) + ": " + e.what());
    }
}

const char* plural(std::size_t n) { return n == 1 ? "" : "s"; }

// A clip's stored rotations: on the reading thread only the raw chunks are fetched; inflating,
// unshuffling and checking them runs on the compute threads (io/chunks.hpp). Layouts qlift
// cannot decode itself are read through HDF5 instead.
template <class T>
struct StoredRotations {
    io::ChunkLayout layout;
    std::vector<io::EncodedChunk> chunks;
    io::QuatArray<T> values;
    std::size_t off_unit = 0;
    bool renormalize = false;

    void read(const io::ArchiveReader& in, const std::string& clip, bool accept_off_unit) {
        renormalize = accept_off_unit;
        layout = in.rotations_layout(clip);
        if (layout.direct && layout.element_size == sizeof(T)) chunks = in.read_rotation_chunks(clip);
        else values = in.rotations<T>(clip, renormalize ? &off_unit : nullptr);
    }
    void decode(const io::ArchiveReader& in, const std::string& clip) {
        if (chunks.empty()) return;
        try {
            values = io::decode_chunks<T>(layout, chunks);
        } catch (const std::runtime_error& e) {
            throw io::ArchiveError(where(in.path(), clip) + ", dataset 'rotations': " + e.what());
        }
        chunks = {};
        in.check_rotations(clip, values, renormalize ? &off_unit : nullptr);
    }
};

// New rotations for a copied clip, compressed on the compute thread when the stored layout
// allows it (io/chunks.hpp), else handed to HDF5 to compress on the writing thread.
template <class T>
struct NewRotations {
    io::ChunkLayout layout;
    io::QuatArray<T> values;
    std::vector<io::EncodedChunk> chunks;

    void encode() {
        if (!layout.direct || layout.element_size != sizeof(T)) return;
        chunks = io::encode_chunks(layout, values);
        values = {};
    }
    void write(io::ArchiveWriter& w, const std::string& clip) const {
        if (chunks.empty()) w.overwrite_rotations(clip, values);
        else w.write_rotation_chunks(clip, layout, chunks);
    }
};

std::string renormalized(std::size_t off_unit) {
    return off_unit ? "; " + std::to_string(off_unit) + " off-unit quaternions renormalized" : std::string();
}

}  // namespace

void run_info(const std::string& path, const Selection& sel) {
    const io::ArchiveReader in(path);
    const auto clips = selected_clips(in, sel);
    std::printf("%s: qlift archive, %zu clip%s\n", path.c_str(), clips.size(), plural(clips.size()));
    std::printf("  %-24s %8s %7s %9s %-9s %s\n", "clip", "frames", "joints", "rate(Hz)", "precision", "decomposition");
    for (const auto& c : clips) {
        const io::ClipInfo i = in.info(c);
        std::string wavelet = "-";
        if (i.wavelet) wavelet = i.wavelet->scheme + ", " + std::to_string(i.wavelet->levels) + " levels";
        std::printf("  %-24s %8zu %7zu %9.3f %-9s %s\n", c.c_str(), i.frames, i.joints, i.frame_rate,
                    std::string(io::precision_name(i.precision)).c_str(), wavelet.c_str());
    }
}

void run_decompose(const TransformArgs& a) {
    const Scheme scheme = scheme_or_throw(a.scheme);
    const Exec exec = resolve(a.exec);
    const io::ArchiveReader in(a.in);
    const auto clips = selected_clips(in, a.sel);
    io::ArchiveWriter w(a.out, a.force);
    Progress progress(clips.size(), "clips");
    std::size_t off_unit = 0;
    run_clips(clips, thread_count(a.exec.threads), [&](const std::string& c) {
        const io::ClipInfo info = in.info(c);
        in_clip(a.in, c, [&] { check_levels(info.frames, a.levels); });
        ClipTask task;
        with_precision(info.precision, [&]<class T>() {
            auto rotations = std::make_shared<StoredRotations<T>>();
            rotations->read(in, c, a.renormalize);
            auto wavelet = std::make_shared<io::WaveletArrays<T>>();
            task.compute = [=, &a, &in] {
                rotations->decode(in, c);
                *wavelet = decompose_clip(rotations->values, scheme, a.levels, exec);
                rotations->values = {};
            };
            task.write = [=, &w, &in, &progress, &a, &off_unit] {
                off_unit += rotations->off_unit;
                w.copy_clip(in, c, /*drop_wavelet=*/true);
                w.write_wavelet(c, *wavelet, info.precision);
                progress.step(c + ": " + a.scheme + ", " + std::to_string(a.levels) + " levels");
            };
        });
        return task;
    });
    progress.finish();
    w.commit();
    std::printf("decomposed %zu clip%s (%s, %d levels%s) into %s\n", clips.size(), plural(clips.size()), a.scheme.c_str(),
                a.levels, renormalized(off_unit).c_str(), a.out.c_str());
}

void run_reconstruct(const TransformArgs& a) {
    const Exec exec = resolve(a.exec);
    const io::ArchiveReader in(a.in);
    const auto clips = selected_clips(in, a.sel);
    io::ArchiveWriter w(a.out, a.force);
    Progress progress(clips.size(), "clips");
    run_clips(clips, thread_count(a.exec.threads), [&](const std::string& c) {
        const io::ClipInfo info = in.info(c);
        if (!info.wavelet) throw UserError(where(a.in, c) + ": no wavelet group to reconstruct from (make one with qlift decompose)");
        if (!parse_scheme(info.wavelet->scheme))
            throw UserError(where(a.in, c) + ", group 'wavelet': unknown scheme '" + info.wavelet->scheme + "' (expected haar or linear)");
        ClipTask task;
        with_precision(info.precision, [&]<class T>() {
            auto wavelet = std::make_shared<io::WaveletArrays<T>>(in.wavelet<T>(c));
            auto rotations = std::make_shared<NewRotations<T>>();
            rotations->layout = in.rotations_layout(c);
            task.compute = [=] {
                rotations->values = reconstruct_clip(*wavelet, exec);
                *wavelet = {};
                rotations->encode();
            };
            task.write = [=, &w, &in, &progress] {
                w.copy_clip(in, c, /*drop_wavelet=*/true);
                rotations->write(w, c);
                progress.step(c + ": reconstructed");
            };
        });
        return task;
    });
    progress.finish();
    w.commit();
    std::printf("reconstructed %zu clip%s into %s\n", clips.size(), plural(clips.size()), a.out.c_str());
}

void run_denoise(const TransformArgs& a) {
    const Scheme scheme = scheme_or_throw(a.scheme);
    const Exec exec = resolve(a.exec);
    const io::ArchiveReader in(a.in);
    const auto clips = selected_clips(in, a.sel);
    io::ArchiveWriter w(a.out, a.force);
    Progress progress(clips.size(), "clips");
    Change total;
    std::size_t quaternions = 0, off_unit = 0;
    run_clips(clips, thread_count(a.exec.threads), [&](const std::string& c) {
        const io::ClipInfo info = in.info(c);
        in_clip(a.in, c, [&] {
            check_levels(info.frames, a.levels);
            if (a.zero < 0 || a.zero > a.levels)
                throw TransformError("--zero " + std::to_string(a.zero) + " must be between 0 and --levels " + std::to_string(a.levels));
        });
        ClipTask task;
        with_precision(info.precision, [&]<class T>() {
            auto original = std::make_shared<StoredRotations<T>>();
            original->read(in, c, a.renormalize);
            auto denoised = std::make_shared<NewRotations<T>>();
            denoised->layout = original->layout;
            auto change = std::make_shared<Change>();
            task.compute = [=, &a, &in] {
                original->decode(in, c);
                denoised->values = denoise_clip(original->values, scheme, a.levels, a.zero, exec);
                *change = rotation_change(original->values, denoised->values);
                original->values = {};
                denoised->encode();
            };
            task.write = [=, &w, &in, &progress, &total, &quaternions, &off_unit] {
                off_unit += original->off_unit;
                w.copy_clip(in, c, /*drop_wavelet=*/true);
                denoised->write(w, c);
                const std::size_t n = info.frames * info.joints;
                total.mean += change->mean * double(n);
                total.max = std::max(total.max, change->max);
                quaternions += n;
                progress.step(c + ": " + std::to_string(info.frames) + " frames x " + std::to_string(info.joints) +
                              " joints; rotation change mean " + degrees(change->mean) + ", max " + degrees(change->max));
            };
        });
        return task;
    });
    progress.finish();
    w.commit();
    std::printf("denoised %zu clip%s (%s, %d levels, finest %d zeroed%s; rotation change mean %s, max %s) into %s\n",
                clips.size(), plural(clips.size()), a.scheme.c_str(), a.levels, a.zero, renormalized(off_unit).c_str(),
                degrees(quaternions ? total.mean / double(quaternions) : 0).c_str(), degrees(total.max).c_str(),
                a.out.c_str());
}

}  // namespace qlift::cli
