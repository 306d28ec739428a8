// Resampling and recognition features over strided views (engine/api/qlift.hpp): the computations
// of `qlift resample` and `qlift features` (engine/jobs/resample_archive.cpp,
// engine/jobs/feature_archive.cpp) for one clip held by the caller.

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "base/levels.hpp"
#include "engine/api/detail/errors.hpp"
#include "engine/api/detail/skeleton_check.hpp"
#include "engine/analysis/features.hpp"
#include "engine/transform/planes.hpp"
#include "engine/api/qlift.hpp"
#include "engine/analysis/resample.hpp"

namespace qlift {
namespace {

// The commands read the stored values as they are (no renormalization): the same planes here.
template <class T>
QuatPlanes<T> planes_as_stored(QuatView<const T> q) {
    if (q.is_contiguous()) return QuatPlanes<T>::from_interleaved(q.data, q.frames, q.joints);
    std::vector<T> c(q.frames * q.joints * 4);
    for (std::size_t f = 0; f < q.frames; ++f)
        for (std::size_t j = 0; j < q.joints; ++j)
            for (std::size_t k = 0; k < 4; ++k) c[(f * q.joints + j) * 4 + k] = q(f, j, k);
    return QuatPlanes<T>::from_interleaved(c.data(), q.frames, q.joints);
}

template <class T>
void check_signal(QuatView<const T> q) {
    if (q.frames == 0 || q.joints == 0)
        throw InputError("the rotations array has shape [" + std::to_string(q.frames) + ", " + std::to_string(q.joints) +
                         ", 4]; expected at least one frame and one joint");
    check_unit(q, false);
}

}  // namespace

template <class T>
QuatArray<T> resample(QuatView<const T> q, double rate_in, double rate_out, Interp method, const Exec& exec) {
    return api::translated([&] {
        check_signal(q);
        ResampleOptions o;
        o.method = method;
        o.exec = exec;
        const QuatPlanes<T> r = resample(planes_as_stored(q), rate_in, rate_out, o);
        QuatArray<T> a{r.frames(), r.lanes(), std::vector<T>(r.frames() * r.lanes() * 4)};
        r.to_interleaved(a.data.data());
        return a;
    });
}

template <class T>
FeatureTable features(QuatView<const T> q, double rate, const std::vector<std::string>& joint_names,
                      const std::vector<int>& parents, const FeaturesOptions& o) {
    return api::translated([&] {
        check_signal(q);
        if (!joint_names.empty() && joint_names.size() != q.joints)
            throw InputError(std::to_string(joint_names.size()) + " joint names for " + std::to_string(q.joints) + " joints");
        // Joint names become column names: each a valid one of its own (a duplicate would repeat
        // columns).
        check_skeleton("", joint_names, {});
        if (o.frame != JointFrame::local && parents.size() != q.joints)
            throw parents.empty()
                ? Hinted<InputError>(Phrase("parents missing (rotations relative to the root need the hierarchy; use ")
                                         .add(Option::frame)
                                         .add(" local)"))
                : Hinted<InputError>(Phrase(std::to_string(parents.size()) + " parents for " +
                                            std::to_string(q.joints) + " joints"));
        // The features job's checks and messages (engine/jobs/feature_archive.cpp).
        if (o.levels < 1 || o.levels > 16)
            throw OptionError(Option::levels, api::num(o.levels), "is out of range; expected 1 to 16");
        if (!(std::isfinite(o.rate) && o.rate > 0))
            throw OptionError(Option::rate, api::num(o.rate), "is not a finite number of Hz > 0");
        if (o.hop != 0 && o.window == 0) throw OptionError(Option::hop, api::num(o.hop), "needs a window");
        if (!(std::isfinite(o.window) && o.window >= 0))
            throw OptionError(Option::window, api::num(o.window), "is not a number of seconds > 0");
        if (!(std::isfinite(o.hop) && o.hop >= 0))
            throw OptionError(Option::hop, api::num(o.hop), "is not a number of seconds > 0");
        std::vector<std::string> names = joint_names;
        for (std::size_t j = names.size(); j < q.joints; ++j) names.push_back("joint" + std::to_string(j));
        const std::vector<int> pars = o.frame == JointFrame::local ? std::vector<int>{} : parents;

        FeatureTable t;
        const std::vector<std::string> full = feature_columns(feature_lane_names(names, pars, o.frame), o.levels);
        const std::vector<std::size_t> keep = kept_feature_columns(full, o.all_statistics);
        for (std::size_t c : keep) t.columns.push_back(full[c]);

        Exec exec = o.exec;
        exec.threads = 1;  // as the command computes a clip (its result does not depend on threads)
        ResampleOptions ro;
        ro.method = o.method;
        ro.exec = exec;
        const QuatPlanes<T> lanes = feature_lanes(resample(planes_as_stored(q), rate, o.rate, ro), pars, o.frame);
        const std::size_t n = lanes.frames();
        const std::size_t win = o.window > 0 ? std::max<std::size_t>(1, std::size_t(std::llround(o.window * o.rate))) : 0;
        const std::size_t hop =
            win ? std::max<std::size_t>(1, std::size_t(std::llround((o.hop > 0 ? o.hop : o.window) * o.rate))) : 0;
        if (win > n)
            throw InputError("the window of " + api::num(o.window) + " s (" + std::to_string(win) + " frames at " +
                             api::num(o.rate) + " Hz) is longer than the clip (" + std::to_string(n) + " frames at " +
                             api::num(o.rate) + " Hz)");
        const std::size_t w = win ? win : n, h = win ? hop : n;
        FeatureOptions fo;
        fo.scheme = o.scheme, fo.levels = o.levels, fo.rate = o.rate, fo.method = o.method, fo.frame = o.frame;
        fo.exec = exec;
        t.levels = std::min(o.levels, max_levels(w));
        auto input_frame = [&](double k) {
            const double f = std::round(k * rate / o.rate);
            return std::int64_t(std::min(std::max(f, 0.0), double(q.frames)));
        };
        std::vector<float> row(full.size());
        for (std::size_t s = 0; s + w <= n; s += h) {
            window_features(lanes, s, w, fo, row.data());
            for (std::size_t c : keep) t.values.push_back(row[c]);
            t.start_frame.push_back(input_frame(double(s)));
            t.end_frame.push_back(win ? std::min<std::int64_t>(input_frame(double(s + w - 1)) + 1, std::int64_t(q.frames))
                                      : std::int64_t(q.frames));
            ++t.rows;
        }
        return t;
    });
}

#define QLIFT_INSTANTIATE(T)                                                                                   \
    template QuatArray<T> resample<T>(QuatView<const T>, double, double, Interp, const Exec&);                 \
    template FeatureTable features<T>(QuatView<const T>, double, const std::vector<std::string>&,              \
                                      const std::vector<int>&, const FeaturesOptions&);
QLIFT_INSTANTIATE(float)
QLIFT_INSTANTIATE(double)
#undef QLIFT_INSTANTIATE

}  // namespace qlift
