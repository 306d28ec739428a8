// qlift info, decompose, reconstruct, denoise: clip by clip, read and written in order,
// transformed in parallel, a few clips in memory at a time. A clip longer than one block
// (--block-frames) is processed in frame blocks the same way (engine/blocks.hpp), so memory
// follows the block length, not the clip length; the result is bitwise the same.

#include <algorithm>
#include <functional>
#include <memory>
#include <numeric>

#include "cli/commands.hpp"
#include "cli/pipeline.hpp"
#include "engine/blocks.hpp"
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

// Frames [first, first + count) of a clip's stored rotations (the whole clip, or a block's
// window): on the reading thread only the raw chunks are fetched; inflating, unshuffling and
// checking them runs on the compute threads (io/chunks.hpp). Layouts qlift cannot decode itself
// are read through HDF5 instead.
template <class T>
struct StoredRotations {
    io::ChunkLayout layout;
    std::size_t first = 0, count = 0;
    std::vector<io::EncodedChunk> chunks;
    io::QuatArray<T> values;
    std::size_t off_unit = 0;
    bool renormalize = false;

    void read(const io::ArchiveReader& in, const std::string& clip, bool accept_off_unit, const io::ChunkLayout& stored,
              std::size_t first_frame, std::size_t frames) {
        renormalize = accept_off_unit;
        layout = stored;
        first = first_frame, count = frames;
        if (layout.direct && layout.element_size == sizeof(T)) chunks = in.read_rotation_chunks(clip, first, count);
        else values = in.rotation_frames<T>(clip, first, count);
    }
    // Decodes, then checks (and counts off-unit quaternions of) clip frames [from, from + n) only:
    // the frames of the block, not the context it shares with its neighbours.
    void decode(const io::ArchiveReader& in, const std::string& clip, std::size_t from, std::size_t n) {
        if (!chunks.empty()) {
            try {
                values = io::decode_chunks<T>(layout, chunks, first, count);
            } catch (const std::runtime_error& e) {
                throw io::ArchiveError(where(in.path(), clip) + ", dataset 'rotations': " + e.what());
            }
            chunks = {};
        }
        in.check_rotations(clip, values, renormalize ? &off_unit : nullptr, first, from - first, n);
    }
};

// New rotations for clip frames [first, first + values.frames) of a copied clip, compressed on
// the compute thread when the stored layout allows it and they fill whole chunks (io/chunks.hpp),
// else handed to HDF5 to compress on the writing thread.
template <class T>
struct NewRotations {
    io::ChunkLayout layout;
    std::size_t first = 0;
    io::QuatArray<T> values;
    std::vector<io::EncodedChunk> chunks;

    void encode() {
        if (!layout.direct || layout.element_size != sizeof(T) || layout.chunk_rows == 0) return;
        const bool whole_chunks = first % layout.chunk_rows == 0 &&
                                  (values.frames % layout.chunk_rows == 0 || first + values.frames == layout.rows);
        if (!whole_chunks) return;
        chunks = io::encode_chunks(layout, values, first);
        values = {};
    }
    void write(io::ArchiveWriter& w, const std::string& clip) const {
        if (chunks.empty()) w.overwrite_rotation_frames(clip, first, values);
        else w.write_rotation_chunks(clip, layout, chunks);
    }
};

// Rotations per block when --block-frames is not given: about this many bytes of them.
// A few blocks are in flight at once (read ahead, computed on each thread, being written), each
// compute holding its window, its planes and its share: about 3 blocks' worth per thread.
constexpr std::size_t kAutoBlockBytes = std::size_t(64) << 20;

// The frame blocks of a clip (one for a clip that fits in one). Where the stored chunks are
// qlift's to encode and no longer than a block, blocks hold whole chunks, so that each block's
// rotations are compressed on its compute thread; otherwise HDF5 completes a chunk that two
// blocks share, at the cost of one chunk per block.
template <class T>
std::vector<FrameBlock> blocks_of(const io::ClipInfo& info, const io::ChunkLayout& layout, Scheme scheme, int levels,
                                  std::size_t block_frames) {
    if (block_frames == 0) block_frames = std::max<std::size_t>(1, kAutoBlockBytes / (info.joints * 4 * sizeof(T)));
    std::size_t align = 1;
    if (layout.direct && layout.element_size == sizeof(T) && layout.chunk_rows > 0 &&
        std::lcm(std::size_t(1) << levels, layout.chunk_rows) <= block_frames)
        align = layout.chunk_rows;
    return frame_blocks(info.frames, scheme, levels, block_frames, align);
}

