// The threshold denoiser's passes (engine/denoise/denoise.hpp, ThresholdStream): noise, rule samples and
// the shifts' transforms over windows of the signal, so that a clip in frame blocks gives bitwise
// what it gives in one piece (threshold_denoise() is one block).
//
// Why blocks are exact: shift s's signal S_s is the extended input without its first s frames
// (engine/denoise/denoise.hpp, steps 1-2); a block's output frames come from a window of S_s that starts
// on a multiple of 2^levels and reaches block_context() beyond them (or to S_s's ends), so each
// coefficient is computed by the same row kernels from the same samples as in the whole S_s
// (engine/transform/frame_blocks.hpp); the thresholds are fixed per lane and level before pass 3, and the
// rotation mean, the normalization and the end guard are per frame. The extension's frames come
// from the signal's first and last frames, kept by pass 1.

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include "base/levels.hpp"
#include "base/quat.hpp"
#include "engine/denoise/denoise.hpp"
#include "engine/denoise/ends.hpp"
#include "engine/denoise/lanes.hpp"
#include "engine/denoise/rules.hpp"
#include "engine/parallel/tasks.hpp"
#include "engine/denoise/noise.hpp"
#include "engine/transform/transform.hpp"
#include "kernels/dispatch.hpp"

#include <tbb/info.h>

namespace qlift {

// The lane blocks' data: engine/denoise/lanes.hpp.
using namespace denoise_detail;

template <class T>
struct ThresholdStream<T>::State {
    // The clip and the options (fixed at construction).
    std::size_t frames;  // the clip's frames, n
    std::size_t lanes;   // the clip's joints (each plane's row is padded beyond them)
    Scheme scheme;
    int levels;
    ThresholdOptions options;
    Exec exec;
    kernels::ArchKernels<T> arch_kernels;  // exec's architecture's
    // The shifted signals S_s (engine/denoise/denoise.hpp, steps 1-2), fixed at construction:
    // S_s's rows are the extended signal's rows [s, s + signal_rows), the extended signal being
    // left_pad mirrored frames, the clip's frames, right_pad mirrored frames.
    std::size_t shifts;       // the shifts averaged away from the ends
    std::size_t left_pad;     // extended row left_pad is frame 0
    std::size_t right_pad;    // extension rows after frame n - 1
    std::size_t signal_rows;  // every S_s's length
    std::size_t period;       // 2^levels: a window of S_s starts on a multiple of it
    std::size_t context;      // a block's frames of context on each side (ThresholdStream::context)
    std::size_t end_frames;   // the first and the last frames kept by pass 1 (head, tail)
    std::size_t fault_margin; // faults on: the context's and the kept frames' frames for find_faults
    std::vector<FaultRepair> faults;  // denoise_whole's faults
    // The ends (engine/denoise/denoise.hpp, step 5): end_shifts >= shifts averaged at the first and last
    // `ramp` frames, the shifts beyond `shifts` weighted 1 at the end frame down to 0 at `ramp`.
    std::size_t end_shifts, ramp;
    // Pass 1 (add_noise, finish_noise) writes these; passes 2 and 3 read them.
    std::size_t all_pairs, pairs;           // the finest details' frame pairs; those sampled (<= kNoisePairs)
    std::unique_ptr<float[]> noise_angles;  // the sampled pairs' angles, lane-major: [lane * pairs + i]
    QuatPlanes<T> head, tail;               // input frames [0, end_frames) and [frames - end_frames, frames)
    std::vector<double> sigma;              // per lane: the noise estimate (radians)
    std::vector<Anchor<T>> anchors;         // per lane: the line anchors of both ends
    // Pass 2 (add_details, finish_details) writes these; pass 3 reads taus.
    std::vector<RowRange> rows;               // per level: the detail rows inside the clip's frames
    std::vector<std::vector<float>> samples;  // per level, lane-major: [lane * count + k]
    QuatPlanes<T> taus;                       // levels x lanes: cos(tau / 2) in plane 0, sin in plane 1
    bool noise_done = false, details_done = false;

    // 1 KiB of each plane's row (256 float lanes): the fill reads that much of every input row,
    // which the hardware prefetchers follow better than the 256 bytes of 64 lanes.
    static constexpr std::size_t block_lanes = 16 * lane_pad<T>;
    std::size_t count(int j) const noexcept {
        return std::min(rows[std::size_t(j - 1)].end - rows[std::size_t(j - 1)].begin, kRuleSamples);
    }

    // The rows [B, E) of S_s a block's output frames [o0, o1) are computed from.
    std::pair<std::size_t, std::size_t> window_of(std::size_t s, std::size_t o0, std::size_t o1) const {
        const std::size_t lo = left_pad - s + o0, hi = left_pad - s + o1;
        const std::size_t ctx = block_context(scheme, levels);
        const std::size_t b = o0 == 0 || lo <= ctx ? 0 : (lo - ctx) / period * period;
        const std::size_t e =
            o1 == frames ? signal_rows : std::min(signal_rows, (hi + ctx + period - 1) / period * period);
        return {b, e};
    }

    // What a lane block from lane0 reads: src, and pass 1's kept first and last frames.
    Input<T> input_of(const Frames<T>& src, std::size_t lane0) const {
        return {src, frames_of(head, 0, lane0), frames_of(tail, frames - tail.frames(), lane0)};
    }

    // Writes lane l's level-j threshold tau (radians; >= pi: every detail) into taus.
    void set_tau(int j, std::size_t l, double tau) {
        const std::size_t i = std::size_t(j - 1) * taus.stride() + l;
        const bool all = !(tau < 3.141592653589793);
        taus.plane(0)[i] = all ? T(0) : T(std::cos(tau / 2));
        taus.plane(1)[i] = all ? T(1) : T(std::sin(tau / 2));
    }

