#include "engine/jobs/archive_transform.hpp"

#include <cmath>
#include <algorithm>
#include <cstdlib>
#include <functional>
#include <memory>
#include <mutex>
#include <numeric>

#include "base/blocks.hpp"
#include "engine/jobs/common.hpp"
#include "engine/jobs/pipeline.hpp"
#include "engine/jobs/profile.hpp"
#include "engine/transform/transform.hpp"
#include "io/archive.hpp"
#include "io/chunks.hpp"
#include "io/raw_rows.hpp"

namespace qlift::jobs {

std::string_view operation_gerund(Operation op) noexcept {
    switch (op) {
    case Operation::decompose: return "decomposing";
    case Operation::reconstruct: return "reconstructing";
    case Operation::denoise: break;
    }
    return "denoising";
}

OutOfMemory::OutOfMemory(Operation o, const std::filesystem::path& file, const std::string& clip, std::size_t frames,
                         std::size_t joint_count)
    : qlift::OutOfMemory("out of memory while " + std::string(operation_gerund(o)) + " clip '" + clip + "' of " +
                             file.string() + " (blocks of " + std::to_string(frames) + " frames x " +
                             std::to_string(joint_count) + " joints)",
                         frames),
      op(o), joints(joint_count) {}

namespace {

// Engine errors carry no file or clip: name them.
template <class F>
void in_clip(const fs::path& file, const std::string& clip, F&& f) {
    try {
        f();
    } catch (const TransformError& e) {
        throw InputError(where(file, clip) + ": " + e.what());
    }
}

// Frames [first, first + count) of a clip's stored rotations (the whole clip, or a block's
// window): on the reading thread only the raw chunks are fetched; inflating, unshuffling and
// checking them runs on the compute threads (io/chunks.hpp). Layouts qlift cannot decode itself
// are read through HDF5 instead.
// QLIFT_RAW_READS=0: read unfiltered rotations through HDF5's chunk calls instead (for comparison).
const bool raw_reads = [] {
    const char* v = std::getenv("QLIFT_RAW_READS");
    return v == nullptr || std::string_view(v) != "0";
}();

template <class T>
struct StoredRotations {
    io::ChunkLayout layout;
    std::size_t first = 0, count = 0;
    std::vector<io::EncodedChunk> chunks;
    io::RawRows raw;  // unfiltered chunks: read with pread on the compute thread (io/raw_rows.hpp)
    io::QuatArray<T> values;
    std::size_t off_unit = 0;
    bool renormalize = false;

