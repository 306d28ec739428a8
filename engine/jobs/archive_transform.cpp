#include "engine/jobs/archive_transform.hpp"

#include "base/quote.hpp"

#include <cmath>
#include <algorithm>
#include <functional>
#include <memory>
#include <mutex>
#include <numeric>
#include <tuple>
#include <utility>

#include "base/blocks.hpp"
#include "engine/jobs/common.hpp"
#include "engine/jobs/pipeline.hpp"
#include "engine/jobs/profile.hpp"
#include "engine/denoise/positions.hpp"
#include "engine/transform/transform.hpp"
#include "io/archive.hpp"
#include "io/rotation_io.hpp"

namespace qlift::jobs {

std::string_view operation_gerund(Operation op) noexcept {
    switch (op) {
    case Operation::decompose: return "decomposing";
    case Operation::reconstruct: return "reconstructing";
    case Operation::edit: return "editing";
    case Operation::denoise: break;
    }
    return "denoising";
}

OutOfMemory::OutOfMemory(Operation o, const std::filesystem::path& file, const std::string& clip, std::size_t frames,
                         std::size_t joint_count)
    : qlift::OutOfMemory("out of memory while " + std::string(operation_gerund(o)) + " clip " + in_quotes(clip) + " of " +
                             escaped(file.string()) + " (blocks of " + std::to_string(frames) + " frames x " +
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
    const std::size_t chunk = io::whole_chunk_rows<T>(layout);
    const std::size_t align = std::lcm(std::size_t(1) << levels, chunk) <= block_frames ? chunk : 1;
    if (context) return frame_blocks_with_context(info.frames, levels, block_frames, align, *context);
    return frame_blocks(info.frames, scheme, levels, block_frames, align);
}

TransformProgress silent;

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
    // Held for every HDF5 call on `w` (the writers of io/rotation_io.hpp hold it for theirs): a
    // clip of one block creates its output on the reading thread (ClipJob::prepare), while the
    // writing thread writes earlier clips.
    mutable std::mutex writing;
};

// Where a clip's new values go (io/rotation_io.hpp: the writers choose raw pwrite, encoded chunks
// or HDF5): set by prepare() before any of the clip's blocks is computed.
template <class T>
struct Outputs {
    io::RowsWriter<T> rotations;            // denoise, reconstruct: the new rotations; decompose: the copied ones
    std::vector<io::RowsWriter<T>> bands;   // decompose: coarse, detail_1 .. detail_levels
};

// One block's data, from its read to its write.
template <class T>
struct BlockWork {
    io::FetchedRotations<T> stored;  // decompose, denoise: the window's rotations as fetched
    io::QuatArray<T> original;       // decompose, denoise: the window's rotations, decoded and checked
    std::size_t off_unit = 0;        // with renormalize: off-unit rotations in the block's own frames
    io::WaveletArrays<T> window;     // reconstruct: the window's rows of every band
    io::WaveletArrays<T> share;      // decompose: the block's rows of every band
    io::QuatArray<T> rotations;      // reconstruct, denoise: the block's new rotations
    io::PendingRows<T> pending;      // reconstruct, denoise: them, prepared for writing
    Change change;                   // denoise: between the block's original and new rotations
    double noise = 0;                // denoise with thresholds: the clip's estimated noise
    std::size_t clamped = 0;         // edit: details clamped in the block's own rows
    std::vector<FaultRepair> faults; // denoise with faults: those starting in the block's frames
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
    io::ChunkLayout layout;       // the input's rotations
    io::Compression compression;  // the output's rotations or wavelet group
    // Thresholds on a clip of several blocks: the passes' state (engine/denoise/denoise.hpp).
    std::shared_ptr<ThresholdStream<T>> stream;
    // decompose, denoise: the input's rotations (io/rotation_io.hpp; made on the reading thread).
    std::shared_ptr<const io::RotationReader<T>> input;
    std::shared_ptr<Outputs<T>> out = std::make_shared<Outputs<T>>();
    // edit: the clip's gains per level and joint, and the joints whose gains are all 1 (copied).
    std::shared_ptr<const LevelGains<T>> gains;
    std::vector<bool> kept;
    // edit with a coarse gain: the gains per joint, the reference set by mean_pass() (else null).
    std::shared_ptr<CoarseGains> coarse;
    // denoise with positions: the mean estimated noise per axis and the axes (set by prepare()).
    std::shared_ptr<std::pair<double, std::size_t>> position_noise = std::make_shared<std::pair<double, std::size_t>>();