    // Reads lanes [l0, l1)'s samples (lane l's at src[j - 1][(l - first) * count(j)]) and sigma;
    // writes their thresholds into taus.
    void rules_for(std::size_t l0, std::size_t l1, const std::vector<std::vector<float>>& src, std::size_t first) {
        for (int j = 1; j <= levels; ++j) {
            if (options.rule == ThresholdRule::fixed) {
                for (std::size_t l = l0; l < l1; ++l) set_tau(j, l, options.tau);
                continue;
            }
            const std::size_t c = count(j);
            const double gain = detail_gain(scheme, j);
            const float* a = src[std::size_t(j - 1)].data();
            for (std::size_t l = l0; l < l1; ++l)
                set_tau(j, l, rule_threshold_samples(options.rule, a + (l - first) * c, c, sigma[l] * gain));
        }
    }

    // Reads the block's input and anchors; writes the extension's rows (extended rows [0, left_pad)
    // and [left_pad + frames, left_pad + frames + right_pad)) into ws.ext rows [0, left_pad +
    // right_pad), lanes [0, used) of the block: the sides in `need` (1 left, 2 right) that
    // ws.ext_sides does not hold yet (the caller resets it when the input or the anchors change).
    void extend(const Input<T>& in, const Anchor<T>* an, std::size_t used, Workspace<T>& ws, unsigned need) const {
        QuatPlanes<T>& ext = ws.ext;
        if (ext.frames() < left_pad + right_pad || ext.lanes() != block_lanes) {
            ext = QuatPlanes<T>(left_pad + right_pad, block_lanes, rows_unset);
            ws.ext_sides = 0;
        }
        need &= ~ws.ext_sides;
        for (std::size_t r = 0; r < left_pad + right_pad; ++r) {
            const bool left = r < left_pad;
            if (!(need & (left ? 1u : 2u))) continue;
            const std::size_t mirror =
                left ? left_pad - r : frames - 1 - (r - left_pad + 1);  // x_-i = x_i, x_(n-1+i) = x_(n-1-i)
            const int end = left ? 0 : 1;
            const kernels::Row<const T> src = in.row(mirror);
            for (std::size_t l = 0; l < used; ++l) {
                const Quat<T> b{src.w[l], src.x[l], src.y[l], src.z[l]};
                set_quat(ext, r, l, an[l].has[end] ? normalize(an[l].q[end] * conj(b) * an[l].q[end]) : b);
            }
        }
        ws.ext_sides |= need;
    }

    // Reads rows [r0, r1) of a window of S_s starting at row B (the lanes [0, vl) of the block: the
    // input, or ext from extend()); writes them into buf's rows [r0, r1), lanes [lane, lane +
    // block_lanes), lanes [vl, block_lanes) the identity.
    void fill(const Input<T>& in, const QuatPlanes<T>& ext, std::size_t s, std::size_t B, std::size_t r0,
              std::size_t r1, std::size_t vl, QuatPlanes<T>& buf, std::size_t lane) const noexcept {
        const std::size_t bs = buf.stride(), width = block_lanes;
        for (std::size_t r = r0; r < r1; ++r) {
            const std::size_t e = B + r + s;  // extended row; input frame e - left_pad
            kernels::Row<const T> src;
            if (e >= left_pad && e - left_pad < frames) src = in.row(e - left_pad);
            else {
                src = ext.row(e < left_pad ? e : e - frames);
            }
            const std::size_t i = r * bs + lane;
            std::memcpy(buf.plane(0) + i, src.w, vl * sizeof(T));
            std::memcpy(buf.plane(1) + i, src.x, vl * sizeof(T));
            std::memcpy(buf.plane(2) + i, src.y, vl * sizeof(T));
            std::memcpy(buf.plane(3) + i, src.z, vl * sizeof(T));
            if (vl < width)
                for (std::size_t p = 0; p < 4; ++p)
                    std::fill(buf.plane(p) + i + vl, buf.plane(p) + i + width, p == 0 ? T(1) : T(0));
        }
    }

    // Reads shift 0's transformed window (rows [B, B + wf) of S_0); writes the rule samples of the
    // block's output frames [o0, o1), lane l's into dst[j - 1][(lane0 + l - first) * count(j)].
    void gather(const QuatPlanes<T>& w, std::size_t B, std::size_t wf, std::size_t o0, std::size_t o1,
                std::size_t lane0, std::size_t used, std::vector<std::vector<float>>& dst, std::size_t first) {
        std::vector<float> tmp;
        for (int j = 1; j <= levels; ++j) {
            const RowRange rr = rows[std::size_t(j - 1)];
            const std::size_t c = count(j), all = rr.end - rr.begin;
            const Band band = detail_band(wf, j);
            LaneMajorTile out(dst[std::size_t(j - 1)].data() + (lane0 - first) * c, c, used, angle_width(used));
            for (std::size_t kk = 0; kk < c; ++kk) {
                const std::size_t g = rr.begin + kk * all / c, start = g << j;
                if ((o0 != 0 && start < left_pad + o0) || (o1 != frames && start >= left_pad + o1)) continue;
                if (g < (B >> j) || g - (B >> j) >= band.count)
                    throw std::logic_error("threshold denoise: a rule's detail is outside the block's window");
                const std::size_t r = (band.first + (g - (B >> j)) * band.step) * w.stride();
                const T* x = w.plane(1) + r;
                const T* y = w.plane(2) + r;
                const T* z = w.plane(3) + r;
                detail_angles(arch_kernels, x, y, z, used, out.slot(kk), tmp);
            }
        }
    }

