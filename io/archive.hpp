#pragma once
// The qlift HDF5 archive (format_version 1, or 2 when a clip is compressed). Layout, readable by
// h5py as is:
//
//   /                      attributes format = "qlift", format_version = 1 | 2 (int32)
//   /clips/<name>          group; attribute frame_rate (float64, Hz)
//     rotations            [frames, joints, 4] float32 | float64, unit quaternions (w, x, y, z)
//     joint_names          [joints] variable-length UTF-8 strings        (optional)
//     parents              [joints] int32, -1 for a root                 (optional)
//     ...                  anything else is carried through unchanged
//     wavelet/             a decomposition (optional): attributes scheme ("haar" | "linear"),
//                          levels (int32), frames (int64, the original length);
//                          datasets coarse, detail_1 (finest) ... detail_<levels>,
//                          each [n, joints, 4] in the precision of rotations
//
// A compressed clip (qlift compress) holds instead of rotations, translations and wavelet:
//     compressed           [bytes] uint8, the codec's stream (io/codec/clip_codec.hpp), in even
//                          chunks of at most 1 MiB with no filter (the stream is entropy coded already), so a
//                          frame range reads only the chunks of the bytes StreamReader::bytes_for
//                          names; attributes codec = "qlift-lifting", codec_version (int32),
//                          bound ("shell" | "angle"), precision_cm, shell_cm, unit_cm,
//                          max_angle_deg (float64), frames (int64), joints (int32), dtype
//                          ("float32" | "float64": what rotations decode to), translations
//                          (int32 1: the stream's translations are the clip's translations
//                          dataset; 0: the clip had none [frames, joints, 3])
// The stream is the truth: the attributes are for h5py users, and the reader checks each against
// the stream's header (a mismatch is an ArchiveError naming the attribute). Every other dataset
// (joint_names, parents, offsets, channels, end_site_*, user data) stays. The reader serves a
// compressed clip's rotations and translations decoded, as if they were stored: info,
// rotations, rotation_frames, read_dataset / read_rows / has_dataset of "rotations" and
// "translations", and rotations_layout (ChunkLayout::codec, for io::RotationReader). The writer's
// copies of a compressed clip hold ordinary rotations and translations, never the stream.
// format_version: the writer stores 2 when it wrote a compressed clip, 1 otherwise (an archive
// without one is the same bytes as before compressed clips existed); a build that reads only 1
// then refuses a compressed archive by its version, naming it, instead of failing on a clip with
// no rotations. The reader accepts 1 and 2.
//
// Every HDF5 call is checked; failures throw ArchiveError naming the file, the clip and the
// dataset. The HDF5 library's own error printing is silenced.
//
// Threads: qlift requires an HDF5 built thread-safe (checked at configure time and by an
// #error in io/hdf5_checked.cpp), so HDF5 calls from several threads are serialized by HDF5's
// global lock: a reader and a writer may be used from different threads at the same time (the
// pipeline's read and write stages do). One ArchiveReader or ArchiveWriter object must still
// not be used from two threads at once (its members are not synchronized).

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "base/arrays.hpp"
#include "base/compression.hpp"
#include "base/scheme.hpp"
#include "base/errors.hpp"
#include "base/unit_norm.hpp"
#include "io/codec/clip_codec.hpp"