// One clip's work from the tasks of its blocks: a clip of one block is one task (read with
// the clip, computed in parallel with other clips); a longer clip runs its blocks as a pipeline
// of their own (read, compute, write in order) inside the clip's write step, with a progress
// bar of its blocks. prepare() runs on the writing thread before the blocks are written,
// finish() after.
ClipTask clip_task(const std::string& clip, const std::vector<FrameBlock>& plan, int threads,
                   const std::function<ClipTask(const FrameBlock&)>& block, const std::function<void()>& prepare,
                   const std::function<void()>& finish) {
    if (plan.size() == 1) {
        ClipTask t = block(plan[0]);
        return {std::move(t.compute), [prepare, write = std::move(t.write), finish] {
                    prepare();
                    write();
                    finish();
                }};
    }
    return {[] {}, [=] {
                prepare();
                Progress progress(plan.size(), "blocks of clip '" + clip + "'");
                run_in_order(plan.size(), threads, [&](std::size_t i) {
                    ClipTask t = block(plan[i]);
                    t.write = [write = std::move(t.write), &progress, &plan, i, &clip] {
                        write();
                        progress.step(clip + ": frames " + std::to_string(plan[i].first) + " to " +
                                      std::to_string(plan[i].last));
                    };
                    return t;
                });
                progress.finish();
                finish();
            }};
}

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
    const int threads = thread_count(a.exec.threads);
    const io::ArchiveReader in(a.in);
    const auto clips = selected_clips(in, a.sel);
    check_room(a.out, {a.in}, 2.2);  // the rotations stay, the coefficients come on top
    io::ArchiveWriter w(a.out, a.force);
    Progress progress(clips.size(), "clips");
    std::size_t off_unit = 0;
    run_clips(clips, threads, [&](const std::string& c) {
        const io::ClipInfo info = in.info(c);
        in_clip(a.in, c, [&] { check_levels(info.frames, a.levels); });
        ClipTask task;
        with_precision(info.precision, [&]<class T>() {
            const io::ChunkLayout layout = in.rotations_layout(c);
            auto clip_off_unit = std::make_shared<std::size_t>(0);
            auto block = [=, &in, &w, &a](const FrameBlock& b) {
                auto rotations = std::make_shared<StoredRotations<T>>();
                rotations->read(in, c, a.renormalize, layout, b.begin, b.end - b.begin);
                auto share = std::make_shared<io::WaveletArrays<T>>();
                return ClipTask{[=, &in, &a] {
                                    rotations->decode(in, c, b.first, b.last - b.first);
                                    *share = decompose_block(rotations->values, b, info.frames, scheme, a.levels, exec);
                                    rotations->values = {};
                                },
                                [=, &w, &a] {
                                    w.write_wavelet_rows(c, 0, block_coarse_rows(b, info.frames, a.levels).first, share->coarse);
                                    for (int j = 1; j <= a.levels; ++j)
                                        w.write_wavelet_rows(c, j, block_detail_rows(b, info.frames, j).first,
                                                             share->details[std::size_t(j - 1)]);
                                    *share = {};
                                    *clip_off_unit += rotations->off_unit;
                                }};
            };
            task = clip_task(
                c, blocks_of<T>(info, layout, scheme, a.levels, a.block_frames), threads, block,
                [=, &w, &in, &a] {
                    w.copy_clip(in, c, /*drop_wavelet=*/true);
                    w.create_wavelet(c, {a.scheme, a.levels, info.frames}, info.joints, info.precision);
                },
                [=, &off_unit, &progress, &a] {
                    off_unit += *clip_off_unit;
                    progress.step(c + ": " + a.scheme + ", " + std::to_string(a.levels) + " levels");
                });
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
    const int threads = thread_count(a.exec.threads);
    const io::ArchiveReader in(a.in);
    const auto clips = selected_clips(in, a.sel);
    check_room(a.out, {a.in}, 0.6);  // the wavelet group, about half the input, is dropped
    io::ArchiveWriter w(a.out, a.force);
    Progress progress(clips.size(), "clips");
    run_clips(clips, threads, [&](const std::string& c) {
        const io::ClipInfo info = in.info(c);
        if (!info.wavelet) throw UserError(where(a.in, c) + ": no wavelet group to reconstruct from (make one with qlift decompose)");
        const auto scheme = parse_scheme(info.wavelet->scheme);
        if (!scheme)
            throw UserError(where(a.in, c) + ", group 'wavelet': unknown scheme '" + info.wavelet->scheme + "' (expected haar or linear)");
        const int levels = info.wavelet->levels;
        ClipTask task;
        with_precision(info.precision, [&]<class T>() {
            const io::ChunkLayout layout = in.rotations_layout(c);
            auto block = [=, &in, &w](const FrameBlock& b) {
                auto window = std::make_shared<io::WaveletArrays<T>>();
                window->meta = {info.wavelet->scheme, levels, b.end - b.begin};
                const BandSlice s = window_coarse_rows(b, info.frames, levels);
                window->coarse = in.wavelet_rows<T>(c, 0, s.first, s.count);
                for (int j = 1; j <= levels; ++j) {
                    const BandSlice d = window_detail_rows(b, info.frames, j);
                    window->details.push_back(in.wavelet_rows<T>(c, j, d.first, d.count));
                }
                auto rotations = std::make_shared<NewRotations<T>>();
                rotations->layout = layout;
                rotations->first = b.first;
                return ClipTask{[=] {
                                    rotations->values = reconstruct_block(*window, b, exec);
                                    *window = {};
                                    rotations->encode();
                                },
                                [=, &w] { rotations->write(w, c); }};
            };
            task = clip_task(
                c, blocks_of<T>(info, layout, *scheme, levels, a.block_frames), threads, block,
                [=, &w, &in] { w.copy_clip(in, c, /*drop_wavelet=*/true); },
                [=, &progress] { progress.step(c + ": reconstructed"); });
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
    const int threads = thread_count(a.exec.threads);
    const io::ArchiveReader in(a.in);
    const auto clips = selected_clips(in, a.sel);
    check_room(a.out, {a.in}, 1.1);  // measured: a denoised archive is up to 6% larger
    io::ArchiveWriter w(a.out, a.force);
    Progress progress(clips.size(), "clips");
    Change total;
    std::size_t quaternions = 0, off_unit = 0;
    run_clips(clips, threads, [&](const std::string& c) {
        const io::ClipInfo info = in.info(c);
        in_clip(a.in, c, [&] {
            check_levels(info.frames, a.levels);
            if (a.zero < 0 || a.zero > a.levels)
                throw TransformError("--zero " + std::to_string(a.zero) + " must be between 0 and --levels " + std::to_string(a.levels));
        });
        ClipTask task;
        with_precision(info.precision, [&]<class T>() {
            const io::ChunkLayout layout = in.rotations_layout(c);
            // The clip's change, summed over its blocks: mean weighted by frames.
            auto clip_change = std::make_shared<Change>();
            auto clip_off_unit = std::make_shared<std::size_t>(0);
            auto block = [=, &in, &w, &a](const FrameBlock& b) {
                auto original = std::make_shared<StoredRotations<T>>();
                original->read(in, c, a.renormalize, layout, b.begin, b.end - b.begin);
                auto denoised = std::make_shared<NewRotations<T>>();
                denoised->layout = layout;
                denoised->first = b.first;
                auto change = std::make_shared<Change>();
                return ClipTask{[=, &in, &a] {
                                    original->decode(in, c, b.first, b.last - b.first);
                                    denoised->values = denoise_block(original->values, b, scheme, a.levels, a.zero, exec);
                                    *change = rotation_change(original->values, denoised->values, b.first - b.begin);
                                    original->values = {};
                                    denoised->encode();
                                },
                                [=, &w] {
                                    denoised->write(w, c);
                                    *denoised = {};
                                    clip_change->mean += change->mean * double(b.last - b.first) / double(info.frames);
                                    clip_change->max = std::max(clip_change->max, change->max);
                                    *clip_off_unit += original->off_unit;
                                }};
            };
            task = clip_task(
                c, blocks_of<T>(info, layout, scheme, a.levels, a.block_frames), threads, block,
                [=, &w, &in] { w.copy_clip(in, c, /*drop_wavelet=*/true); },
                [=, &total, &quaternions, &off_unit, &progress] {
                    off_unit += *clip_off_unit;
                    const std::size_t n = info.frames * info.joints;
                    total.mean += clip_change->mean * double(n);
                    total.max = std::max(total.max, clip_change->max);
                    quaternions += n;
                    progress.step(c + ": " + std::to_string(info.frames) + " frames x " + std::to_string(info.joints) +
                                  " joints; rotation change mean " + degrees(clip_change->mean) + ", max " +
                                  degrees(clip_change->max));
                });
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