    // One lane block's passes through the level drivers' hooks (kernels/views.hpp, LevelHooks): the
    // window's rows of every shift are filled just before the drivers first read them, the details
    // thresholded once final, and each output frame's rotation mean taken once its rows are final,
    // while they are in cache. The row operations, their operands and their order per row are
    // those of a fill, forward, threshold, inverse and mean over whole windows, one shift after the
    // other (bitwise the same: tests/engine/test_denoise_fused.cpp holds it against that reference).
    struct Fuse {
        const State* st;
        const Input<T>* in;
        const QuatPlanes<T>* ext;  // the extension's rows (State::extend)
        Workspace<T>* ws;
        std::size_t window_row0, window_rows;  // the window: rows [window_row0, window_row0 + window_rows) of S_s
        std::size_t group_begin, group_end;    // the group of shifts: shift s in buf lanes from (s - group_begin) block
        std::size_t run_begin, run_end;        // the shifts the driver runs (fed and thresholded by the hooks)
        std::size_t lane0, used;               // the lane block: lanes [lane0, lane0 + used) of the clip
        std::size_t padded_used;               // used rounded up to lane_pad<T>: the lanes the row kernels walk
        kernels::ThresholdKind kind;
        std::size_t out_begin, out_end;  // the output frames
        std::size_t next_out;            // the next output frame to finish
        bool last;                       // the last group: normalize, write the output
        Sink<T> out;
        std::size_t averaged;     // the shifts averaged (shifts, or end_shifts at the ends)
        std::size_t first_shift;  // the first shift computed (shifts at the ends: the others' sum is kept)

        // Row r of shift s's window in ws->buf.
        kernels::Row<T> at(std::size_t r, std::size_t s) const noexcept {
            return ws->buf->row(r, (s - group_begin) * st->block_lanes);
        }
        // LevelHooks::feed: writes rows [r0, r1) of the driven shifts' windows (State::fill).
        static void feed(void* c, std::size_t r0, std::size_t r1) noexcept {
            const Fuse& f = *static_cast<const Fuse*>(c);
            for (std::size_t s = f.run_begin; s < f.run_end; ++s)
                f.st->fill(*f.in, *f.ext, s, f.window_row0, r0, r1, f.padded_used, *f.ws->buf,
                           (s - f.group_begin) * f.st->block_lanes);
        }
        // LevelHooks::details: reads taus; thresholds the driven shifts' level-j details [d0, d1).
        static void details(void* c, int j, std::size_t d0, std::size_t d1) noexcept {
            const Fuse& f = *static_cast<const Fuse*>(c);
            const State& st = *f.st;
            const std::size_t bs = st.block_lanes, t = std::size_t(j - 1) * st.taus.stride() + f.lane0;
            const T* cs = st.taus.plane(0) + t;
            const T* sn = st.taus.plane(1) + t;
            const Band b = detail_band(f.window_rows, j);
            for (std::size_t i = d0; i < d1; ++i)
                for (std::size_t s = f.run_begin; s < f.run_end; ++s)
                    st.arch_kernels.threshold(f.kind, f.at(b.first + i * b.step, s), cs, sn, bs);
        }
        // Reads output frame fr's rows of the group's shifts (shift s: window row left_pad - s + fr -
        // window_row0) and its input frame; adds them to its sum (ws->sum, ws->row, ws->ramp), and in
        // the last group writes the normalized mean into out.
        void finish(std::size_t fr) const noexcept {
            const State& st = *this->st;
            const kernels::Row<T> dst = out.row(fr - out_begin);
            auto put = [&](kernels::Row<const T> r) {
                std::memcpy(dst.w, r.w, used * sizeof(T));
                std::memcpy(dst.x, r.x, used * sizeof(T));
                std::memcpy(dst.y, r.y, used * sizeof(T));
                std::memcpy(dst.z, r.z, used * sizeof(T));
            };
            // The main pass keeps its sums of the ends' ramps for their extra shifts (run_all).
            const std::size_t keep = averaged == st.shifts && st.end_shifts > st.shifts ? st.ramp_row(fr) : st.frames;
            const kernels::Row<const T> ref = in->row(fr);
            if (averaged == 1) {
                // (ref before put: in place, the output row is the input row)
                if (keep < st.frames)
                    st.arch_kernels.mean_add(ref, at(st.left_pad + fr - window_row0, 0), row_of(ws->ramp, keep), true,
                                             padded_used);
                put(at(st.left_pad + fr - window_row0, 0));
                return;
            }
            // Sign-aligned to the input frame, summed in shift order; after the last shift
            // normalized (the rotation mean). The input frame is read before the output (which may be
            // the input: in place) is written.
            const kernels::Row<T> acc =
                group_begin == first_shift && last ? row_of(ws->row, 0) : row_of(ws->sum, fr - out_begin);
            if (group_begin == first_shift && first_shift > 0)
                copy_row(row_of(ws->ramp, st.ramp_row(fr)), acc, padded_used);
            for (std::size_t s = group_begin; s < group_end; ++s) {
                if (s < st.shifts)
                    st.arch_kernels.mean_add(ref, at(st.left_pad - s + fr - window_row0, s), acc, s == 0, padded_used);
                else
                    add_weighted(ref, at(st.left_pad - s + fr - window_row0, s), acc, T(st.end_weight(fr)),
                                 padded_used);
            }
            if (!last) return;
            if (keep < st.frames) copy_row(acc, row_of(ws->ramp, keep), padded_used);
            st.arch_kernels.normalize(acc, padded_used);
            put(acc);
        }
        static void copy_row(kernels::Row<const T> from, kernels::Row<T> to, std::size_t lanes) noexcept {
            std::memcpy(to.w, from.w, lanes * sizeof(T));
            std::memcpy(to.x, from.x, lanes * sizeof(T));
            std::memcpy(to.y, from.y, lanes * sizeof(T));
            std::memcpy(to.z, from.z, lanes * sizeof(T));
        }
        // sum += w x or -w x, whichever lies in ref's hemisphere (mean_add with a weight).
        static void add_weighted(kernels::Row<const T> ref, kernels::Row<const T> x, kernels::Row<T> sum, T w,
                                 std::size_t lanes) noexcept {
            for (std::size_t l = 0; l < lanes; ++l) {
                const T d = ref.w[l] * x.w[l] + ref.x[l] * x.x[l] + ref.y[l] * x.y[l] + ref.z[l] * x.z[l];
                const T f = d < T(0) ? -w : w;
                sum.w[l] += f * x.w[l], sum.x[l] += f * x.x[l], sum.y[l] += f * x.y[l], sum.z[l] += f * x.z[l];
            }
        }
        // LevelHooks::done: finishes the output frames whose rows are final once rows [0, r1) are.
        static void done(void* c, std::size_t, std::size_t r1) noexcept {
            Fuse& f = *static_cast<Fuse*>(c);
            // Frame fr is final when its row of the driver's first shift (the highest) is.
            const std::size_t final_to = r1 + f.window_row0 + f.run_begin > f.st->left_pad
                                             ? r1 + f.window_row0 + f.run_begin - f.st->left_pad
                                             : 0;
            const std::size_t to = std::min(f.out_end, final_to);
            for (; f.next_out < to; ++f.next_out) f.finish(f.next_out);
        }
    };