namespace qlift::io {

enum class Precision { f32, f64 };
struct ChunkLayout;   // io/chunks.hpp
struct EncodedChunk;  // io/chunks.hpp
struct RawRows;       // io/raw_rows.hpp
using qlift::Compression;  // base/compression.hpp
std::string_view precision_name(Precision p) noexcept;  // "float32" | "float64"

/// what() is one line: "<file>: clip '<clip>', dataset '<dataset>': <what was expected, found>"
/// (the clip and dataset parts are left out where they do not apply).
class ArchiveError : public FileError {
public:
    using FileError::FileError;
};

struct WaveletMeta {
    Scheme scheme = Scheme::linear;  ///< stored as its name, "haar" | "linear" (base/scheme.hpp)
    int levels = 0;
    std::size_t frames = 0;  ///< length of the original signal
};

/// A compressed clip's stream (/clips/<name>/compressed), as its header and attributes say.
struct CompressedInfo {
    std::size_t stored_bytes = 0;  ///< the stream's length
    codec::Bound bound;            ///< the error bound the encoder kept
    Precision precision = Precision::f32;  ///< what the rotations decode to (the dtype attribute)
    bool translations = false;     ///< the stream's translations are the clip's `translations`
};

struct ClipInfo {
    std::string name;
    std::size_t frames = 0;
    std::size_t joints = 0;
    Precision precision = Precision::f32;
    double frame_rate = 0;
    std::optional<WaveletMeta> wavelet;
    std::optional<CompressedInfo> compressed;  ///< a compressed clip (no rotations dataset)
};

/// Interleaved quaternions [frames, joints, 4], (w, x, y, z): the one array type of every layer.
using qlift::QuatArray;

template <class T>
struct WaveletArrays {
    WaveletMeta meta;
    QuatArray<T> coarse;
    std::vector<QuatArray<T>> details;  ///< details[0] is detail_1, the finest
};

/// Largest accepted | |q| - 1 | for a stored rotation (base/unit_norm.hpp: the one rule).
using qlift::unit_tolerance;

/// An archive opened read-only. The file is never modified.
class ArchiveReader {
public:
    /// Throws ArchiveError if the file is missing, not HDF5, or lacks format = "qlift".
    explicit ArchiveReader(const std::filesystem::path& path);
    /// Opens an archive held in memory — the bytes of a whole HDF5 file — read-only, through
    /// HDF5's core driver (H5Pset_fapl_core + H5Pset_file_image: the bytes are copied, no file
    /// is opened or written). `name` stands for the file in messages and is path(). Throws
    /// ArchiveError as the path constructor does (not HDF5, not a qlift archive, ...).
    static ArchiveReader from_image(const void* data, std::size_t size, const std::string& name = "(memory)");
    ~ArchiveReader();
    ArchiveReader(ArchiveReader&&) noexcept;
    ArchiveReader& operator=(ArchiveReader&&) noexcept;

    const std::filesystem::path& path() const noexcept;
    /// Clip names, sorted.
    std::vector<std::string> clips() const;
    /// Validates the clip's rotations (rank 3, last dimension 4, float32/float64, frames >= 1,
    /// joints >= 1), frame_rate (finite, > 0) and, if present, the wavelet group: every
    /// attribute before any arithmetic uses it — scheme "haar" | "linear"; frames an integer
    /// equal to the frames of rotations (every clip has rotations) and >= 2; levels an integer
    /// in 1 .. max_levels(frames) (base/levels.hpp) — then each dataset's shape (rows from
    /// base/levels.hpp, the joints and the precision of rotations). One line names file, clip,
    /// attribute or dataset, what was found and what was expected.
    ClipInfo info(const std::string& clip) const;
    /// Reads rotations converted to T; throws if any value is non-finite or any quaternion's
    /// norm is off 1 by more than unit_tolerance (naming frame and joint). Given `off_unit`,
    /// such quaternions are accepted instead (the caller renormalizes them) and counted into
    /// *off_unit; a quaternion of norm below 1e-6 is still refused (it has no direction).
    template <class T>
    QuatArray<T> rotations(const std::string& clip, std::size_t* off_unit = nullptr) const;
    /// Reads the wavelet group converted to T. Every coefficient must pass the rule rotations
    /// do: finite, norm within unit_tolerance of 1 (a decomposition's coefficients are unit
    /// quaternions up to rounding; an edited zero or off-unit one would reconstruct to NaN or
    /// garbage), else ArchiveError naming the dataset, row and joint. Given `off_unit`,
    /// off-unit coefficients (finite, norm >= 1e-6) are accepted and counted into *off_unit
    /// instead; the caller renormalizes them (a norm below 1e-6 is still refused).
    template <class T>
    WaveletArrays<T> wavelet(const std::string& clip, std::size_t* off_unit = nullptr) const;

    // The three ways to rotations' values below (rotation_frames through HDF5, read_rotation_chunks
    // + decode_chunks, raw_rotations + read_raw_rows) are what io::RotationReader
    // (io/rotation_io.hpp) chooses among from the layout; the jobs use that reader.

