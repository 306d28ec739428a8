#pragma once
// qlift's public C++ API, files: BVH captures read into the archive's layout, and qlift archives
// (HDF5; docs/archive-format.md) opened read-only or written atomically (a temporary that becomes
// the file on commit; nothing is left on failure).
//
// Errors (base/errors.hpp): FileError for a file that cannot be read or written or whose contents
// are malformed (OutputExists for an output that exists), InputError for bad arguments.

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "base/compression.hpp"
#include "engine/api/clip_codec.hpp"
#include "engine/api/transforms.hpp"

namespace qlift {

// ---- BVH -----------------------------------------------------------------------------------

/// A parsed BVH file in the archive's layout (what `qlift import` stores).
struct BvhClip {
    std::size_t frames = 0, joints = 0;
    double frame_rate = 0;                         ///< Hz, 1 / Frame Time
    std::vector<double> rotations;                 ///< [frames, joints, 4] local joint rotations, w x y z
    std::vector<double> translations;              ///< [frames, joints, 3] position channels (0 where none)
    std::vector<double> offsets;                   ///< [joints, 3]
    std::vector<int> parents;                      ///< [joints], -1 for a root
    std::vector<std::string> joint_names;          ///< [joints]
    std::vector<std::vector<std::string>> channels;  ///< per joint, in file order ("Zrotation", ...)
};
/// Reads a BVH file (FileError "<file>:<line>: ..." if it is malformed, not a regular file, or
/// larger than max_bytes).
BvhClip read_bvh(const std::filesystem::path& path, std::uint64_t max_bytes = std::uint64_t(1) << 30);

// ---- archives ------------------------------------------------------------------------------

enum class Precision { f32, f64 };

struct ClipInfo {
    std::string name;
    std::size_t frames = 0, joints = 0;
    Precision precision = Precision::f32;  ///< a compressed clip: what its rotations decode to
    double frame_rate = 0;
    bool has_decomposition = false;
    Scheme scheme = Scheme::linear;  ///< of the stored decomposition, if any
    int levels = 0;                  ///< of the stored decomposition, if any
    /// A compressed clip (its rotations and translations one codec stream; read transparently).
    bool compressed = false;
    std::size_t stored_bytes = 0;    ///< compressed: the stream's length
    ClipBound bound;                 ///< compressed: the bound the encoder kept (engine/api/clip_codec.hpp)
};

/// A qlift archive opened read-only (docs/archive-format.md).
class Archive {
public:
    /// FileError if missing, not HDF5 or not a qlift archive.
    explicit Archive(const std::filesystem::path& path);
    ~Archive();
    Archive(Archive&&) noexcept;
    Archive& operator=(Archive&&) noexcept;

    const std::filesystem::path& path() const noexcept;
    std::vector<std::string> clips() const;  ///< sorted
    ClipInfo info(const std::string& clip) const;
    /// Rotations converted to T, checked (finite, unit within tolerance: else FileError); a
    /// compressed clip's decoded (dataset() of "rotations" and "translations" too).
    template <class T>
    QuatArray<T> rotations(const std::string& clip) const;
    /// The stored decomposition (the clip's wavelet group) converted to T, checked.
    template <class T>
    Decomposition<T> decomposition(const std::string& clip) const;
    bool has_dataset(const std::string& clip, const std::string& name) const;
    /// A numeric dataset of the clip as doubles, row-major; `shape` receives its dimensions.
    std::vector<double> dataset(const std::string& clip, const std::string& name,
                                std::vector<std::size_t>* shape = nullptr) const;
    std::vector<std::string> strings(const std::string& clip, const std::string& name) const;

    /// What verify() found of a clip.
    struct Verified {
        std::size_t datasets = 0;                ///< datasets read whole
        std::vector<std::string> no_checksum;    ///< those stored without a checksum (paths inside the clip)
    };
    /// Checks the clip's schema (as info() does) and reads every dataset of it whole, so that the
    /// checksum of every stored chunk is checked (docs/archive-format.md#checksums), and decodes a
    /// compressed clip's stream. FileError naming the file, the clip and the dataset at the first
    /// failure (a damaged chunk: "checksum mismatch: ...").
    Verified verify(const std::string& clip) const;

    struct Impl;

private:
    friend class ArchiveOutput;
    friend std::vector<std::string> select_clips(const Archive&, const std::vector<std::string>&);
    std::unique_ptr<Impl> impl_;
};

/// A new archive, written to a temporary beside `path` that becomes `path` on commit()
/// (atomically; destroyed without commit, it leaves nothing). FileError if `path` exists and
/// !overwrite, or exists and is not a qlift archive.
class ArchiveOutput {
public:
    ArchiveOutput(const std::filesystem::path& path, bool overwrite = false);
    ~ArchiveOutput();
    ArchiveOutput(ArchiveOutput&&) noexcept;
    ArchiveOutput& operator=(ArchiveOutput&&) noexcept;

    /// A new clip with its rotations, stored in `precision`; joint_names and parents are
    /// optional (empty: not written), else one per joint: names as import takes them (not
    /// empty, no control character, UTF-8, each once), parents each -1 (a root) or an earlier
    /// joint's index (InputError naming the joint otherwise, nothing written).
    template <class T>
    void add_clip(const std::string& clip, QuatView<const T> rotations, double frame_rate, Precision precision,
                  const std::vector<std::string>& joint_names = {}, const std::vector<int>& parents = {});
    /// The clip's decomposition (its wavelet group), in the clip's precision.
    template <class T>
    void add_decomposition(const std::string& clip, const DecompositionView<T>& d, Precision precision);
    /// Copies a clip of another archive as is.
    void copy_clip(const Archive& from, const std::string& clip);
    void commit();

    struct Impl;

private:
    std::unique_ptr<Impl> impl_;
};


}  // namespace qlift