    // The weight of the shifts beyond `shifts` at output frame f: 1 at the first and last frame, down
    // linearly to 0 at `ramp` frames from them (0 beyond; no end shifts: 0).
    double end_weight(std::size_t f) const noexcept {
        if (end_shifts <= shifts) return 0;
        const std::size_t d = std::min(f, frames - 1 - f);
        return d >= ramp ? 0.0 : 1 - double(d) / double(ramp);
    }

    // Frame f's row in Workspace::ramp (the left ramp, then the right one), `frames` if f is in neither.
    std::size_t ramp_row(std::size_t f) const noexcept {
        return f < ramp ? f : f >= frames - ramp ? ramp + f - (frames - ramp) : frames;
    }

    // The driver's rows per wavefront step for `lanes` lanes: about 256 KiB of them.
    static std::size_t step_rows(std::size_t lanes) noexcept {
        return std::max<std::size_t>(16, (std::size_t(256) << 10) / (lanes * 4 * sizeof(T)));
    }

    // Output frames [o0, o1) of lanes [lane0, lane0 + used) into `out` (no end guard); Pass::details
    // stops after shift 0's samples. Pass::fused: shift 0's forward, its samples and the lanes'
    // thresholds, then the other shifts' round trips, then shift 0's inverse with the means.
    // `ns`: the shifts to average (0: `shifts`; end_shifts for the ends' frames, Pass::apply);
    // `first`: the first shift to compute (shifts at the ends: the sums of the others are in ws.ramp).
    void run(const Input<T>& in, const Anchor<T>* an, std::size_t o0, std::size_t o1, std::size_t lane0,
             std::size_t used, Pass pass, Workspace<T>& ws, Sink<T> out, std::size_t ns = 0, std::size_t first = 0) {
        if (ns == 0) ns = shifts;
        Fuse fu = prepare_window(in, an, o0, o1, lane0, used, pass, ws, out, ns, first);
        QuatPlanes<T>& buf = *ws.buf;
        const kernels::PlanesView<T> v{
            {buf.plane(0), buf.plane(1), buf.plane(2), buf.plane(3)}, buf.stride(), fu.window_rows};
        if (pass != Pass::apply) {
            forward_shift0(fu, v);
            if (pass == Pass::details) {
                if (options.rule != ThresholdRule::fixed)
                    gather(buf, fu.window_row0, fu.window_rows, o0, o1, lane0, used, samples, 0);
                return;
            }
            block_rules(fu, ws);
        }
        average_shifts(fu, v, pass);
    }

    // Reads the block's input, the anchors; writes the extension's missing sides into ws.ext, sizes
    // ws's buffers, and returns the hooks' state for one window of S_s holding every shift's rows for
    // output frames [o0, o1) (Pass::details: shift 0's only). Throws if an input frame the hooks
    // would read is outside the block's input (the hooks must not throw).
    Fuse prepare_window(const Input<T>& in, const Anchor<T>* an, std::size_t o0, std::size_t o1, std::size_t lane0,
                        std::size_t used, Pass pass, Workspace<T>& ws, Sink<T> out, std::size_t ns, std::size_t first) {
        const std::size_t bs = block_lanes;
        const std::size_t count_shifts = pass == Pass::details ? 1 : ns;
        // One window for every shift: the union of theirs (each starts on a multiple of 2^levels
        // and reaches the context beyond the output frames, so the union does too).
        std::size_t B = signal_rows, E = 0;
        for (std::size_t s = first; s < count_shifts; ++s) {
            const auto [b, e] = window_of(s, o0, o1);
            B = std::min(B, b), E = std::max(E, e);
        }
        const unsigned sides = (B < left_pad ? 1u : 0u) | (E + count_shifts - 1 > left_pad + frames ? 2u : 0u);
        if (sides) extend(in, an, used, ws, sides);
        for (std::size_t e = std::max(B, left_pad); e < std::min(E + count_shifts - 1, left_pad + frames); ++e)
            (void)in.of(e - left_pad);
        for (std::size_t f = o0; f < o1 && pass != Pass::details; ++f) (void)in.of(f);
        const std::size_t group = std::min(ns - first, kGroup);
        ws.buf = &ws.bufs[group - 1];
        ensure(*ws.buf, E - B, group * bs);
        ensure(ws.row, 1, bs);
        if (ns - first > group && pass != Pass::details) ensure(ws.sum, o1 - o0, bs);
        return Fuse{
            .st = this,
            .in = &in,
            .ext = &ws.ext,
            .ws = &ws,
            .window_row0 = B,
            .window_rows = E - B,
            .group_begin = first,
            .group_end = first + group,
            .run_begin = first,
            .run_end = first + 1,
            .lane0 = lane0,
            .used = used,
            .padded_used = (used + lane_pad<T> - 1) / lane_pad<T> * lane_pad<T>,
            .kind = options.mode == ThresholdMode::hard ? kernels::ThresholdKind::hard : kernels::ThresholdKind::soft,
            .out_begin = o0,
            .out_end = o1,
            .next_out = o0,
            .last = first + group == ns,
            .out = out,
            .averaged = ns,
            .first_shift = first,
        };
    }