    Operation op() const { return job.r.op; }

    // On the writing thread, before the clip's first block is written. New rotations go into a
    // dataset made anew (the input's are not copied only to be overwritten), chunked as the
    // input's where qlift writes those chunks itself, so that blocks stay aligned to whole chunks.
    void prepare() const {
        const profile::Scope timed(profile::write_prepare);
        const std::lock_guard lock(job.writing);
        if (op() == Operation::decompose) {
            // The copied rotations are written from the values read for the transform when that
            // is cheaper than HDF5's copy (the writer says so: wants_rows()).
            out->rotations = io::copy_clip_for_rows<T>(job.w, job.in, clip, layout, job.r.storage, &job.writing);
            out->bands = io::create_wavelet_bands<T>(job.w, clip, {scheme, levels, info.frames}, info.joints,
                                                     info.precision, compression, job.r.storage, &job.writing);
            return;
        }
        if (denoises_positions()) {
            job.w.copy_clip_without(job.in, clip, {"wavelet", "rotations", "translations"});
            write_denoised_positions();
        } else {
            job.w.copy_clip(job.in, clip, /*drop_wavelet=*/true, /*drop_rotations=*/true);
        }
        out->rotations = io::create_rotations<T>(job.w, job.in, clip, compression, io::kept_chunk_rows(layout),
                                                 job.r.storage, &job.writing);
    }
    bool denoises_positions() const {
        return op() == Operation::denoise && job.r.thresholds && job.r.positions && job.in.has_dataset(clip, "translations");
    }
    // The clip's translations with each joint's position channels denoised (whole: a few doubles
    // per frame), written in place of the copied ones; the noise estimate into *position_noise.
    void write_denoised_positions() const {
        std::vector<std::size_t> shape;
        std::vector<double> t = job.in.read_dataset<double>(clip, "translations", &shape);
        if (shape.size() != 3 || shape[0] != info.frames || shape[1] != info.joints || shape[2] != 3)
            throw FileError(where(job.r.in, clip) + ", dataset 'translations': expected shape [" +
                            std::to_string(info.frames) + ", " + std::to_string(info.joints) + ", 3]");
        const std::vector<std::uint8_t> axes = jobs::position_axes(job.in, clip, info.joints);
        const ThresholdOptions& o = *job.r.thresholds;
        double sum = 0;
        std::size_t count = 0;
        for (std::size_t j = 0; j < info.joints; ++j) {
            if (!axes[j]) continue;
            double noise[3];
            denoise_positions(t.data() + 3 * j, info.frames, 3 * info.joints, axes[j], scheme, levels, o.mode, o.rule, noise);
            for (int a = 0; a < 3; ++a)
                if (axes[j] >> a & 1) sum += noise[a], ++count;
        }
        job.w.write_dataset<double>(clip, "translations", t.data(), shape);
        position_noise->first = count ? sum / double(count) : 0;
        position_noise->second = count;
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
            k.stored = input->fetch(b.begin, b.end - b.begin);
        }
    }
    // On any thread.
    void compute(BlockWork<T>& k, const FrameBlock& b) const {
        if (op() != Operation::reconstruct) {
            const profile::Scope timed(profile::decode);
            // Checks (and counts off-unit quaternions of) the block's own frames only, not the
            // context it shares with its neighbours.
            k.original = k.stored.decode(b.first, b.last - b.first, job.r.renormalize ? &k.off_unit : nullptr);
            k.stored = {};
        }
        profile::Scope timed(profile::transform);
        switch (op()) {
        case Operation::decompose:
            k.share = decompose_block(k.original, b, info.frames, scheme, levels, job.exec);
            break;
        case Operation::reconstruct:
            k.rotations = reconstruct_block(k.window, b, job.exec);
            k.window = {};
            break;
        case Operation::denoise:
            if (job.r.thresholds && stream) {  // a block of a long clip, after the first passes
                k.rotations = threshold_denoise_block(*stream, k.original, b, job.exec, &k.faults);
                k.noise = mean_noise();
            } else if (job.r.thresholds) {  // one block: the whole clip
                k.rotations = threshold_denoise_clip(k.original, scheme, levels, *job.r.thresholds, job.exec, k.noise,
                                                    &k.faults);
            } else
                k.rotations = denoise_block(k.original, b, scheme, levels, job.r.zero, job.exec);
            timed.then(profile::change);
            k.change = rotation_change(k.original, k.rotations, b.first - b.begin, job.exec);
            break;
        case Operation::edit:
            k.rotations = edit_block(k.original, b, info.frames, scheme, levels, *gains, kept, job.exec, k.clamped, coarse.get());
            timed.then(profile::change);
            k.change = rotation_change(k.original, k.rotations, b.first - b.begin, job.exec);
            break;
        }
        timed.then(profile::encode);
        if (op() != Operation::decompose) k.pending = out->rotations.prepare(b.first, std::move(k.rotations));
        if (op() != Operation::decompose || !out->rotations.wants_rows()) k.original = {};  // else written by write()
    }
    // On the writing thread, before the blocks of a long clip denoised by thresholds: passes 1
    // and 2 over every block's window (read and checked as the blocks are, then dropped).
    void first_passes(const std::vector<FrameBlock>& plan) const {
        for (int pass = 1; pass <= 2; ++pass) {
            for (const FrameBlock& b : plan) {
                std::size_t off_unit = 0;
                const io::QuatArray<T> window = input->fetch(b.begin, b.end - b.begin)
                                                    .decode(b.first, b.last - b.first, job.r.renormalize ? &off_unit : nullptr);
                if (pass == 1) threshold_noise_pass(*stream, window, b, job.exec);
                else threshold_details_pass(*stream, window, b, job.exec);
            }
            if (pass == 1) stream->finish_noise();
            else stream->finish_details();
        }
    }
    // Before the blocks of an edit with a coarse gain: the clip's mean orientation per joint from
    // every block's own frames, in order (read and checked as the blocks are, then dropped).
    void mean_pass(const std::vector<FrameBlock>& plan) const {
        MeanOrientation<T> mean(info.joints);
        for (const FrameBlock& b : plan) {
            std::size_t off_unit = 0;
            add_to_mean(mean,
                        input->fetch(b.begin, b.end - b.begin).decode(b.first, b.last - b.first, job.r.renormalize ? &off_unit : nullptr),
                        b, job.exec);
        }
        coarse->reference = mean.mean();
    }
    double mean_noise() const {
        double sum = 0;
        for (double v : stream->noise()) sum += v;
        return stream->noise().empty() ? 0 : sum / double(stream->noise().size());
    }
    // On the writing thread, in order. The writers hold job.writing for their HDF5 calls only:
    // values written raw do not wait for the reading thread's prepare() of another clip.
    void write(BlockWork<T>& k, const FrameBlock& b) const {
        const profile::Scope timed(profile::write_values);
        if (op() != Operation::decompose) return out->rotations.write(std::move(k.pending));
        if (out->rotations.wants_rows() && !k.original.data.empty())  // the block's own rows of the copied rotations
            out->rotations.write(b.first, k.original.data.data() + (b.first - b.begin) * info.joints * 4, b.last - b.first);
        k.original = {};
        out->bands[0].write(block_coarse_rows(b, info.frames, levels).first, k.share.coarse);
        for (int j = 1; j <= levels; ++j)
            out->bands[std::size_t(j)].write(block_detail_rows(b, info.frames, j).first, k.share.details[std::size_t(j - 1)]);
        k.share = {};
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

// edit: a clip's gains (row j - 1: level j's, per joint; 1 for the joints not selected), the
// joints left as they are (all their gains 1) and, with a coarse gain, its gain per joint (its
// reference still to find: mean_pass).
template <class T>
std::tuple<std::shared_ptr<const LevelGains<T>>, std::vector<bool>, std::shared_ptr<CoarseGains>> edit_gains(const Job& job, const std::string& c,
                                                                             const io::ClipInfo& info, int levels) {
    std::vector<bool> selected(info.joints, job.r.joints.empty());
    if (!job.r.joints.empty()) {
        const std::vector<std::string> names =
            job.in.has_dataset(c, "joint_names") ? job.in.read_strings(c, "joint_names") : std::vector<std::string>{};
        for (const std::string& name : job.r.joints) {
            const auto it = std::find(names.begin(), names.end(), name);
            if (it == names.end() || std::size_t(it - names.begin()) >= info.joints)
            {
                std::string all;
                for (std::size_t l = 0; l < names.size() && l < info.joints; ++l) all += (l ? ", " : "") + names[l];
                throw OptionError(Option::joints, in_quotes(name),
                                  names.empty() ? "names no joint: the clip has no joint_names"
                                                : "names no joint of the clip (its joints: " + all + ")",
                                  where(job.r.in, c));
            }
            selected[std::size_t(it - names.begin())] = true;
        }
    }
    auto gains = std::make_shared<LevelGains<T>>(std::size_t(levels), info.joints);
    std::vector<bool> kept(info.joints, true);
    for (std::size_t j = 0; j < job.r.gains.size() && j < std::size_t(levels); ++j) {
        if (job.r.gains[j] == 1) continue;
        for (std::size_t l = 0; l < info.joints; ++l)
            if (selected[l]) gains->plane(0)[j * gains->stride() + l] = T(job.r.gains[j]), kept[l] = false;
    }
    std::shared_ptr<CoarseGains> coarse;
    if (job.r.coarse_gain != 1) {
        coarse = std::make_shared<CoarseGains>(CoarseGains{std::vector<double>(info.joints, 1.0), {}});
        for (std::size_t l = 0; l < info.joints; ++l)
            if (selected[l]) coarse->gain[l] = job.r.coarse_gain, kept[l] = false;
    }
    return {gains, kept, coarse};
}

template <class T>
Task clip_task_of(Job& job, const std::string& c, const io::ClipInfo& info, Scheme scheme, int levels) {
    // decompose, denoise: the reader chooses how the rotations are read (io/rotation_io.hpp).
    std::shared_ptr<const io::RotationReader<T>> input;
    if (job.r.op != Operation::reconstruct) input = std::make_shared<const io::RotationReader<T>>(job.in, c, job.r.storage);
    const io::ChunkLayout in_layout = input ? input->layout() : job.in.rotations_layout(c);
    const io::Compression compression = job.r.compression.value_or(io::kept_compression(in_layout));
    std::shared_ptr<ThresholdStream<T>> stream;
    if (job.r.op == Operation::denoise && job.r.thresholds)
        stream = std::make_shared<ThresholdStream<T>>(info.frames, info.joints, scheme, levels, *job.r.thresholds, job.exec);
    // Thresholds: blocks with the context their shifts need; one block is the whole clip.
    const auto plan = stream ? blocks_of<T>(info, in_layout, scheme, levels, job.r.block_frames, stream->context())
                             : blocks_of<T>(info, in_layout, scheme, levels, job.r.block_frames);
    if (plan.size() == 1) stream.reset();
    auto cj = std::make_shared<ClipJob<T>>(ClipJob<T>{job, c, info, scheme, levels, in_layout, compression, stream, input, std::make_shared<Outputs<T>>(), {}, {}, {},
                                                       std::make_shared<std::pair<double, std::size_t>>()});
    if (job.r.op == Operation::edit) std::tie(cj->gains, cj->kept, cj->coarse) = edit_gains<T>(job, c, info, levels);
    auto result = std::make_shared<ClipResult>(ClipResult{c, info.frames, info.joints, scheme, levels, 0, {}, 0, {}});
    auto block = [cj, result](const FrameBlock& b) {
        auto k = std::make_shared<BlockWork<T>>();
        cj->read(*k, b);
        return Task{[cj, k, b] { cj->compute(*k, b); },
                    [cj, k, b, result] {
                        cj->write(*k, b);
                        // The clip's change, summed over its blocks: mean weighted by frames.
                        result->change.mean += k->change.mean * double(b.last - b.first) / double(cj->info.frames);
                        result->change.max = std::max(result->change.max, k->change.max);
                        result->off_unit += k->off_unit + k->off_unit_coefficients;
                        result->noise = k->noise;
                        result->clamped += k->clamped;
                        result->faults.insert(result->faults.end(), k->faults.begin(), k->faults.end());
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
                             if (cj->coarse) cj->mean_pass(plan);
                         },
        [&job, result, cj] {
            result->position_noise = cj->position_noise->first;
            result->position_axes = cj->position_noise->second;
            job.total.position_noise += result->position_noise * double(result->position_axes);
            job.total.position_axes += result->position_axes;
            const std::size_t n = result->frames * result->joints;
            std::sort(result->faults.begin(), result->faults.end(), [](const FaultRepair& a, const FaultRepair& b) {
                return a.joint != b.joint ? a.joint < b.joint : a.first < b.first;
            });
            for (const FaultRepair& f : result->faults) {
                job.total.fault_samples += f.last - f.first + 1;
                job.total.max_fault = std::max(job.total.max_fault, f.angle);
            }
            job.total.off_unit += result->off_unit;
            job.total.clamped += result->clamped;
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
    case Operation::denoise:
    case Operation::edit: break;
    }
    return 1.1;  // measured: a denoised archive is up to 6% larger
}

}  // namespace

TransformResult transform_archive(const TransformRequest& r, TransformProgress* progress) {
    const io::ArchiveReader in(r.in);
    const auto clips = selected_clips(in, r.clips);
    check_room(r.out, {r.in}, room_factor(r.op));
    io::ArchiveWriter w(r.out, r.overwrite);
    Job job{r, in, w, progress ? *progress : silent, r.exec, thread_count(r.exec.threads), {}, 0, 0, {}};
    job.progress.started(clips.size());
    run_clips(clips, job.threads, [&](const std::string& c) {
        const profile::Scope timed(profile::reading);
        const io::ClipInfo info = in.info(c);
        Scheme scheme = r.scheme;
        int levels = r.levels;
        if (r.op == Operation::denoise && r.thresholds && levels == 0) levels = default_denoise_levels(info.frames);
        if (r.op == Operation::edit && levels == 0) levels = int(r.gains.size());
        if (r.op == Operation::reconstruct) {
            if (!info.wavelet)
                throw FileError(where(r.in, c) + ": no wavelet group to reconstruct from (make one with qlift decompose)");
            scheme = info.wavelet->scheme;  // parsed and checked by info()
            levels = info.wavelet->levels;
        } else {
            in_clip(r.in, c, [&] { check_levels(info.frames, levels); });
            if (r.op == Operation::denoise && r.thresholds)
                check_shifts(r.thresholds->shifts, levels, where(r.in, c));
            else if (r.op == Operation::denoise)
                check_zero(r.zero, levels, where(r.in, c));
            else if (r.op == Operation::edit)
                check_gains(r.gains, levels, where(r.in, c));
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
    if (job.total.position_axes) job.total.position_noise /= double(job.total.position_axes);
    return job.total;
}

}  // namespace qlift::jobs
