#pragma once
// Private to qlift_io: the archive schema — what a clip and its wavelet group must hold (the
// rotations dataset, frame_rate, the wavelet group's attributes and the coarse / detail_<j>
// datasets with the band lengths of base/levels.hpp), checked on opening for the reader and
// before creating for the writer, so the writer never produces what the reader refuses.

#include "base/unit_norm.hpp"
#include "io/hdf5_dataset.hpp"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

namespace qlift::io::detail {

/// "coarse" for part 0, "detail_<part>" otherwise.
std::string wavelet_part_name(int part);
/// Rows of part 0 (coarse) or detail_<part> of a decomposition of `frames` frames into `levels`
/// levels (base/levels.hpp).
std::size_t wavelet_part_rows(std::size_t frames, int levels, int part);

/// A clip's wavelet group, opened and checked against its rotations.
struct WaveletLayout {
    WaveletMeta meta;
    QuatDataset coarse;
    std::vector<QuatDataset> details;  ///< details[0] is detail_1
};

/// The clip's rotations: [frames >= 1, joints >= 1, 4], float32 or float64 (`clip` names the
/// clip, its object is ignored).
QuatDataset open_rotations(hid_t clip_group, const Where& clip);
/// The clip's frame_rate attribute (on the clip group, or else on rotations): finite, > 0.
double read_frame_rate(hid_t clip_group, const QuatDataset& rot, const Where& clip);
/// The same for a clip without rotations (a compressed clip): on the clip group only.
double read_frame_rate(hid_t clip_group, const Where& clip);
/// Opens the clip's wavelet group and checks its attributes and datasets against `rot`.
WaveletLayout open_wavelet(hid_t clip_group, const QuatDataset& rot, const Where& clip);

/// The value rule for every quaternion qlift reads, rotations and coefficients alike: finite,
/// and a norm within unit_tolerance of 1. Given `off_unit`, a quaternion off unit norm but not
/// below 1e-6 is counted into *off_unit instead of refused (the caller renormalizes it).
/// Checks rows [rows_first, rows_first + rows_count) of q; q's row 0 is named "<row_word>
/// <first_row>" in messages; `hint` comes before the option in the refusal's "<hint>renormalize
/// accepts it" (base/unit_norm.hpp).
template <class T>
void check_unit_quats(const QuatArray<T>& q, const Where& w, const char* row_word, std::size_t first_row,
                      std::size_t* off_unit, const char* hint, std::size_t rows_first = 0,
                      std::size_t rows_count = std::size_t(-1)) {
    const std::size_t rows_end = rows_first + std::min(rows_count, q.frames - std::min(rows_first, q.frames));
    for (std::size_t f = rows_first; f < rows_end; ++f) {
        const T* p = q.data.data() + f * q.joints * 4;
        for (std::size_t j = 0; j < q.joints; ++j, p += 4) {
            for (int c = 0; c < 4; ++c)
                if (!std::isfinite(p[c]))
                    fail(w, non_finite_refusal(std::string(row_word) + " " + num(first_row + f) + ", joint " + num(j), c, p[c]));
            const double n2 = double(p[0]) * double(p[0]) + double(p[1]) * double(p[1]) +
                              double(p[2]) * double(p[2]) + double(p[3]) * double(p[3]);
            const double norm = std::sqrt(n2);
            if (std::abs(norm - 1.0) <= unit_tolerance) continue;
            if (off_unit && norm >= renormalize_floor) {
                ++*off_unit;
                continue;
            }
            throw Hinted<ArchiveError>(
                Phrase(message(w, "") + " ").add(off_unit_refusal(std::string("quaternion at ") + row_word + " " +
                                                                num(first_row + f) + ", joint " + num(j),
                                                            norm, off_unit != nullptr, hint)));
        }
    }
}

/// What create_wavelet checks of its arguments before creating anything (`wg` names the group):
/// the rules open_wavelet applies to what it reads.
void check_wavelet_meta(const WaveletMeta& meta, std::size_t joints, const Where& wg);

}  // namespace qlift::io::detail
