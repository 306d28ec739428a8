#pragma once
// Private to qlift_io: the archive schema — what a clip and its wavelet group must hold (the
// rotations dataset, frame_rate, the wavelet group's attributes and the coarse / detail_<j>
// datasets with the band lengths of base/levels.hpp), checked on opening for the reader and
// before creating for the writer, so the writer never produces what the reader refuses.

#include "io/hdf5_dataset.hpp"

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
/// Opens the clip's wavelet group and checks its attributes and datasets against `rot`.
WaveletLayout open_wavelet(hid_t clip_group, const QuatDataset& rot, const Where& clip);

/// "haar" | "linear".
bool known_scheme(const std::string& scheme);
/// What create_wavelet checks of its arguments before creating anything (`wg` names the group):
/// the rules open_wavelet applies to what it reads.
void check_wavelet_meta(const WaveletMeta& meta, std::size_t joints, const Where& wg);

}  // namespace qlift::io::detail