    // Reads the block's input (fed by the hooks); writes shift 0's forward transform into the
    // window's lanes [0, block_lanes) of v.
    void forward_shift0(Fuse& fu, const kernels::PlanesView<T>& v) const {
        const std::size_t bs = block_lanes;
        const kernels::LevelHooks h{&fu, &Fuse::feed, nullptr, nullptr};
        arch_kernels.levels(kernels::Direction::forward, v, scheme, levels, 0, bs, step_rows(bs), &h);
    }

    // One piece (Pass::fused): reads shift 0's transformed window and sigma; writes the block's rule
    // samples into ws.samples and its lanes' thresholds into taus (no memory for every lane's samples).
    void block_rules(const Fuse& fu, Workspace<T>& ws) {
        const std::size_t bs = block_lanes;
        ws.samples.resize(std::size_t(levels));
        for (int j = 1; j <= levels; ++j) ws.samples[std::size_t(j - 1)].resize(count(j) * bs);
        if (options.rule != ThresholdRule::fixed)
            gather(*ws.buf, fu.window_row0, fu.window_rows, fu.out_begin, fu.out_end, fu.lane0, fu.used, ws.samples,
                   fu.lane0);
        rules_for(fu.lane0, fu.lane0 + fu.used, ws.samples, fu.lane0);
    }

    // Reads the block's input (fed by the hooks), taus, and shift 0's forward in v unless
    // pass == Pass::apply; writes the rotation mean of the shifts [first_shift, averaged) of every
    // output frame into fu.out (groups of kGroup shifts, their sums in ws.sum between groups).
    void average_shifts(Fuse& fu, const kernels::PlanesView<T>& v, Pass pass) const {
        const std::size_t bs = block_lanes, ns = fu.averaged, group = fu.group_end - fu.group_begin;
        for (std::size_t g0 = fu.first_shift; g0 < ns; g0 += group) {
            fu.group_begin = g0, fu.group_end = std::min(ns, g0 + group), fu.next_out = fu.out_begin;
            fu.last = fu.group_end == ns;
            if (g0 == 0 && pass != Pass::apply) {
                // Shift 0 is transformed: the group's other shifts first, then shift 0's inverse.
                if (fu.group_end > 1) {
                    fu.run_begin = 1, fu.run_end = fu.group_end;
                    const kernels::LevelHooks h{&fu, &Fuse::feed, &Fuse::details, nullptr};
                    arch_kernels.levels(kernels::Direction::round_trip, v, scheme, levels, bs, (fu.group_end - 1) * bs,
                                        step_rows((fu.group_end - 1) * bs), &h);
                }
                fu.run_begin = 0, fu.run_end = 1;
                const kernels::LevelHooks h{&fu, nullptr, &Fuse::details, &Fuse::done};
                arch_kernels.levels(kernels::Direction::inverse, v, scheme, levels, 0, bs, step_rows(bs), &h);
            } else {
                fu.run_begin = g0, fu.run_end = fu.group_end;
                const kernels::LevelHooks h{&fu, &Fuse::feed, &Fuse::details, &Fuse::done};
                arch_kernels.levels(kernels::Direction::round_trip, v, scheme, levels, 0, (fu.group_end - g0) * bs,
                                    step_rows((fu.group_end - g0) * bs), &h);
            }
            if (fu.next_out != fu.out_end)
                throw std::logic_error("threshold denoise: a shift's window missed output frames");
        }
    }

    // The ends' safeguard (engine/denoise/denoise.hpp, step 6; engine/denoise/ends.hpp) for the result y of
    // input frame x = frame `end == 0 ? 0 : frames - 1`, in `out` row `row`: the lane block's end denoised
    // again (every shift, from the first or last frames, thresholds fixed, the line anchor refitted)
    // with x turned about the guard's direction, then the James-Stein step.
    void guard_end(const Input<T>& in, int end, std::size_t row, std::size_t lane0, std::size_t used,
                   Workspace<T>& ws, const Sink<T>& out) {
        const std::size_t bs = block_lanes, f_in = end == 0 ? 0 : frames - 1;
        if (!ws.fd) ws.fd = std::make_unique<Workspace<T>>();
        Workspace<T>& fd = *ws.fd;
        const Frames<T>& ends = end == 0 ? in.head : in.tail;
        ensure(ws.pert, ends.count, bs);
        for (std::size_t r = 0; r < ends.count; ++r)
            for (std::size_t p = 0; p < 4; ++p)
                std::copy(ends.p[p] + r * ends.stride, ends.p[p] + r * ends.stride + used, ws.pert.plane(p) + r * bs);
        EndProbe probe[block_lanes];
        Quat<double> y[block_lanes];
        for (std::size_t l = 0; l < used; ++l) {
            const kernels::Row<T> yr = out.row(row);
            y[l] = q64(Quat<T>{yr.w[l], yr.x[l], yr.y[l], yr.z[l]});
            Quat<double> t;
            if (end_probe(y[l], q64(in.get(f_in, l)), sigma[lane0 + l], probe[l], t))
                set_quat(ws.pert, f_in - ends.first, l, Quat<T>{T(t.w), T(t.x), T(t.y), T(t.z)});
        }
        Frames<T> pf{
            {ws.pert.plane(0), ws.pert.plane(1), ws.pert.plane(2), ws.pert.plane(3)}, bs, ends.first, ends.count};
        const Input<T> pin{pf, in.head, in.tail};
        // The anchors refitted with x turned: this end's; the other end's frames are not x's when the
        // 32 frames of each end do not overlap (else both refitted).
        fd.anchors.resize(used);
        const bool apart = frames >= 64;
        for (std::size_t l = 0; l < used; ++l) {
            const Anchor<T> mine = anchors_of(pin, frames, l, sigma[lane0 + l], apart ? end : -1);
            if (!apart) {
                fd.anchors[l] = mine;
                continue;
            }
            fd.anchors[l] = anchors[lane0 + l];
            fd.anchors[l].q[end] = mine.q[end], fd.anchors[l].has[end] = mine.has[end];
        }
        ensure(fd.sum, 1, bs);
        fd.ext_sides = 0;  // x and the anchors are new
        run(pin, fd.anchors.data(), f_in, f_in + 1, lane0, used, Pass::apply, fd, sink_of(fd.sum, 0, 0),
            std::max(shifts, end_shifts));
        for (std::size_t l = 0; l < used; ++l) {
            Quat<double> z;
            if (!end_guard(y[l], q64(get_quat(fd.sum, 0, l)), probe[l], sigma[lane0 + l], z)) continue;
            const kernels::Row<T> zr = out.row(row);
            zr.w[l] = T(z.w), zr.x[l] = T(z.x), zr.y[l] = T(z.y), zr.z[l] = T(z.z);
        }
    }