    /// How the clip's rotations are stored (chunking and filters), for ArchiveWriter::
    /// write_chunks after copy_clip (which keeps the layout). A compressed clip's: codec set,
    /// not direct, rows, joints and element_size of the decoded rotations.
    ChunkLayout rotations_layout(const std::string& clip) const;

    // ---- compressed clips (/clips/<clip>/compressed) ----
    /// The clip's stream header, parsed and checked against the dataset's attributes once and
    /// cached (the StreamReader is immutable: share it across threads); nullptr for a clip that
    /// is not compressed. Throws ArchiveError naming the file, the clip and the dataset (or the
    /// attribute that disagrees with the header).
    std::shared_ptr<const codec::StreamReader> stream(const std::string& clip) const;
    /// Bytes [begin, end) of a compressed clip's stream, one H5Dread of a uint8 hyperslab (on the
    /// reading thread); decode them with decode_stream(). Throws ArchiveError.
    std::vector<std::uint8_t> stream_bytes(const std::string& clip, std::size_t begin, std::size_t end) const;
    /// Frames [first, first + count) of a compressed clip decoded from its stream's bytes from
    /// offset `begin` (stream_bytes of stream(clip)->bytes_for(first, count)), converted to T from
    /// the stream's precision, not checked (check_rotations them); translations [count, joints, 3]
    /// into *translations when given. No HDF5 call: safe on any thread. A corrupt stream:
    /// ArchiveError "<file>: clip '<clip>', dataset 'compressed': <what>".
    template <class T>
    QuatArray<T> decode_stream(const std::string& clip, const codec::StreamReader& s, std::span<const std::uint8_t> bytes,
                               std::size_t begin, std::size_t first, std::size_t count,
                               std::vector<double>* translations = nullptr) const;
    /// The stored chunks of the clip's rotations, undecoded (decode_chunks decodes them on any
    /// thread). Contract: rotations_layout(clip).direct. Every chunk must be allocated.
    std::vector<EncodedChunk> read_rotation_chunks(const std::string& clip) const;
    /// The stored chunks that hold frames [first, first + count) (decode_chunks with that range).
    std::vector<EncodedChunk> read_rotation_chunks(const std::string& clip, std::size_t first, std::size_t count) const;
    /// Where the clip's rotations are in the file, for io::read_raw_rows on any thread
    /// (io/raw_rows.hpp), when they are stored unfiltered, little-endian, in chunks that are all
    /// written, full size and inside the file; not valid() otherwise (read them with
    /// read_rotation_chunks or rotation_frames then, which say what is wrong). Valid while the
    /// reader lives. The first call opens the file a second time, read-only.
    RawRows raw_rotations(const std::string& clip) const;
    /// The checks rotations<T>() makes (finite; unit within unit_tolerance, or counted into
    /// *off_unit when given), on values decoded elsewhere. No HDF5 call: safe on any thread.
    /// For part of a clip (rotation_frames): q's row 0 is frame `first_frame` of the clip
    /// (messages name clip frames), and only rows [rows_first, rows_first + rows_count) are
    /// checked and counted.
    template <class T>
    void check_rotations(const std::string& clip, const QuatArray<T>& q, std::size_t* off_unit = nullptr,
                         std::size_t first_frame = 0, std::size_t rows_first = 0,
                         std::size_t rows_count = std::size_t(-1)) const;

    // ---- parts of a clip, for clips processed in frame blocks (engine/transform/frame_blocks.hpp) ----
    /// Frames [first, first + count) of the clip's rotations, converted to T and not checked:
    /// check_rotations() them (with first_frame = first).
    template <class T>
    QuatArray<T> rotation_frames(const std::string& clip, std::size_t first, std::size_t count) const;
    /// Rows [first, first + count) of the wavelet group's coarse (part 0) or detail_<part>
    /// dataset, converted to T, checked as wavelet() checks them (rows named as in the
    /// dataset; off-unit ones counted into *off_unit when given).
    template <class T>
    QuatArray<T> wavelet_rows(const std::string& clip, int part, std::size_t first, std::size_t count,
                              std::size_t* off_unit = nullptr) const;

