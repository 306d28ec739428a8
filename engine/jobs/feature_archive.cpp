#include "engine/jobs/feature_archive.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <memory>
#include <optional>

#include "base/levels.hpp"
#include "base/quote.hpp"
#include "engine/jobs/common.hpp"
#include "engine/jobs/pipeline.hpp"
#include "engine/analysis/resample.hpp"
#include "io/archive.hpp"
#include "io/feature_table.hpp"

namespace qlift::jobs {

namespace {

std::string num(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.6g", v);
    return buf;
}

// The clip's joint names (the columns' names): its joint_names, which must name every joint of
// the rotations (a list of another length is refused, never replaced), or joint0, joint1, ...
// when the clip has none.
std::vector<std::string> joint_names(const io::ArchiveReader& in, const std::string& clip, std::size_t joints) {
    if (in.has_dataset(clip, "joint_names")) {
        std::vector<std::string> n = in.read_strings(clip, "joint_names");
        if (n.size() == joints) return n;
        throw FileError(where(in.path(), clip) + ": dataset 'joint_names' has " + std::to_string(n.size()) + " name" +
                        (n.size() == 1 ? "" : "s") + "; the rotations have " + std::to_string(joints) + " joint" +
                        (joints == 1 ? "" : "s"));
    }
    std::vector<std::string> n;
    for (std::size_t j = 0; j < joints; ++j) n.push_back("joint" + std::to_string(j));
    return n;
}

}  // namespace

bool is_csv(const std::filesystem::path& p) {
    std::string e = p.extension().string();
    std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    return e == ".csv";
}

FeatureResult features_archive(const FeatureRequest& r, FeatureProgress* progress) {
    const FeatureOptions& o = r.options;
    if (!std::isfinite(o.rate) || o.rate <= 0) throw OptionError(Option::rate, num(o.rate), "is not a finite number of Hz > 0");
    if (o.levels < 1 || o.levels > 16) throw OptionError(Option::levels, num(o.levels), "is out of range; expected 1 to 16");
    if (r.hop && !r.window) throw OptionError(Option::hop, num(*r.hop), "needs a window");
    if (r.window && (!std::isfinite(*r.window) || *r.window <= 0))
        throw OptionError(Option::window, num(*r.window), "is not a number of seconds > 0");
    if (r.hop && (!std::isfinite(*r.hop) || *r.hop <= 0))
        throw OptionError(Option::hop, num(*r.hop), "is not a number of seconds > 0");
    const std::size_t win = r.window ? std::max<std::size_t>(1, std::size_t(std::llround(*r.window * o.rate))) : 0;
    const std::size_t hop = r.window ? std::max<std::size_t>(1, std::size_t(std::llround((r.hop ? *r.hop : *r.window) * o.rate))) : 0;

    // Refused before any work (the writer checks again when it commits).
    if (!r.table_out && !r.overwrite && std::filesystem::exists(r.out))
        throw OutputExists(r.out, true);
    if (!r.table_out) io::check_feature_table_dest(r.out, is_csv(r.out), r.overwrite);
    const io::ArchiveReader in(r.in);
    const std::vector<std::string> clips = selected_clips(in, r.clips);

    // One skeleton, and every clip long enough for a window: checked before any work.
    std::vector<io::ClipInfo> infos;
    std::vector<std::size_t> at_rate;  // each clip's frames at the common rate
    std::vector<std::string> joints;
    std::vector<int> parents;
    for (const auto& c : clips) {
        infos.push_back(in.info(c));
        const io::ClipInfo& i = infos.back();
        std::vector<std::string> names = joint_names(in, c, i.joints);
        std::vector<int> pars;
        if (o.frame != JointFrame::local) {
            if (!in.has_dataset(c, "parents"))
                throw Hinted<FileError>(Phrase(where(r.in, c) + ": dataset 'parents' missing (rotations relative to the "
                                               "root need the hierarchy; use ")
                                            .add(Option::frame)
                                            .add(" local)"));
            for (std::int32_t p : in.read_dataset<std::int32_t>(c, "parents")) pars.push_back(int(p));
        }
        if (joints.empty()) joints = names, parents = pars;
        else if (names != joints || pars != parents)
            throw Hinted<InputError>(Phrase(where(r.in, c) + ": its skeleton (" + std::to_string(i.joints) +
                                            " joints, first " + in_quotes(names[0]) + ") differs from clip " + in_quotes(clips[0]) + " (" +
                                            std::to_string(joints.size()) + " joints, first " + in_quotes(joints[0]) +
                                            "); features need one skeleton per run: select clips of one skeleton with ")
                                         .add(Option::clips));
        // Every clip's count at the common rate, checked (and bounded) before any work.
        std::size_t n = 0;
        try {
            n = resampled_frames(i.frames, i.frame_rate, o.rate);
        } catch (const ResampleError& e) {
            throw InputError(where(r.in, c) + ": " + e.what());
        }
        at_rate.push_back(n);
        if (win) {
            if (win > n)
                throw InputError(where(r.in, c) + ": the window of " + num(*r.window) + " s (" + std::to_string(win) +
                                " frames at " + num(o.rate) + " Hz) is longer than the clip (" + std::to_string(n) +
                                " frames at " + num(o.rate) + " Hz, " + num(double(i.frames) / i.frame_rate) + " s)");
        }
    }

    io::FeatureTableHead head;
    try {
        head.columns = feature_columns(feature_lane_names(joints, parents, o.frame), o.levels);
    } catch (const std::invalid_argument& e) {
        throw FileError(where(r.in, clips[0]) + ": " + e.what());
    }
    // The columns kept (the default set, or all), from the full set window_features computes.
    const std::size_t full = head.columns.size();
    const std::vector<std::size_t> keep = kept_feature_columns(head.columns, r.all_statistics);
    {
        std::vector<std::string> kept;
        for (std::size_t c : keep) kept.push_back(head.columns[c]);
        head.columns = std::move(kept);
    }
    const std::size_t cols = head.columns.size();
    head.text_params = {{"qlift_features", "per joint and level statistics of detail rotation angles and the coarse signal"},
                        {"scheme", std::string(scheme_name(o.scheme))},
                        {"resample_method", std::string(interp_name(o.method))},
                        {"frame", o.frame == JointFrame::local ? "local" : o.frame == JointFrame::root ? "root" : "both"},
                        {"source", r.in.string()}};
    head.text_params.push_back({"statistics", r.all_statistics ? "all" : "default"});
    head.number_params = {{"rate_hz", o.rate}, {"levels", double(o.levels)}};
    if (r.window) {
        head.number_params.push_back({"window_seconds", *r.window});
        head.number_params.push_back({"hop_seconds", r.hop ? *r.hop : *r.window});
    }
    // The row count, known before any work: one row per clip, or per window start s with
    // s + win <= frames at the common rate (checked above: at least one).
    for (std::size_t k = 0; k < clips.size(); ++k) {
        head.rows += win ? (at_rate[k] - win) / hop + 1 : 1;
        head.longest_clip_name = std::max(head.longest_clip_name, clips[k].size());
    }

    // Rows go out as each clip's write() runs (in the clips' order, whatever the threads): to the
    // table's writer, which holds one block of rows, or, for a sharded run's rank, into
    // *r.table_out. The pipeline keeps at most threads + 1 clips (their rotations and their rows)
    // in flight, so memory does not grow with the number of clips.
    std::optional<io::FeatureTableWriter> out;
    io::FeatureTable* table = r.table_out;
    if (table) {
        *table = io::FeatureTable{};
        table->columns = head.columns;
        table->text_params = head.text_params;
        table->number_params = head.number_params;
    } else {
        out.emplace(r.out, is_csv(r.out), r.overwrite, head);
    }
    FeatureProgress none;
    FeatureProgress& report = progress ? *progress : none;
    report.started(clips.size());
    FeatureResult result;
    result.columns = cols;
    Exec exec = r.exec;
    exec.threads = 1;  // clips run in parallel, each serially: the same result for any thread count

    std::size_t index = 0;
    const auto read_clip = [&](const std::string& clip) -> Task {
        const io::ClipInfo info = infos[index++];
        struct State {
            FeatureClip done;
            std::vector<float> values;
            std::vector<std::int64_t> start, end;
        };
        auto st = std::make_shared<State>();
        st->done.clip = clip;
        st->done.frames = info.frames;
        std::function<void()> compute;
        with_precision(info.precision, [&]<class T>() {
            auto a = std::make_shared<io::QuatArray<T>>(in.rotations<T>(clip));
            compute = [&, a, st, info] {
                ResampleOptions ro;
                ro.method = o.method;
                ro.exec = exec;
                const QuatPlanes<T> q = feature_lanes(
                    resample(QuatPlanes<T>::from_interleaved(a->data.data(), a->frames, a->joints), info.frame_rate, o.rate, ro),
                    parents, o.frame);
                a->data.clear();
                const std::size_t n = q.frames();
                st->done.frames_at_rate = n;
                const std::size_t w = win ? win : n, h = win ? hop : n;
                FeatureOptions fo = o;
                fo.exec = exec;
                st->done.levels = std::min(o.levels, max_levels(w));
                // Input frame of a time in frames at the common rate (clamped to the clip).
                auto input_frame = [&](double k) {
                    const double f = std::round(k * info.frame_rate / o.rate);
                    return std::int64_t(std::min(std::max(f, 0.0), double(info.frames)));
                };
                std::vector<float> row(full);
                for (std::size_t s = 0; s + w <= n; s += h) {
                    window_features(q, s, w, fo, row.data());
                    for (std::size_t c : keep) st->values.push_back(row[c]);
                    st->start.push_back(input_frame(double(s)));
                    st->end.push_back(win ? std::min<std::int64_t>(input_frame(double(s + w - 1)) + 1, std::int64_t(info.frames))
                                          : std::int64_t(info.frames));
                }
                st->done.rows = st->start.size();
            };
        });
        return {std::move(compute), [&, st] {
                    const std::size_t rows = st->done.rows;
                    if (out) {
                        out->add_rows(st->done.clip, rows, st->start.data(), st->end.data(), st->values.data());
                    } else {
                        table->values.insert(table->values.end(), st->values.begin(), st->values.end());
                        table->start_frame.insert(table->start_frame.end(), st->start.begin(), st->start.end());
                        table->end_frame.insert(table->end_frame.end(), st->end.begin(), st->end.end());
                        table->clip.insert(table->clip.end(), rows, st->done.clip);
                    }
                    ++result.clips;
                    result.rows += rows;
                    result.short_clips += st->done.levels < o.levels;
                    report.clip_done(st->done);
                }};
    };
    const int threads = thread_count(r.exec.threads);
    const bool parallel = threads > 1 && clips.size() > 1;  // several clips' memory at once
    run_clips(clips, threads, [&](const std::string& clip) -> Task {
        const io::ClipInfo& info = infos[index];
        return memory_guarded("computing the features of", r.in, clip, info.frames, info.joints, parallel,
                              [&] { return read_clip(clip); });
    });
    if (out) out->commit();
    return result;
}

}  // namespace qlift::jobs
