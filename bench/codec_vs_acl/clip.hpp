#pragma once
// One BVH file as both codecs receive it (qlift_compression, main.cpp): float32 local transforms
// and the hierarchy, in the file's own length unit.

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace qlift::bench::codec {

struct Clip {
    std::string path;
    std::size_t frames = 0, joints = 0;
    double rate = 0;                          ///< samples per second (1 / Frame Time)
    double unit_cm = 1;                       ///< centimetres per offset unit
    std::vector<int> parents;                 ///< per joint, -1 for a root; parents[j] < j
    std::vector<std::array<double, 3>> offsets;  ///< per joint, float32 values
    std::vector<std::uint8_t> position_axes;  ///< per joint: bit 0 x, bit 1 y, bit 2 z
    /// [frames, joints, 4] (w, x, y, z): the BVH rotation rounded to float32 (as double).
    std::vector<double> rotations;
    /// [frames, joints, 3]: the joint's local translation, its offset with the components it has
    /// position channels for replaced by those channels, rounded to float32 (as double).
    std::vector<double> translations;
};

/// What a codec's decoder gave back, for the one metric: full local transforms like Clip's.
struct Decoded {
    std::vector<double> rotations;     ///< [frames, joints, 4] (w, x, y, z)
    std::vector<double> translations;  ///< [frames, joints, 3], full local translations
};

}  // namespace qlift::bench::codec