    // ---- generic access to the other datasets of a clip (used by BVH export) ----
    /// True if /clips/<clip>/<name> exists (a link of any kind). Throws if the clip does not.
    /// A compressed clip has "rotations", and "translations" when its stream stands for them
    /// (CompressedInfo::translations); read_dataset and read_rows of those two decode them.
    bool has_dataset(const std::string& clip, const std::string& name) const;
    /// Reads the numeric dataset /clips/<clip>/<name>, converted to T (float, double,
    /// std::int32_t, std::int64_t), in row-major order; `shape`, if given, receives its
    /// dimensions ({} for a scalar). Floating T accepts integer or float data; integer T
    /// accepts integer data only and throws if a value is out of T's range. No finiteness
    /// check: the caller knows what the values mean.
    template <class T>
    std::vector<T> read_dataset(const std::string& clip, const std::string& name,
                                std::vector<std::size_t>* shape = nullptr) const;
    /// Rows [first, first + count) (along the first dimension) of the numeric dataset
    /// /clips/<clip>/<name>, converted to T (float or double), in row-major order; `shape`, if
    /// given, receives the whole dataset's dimensions. Throws if the rows are not there.
    template <class T>
    std::vector<T> read_rows(const std::string& clip, const std::string& name, std::size_t first, std::size_t count,
                             std::vector<std::size_t>* shape = nullptr) const;
    /// The bytes /clips/<clip>/<name> takes in the file (H5Dget_storage_size: after its filters);
    /// 0 if there is no such dataset.
    std::size_t storage_bytes(const std::string& clip, const std::string& name) const;
    /// Reads a 1-D dataset of strings (variable- or fixed-length) from /clips/<clip>/<name>.
    std::vector<std::string> read_strings(const std::string& clip, const std::string& name) const;

    /// What verify() found of a clip.
    struct ClipChecksums {
        std::size_t datasets = 0;            ///< datasets read whole (the clip's, its groups', links followed)
        std::vector<std::string> unchecked;  ///< those stored without a checksum (paths inside the clip)
    };
    /// Checks the clip as info() does (the schema), then the Fletcher-32 checksum of every stored
    /// chunk of every dataset of the clip and of its groups (docs/archive-format.md#checksums;
    /// a dataset without one, or with it not last, is read whole through HDF5 in slabs of at most
    /// about 16 MiB); a compressed clip's stream is
    /// decoded too, in frame blocks (the codec checks its own checksums and bounds). Throws
    /// ArchiveError naming the file, the clip and the dataset at the first failure ("checksum
    /// mismatch: ..." for a damaged chunk).
    ClipChecksums verify(const std::string& clip) const;

    struct Impl;
    const Impl& impl() const noexcept { return *impl_; }
private:
    explicit ArchiveReader(std::unique_ptr<Impl> impl) noexcept;
    void open_checked();
    void check_format() const;
    std::unique_ptr<Impl> impl_;
};

/// Writes a new archive to a temporary file beside `dest` and makes it `dest` on commit()
/// (io/atomic_file.hpp: without overwrite, a file that appeared at `dest` meanwhile is never
/// replaced). An existing `dest` that is not a qlift archive (not HDF5, or no root attribute
/// format = "qlift") is never replaced, even with overwrite.
/// Destroyed without commit() (an exception, an early return), it removes the temporary and
/// leaves `dest` as it was.
class ArchiveWriter {
public:
    /// Throws OutputExists if `dest` exists and !overwrite (replaceable), or if it exists and is
    /// not a qlift archive (never replaced); ArchiveError if its folder is not writable.
    ArchiveWriter(const std::filesystem::path& dest, bool overwrite);
    ~ArchiveWriter();
    ArchiveWriter(const ArchiveWriter&) = delete;
    ArchiveWriter& operator=(const ArchiveWriter&) = delete;

    const std::filesystem::path& dest() const noexcept;

