#pragma once
// Private to qlift_io: HDF5 datasets — creation (chunked and compressed when large), the limits a
// hostile header meets before anything is allocated for it (declared size against the file's
// size, chunks never written, what fits in memory), and reading and writing rows of
// quaternion datasets [rows, joints, 4].

#include "io/chunks.hpp"
#include "io/hdf5_checked.hpp"

#include <cmath>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace qlift::io::detail {

/// Values per chunk of a chunked dataset (256 KiB of float32, 512 KiB of float64: both fit
/// the default 1 MiB chunk cache).
inline constexpr std::size_t kChunkTargetElements = std::size_t{1} << 16;
/// Datasets smaller than this are stored contiguous and uncompressed.
inline constexpr std::size_t kChunkMinElements = 4096;
inline constexpr unsigned kDeflateLevel = 1;

template <class T> hid_t native_type();
template <> inline hid_t native_type<float>() { return H5T_NATIVE_FLOAT; }
template <> inline hid_t native_type<double>() { return H5T_NATIVE_DOUBLE; }
template <> inline hid_t native_type<std::int32_t>() { return H5T_NATIVE_INT32; }
template <> inline hid_t native_type<std::int64_t>() { return H5T_NATIVE_INT64; }

template <class T> hid_t file_type();
template <> inline hid_t file_type<float>() { return H5T_IEEE_F32LE; }
template <> inline hid_t file_type<double>() { return H5T_IEEE_F64LE; }
template <> inline hid_t file_type<std::int32_t>() { return H5T_STD_I32LE; }
template <> inline hid_t file_type<std::int64_t>() { return H5T_STD_I64LE; }

inline hid_t file_type(Precision p) { return p == Precision::f64 ? H5T_IEEE_F64LE : H5T_IEEE_F32LE; }

/// True for the four IEEE 754 binary32/binary64 types (either byte order). A float type of the
/// same size with other fields (exponent position, normalization, padding) is not one of them.
bool is_ieee_float(hid_t type);

// ---- creation ----------------------------------------------------------------------------

/// Creates a dataset; `compress` allows chunked, shuffled, deflated storage for large ones.
Handle create_dataset(hid_t loc, const std::string& name, hid_t ftype, const std::vector<hsize_t>& dims,
                      bool compress, const Where& w);
/// Creates a dataset, chunked when `chunked` and large (chunk_rows rows per chunk, 0: about
/// kChunkTargetElements values), shuffled and deflated at deflate_level when that is >= 0.
/// With `checksum` (the default: docs/archive-format.md#checksums) the dataset carries HDF5's
/// Fletcher-32, last in its filters, and is chunked even when small (one chunk of its shape).
/// Without it, and with allocate_early, an unfiltered chunked dataset has all its chunks
/// allocated at creation and no fill value written (for its rows to be written raw:
/// io/raw_rows.hpp).
Handle create_dataset(hid_t loc, const std::string& name, hid_t ftype, const std::vector<hsize_t>& dims, bool chunked,
                      int deflate_level, std::size_t chunk_rows, const Where& w, bool allocate_early = false,
                      bool checksum = true);
/// Creates a 1-D dataset of `values` as fixed-length UTF-8 strings (NUL-padded, as long as the
/// longest, at least 1 byte) in one chunk with its checksum, and writes it; on failure the
/// half-made dataset is unlinked again. Fixed-length, not variable-length: a variable-length
/// string lives in HDF5's global heap, which no filter covers, so no checksum would see a
/// damaged name. Values must hold no NUL (check_string_value refuses one).
void create_strings(hid_t loc, const std::string& name, const std::vector<std::string>& values, const Where& w);
/// Creates a dataset and writes it; on failure the half-made dataset is unlinked again.
void create_and_write(hid_t loc, const std::string& name, hid_t ftype, hid_t mtype, const std::vector<hsize_t>& dims,
                      const void* data, bool compress, const Where& w);

/// Checks every dataset in group `g` and its groups (links followed; at depth 0 the names in
/// `skip` left out): the Fletcher-32 checksum of each stored chunk where it is the last filter
/// (chunks read as stored, not inflated), else the dataset read whole in slabs; appends the
/// paths (from the clip, `prefix` being g's) of those stored without one to *unchecked and counts
/// those read into *count, when given. ArchiveError naming the dataset at the first failure.
/// Defined in io/archive_verify.cpp.
void read_all_datasets(hid_t g, const std::string& prefix, const Where& clip_where, int depth,
                       const std::vector<std::string>& skip, std::vector<std::string>* unchecked = nullptr,
                       std::size_t* count = nullptr);

// ---- hostile-header limits ---------------------------------------------------------------

/// Refuses [rows, joints, 4] values of value_size bytes that this machine could never hold.
void check_fits_in_memory(std::size_t rows, std::size_t joints, std::size_t value_size, const Where& w);
/// Refuses a chunked dataset with chunks never written.
void check_chunks_written(hid_t ds, const Where& w);
/// Refuses a dataset whose header declares more data (`bytes`) than its file can hold.
void check_declared_size(hid_t ds, double bytes, const Where& w);

// ---- quaternion datasets [rows, joints, 4] ------------------------------------------------

/// Selects rows [first, first + count) (along the first dimension) of a dataset of shape `dims`
/// in its file space, and returns the matching memory space.
Handle select_rows(hid_t file_space, std::vector<hsize_t> dims, std::size_t first, std::size_t count, const Where& w);