    void read(const io::ArchiveReader& in, const std::string& clip, bool accept_off_unit, const io::ChunkLayout& stored,
              std::size_t first_frame, std::size_t frames) {
        renormalize = accept_off_unit;
        layout = stored;
        first = first_frame, count = frames;
        if (layout.unfiltered() && layout.element_size == sizeof(T) && raw_reads)
            raw = in.raw_rotations(clip);
        if (raw.valid()) return;
        if (layout.direct && layout.element_size == sizeof(T)) chunks = in.read_rotation_chunks(clip, first, count);
        else values = in.rotation_frames<T>(clip, first, count);
    }
    // Decodes, then checks (and counts off-unit quaternions of) clip frames [from, from + n) only:
    // the frames of the block, not the context it shares with its neighbours.
    void decode(const io::ArchiveReader& in, const std::string& clip, std::size_t from, std::size_t n) {
        if (raw.valid()) {
            try {
                values = io::read_raw_rows<T>(raw, first, count);
            } catch (const std::runtime_error& e) {
                throw io::ArchiveError(where(in.path(), clip) + ", dataset 'rotations': " + e.what());
            }
            raw = {};
        } else if (!chunks.empty()) {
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
    bool written = false;  // raw (io/raw_rows.hpp), by write_raw()

    void encode() {
        if (!layout.direct || layout.element_size != sizeof(T) || layout.chunk_rows == 0) return;
        const bool whole_chunks = first % layout.chunk_rows == 0 &&
                                  (values.frames % layout.chunk_rows == 0 || first + values.frames == layout.rows);
        if (!whole_chunks) return;
        chunks = io::encode_chunks(layout, values, first);
        values = {};
    }
    void write(io::ArchiveWriter& w, const std::string& clip) const {
        if (written) return;
        if (chunks.empty()) w.overwrite_rotation_frames(clip, first, values);
        else w.write_chunks(clip, "rotations", layout, chunks);
    }
};

// Rotations per block when no block length is given: default_block_bytes of them (base/blocks.hpp).
// A few blocks are in flight at once (read ahead, computed on each thread, being written), each
// compute holding its window, its planes and its share: about 3 blocks' worth per thread.

// The frame blocks of a clip (one for a clip that fits in one). Where the stored chunks are
// qlift's to encode and no longer than a block, blocks hold whole chunks, so that each block's
// rotations are compressed on its compute thread; otherwise HDF5 completes a chunk that two
// blocks share, at the cost of one chunk per block.
template <class T>
std::vector<FrameBlock> blocks_of(const io::ClipInfo& info, const io::ChunkLayout& layout, Scheme scheme, int levels,
                                  std::size_t block_frames, std::optional<std::size_t> context = std::nullopt) {
    if (block_frames == 0) block_frames = default_block_frames(info.joints * 4 * sizeof(T));
    std::size_t align = 1;
    if (layout.direct && layout.element_size == sizeof(T) && layout.chunk_rows > 0 &&
        std::lcm(std::size_t(1) << levels, layout.chunk_rows) <= block_frames)
        align = layout.chunk_rows;
    if (context) return frame_blocks_with_context(info.frames, levels, block_frames, align, *context);
    return frame_blocks(info.frames, scheme, levels, block_frames, align);
}

TransformProgress silent;

bool raw_writes_enabled() {
    const char* v = std::getenv("QLIFT_RAW_WRITES");
    return v == nullptr || std::string_view(v) != "0";
}

// The whole job's state; lives for the duration of transform_archive().
struct Job {
    const TransformRequest& r;
    const io::ArchiveReader& in;
    io::ArchiveWriter& w;
    TransformProgress& progress;
    Exec exec;
    int threads;
    TransformResult total;
    std::size_t quaternions = 0;
    std::size_t joints = 0;  // of every clip done, for the mean noise
    // Held for every call on `w`: a clip of one block creates its output on the reading thread
    // (ClipJob::prepare), while the writing thread writes earlier clips.
    mutable std::mutex writing;
    // New unfiltered values are written raw (io/raw_rows.hpp) by the writing thread, not through
    // HDF5 (its chunk path and global lock); QLIFT_RAW_WRITES=0 turns that off (for comparison).
    bool raw = true;
};

// Where a clip's new values go when they are written raw (io/raw_rows.hpp): set by prepare()
// before any of the clip's blocks is computed.
struct RawTargets {
    io::RawRows rotations;           // denoise, reconstruct: the new rotations; decompose: the copied ones
    std::vector<io::RawRows> parts;  // decompose: coarse, detail_1 .. detail_levels (empty: through HDF5)
};

// One block's data, from its read to its write.
template <class T>
struct BlockWork {
    StoredRotations<T> original;  // decompose, denoise: the window's rotations
    io::WaveletArrays<T> window;  // reconstruct: the window's rows of every band
    io::WaveletArrays<T> share;   // decompose: the block's rows of every band
    bool share_written = false;   // decompose: written raw, by write_raw()
    NewRotations<T> rotations;    // reconstruct, denoise: the block's new rotations
    Change change;                // denoise: between the block's original and new rotations
    double noise = 0;             // denoise with thresholds: the clip's estimated noise
    std::size_t off_unit_coefficients = 0;  // reconstruct: in the block's own rows (not its context)
};

// Quaternions of rows [first, first + count) of a whose norm is off 1 by more than the reader's
// tolerance: the ones reconstruct --renormalize accepted and renormalizes.
template <class T>
std::size_t off_unit_rows(const io::QuatArray<T>& a, std::size_t first, std::size_t count) {
    std::size_t n = 0;
    for (std::size_t i = first * a.joints * 4, end = (first + count) * a.joints * 4; i < end; i += 4) {
        const double w = a.data[i], x = a.data[i + 1], y = a.data[i + 2], z = a.data[i + 3];
        n += std::abs(std::sqrt(w * w + x * x + y * y + z * z) - 1) > io::unit_tolerance;
    }
    return n;
}

// A clip of the job, in its own precision: what the operations differ in, step by step.
template <class T>
struct ClipJob {
    const Job& job;
    std::string clip;
    io::ClipInfo info;
    Scheme scheme;
    int levels;
    io::ChunkLayout layout;      // the input's rotations
    io::Compression compression;  // the output's rotations or wavelet group
    io::ChunkLayout out_layout;  // the output's rotations (reconstruct, denoise)
    // Thresholds on a clip of several blocks: the passes' state (engine/denoise/denoise.hpp).
    std::shared_ptr<ThresholdStream<T>> stream;
    std::shared_ptr<RawTargets> raw = std::make_shared<RawTargets>();

    Operation op() const { return job.r.op; }

    static bool unfiltered(const io::ChunkLayout& l) {
        return l.unfiltered() && l.element_size == sizeof(T);
    }
    // Values written raw name the output and the clip when that fails.
    template <class F>
    void raw_write(F&& f) const {
        try {
            f();
        } catch (const std::runtime_error& e) {
            throw io::ArchiveError(where(job.w.dest(), clip) + ": " + e.what());
        }
    }

    // On the writing thread, before the clip's first block is written. New rotations go into a
    // dataset made anew (the input's are not copied only to be overwritten), chunked as the
    // input's so that blocks stay aligned to whole chunks.
    void prepare() const {
        const profile::Scope timed(profile::write_prepare);
        const std::lock_guard lock(job.writing);
        if (op() == Operation::decompose) {
            // Unfiltered rotations are not copied by HDF5 but written raw from the values read
            // for the transform (compute); others are copied as they are.
            if (unfiltered(layout) && job.raw) {
                job.w.copy_clip(job.in, clip, /*drop_wavelet=*/true, /*drop_rotations=*/true);
                job.w.create_rotations_like(job.in, clip, io::Compression{-1}, layout.chunk_rows);
                raw->rotations = job.w.raw_rows(clip, "rotations");
                if (!raw->rotations.valid())
                    throw io::ArchiveError(where(job.w.dest(), clip) + ", dataset 'rotations': not allocated for raw "
                                           "writes (internal error)");
            } else {
                job.w.copy_clip(job.in, clip, /*drop_wavelet=*/true);
            }
            job.w.set_quaternion_compression(compression);
            job.w.create_wavelet(clip, {std::string(scheme_name(scheme)), levels, info.frames}, info.joints, info.precision);
            if (compression.deflate_level < 0 && job.raw) {
                for (int j = 0; j <= levels; ++j) {
                    raw->parts.push_back(
                        job.w.raw_rows(clip, "wavelet/" + (j == 0 ? std::string("coarse") : "detail_" + std::to_string(j))));
                    if (!raw->parts.back().valid()) {
                        raw->parts.clear();
                        break;
                    }
                }
            }
            return;
        }
        job.w.copy_clip(job.in, clip, /*drop_wavelet=*/true, /*drop_rotations=*/true);
        const io::ChunkLayout made =
            job.w.create_rotations_like(job.in, clip, compression, layout.direct ? layout.chunk_rows : 0);
        if (unfiltered(out_layout) && job.raw) raw->rotations = job.w.raw_rows(clip, "rotations");
        if (out_layout.direct && (!made.direct || made.chunk_rows != out_layout.chunk_rows ||
                                  made.deflate_level != out_layout.deflate_level || made.shuffle != out_layout.shuffle))
            throw io::ArchiveError(where(job.w.dest(), clip) + ", dataset 'rotations': not stored as " +
                                   compression.name() + " asked (internal error)");
    }
    // On the reading thread.
    void read(BlockWork<T>& k, const FrameBlock& b) const {
        const profile::Scope timed(profile::read);
        if (op() == Operation::reconstruct) {
            // With renormalize, off-unit coefficients are accepted here (the reader counts every
            // row it reads, context included) and counted once, in the block's own rows, below.
            std::size_t accepted = 0;
            std::size_t* accept = job.r.renormalize ? &accepted : nullptr;
            k.window.meta = {info.wavelet->scheme, levels, b.end - b.begin};
            const BandSlice s = window_coarse_rows(b, info.frames, levels), own = block_coarse_rows(b, info.frames, levels);
            k.window.coarse = job.in.wavelet_rows<T>(clip, 0, s.first, s.count, accept);
            if (accept) k.off_unit_coefficients += off_unit_rows(k.window.coarse, own.first - s.first, own.count);
            for (int j = 1; j <= levels; ++j) {
                const BandSlice d = window_detail_rows(b, info.frames, j), mine = block_detail_rows(b, info.frames, j);
                k.window.details.push_back(job.in.wavelet_rows<T>(clip, j, d.first, d.count, accept));
                if (accept) k.off_unit_coefficients += off_unit_rows(k.window.details.back(), mine.first - d.first, mine.count);
            }
        } else {
            k.original.read(job.in, clip, job.r.renormalize, layout, b.begin, b.end - b.begin);
        }
        k.rotations.layout = out_layout;
        k.rotations.first = b.first;
    }
    // On any thread.
    void compute(BlockWork<T>& k, const FrameBlock& b) const {
        if (op() != Operation::reconstruct) {
            const profile::Scope timed(profile::decode);
            k.original.decode(job.in, clip, b.first, b.last - b.first);
        }
        profile::Scope timed(profile::transform);
        switch (op()) {
        case Operation::decompose:
            k.share = decompose_block(k.original.values, b, info.frames, scheme, levels, job.exec);
            break;
        case Operation::reconstruct:
            k.rotations.values = reconstruct_block(k.window, b, job.exec);
            k.window = {};
            break;
        case Operation::denoise:
            if (job.r.thresholds && stream) {  // a block of a long clip, after the first passes
                k.rotations.values = threshold_denoise_block(*stream, k.original.values, b, job.exec);
                k.noise = mean_noise();
            } else if (job.r.thresholds) {  // one block: the whole clip
                k.rotations.values =
                    threshold_denoise_clip(k.original.values, scheme, levels, *job.r.thresholds, job.exec, k.noise);
            } else
                k.rotations.values = denoise_block(k.original.values, b, scheme, levels, job.r.zero, job.exec);
            timed.then(profile::change);
            k.change = rotation_change(k.original.values, k.rotations.values, b.first - b.begin);
            break;
        }
        timed.then(profile::encode);
        if (op() != Operation::decompose) {
            if (raw->rotations.valid()) k.rotations.written = true;
            else k.rotations.encode();
        } else if (!raw->parts.empty())
            k.share_written = true;
        if (op() != Operation::decompose || !raw->rotations.valid()) k.original.values = {};  // else written raw
    }
    // The values that go out raw (io/raw_rows.hpp), on the writing thread: one writer per file.
    // From the compute threads, two pwrites into one file at once spun on the file's lock in the
    // kernel (4-6 s of system time in some runs of the 800-clip archive, 1.3-2.3 s in others).
    void write_raw(BlockWork<T>& k, const FrameBlock& b) const {
        if (op() == Operation::decompose) {
            if (raw->rotations.valid() && !k.original.values.data.empty()) {  // the block's own rows of the copied rotations
                raw_write([&] {
                    io::write_raw_rows(raw->rotations, b.first,
                                       k.original.values.data.data() + (b.first - b.begin) * info.joints * 4,
                                       b.last - b.first);
                });
                k.original.values = {};
            }
            if (!raw->parts.empty() && !k.share.details.empty()) {
                raw_write([&] {
                    io::write_raw_rows(raw->parts[0], block_coarse_rows(b, info.frames, levels).first, k.share.coarse);
                    for (int j = 1; j <= levels; ++j)
                        io::write_raw_rows(raw->parts[std::size_t(j)], block_detail_rows(b, info.frames, j).first,
                                           k.share.details[std::size_t(j - 1)]);
                });
                k.share = {};
            }
        } else if (raw->rotations.valid() && k.rotations.values.frames > 0) {
            raw_write([&] { io::write_raw_rows(raw->rotations, k.rotations.first, k.rotations.values); });
            k.rotations.values = {};
        }
    }
    // On the writing thread, before the blocks of a long clip denoised by thresholds: passes 1
    // and 2 over every block's window (read and checked as the blocks are, then dropped).
    void first_passes(const std::vector<FrameBlock>& plan) const {
        for (int pass = 1; pass <= 2; ++pass) {
            for (const FrameBlock& b : plan) {
                StoredRotations<T> r;
                r.read(job.in, clip, job.r.renormalize, layout, b.begin, b.end - b.begin);
                r.decode(job.in, clip, b.first, b.last - b.first);
                if (pass == 1) threshold_noise_pass(*stream, r.values, b, job.exec);
                else threshold_details_pass(*stream, r.values, b, job.exec);
            }
            if (pass == 1) stream->finish_noise();
            else stream->finish_details();
        }
    }
    double mean_noise() const {
        double sum = 0;
        for (double v : stream->noise()) sum += v;
        return stream->noise().empty() ? 0 : sum / double(stream->noise().size());
    }
    // On the writing thread, in order.
    void write(BlockWork<T>& k, const FrameBlock& b) const {
        const profile::Scope timed(profile::write_values);
        write_raw(k, b);
        if (k.rotations.written || k.share_written) return;
        const std::lock_guard lock(job.writing);
        if (op() != Operation::decompose) return k.rotations.write(job.w, clip);
        job.w.write_wavelet_rows(clip, 0, block_coarse_rows(b, info.frames, levels).first, k.share.coarse);
        for (int j = 1; j <= levels; ++j)
            job.w.write_wavelet_rows(clip, j, block_detail_rows(b, info.frames, j).first, k.share.details[std::size_t(j - 1)]);
    }
};

// One clip's work from the tasks of its blocks: a clip of one block is one task (read with
// the clip, computed in parallel with other clips); a longer clip runs its blocks as a pipeline
// of their own (read, compute, write in order) inside the clip's write step, reporting its
// blocks. prepare() runs before the blocks are computed — for a clip of one block on the reading
// thread, with the clip's read, for a longer clip in its write step — and finish() after they
// are written.
Task clip_task(const std::string& clip, const std::vector<FrameBlock>& plan, int threads, TransformProgress& progress,
               const std::function<Task(const FrameBlock&)>& block, const std::function<void()>& prepare,
               const std::function<void()>& finish) {
    if (plan.size() == 1) {
        prepare();
        Task t = block(plan[0]);
        return {std::move(t.compute), [write = std::move(t.write), finish] {
                    write();
                    finish();
                }};
    }
    return {[] {}, [=, &progress] {
                prepare();
                progress.blocks_started(clip, plan.size());
                run_in_order(plan.size(), threads, [&](std::size_t i) {
                    Task t = block(plan[i]);
                    t.write = [write = std::move(t.write), &progress, &plan, i, &clip] {
                        write();
                        progress.block_done(clip, plan[i]);
                    };
                    return t;
                });
                progress.blocks_finished(clip);
                finish();
            }};
}

// What a clip's work was doing, for OutOfMemory.
struct MemoryContext {
    Operation op;
    const fs::path& file;
    std::string clip;
    std::size_t block_frames, joints;

    template <class F>
    void run(F&& f) const {
        try {
            f();
        } catch (const qlift::OutOfMemory&) {
            throw;
        } catch (const std::bad_alloc&) {
            throw OutOfMemory(op, file, clip, block_frames, joints);
        }
    }
    Task guard(Task t) const {
        return {[*this, f = std::move(t.compute)] { run(f); }, [*this, f = std::move(t.write)] { run(f); }};
    }
};

template <class T>
Task clip_task_of(Job& job, const std::string& c, const io::ClipInfo& info, Scheme scheme, int levels) {
    const io::ChunkLayout in_layout = job.in.rotations_layout(c);
    const io::Compression kept = in_layout.direct && (in_layout.shuffle || in_layout.deflate_level < 0)
                                     ? io::Compression{in_layout.deflate_level}
                                     : io::kDefaultQuatCompression;
    const io::Compression compression = job.r.compression.value_or(kept);
    io::ChunkLayout out_layout = in_layout;
    out_layout.shuffle = compression.deflate_level >= 0;
    out_layout.deflate_level = compression.deflate_level;
    std::shared_ptr<ThresholdStream<T>> stream;
    if (job.r.op == Operation::denoise && job.r.thresholds)
        stream = std::make_shared<ThresholdStream<T>>(info.frames, info.joints, scheme, levels, *job.r.thresholds, job.exec);
    // Thresholds: blocks with the context their shifts need; one block is the whole clip.
    const auto plan = stream ? blocks_of<T>(info, in_layout, scheme, levels, job.r.block_frames, stream->context())
                             : blocks_of<T>(info, in_layout, scheme, levels, job.r.block_frames);
    if (plan.size() == 1) stream.reset();
    auto cj = std::make_shared<const ClipJob<T>>(
        ClipJob<T>{job, c, info, scheme, levels, in_layout, compression, out_layout, stream});
    auto result = std::make_shared<ClipResult>(ClipResult{c, info.frames, info.joints, scheme, levels, 0, {}, 0});
    auto block = [cj, result](const FrameBlock& b) {
        auto k = std::make_shared<BlockWork<T>>();
        cj->read(*k, b);
        return Task{[cj, k, b] { cj->compute(*k, b); },
                    [cj, k, b, result] {
                        cj->write(*k, b);
                        // The clip's change, summed over its blocks: mean weighted by frames.
                        result->change.mean += k->change.mean * double(b.last - b.first) / double(cj->info.frames);
                        result->change.max = std::max(result->change.max, k->change.max);
                        result->off_unit += k->original.off_unit + k->off_unit_coefficients;
                        result->noise = k->noise;
                        *k = {};
                    }};
    };
    const MemoryContext memory{job.r.op, job.r.in, c, plan[0].last - plan[0].first, info.joints};
    Task task;
    memory.run([&] {
        task = clip_task(c, plan, job.threads, job.progress, block,
                         [cj, plan] {
                             cj->prepare();
                             if (cj->stream) cj->first_passes(plan);
                         },
        [&job, result] {
            const std::size_t n = result->frames * result->joints;
            job.total.off_unit += result->off_unit;
            job.total.change.mean += result->change.mean * double(n);
            job.total.change.max = std::max(job.total.change.max, result->change.max);
            job.total.noise += result->noise * double(result->joints);
            job.joints += result->joints;
            job.quaternions += n;
            ++job.total.clips;
            job.progress.clip_done(*result);
        });
    });
    return memory.guard(std::move(task));
}

// Measured or reasoned sizes of the output against the input's.
double room_factor(Operation op) {
    switch (op) {
    case Operation::decompose: return 2.2;    // the rotations stay, the coefficients come on top
    case Operation::reconstruct: return 0.6;  // the wavelet group, about half the input, is dropped
    case Operation::denoise: break;
    }
    return 1.1;  // measured: a denoised archive is up to 6% larger
}

}  // namespace

TransformResult transform_archive(const TransformRequest& r, TransformProgress* progress) {
    const io::ArchiveReader in(r.in);
    const auto clips = selected_clips(in, r.clips);
    check_room(r.out, {r.in}, room_factor(r.op));
    io::ArchiveWriter w(r.out, r.overwrite);
    Job job{r, in, w, progress ? *progress : silent, r.exec, thread_count(r.exec.threads), {}, 0, 0, {}, raw_writes_enabled()};
    w.set_raw_allocation(job.raw);
    job.progress.started(clips.size());
    run_clips(clips, job.threads, [&](const std::string& c) {
        const profile::Scope timed(profile::reading);
        const io::ClipInfo info = in.info(c);
        Scheme scheme = r.scheme;
        int levels = r.levels;
        if (r.op == Operation::denoise && r.thresholds && levels == 0) levels = default_denoise_levels(info.frames);
        if (r.op == Operation::reconstruct) {
            if (!info.wavelet)
                throw FileError(where(r.in, c) + ": no wavelet group to reconstruct from (make one with qlift decompose)");
            const auto stored = parse_scheme(info.wavelet->scheme);
            if (!stored)
                throw FileError(where(r.in, c) + ", group 'wavelet': unknown scheme '" + info.wavelet->scheme +
                                "' (expected haar or linear)");
            scheme = *stored;
            levels = info.wavelet->levels;
        } else {
            in_clip(r.in, c, [&] { check_levels(info.frames, levels); });
            if (r.op == Operation::denoise && r.thresholds)
                check_shifts(r.thresholds->shifts, levels, where(r.in, c));
            else if (r.op == Operation::denoise)
                check_zero(r.zero, levels, where(r.in, c));
        }
        Task task;
        with_precision(info.precision, [&]<class T>() { task = clip_task_of<T>(job, c, info, scheme, levels); });
        return task;
    });
    {
        const profile::Scope timed(profile::commit);
        w.commit();
    }
    if (job.quaternions) job.total.change.mean /= double(job.quaternions);
    if (job.joints) job.total.noise /= double(job.joints);
    return job.total;
}

}  // namespace qlift::jobs