    /// Copies /clips/<clip> of `from` (all datasets, groups and attributes) into this archive.
    /// With drop_wavelet, the copy has no wavelet group.
    void copy_clip(const ArchiveReader& from, const std::string& clip, bool drop_wavelet);
    /// Copies /clips/<clip> of `from` as copy_clip does, without the members named in `skip`
    /// (datasets or groups; names that are not there are ignored).
    void copy_clip_without(const ArchiveReader& from, const std::string& clip, const std::vector<std::string>& skip);
    /// Sets (replaces) the frame_rate attribute of /clips/<clip>. Throws unless finite and > 0.
    void set_frame_rate(const std::string& clip, double frame_rate);
    /// copy_clip without the rotations either (with drop_rotations), for
    /// create_rotations_like to make them anew.
    /// Copies of a compressed clip (every copy_clip*) never hold its stream: the rotations (unless
    /// dropped or skipped) are written decoded, in the stream's precision, stored as
    /// set_quaternion_compression says, and the translations (unless skipped) decoded as float64,
    /// as import stores them; both decoded in frame blocks (set_decode_block_frames).
    void copy_clip(const ArchiveReader& from, const std::string& clip, bool drop_wavelet, bool drop_rotations);
    /// How the rotations and wavelet datasets created from now on are stored (io/compression.hpp;
    /// default kDefaultQuatCompression). Other datasets keep shuffle + deflate level 1.
    void set_quaternion_compression(Compression c) noexcept;
    /// Frames per block in which copies of a compressed clip are decoded and written (0, the
    /// default: about 64 MiB of rotations and translations as float64 per block).
    void set_decode_block_frames(std::size_t frames) noexcept;
    /// Creates /clips/<clip>/rotations (copied without them) with the shape, precision and
    /// attributes of `from`'s (a compressed clip's: its decoded shape and precision, no attributes), stored with `c` in chunks of chunk_rows rows (0: the default),
    /// and returns its layout (for encode_chunks / write_chunks).
    ChunkLayout create_rotations_like(const ArchiveReader& from, const std::string& clip, Compression c,
                                      std::size_t chunk_rows);
    // The ways to new rotations and wavelet bands below (HDF5 writes, write_chunks of encoded
    // chunks, raw_rows + write_raw_rows) are what io::RowsWriter (io/rotation_io.hpp) chooses
    // among from the layout it creates; the jobs use those writers.

    /// Checksums off: the rotations, wavelet and rows datasets created from now on are stored
    /// without their Fletcher-32 checksum (unfiltered ones then take the raw path), as archives
    /// were before checksums. For tests and benchmarks of that path only: qlift itself always
    /// writes checksums (docs/archive-format.md#checksums).
    void set_checksums(bool on) noexcept;
    /// With raw allocation on, the unfiltered rotations and wavelet datasets created from now on
    /// (create_rotations_like, create_wavelet) have all their chunks allocated at creation, so
    /// that raw_rows() can say where their rows go.
    void set_raw_allocation(bool on) noexcept;
    /// Where the rows of /clips/<clip>/<name> ("rotations", "wavelet/coarse", "wavelet/detail_J")
    /// are in the temporary file, for io::write_raw_rows from any thread (io/raw_rows.hpp); the
    /// RawRows stays valid until commit(). Not valid (valid() false) for a dataset whose chunks
    /// are filtered or not all allocated: write it through HDF5 then.
    RawRows raw_rows(const std::string& clip, const std::string& name);
    /// Creates an empty /clips/<clip> group with attribute frame_rate.
    void create_clip(const std::string& clip, double frame_rate);
    /// Creates /clips/<clip>/compressed from a codec stream (io/codec/clip_codec.hpp) with the
    /// attributes its header states (layout above); `translations`: the stream's translations
    /// stand for the clip's translations dataset. The archive is then format_version 2.
    /// The clip must not hold rotations, translations (when `translations`) or a wavelet group.
    void write_compressed(const std::string& clip, std::span<const std::uint8_t> stream, bool translations);

    /// Copies /clips/<clip> of `from` as it is stored, a compressed clip's stream too (the
    /// archive is then format_version 2), following soft and external links (a sharded archive's
    /// clip, docs/archive-format.md): the copy is self-contained.
    void copy_clip_as_stored(const ArchiveReader& from, const std::string& clip);
    /// Makes /clips/<clip> an external link to /clips/<clip> of `file`, as the link stores it (a
    /// relative name is resolved by HDF5 from this archive's folder): a sharded archive's clip.
    /// Nothing is checked of `file` here (link_shard in io/sharded_archive.hpp reads it).
    void link_clip(const std::string& clip, const std::string& file);
    /// Sets format_version 2 (as write_compressed does): a linking archive whose shards hold
    /// compressed clips.
    void mark_version_2();

