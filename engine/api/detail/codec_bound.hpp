#pragma once
// The one translation between the public ClipBound (engine/api/clip_codec.hpp) and the codec's
// Bound (io/codec/clip_codec.hpp): max_angle_deg > 0 is the angle bound, 0 the shell bound; a
// negative or non-finite one is refused.

#include <cmath>
#include <cstdio>

#include "base/errors.hpp"
#include "engine/api/clip_codec.hpp"
#include "io/codec/clip_codec.hpp"

namespace qlift::api {

inline io::codec::Bound codec_bound(const ClipBound& b) {
    if (!std::isfinite(b.max_angle_deg) || b.max_angle_deg < 0) {
        char text[32];
        std::snprintf(text, sizeof text, "%g", b.max_angle_deg);
        throw OptionError(Option::max_angle, text, "is not a finite number of degrees > 0 (0: the shell bound)");
    }
    io::codec::Bound c;
    c.kind = b.max_angle_deg > 0 ? io::codec::Bound::Kind::angle : io::codec::Bound::Kind::shell;
    c.precision_cm = b.precision_cm;
    c.shell_cm = b.shell_cm;
    c.unit_cm = b.unit_cm;
    c.max_angle_deg = b.max_angle_deg;
    return c;
}

inline ClipBound clip_bound(const io::codec::Bound& b) {
    return {b.precision_cm, b.shell_cm, b.unit_cm, b.kind == io::codec::Bound::Kind::angle ? b.max_angle_deg : 0.0};
}

}  // namespace qlift::api