    // Reads a window of input frames (src's rows, frame src_first on); writes output frames [o0, o1)
    // of every lane into `out` rows [out_row0, ...) (Pass::details: the samples instead); lane blocks
    // in parallel, each with its own workspace.
    void run_all(const QuatPlanes<T>& src, std::size_t src_first, std::size_t o0, std::size_t o1, Pass pass,
                 QuatPlanes<T>* out, std::size_t out_row0) {
        const std::size_t bs = block_lanes, blocks = (lanes + bs - 1) / bs;
        auto work = [&](std::size_t b0, std::size_t b1) {
            Workspace<T> ws;
            for (std::size_t b = b0; b < b1; ++b) {
                const std::size_t lane0 = b * bs, used = std::min(bs, lanes - lane0);
                const Input<T> in = input_of(frames_of(src, src_first, lane0), lane0);
                const Sink<T> sink = out ? sink_of(*out, out_row0, lane0) : Sink<T>{};
                if (pass != Pass::details && end_shifts > shifts) ensure(ws.ramp, 2 * ramp, bs);
                ws.ext_sides = 0;  // the ends' runs below reuse this block's extension (the same frames, anchors)
                run(in, anchors.data() + lane0, o0, o1, lane0, used, pass, ws, sink);
                if (pass == Pass::details || options.rule == ThresholdRule::fixed) continue;
                // The end frames from the kept first and last frames: in place, the window's are
                // the output now.
                const Input<T> ends{Frames<T>{}, in.head, in.tail};
                if (end_shifts > shifts) {
                    // The ends' frames with the shifts beyond `shifts`, added to the main pass's sums
                    // of the first `shifts` (kept in ws.ramp).
                    const std::size_t regions[2][2] = {{0, ramp}, {frames - ramp, frames}};
                    for (const auto& r : regions) {
                        const std::size_t a = std::max(o0, r[0]), e = std::min(o1, r[1]);
                        if (a >= e) continue;
                        Sink<T> at = sink;
                        for (std::size_t p = 0; p < 4; ++p) at.p[p] += (a - o0) * at.stride;
                        run(ends, anchors.data() + lane0, a, e, lane0, used, Pass::apply, ws, at, end_shifts, shifts);
                    }
                }
                if (o0 == 0) guard_end(ends, 0, 0, lane0, used, ws, sink);
                if (o1 == frames) guard_end(ends, 1, o1 - o0 - 1, lane0, used, ws, sink);
            }
        };
        const int threads =
            std::min<int>(exec.threads > 0 ? exec.threads : tbb::info::default_concurrency(), int(blocks));
        if (threads <= 1) {
            work(0, blocks);
            return;
        }
        // One contiguous group of blocks per thread, in the engine's kept arena (engine/transform/transform.cpp);
        // ordered by oneTBB, announced to ThreadSanitizer (engine/parallel/thread_order.hpp).
        const std::size_t groups = std::size_t(threads);
        auto task = [&](std::size_t g0, std::size_t g1) { work(blocks * g0 / groups, blocks * g1 / groups); };
        run_in_arena(threads, [&] { parallel_tasks(groups, task); });
    }
};

template <class T>
ThresholdStream<T>::ThresholdStream(std::size_t frames, std::size_t lanes, Scheme scheme, int levels,
                                    const ThresholdOptions& o, const Exec& exec) {
    check_levels(frames, levels);
    const std::size_t max_shifts = std::size_t(1) << std::min(levels, 20);
    if (o.shifts < 1 || std::size_t(o.shifts) > max_shifts)
        throw TransformError("cannot average " + std::to_string(o.shifts) + " shifts of a " + std::to_string(levels) +
                             "-level decomposition (allowed 1 to " + std::to_string(max_shifts) + ")");
    if (!(o.tau >= 0)) throw TransformError("a threshold must be >= 0 degrees");
    const Arch arch = exec.arch ? *exec.arch : default_arch();
    if (!arch_supported(arch))
        throw TransformError("architecture " + std::string(arch_name(arch)) + " is not supported by this CPU");
    s_ = std::make_unique<State>();
    State& s = *s_;
    s.frames = frames, s.lanes = lanes, s.scheme = scheme, s.levels = levels, s.options = o, s.exec = exec;
    s.arch_kernels = kernels::kernels_for<T>(arch);
    // A shift's signal must hold frame 0 (shift s starts at extended row s, frame 0 at row left_pad = n - 1
    // at most): a signal shorter than 2^levels averages at most n shifts (before, more read out of
    // bounds).
    s.shifts = std::min<std::size_t>(std::size_t(o.shifts), frames);
    s.period = std::size_t(1) << levels;
    s.left_pad = std::min<std::size_t>(frames - 1, 2 * s.period);
    s.right_pad = std::min<std::size_t>(frames - 1, s.left_pad + s.shifts - 1);
    s.signal_rows = s.left_pad + frames + s.right_pad - (s.shifts - 1);
    // The ends' shifts need a longer extension after the end (S_s has signal_rows for every s): as many
    // as it can hold, at most 2^levels.
    const std::size_t asked = o.rule == ThresholdRule::fixed ? 0 : std::size_t(std::max(0, o.end_shifts));
    s.end_shifts = std::min<std::size_t>(std::max(s.shifts, asked), std::min(max_shifts, frames));
    s.right_pad = std::min<std::size_t>(frames - 1, s.left_pad + s.end_shifts - 1);
    s.end_shifts = std::min(s.end_shifts, s.left_pad + frames + s.right_pad - s.signal_rows + 1);
    s.ramp = std::max<std::size_t>(1, std::min(s.left_pad, frames / 2));
    // A window reaches block_context() beyond its output frames in S_s, rounded out to 2^levels.
    // One more 2^levels for the shifts' common window (State::prepare_window: the union of theirs;
    // shifts <= 2^levels).
    s.context = block_context(scheme, levels) + 2 * s.period;
    // The ends: the extension's mirror frames (up to left_pad), the line anchors' 32 frames, and the
    // end guard's windows (its output frame plus the context).
    s.end_frames = std::min(frames, std::max<std::size_t>(33, s.context + s.left_pad + 2));
    // Faults: every frame a window or the kept frames give the passes is repaired as in the whole
    // signal when fault_radius more frames lie beyond it (faults.hpp).
    s.fault_margin = o.faults == FaultMode::off ? 0 : (fault_radius + s.period - 1) / s.period * s.period;
    s.context += s.fault_margin;
    s.end_frames = std::min(frames, s.end_frames + s.fault_margin);
    s.all_pairs = scheme == Scheme::haar ? frames / 2 : (frames - 1) / 2;
    s.pairs = std::min(s.all_pairs, kNoisePairs);
    // Not initialized: add_noise writes every pair's angle of every lane and every lane of the first
    // and last frames (the blocks cover the signal).
    s.noise_angles.reset(new float[s.pairs * lanes]);
    s.head = QuatPlanes<T>(s.end_frames, lanes, rows_unset);
    s.tail = QuatPlanes<T>(s.end_frames, lanes, rows_unset);
    for (int j = 1; j <= levels; ++j) {
        s.rows.push_back(interior_rows(frames, s.left_pad, s.signal_rows, j));
    }
    const std::size_t bs = s.block_lanes;
    s.taus = QuatPlanes<T>(std::size_t(levels), (lanes + bs - 1) / bs * bs);  // identity: tau = 0
}

template <class T>
ThresholdStream<T>::~ThresholdStream() = default;
template <class T>
ThresholdStream<T>::ThresholdStream(ThresholdStream&&) noexcept = default;
template <class T>
ThresholdStream<T>& ThresholdStream<T>::operator=(ThresholdStream&&) noexcept = default;

template <class T>
std::size_t ThresholdStream<T>::context() const noexcept {
    return s_->context;
}

template <class T>
std::vector<FrameBlock> ThresholdStream<T>::blocks(std::size_t block_frames, std::size_t align) const {
    return frame_blocks_with_context(s_->frames, s_->levels, block_frames, align, s_->context);
}

template <class T>
const std::vector<double>& ThresholdStream<T>::noise() const noexcept {
    return s_->sigma;
}

// Pass 1: the signal's first and last frames, and per lane the finest details' angles of the
// frame pairs (2k, 2k+1) (Haar) or triples (2k, 2k+1, 2k+2) (linear) that start in the block,
// through the scheme's own row kernels, as a decomposition from frame 0 gives them.
template <class T>
void ThresholdStream<T>::add_noise(const QuatPlanes<T>& window, const FrameBlock& b) {
    State& s = *s_;
    const std::size_t n = s.frames, H = s.end_frames, stride = window.stride();
    for (std::size_t f = b.begin; f < b.end; ++f) {
        const std::size_t r = f - b.begin;
        for (std::size_t p = 0; p < 4; ++p) {
            const T* src = window.plane(p) + r * stride;
            if (f < H) std::copy(src, src + stride, s.head.plane(p) + f * stride);
            if (f >= n - H) std::copy(src, src + stride, s.tail.plane(p) + (f - (n - H)) * stride);
        }
    }
    const std::size_t block = s.block_lanes, lanes = s.lanes;
    QuatPlanes<T> scratch(2, block);
    std::vector<float> tmp;
    auto at = [](const QuatPlanes<T>& p, std::size_t r, std::size_t lane0) -> kernels::Row<T> {
        return const_cast<QuatPlanes<T>&>(p).row(r, lane0);  // the row kernels take Row<T> operands
    };
    std::size_t i0 = 0, i1 = s.pairs;
    while (i0 < s.pairs && 2 * (i0 * s.all_pairs / s.pairs) < b.first) ++i0;
    i1 = i0;
    while (i1 < s.pairs && 2 * (i1 * s.all_pairs / s.pairs) < b.last) ++i1;
    for (std::size_t lane0 = 0; lane0 < lanes; lane0 += block) {
        const std::size_t width = std::min(block, stride - lane0), used = std::min(block, lanes - lane0);
        LaneMajorTile angles(s.noise_angles.get() + lane0 * s.pairs, s.pairs, used, angle_width(used));
        for (std::size_t i = i0; i < i1; ++i) {
            const std::size_t r0 = 2 * (i * s.all_pairs / s.pairs) - b.begin;  // the pair's first frame in the window
            if (s.scheme == Scheme::haar) {
                for (std::size_t p = 0; p < 4; ++p) {
                    const T* src = window.plane(p) + r0 * stride + lane0;
                    std::copy(src, src + width, scratch.plane(p));
                    std::copy(src + stride, src + stride + width, scratch.plane(p) + scratch.stride());
                }
                s.arch_kernels.row(kernels::RowOp::haar_forward, at(scratch, 0, 0), at(scratch, 1, 0),
                                   at(scratch, 1, 0), width);
            } else {
                // The detail of frame r0 + 1 (copied: the row's output operand) from frames r0, r0 + 2.
                for (std::size_t p = 0; p < 4; ++p) {
                    const T* src = window.plane(p) + (r0 + 1) * stride + lane0;
                    std::copy(src, src + width, scratch.plane(p) + scratch.stride());
                }
                s.arch_kernels.row(kernels::RowOp::linear_predict, at(window, r0, lane0), at(window, r0 + 2, lane0),
                                   at(scratch, 1, 0), width);
            }
            const T* x = scratch.plane(1) + scratch.stride();
            const T* y = scratch.plane(2) + scratch.stride();
            const T* z = scratch.plane(3) + scratch.stride();
            detail_angles(s.arch_kernels, x, y, z, used, angles.slot(i), tmp);
        }
    }
}

// sigma per lane: the median's estimate, capped by the first quartile of the lanes' (positive)
// estimates (a capture's joints share their noise; a fast joint's finest details also hold motion,
// which would inflate its own estimate: measured at 30 Hz); then the line anchors of both ends.
template <class T>
void ThresholdStream<T>::finish_noise() {
    State& s = *s_;
    s.sigma.assign(s.lanes, 0.0);
    for (std::size_t l = 0; l < s.lanes; ++l)
        s.sigma[l] = noise_from_finest(s.scheme, std::span<const float>(s.noise_angles.get() + l * s.pairs, s.pairs));
    s.noise_angles.reset();
    std::vector<double> positive;
    for (double v : s.sigma)
        if (v > 0) positive.push_back(v);
    if (!positive.empty()) {
        const std::size_t qi = positive.size() / 4;
        std::nth_element(positive.begin(), positive.begin() + std::ptrdiff_t(qi), positive.end());
        for (double& v : s.sigma) v = std::min(v, positive[qi]);
    }
    if (s.options.faults == FaultMode::repair) {
        find_faults(s.head, 0, s.frames, s.sigma, true, 0, 0, nullptr);
        find_faults(s.tail, s.frames - s.tail.frames(), s.frames, s.sigma, true, 0, 0, nullptr);
    }
    s.anchors.resize((s.lanes + s.block_lanes - 1) / s.block_lanes * s.block_lanes);
    const Input<T> in = s.input_of(Frames<T>{}, 0);
    for (std::size_t l = 0; l < s.lanes; ++l) s.anchors[l] = anchors_of(in, s.frames, l, s.sigma[l]);
    s.noise_done = true;
}

template <class T>
void ThresholdStream<T>::add_details(const QuatPlanes<T>& window, const FrameBlock& b) {
    State& s = *s_;
    if (!s.noise_done) throw std::logic_error("ThresholdStream: add_details before finish_noise");
    if (s.options.rule == ThresholdRule::fixed) return;
    if (s.samples.empty())  // every lane's samples, kept until finish_details
        for (int j = 1; j <= s.levels; ++j) s.samples.emplace_back(s.count(j) * s.lanes, 0.0f);
    if (s.options.faults == FaultMode::repair) {
        QuatPlanes<T> w = window.clone();
        find_faults(w, b.begin, s.frames, s.sigma, true, 0, 0, nullptr);
        s.run_all(w, b.begin, b.first, b.last, Pass::details, nullptr, 0);
        return;
    }
    s.run_all(window, b.begin, b.first, b.last, Pass::details, nullptr, 0);
}

template <class T>
void ThresholdStream<T>::finish_details() {
    State& s = *s_;
    if (s.samples.empty())
        for (int j = 1; j <= s.levels; ++j)
            s.samples.emplace_back(s.options.rule == ThresholdRule::fixed ? 0 : s.count(j) * s.lanes, 0.0f);
    s.rules_for(0, s.lanes, s.samples, 0);
    s.samples = {};
    s.details_done = true;
}

template <class T>
QuatPlanes<T> ThresholdStream<T>::denoise(const QuatPlanes<T>& window, const FrameBlock& b) const {
    State& s = *s_;
    if (!s.details_done) throw std::logic_error("ThresholdStream: denoise before finish_details");
    QuatPlanes<T> out(b.last - b.first, s.lanes, rows_unset);
    if (s.options.faults == FaultMode::repair) {
        QuatPlanes<T> w = window.clone();
        find_faults(w, b.begin, s.frames, s.sigma, true, 0, 0, nullptr);
        s.run_all(w, b.begin, b.first, b.last, Pass::apply, &out, 0);
        return out;
    }
    s.run_all(window, b.begin, b.first, b.last, Pass::apply, &out, 0);
    return out;
}

template <class T>
std::vector<FaultRepair> ThresholdStream<T>::faults(const QuatPlanes<T>& window, const FrameBlock& b) const {
    const State& s = *s_;
    if (!s.noise_done) throw std::logic_error("ThresholdStream: faults before finish_noise");
    std::vector<FaultRepair> found;
    if (s.options.faults == FaultMode::off) return found;
    QuatPlanes<T>& w = const_cast<QuatPlanes<T>&>(window);  // detect only: not written
    find_faults(w, b.begin, s.frames, s.sigma, false, b.first, b.last, &found);
    return found;
}

template <class T>
const std::vector<FaultRepair>& ThresholdStream<T>::faults() const noexcept {
    return s_->faults;
}

template <class T>
void ThresholdStream<T>::denoise_whole(QuatPlanes<T>& q) {
    State& s = *s_;
    if (!s.noise_done) throw std::logic_error("ThresholdStream: denoise_whole before finish_noise");
    if (s.options.rule == ThresholdRule::fixed) finish_details();
    s.faults.clear();
    if (s.options.faults != FaultMode::off)
        find_faults(q, 0, s.frames, s.sigma, s.options.faults == FaultMode::repair, 0, s.frames, &s.faults);
    // In place: each lane block reads only its own lanes, and writes them last.
    s.run_all(q, 0, 0, s.frames, s.details_done ? Pass::apply : Pass::fused, &q, 0);
    s.details_done = true;
}

template class ThresholdStream<float>;
template class ThresholdStream<double>;

}  // namespace qlift