/// An opened dataset of quaternions [n, joints, 4] in float32 or float64.
struct QuatDataset {
    Handle ds;
    std::size_t rows = 0;
    std::size_t joints = 0;
    Precision precision = Precision::f32;
};

/// Opens `name` as a quaternion dataset (shape, IEEE float type, declared size checked);
/// `rows_word` names the first dimension in messages.
QuatDataset open_quat_dataset(hid_t loc, const std::string& name, const Where& w, const char* rows_word);

template <class T>
QuatArray<T> read_quats(const QuatDataset& q, const Where& w) {
    QuatArray<T> out;
    out.frames = q.rows;
    out.joints = q.joints;
    const std::size_t count = checked_mul(checked_mul(q.rows, q.joints, w), 4, w);
    check_fits_in_memory(q.rows, q.joints, sizeof(T), w);
    check_chunks_written(q.ds.get(), w);
    out.data.resize(count);
    if (!out.data.empty())
        check(H5Dread(q.ds.get(), native_type<T>(), H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data.data()), w, "H5Dread");
    return out;
}

/// Rows [first, first + count) of a [rows, joints, 4] dataset, through a hyperslab.
template <class T>
QuatArray<T> read_quat_rows(const QuatDataset& q, std::size_t first, std::size_t count, const Where& w) {
    if (first > q.rows || count > q.rows - first)
        fail(w, "rows " + num(first) + " to " + num(first + count) + " asked for, but the dataset has " + num(q.rows));
    QuatArray<T> out;
    out.frames = count;
    out.joints = q.joints;
    check_fits_in_memory(count, q.joints, sizeof(T), w);
    check_chunks_written(q.ds.get(), w);
    out.data.resize(checked_mul(checked_mul(count, q.joints, w), 4, w));
    if (out.data.empty()) return out;
    Handle file_space = check_id(H5Dget_space(q.ds.get()), w, "H5Dget_space");
    Handle mem_space = select_rows(file_space.get(), {q.rows, q.joints, 4}, first, count, w);
    check(H5Dread(q.ds.get(), native_type<T>(), mem_space.get(), file_space.get(), H5P_DEFAULT, out.data.data()), w,
          "H5Dread");
    return out;
}

inline const char* const kComponent[4] = {"w", "x", "y", "z"};

/// Throws unless q.data holds frames * joints * 4 values.
template <class T>
void check_quats(const QuatArray<T>& q, const Where& w, const char* rows_word) {
    const std::size_t expected = checked_mul(checked_mul(q.frames, q.joints, w), 4, w);
    if (q.data.size() != expected)
        fail(w, std::string("expected ") + num(expected) + " values for [" + num(q.frames) + " " + rows_word + ", " +
                    num(q.joints) + " joints, 4], found " + num(q.data.size()));
}

/// Writes `rows` rows (of the dataset's row shape) from data into rows [first, first + rows) of
/// an opened dataset.
void write_rows_raw(hid_t ds, std::size_t first, std::size_t rows, hid_t mem_type, const void* data, const Where& w);

/// Writes q into rows [first, first + q.frames) of an opened [rows, joints, 4] dataset.
template <class T>
void write_quat_rows(hid_t ds, std::size_t first, const QuatArray<T>& q, const Where& w) {
    check_quats(q, w, "rows");
    Handle space = check_id(H5Dget_space(ds), w, "H5Dget_space");
    const auto dims = extent(space.get(), w);
    if (!dims || dims->size() != 3 || (*dims)[1] != q.joints || (*dims)[2] != 4)
        fail(w, "cannot hold rows of " + num(q.joints) + " joints: its shape is " + extent_str(dims));
    write_rows_raw(ds, first, q.frames, native_type<T>(), q.data.data(), w);
}

/// What direct chunk writing needs to know of a [rows, joints, components] dataset (io/chunks.hpp).
ChunkLayout layout_of(hid_t ds, std::size_t rows, std::size_t joints, const Where& w, std::size_t components = 4);
/// The layout create_dataset(..., chunked, deflate_level, chunk_rows, ...) gives a [rows, joints,
/// components] dataset of value_size-byte little-endian floats, known before it exists (for
/// chunks encoded on other threads meanwhile). No HDF5 call: `deflate_available` is what
/// H5Zfilter_avail(H5Z_FILTER_DEFLATE) said, asked beforehand on the HDF5 thread.
ChunkLayout planned_layout(std::size_t rows, std::size_t joints, std::size_t components, std::size_t value_size,
                           bool chunked, int deflate_level, std::size_t chunk_rows, bool deflate_available,
                           bool checksum = true);

/// The file offsets of the chunks of an unfiltered chunked dataset laid out as `l`, in row order
/// (chunk i holds rows [i * chunk_rows, (i + 1) * chunk_rows)), for raw reads and writes
/// (io/raw_rows.hpp); nullopt if a chunk is unallocated, filtered or not a whole chunk's bytes, or
/// ends beyond `file_size` when one is given.
std::optional<std::vector<std::uint64_t>> raw_chunk_offsets(hid_t ds, const ChunkLayout& l,
                                                            std::optional<std::uint64_t> file_size = std::nullopt);

}  // namespace qlift::io::detail