    /// Creates a dataset in /clips/<clip> (throws if it exists). shape's product must equal
    /// the element count. T: float, double, std::int32_t, std::int64_t.
    template <class T>
    void write_dataset(const std::string& clip, const std::string& name, const T* data,
                       const std::vector<std::size_t>& shape);
    /// Creates /clips/<clip>/<name> of `shape` (rows first) in float32 or float64, stored as
    /// write_dataset stores it (chunked and compressed when large), for write_rows to fill in
    /// pieces; every row must be written before commit().
    void create_rows_dataset(const std::string& clip, const std::string& name, const std::vector<std::size_t>& shape,
                             Precision p);
    /// The layout create_rows_dataset will give /clips/<c>/<name> of shape [rows, joints,
    /// components] in precision p, for encode_chunks and write_chunks. No HDF5 call: safe on any
    /// thread while this writer works on another (set_quaternion_compression must not run meanwhile).
    ChunkLayout planned_rows_layout(const std::string& name, std::size_t rows, std::size_t joints,
                                    std::size_t components, Precision p) const noexcept;
    /// Writes rows [first, first + rows) of a float dataset of /clips/<clip> (data holds `rows`
    /// rows of the dataset's row shape), converting from T (float or double).
    template <class T>
    void write_rows(const std::string& clip, const std::string& name, std::size_t first, const T* data, std::size_t rows);
    /// A 1-D dataset of variable-length UTF-8 strings.
    void write_strings(const std::string& clip, const std::string& name,
                       const std::vector<std::string>& values);

    /// Creates /clips/<clip>/rotations in precision P from `q`.
    template <class T>
    void write_rotations(const std::string& clip, const QuatArray<T>& q, Precision p);
    /// Overwrites the values of an existing /clips/<clip>/rotations (same shape; its dtype,
    /// attributes and storage layout are kept), converting from T.
    template <class T>
    void overwrite_rotations(const std::string& clip, const QuatArray<T>& q);
    /// Overwrites an existing [rows, joints, components] dataset /clips/<clip>/<name> (the
    /// rotations, or one made by create_rows_dataset as planned_rows_layout said) chunk by chunk
    /// with chunks encoded by encode_chunks for `layout`; throws unless the dataset is stored
    /// exactly as `layout` says.
    void write_chunks(const std::string& clip, const std::string& name, const ChunkLayout& layout,
                      const std::vector<EncodedChunk>& chunks);
    /// Writes /clips/<clip>/wavelet in precision P, replacing any existing one.
    template <class T>
    void write_wavelet(const std::string& clip, const WaveletArrays<T>& w, Precision p);

    // ---- parts of a clip, for clips processed in frame blocks (engine/transform/frame_blocks.hpp) ----
    /// Overwrites frames [first, first + q.frames) of an existing /clips/<clip>/rotations
    /// (q.joints must match), converting from T.
    template <class T>
    void overwrite_rotation_frames(const std::string& clip, std::size_t first, const QuatArray<T>& q);
    /// Creates /clips/<clip>/wavelet for `meta` and `joints` in precision P, replacing any
    /// existing one, with datasets of the full shapes for write_wavelet_rows to fill; every row
    /// must be written before commit().
    void create_wavelet(const std::string& clip, const WaveletMeta& meta, std::size_t joints, Precision p);
    /// Writes rows [first, first + q.frames) of the coarse (part 0) or detail_<part> dataset of
    /// a wavelet group made by create_wavelet, converting from T.
    template <class T>
    void write_wavelet_rows(const std::string& clip, int part, std::size_t first, const QuatArray<T>& q);

    /// Flushes and closes the temporary and makes it dest (without overwrite: refused if dest
    /// exists by now; with overwrite: refused if dest is by now a file that is not a qlift archive).
    void commit();

    struct Impl;
private:
    std::unique_ptr<Impl> impl_;
};

}  // namespace qlift::io
