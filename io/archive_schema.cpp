// The archive schema (io/archive_schema.hpp): what a clip and a wavelet group must hold.

#include "io/archive_schema.hpp"

#include "base/levels.hpp"
#include "io/hdf5_attr.hpp"
#include "base/quote.hpp"

#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>

namespace qlift::io {

std::string_view precision_name(Precision p) noexcept {
    return p == Precision::f64 ? "float64" : "float32";
}

namespace detail {

std::string wavelet_part_name(int part) { return part == 0 ? std::string("coarse") : "detail_" + num(part); }

std::size_t wavelet_part_rows(std::size_t frames, int levels, int part) {
    return part == 0 ? level_length(frames, levels) : detail_length(frames, part);
}

QuatDataset open_rotations(hid_t clip_group, const Where& clip) {
    const Where w = clip.in("rotations");
    QuatDataset q = open_quat_dataset(clip_group, "rotations", w, "frames");
    if (q.rows < 1 || q.joints < 1)
        fail(w, "expected at least 1 frame and 1 joint, found shape [" + num(q.rows) + ", " + num(q.joints) + ", 4]");
    return q;
}

double read_frame_rate(hid_t clip_group, const QuatDataset& rot, const Where& clip) {
    Where w = clip.in({});
    double rate = 0;
    if (attr_exists(clip_group, "frame_rate", w)) {
        rate = read_real_attr(clip_group, "frame_rate", w);
    } else if (attr_exists(rot.ds.get(), "frame_rate", w.in("rotations"))) {
        w = w.in("rotations");
        rate = read_real_attr(rot.ds.get(), "frame_rate", w);
    } else {
        fail(w, "attribute 'frame_rate' missing (expected a float64 attribute on the clip group)");
    }
    if (!std::isfinite(rate) || rate <= 0)
        fail(w, "attribute 'frame_rate': expected a finite value > 0, found " + num(rate));
    return rate;
}

double read_frame_rate(hid_t clip_group, const Where& clip) {
    const Where w = clip.in({});
    if (!attr_exists(clip_group, "frame_rate", w))
        fail(w, "attribute 'frame_rate' missing (expected a float64 attribute on the clip group)");
    const double rate = read_real_attr(clip_group, "frame_rate", w);
    if (!std::isfinite(rate) || rate <= 0)
        fail(w, "attribute 'frame_rate': expected a finite value > 0, found " + num(rate));
    return rate;
}

WaveletLayout open_wavelet(hid_t clip_group, const QuatDataset& rot, const Where& clip) {
    const Where wc = clip.in({});
    const Where wg = clip.in("wavelet", "group");
    Handle g = open_group(clip_group, "wavelet", wc);
    WaveletLayout out;

    // Every attribute is checked against the others and against rotations before any
    // arithmetic uses it: scheme, then frames, then levels (whose range frames sets).
    // The one place the stored name is parsed: WaveletMeta holds the Scheme from here on.
    const std::string scheme = read_string_attr_required(g.get(), "scheme", wg);
    const std::optional<Scheme> parsed = parse_scheme(scheme);
    if (!parsed) fail(wg, "attribute 'scheme' is " + in_quotes(scheme) + "; expected 'haar' or 'linear'");
    out.meta.scheme = *parsed;
    std::string text;
    const std::int64_t frames = read_int_attr_required(g.get(), "frames", wg, &text);
    if (rot.rows < 2)
        fail(wg, "attribute 'frames' is " + text + "; the clip has " + num(rot.rows) +
                     " frame, too few for a decomposition (at least 2)");
    if (frames < 0 || static_cast<std::uint64_t>(frames) != rot.rows)
        fail(wg, "attribute 'frames' is " + text + "; expected " + num(rot.rows) + " (the frames of rotations)");
    out.meta.frames = static_cast<std::size_t>(frames);
    const std::int64_t levels = read_int_attr_required(g.get(), "levels", wg, &text);
    const int most = max_levels(out.meta.frames);
    if (levels < 1 || levels > most)
        fail(wg, "attribute 'levels' is " + text + "; expected 1 to " + num(most) + " for " + num(out.meta.frames) +
                     " frames");
    out.meta.levels = static_cast<int>(levels);

    auto open_part = [&](const std::string& name, std::size_t expected_rows, const std::string& why) {
        const Where w = wc.in("wavelet/" + name);
        QuatDataset q = open_quat_dataset(g.get(), name, w, "n");
        if (q.joints != rot.joints)
            fail(w, "expected " + num(rot.joints) + " joints (as rotations), found shape [" + num(q.rows) + ", " +
                        num(q.joints) + ", 4]");
        if (q.precision != rot.precision)
            fail(w, std::string("expected ") + std::string(precision_name(rot.precision)) +
                        " (the precision of rotations), found " + std::string(precision_name(q.precision)));
        if (q.rows != expected_rows)
            fail(w, "expected " + num(expected_rows) + (expected_rows == 1 ? " row" : " rows") + " (" + why +
                        "), found shape [" + num(q.rows) + ", " + num(q.joints) + ", 4]");
        return q;
    };
    for (int j = 1; j <= out.meta.levels; ++j) {
        const std::size_t n = level_length(out.meta.frames, j - 1);
        const std::string why =
            "floor(" + num(n) + " / 2) for level " + num(j) + " of " + num(out.meta.frames) + " frames";
        out.details.push_back(open_part(wavelet_part_name(j), wavelet_part_rows(out.meta.frames, out.meta.levels, j), why));
    }
    out.coarse = open_part("coarse", wavelet_part_rows(out.meta.frames, out.meta.levels, 0),
                           "the length after " + num(out.meta.levels) + " levels of " + num(out.meta.frames) + " frames");
    return out;
}

void check_wavelet_meta(const WaveletMeta& meta, std::size_t joints, const Where& wg) {
    if (meta.frames < 2) fail(wg, "frames is " + num(meta.frames) + "; expected at least 2");
    if (meta.frames > static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max()))
        fail(wg, "frames: too large");
    const int most = max_levels(meta.frames);
    if (meta.levels < 1 || meta.levels > most)
        fail(wg, "levels is " + num(meta.levels) + "; expected 1 to " + num(most) + " for " + num(meta.frames) + " frames");
    if (joints < 1) fail(wg, "expected at least 1 joint, found 0");
}

}  // namespace detail
}  // namespace qlift::io
