#include "engine/jobs/resample_archive.hpp"

#include <algorithm>
#include <cmath>
#include <memory>

#include "engine/jobs/common.hpp"
#include "engine/jobs/pipeline.hpp"
#include "engine/analysis/resample.hpp"
#include "io/archive.hpp"

namespace qlift::jobs {

ResampleResult resample_archive(const ResampleRequest& r, ResampleProgress* progress) {
    if (!std::isfinite(r.rate) || r.rate <= 0)
        throw OptionError(Option::rate, num(r.rate), "is not a finite number of Hz > 0");
    const io::ArchiveReader in(r.in);
    const std::vector<std::string> clips = selected_clips(in, r.clips);
    double growth = 1;
    for (const auto& c : clips) growth = std::max(growth, r.rate / in.info(c).frame_rate);
    check_room(r.out, {r.in}, growth + 0.1);
    io::ArchiveWriter w(r.out, r.overwrite);
    ResampleProgress none;
    ResampleProgress& report = progress ? *progress : none;
    report.started(clips.size());
    ResampleResult result;
    Exec exec = r.exec;
    exec.threads = 1;  // clips run in parallel; each clip serially (the result is the same)

    const auto read_clip = [&](const std::string& clip) -> Task {
        auto st = std::make_shared<ResampledClip>();
        const io::ClipInfo info = in.info(clip);
        st->clip = clip;
        st->frames_in = info.frames;
        st->joints = info.joints;
        st->rate_in = info.frame_rate;
        st->dropped_wavelet = info.wavelet.has_value() && info.frame_rate != r.rate;
        if (info.frame_rate == r.rate) {  // bit for bit: the clip as it is
            st->frames_out = info.frames;
            return {[] {}, [&, st] {
                        w.copy_clip(in, clip, false);
                        ++result.clips;
                        report.clip_done(*st);
                    }};
        }
        try {
            st->frames_out = resampled_frames(info.frames, info.frame_rate, r.rate);
        } catch (const ResampleError& e) {
            throw InputError(where(r.in, clip) + ": " + e.what());
        }
        // Translations [frames, joints, 3] are resampled; a dataset of that name with another
        // first dimension is carried through as it is.
        auto trans = std::make_shared<std::vector<double>>();
        std::vector<std::size_t> tshape;
        if (in.has_dataset(clip, "translations")) {
            *trans = in.read_dataset<double>(clip, "translations", &tshape);
            st->translations = !tshape.empty() && tshape[0] == info.frames;
            if (!st->translations) trans->clear();
        }
        std::function<void()> compute, write;
        with_precision(info.precision, [&]<class T>() {
            auto q = std::make_shared<QuatPlanes<T>>();
            {
                const io::QuatArray<T> a = in.rotations<T>(clip);
                *q = QuatPlanes<T>::from_interleaved(a.data.data(), a.frames, a.joints);
            }
            auto tout = std::make_shared<std::vector<double>>();
            compute = [&, q, st, trans, tout] {
                ResampleOptions o;
                o.method = r.method;
                o.exec = exec;
                try {
                    *q = resample(*q, st->rate_in, r.rate, o);
                } catch (const ResampleError& e) {
                    throw InputError(where(r.in, clip) + ": " + e.what());
                }
                if (st->translations) {
                    const std::size_t width = trans->size() / st->frames_in;
                    *tout = resample_linear(trans->data(), st->frames_in, width, st->rate_in, r.rate);
                    trans->clear();
                }
            };
            write = [&, q, st, tshape, tout, precision = info.precision] {
                std::vector<std::string> skip = {"rotations", "wavelet"};
                if (st->translations) skip.push_back("translations");
                w.copy_clip_without(in, clip, skip);
                w.set_frame_rate(clip, r.rate);
                io::QuatArray<T> a;
                a.frames = q->frames();
                a.joints = q->lanes();
                a.data.resize(a.frames * a.joints * 4);
                q->to_interleaved(a.data.data());
                w.write_rotations(clip, a, precision);
                if (st->translations) {
                    std::vector<std::size_t> shape = tshape;
                    shape[0] = a.frames;
                    w.write_dataset(clip, "translations", tout->data(), shape);
                }
                ++result.clips;
                result.dropped_wavelets += st->dropped_wavelet;
                report.clip_done(*st);
            };
        });
        return {std::move(compute), std::move(write)};
    };
    const int threads = thread_count(r.exec.threads);
    const bool parallel = threads > 1 && clips.size() > 1;  // several clips' memory at once
    run_clips(clips, threads, [&](const std::string& clip) -> Task {
        const io::ClipInfo info = in.info(clip);
        return memory_guarded("resampling", r.in, clip, info.frames, info.joints, parallel, [&] { return read_clip(clip); });
    });
    w.commit();
    return result;
}

}  // namespace qlift::jobs
