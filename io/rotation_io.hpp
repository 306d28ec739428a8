#pragma once
// How the jobs read a clip's rotations and write rotations and wavelet bands, whatever their
// storage: the reader and the writers below choose the path from the stored (or created) layout,
// and their callers see one type each.
//
//   reading   RotationReader::fetch (on the reading thread: every HDF5 call) ->
//             FetchedRotations::decode (on any thread: no HDF5 call) -> the frames as T, checked
//             as ArchiveReader::check_rotations checks them
//   writing   RowsWriter::prepare (on any thread: encoding, no HDF5 call) ->
//             RowsWriter::write (on the writing thread)
//
// The storage kinds, chosen per dataset:
//   raw     unfiltered chunks, every one allocated and inside the file, of the precision asked:
//           their bytes moved by pread / pwrite at the chunks' offsets (io/raw_rows.hpp), without
//           HDF5's global lock; reads on the decoding thread, writes on the writing thread (one
//           writer per file: concurrent pwrites into one file contend on its lock in the kernel)
//   chunks  chunked with filters qlift encodes itself (none, shuffle, deflate, both; io/chunks.hpp)
//           and not raw: stored chunks fetched undecoded (H5Dread_chunk) and decoded on a compute
//           thread; new rows that fill whole chunks encoded on a compute thread and stored by
//           H5Dwrite_chunk on the writing thread
//   hdf5    anything else (contiguous, other filters, another precision, rows that share a chunk
//           with another block): H5Dread / H5Dwrite, converting, on the reading / writing thread
//   codec   (reading only) a compressed clip (io/archive.hpp, ChunkLayout::codec): the bytes of
//           the stream that the frames need (StreamReader::bytes_for) read by one H5Dread on the
//           reading thread, decoded on the compute thread; one StreamReader per clip, shared.
//           New rotations of such a clip are written as ordinary ones (default storage).
//
// Every choice is made from the layout and from StorageOptions, which the caller sets; nothing is
// read from the environment.

#include <cstddef>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "io/archive.hpp"
#include "io/chunks.hpp"
#include "io/compression.hpp"
#include "io/raw_rows.hpp"

namespace qlift::io {

/// Switches for comparing the storage paths (benchmarks); the defaults are the fast paths.
struct StorageOptions {
    /// Unfiltered rotations read by pread at their chunks' offsets; false: fetched through
    /// H5Dread_chunk as the other chunks are. The values are the same.
    bool raw_reads = true;
    /// Unfiltered datasets made by create_rotations, copy_clip_for_rows and create_wavelet_bands
    /// allocated at creation and written by pwrite; false: written through HDF5. The values are
    /// the same.
    bool raw_writes = true;
};

// ---- how a clip's rotations are stored again (reconstruct, denoise) ---------------------------

/// The compression new rotations of a clip stored as `stored` keep unless asked otherwise: its
/// own where qlift encodes those chunks itself (shuffle + deflate at its level, or none), else
/// kDefaultQuatCompression.
inline Compression kept_compression(const ChunkLayout& stored) noexcept {
    return stored.direct && (stored.shuffle || stored.deflate_level < 0) ? Compression{stored.deflate_level}
                                                                         : kDefaultQuatCompression;
}
/// The chunk_rows for create_rotations of new rotations of a clip stored as `stored`: its chunks'
/// where qlift writes chunks of that layout itself, else 0 (HDF5 chunks them).
inline std::size_t kept_chunk_rows(const ChunkLayout& stored) noexcept {
    return stored.direct ? stored.chunk_rows : 0;
}
/// The rows frame blocks of the clip (in precision T) start on so that each block's new rows fill
/// whole chunks of kept_chunk_rows, encoded on its compute thread: the chunks' length where qlift
/// writes them, else 1 (any row).
template <class T>
std::size_t whole_chunk_rows(const ChunkLayout& stored) noexcept {
    return stored.direct && stored.element_size == sizeof(T) && stored.chunk_rows > 0 ? stored.chunk_rows : 1;
}

template <class T>
class RotationReader;

/// Frames of a clip's rotations as RotationReader::fetch got them: chunk offsets (raw), stored
/// chunks (chunks) or values (hdf5). Holds a pointer to its reader, which must outlive it.
template <class T>
class FetchedRotations {
public:
    FetchedRotations() = default;
    /// The fetched frames as T, once (what was fetched is released). No HDF5 call: safe on any
    /// thread. Clip frames [from, from + n) (inside the fetched ones: a block's own frames, not
    /// the context it shares with its neighbours) are checked as ArchiveReader::check_rotations
    /// checks them, off-unit ones counted into *off_unit when given. Throws ArchiveError naming
    /// the file, the clip and dataset 'rotations' (a chunk that does not decode, a read that comes
    /// short, a value refused).
    QuatArray<T> decode(std::size_t from, std::size_t n, std::size_t* off_unit = nullptr);
    std::size_t first() const noexcept { return first_; }
    std::size_t count() const noexcept { return count_; }

private:
    friend class RotationReader<T>;
    const RotationReader<T>* reader_ = nullptr;
    std::size_t first_ = 0, count_ = 0;
    std::vector<EncodedChunk> chunks_;  // chunks
    QuatArray<T> values_;               // hdf5
    std::vector<std::uint8_t> bytes_;   // codec: the stream's bytes from offset bytes_begin_
    std::size_t bytes_begin_ = 0;
};

/// A clip's rotations, read in frame ranges as T through the cheapest path their storage allows.
/// The object must stay in place while FetchedRotations of it live (they point to it).
template <class T>
class RotationReader {
public:
    enum class Kind { raw, chunks, hdf5, codec };

    /// On the reading thread (HDF5 calls): the stored layout, and for raw reads where the chunks
    /// are (ArchiveReader::raw_rotations, asked once). `in` must outlive the reader.
    RotationReader(const ArchiveReader& in, const std::string& clip, StorageOptions options = {});
    RotationReader(const RotationReader&) = delete;
    RotationReader& operator=(const RotationReader&) = delete;

    /// How the rotations are stored (ArchiveReader::rotations_layout).
    const ChunkLayout& layout() const noexcept { return layout_; }
    Kind kind() const noexcept { return kind_; }
    const std::string& clip() const noexcept { return clip_; }
    /// On the reading thread: frames [first, first + count), as cheaply as the storage allows
    /// (raw: nothing but the range; chunks: the stored chunks holding them; hdf5: the values
    /// read and converted, not checked; codec: the stream's bytes for them). Throws ArchiveError.
    FetchedRotations<T> fetch(std::size_t first, std::size_t count) const;

private:
    friend class FetchedRotations<T>;
    const ArchiveReader* in_;
    std::string clip_;
    ChunkLayout layout_;
    RawRows raw_;
    std::shared_ptr<const codec::StreamReader> stream_;  // codec
    Kind kind_ = Kind::hdf5;
};

template <class T>
class RowsWriter;

// The writers, made on the writing thread (HDF5 calls; the caller holds its lock around them if it
// has one). `hdf5_lock`, if given, is held by RowsWriter::write around every HDF5 call on `w`
// (a caller that uses `w` from more than one thread serializes its calls with it).

/// Creates /clips/<clip>/rotations (in a clip copied without them) with the shape, precision and
/// attributes of `from`'s, stored with `c`. With chunk_rows > 0 they are stored in chunks of that
/// many rows, which qlift writes itself (the caller's row ranges are aligned to them): raw when
/// unfiltered (and options.raw_writes), else encoded by prepare(); throws ArchiveError (internal
/// error) if the dataset is not stored so. With chunk_rows = 0 HDF5 chunks and writes them.
template <class T>
RowsWriter<T> create_rotations(ArchiveWriter& w, const ArchiveReader& from, const std::string& clip, Compression c,
                               std::size_t chunk_rows, StorageOptions options, std::mutex* hdf5_lock = nullptr);

/// Copies /clips/<clip> of `from` without its wavelet group. Its rotations, stored as `stored`
/// says (from.rotations_layout), are copied by HDF5 (the writer returned wants no rows), unless
/// they are uncompressed chunks of T (unfiltered, or with only a checksum) and options.raw_writes:
/// then they are made anew, uncompressed (with their checksum) in the same chunks, for the caller
/// to write from the values it read (cheaper than HDF5's copy of every chunk through its cache,
/// and than reading them once more to check them before that copy).
template <class T>
RowsWriter<T> copy_clip_for_rows(ArchiveWriter& w, const ArchiveReader& from, const std::string& clip,
                                 const ChunkLayout& stored, StorageOptions options, std::mutex* hdf5_lock = nullptr);

/// Creates /clips/<clip>/wavelet (ArchiveWriter::create_wavelet) with its bands stored with `c`
/// (set as the writer's quaternion compression); returns the writers of coarse, detail_1 ..
/// detail_<levels>, in that order: raw when every band is unfiltered and allocated (and
/// options.raw_writes), else through HDF5.
template <class T>
std::vector<RowsWriter<T>> create_wavelet_bands(ArchiveWriter& w, const std::string& clip, const WaveletMeta& meta,
                                                std::size_t joints, Precision p, Compression c,
                                                StorageOptions options, std::mutex* hdf5_lock = nullptr);

/// Rows on their way to a RowsWriter: encoded chunks, or the values themselves.
template <class T>
class PendingRows {
public:
    PendingRows() = default;
    std::size_t first() const noexcept { return first_; }
    /// Nothing left to write (default-made, or written).
    bool empty() const noexcept { return values_.data.empty() && chunks_.empty(); }

private:
    friend class RowsWriter<T>;
    std::size_t first_ = 0;
    QuatArray<T> values_;
    std::vector<EncodedChunk> chunks_;
};

/// One [rows, joints, 4] dataset of an archive being written (rotations or a wavelet band),
/// filled in row ranges by the path its storage allows. Made on the writing thread by
/// create_rotations, copy_clip_for_rows or create_wavelet_bands; holds pointers to the
/// ArchiveWriter and the lock, which must outlive it.
template <class T>
class RowsWriter {
public:
    /// none: the archive holds the rows already (copied by HDF5); write() stores nothing.
    enum class Kind { none, raw, chunks, hdf5 };

    RowsWriter() = default;
    Kind kind() const noexcept { return kind_; }
    /// Whether the rows are to be written (false for kind none).
    bool wants_rows() const noexcept { return kind_ != Kind::none; }
    /// The dataset's layout as created.
    const ChunkLayout& layout() const noexcept { return layout_; }

    /// On any thread (no HDF5 call): rows [first, first + values.frames) made ready for write():
    /// encoded into chunks when the dataset's chunks are qlift's to encode and the rows fill whole
    /// chunks (the last may end with the dataset), else kept as they are.
    PendingRows<T> prepare(std::size_t first, QuatArray<T>&& values) const;
    /// On the writing thread: stores prepared rows (pwrite without the lock; H5Dwrite_chunk or
    /// H5Dwrite holding it). Throws ArchiveError naming the output file and the clip.
    void write(PendingRows<T>&& rows) const;
    /// On the writing thread: rows [first, first + q.frames) as they are (pwrite, or H5Dwrite).
    void write(std::size_t first, const QuatArray<T>& q) const;
    /// As above for `count` rows of `data` (count * joints * 4 values).
    void write(std::size_t first, const T* data, std::size_t count) const;

private:
    template <class U>
    friend RowsWriter<U> create_rotations(ArchiveWriter&, const ArchiveReader&, const std::string&, Compression,
                                          std::size_t, StorageOptions, std::mutex*);
    template <class U>
    friend RowsWriter<U> copy_clip_for_rows(ArchiveWriter&, const ArchiveReader&, const std::string&,
                                            const ChunkLayout&, StorageOptions, std::mutex*);
    template <class U>
    friend std::vector<RowsWriter<U>> create_wavelet_bands(ArchiveWriter&, const std::string&, const WaveletMeta&,
                                                           std::size_t, Precision, Compression, StorageOptions,
                                                           std::mutex*);
    void write_raw(std::size_t first, const T* data, std::size_t count) const;

    Kind kind_ = Kind::none;
    ArchiveWriter* w_ = nullptr;
    std::mutex* lock_ = nullptr;
    std::string clip_;
    int part_ = -1;  ///< -1: the rotations; 0: wavelet/coarse; j: wavelet/detail_j
    ChunkLayout layout_;
    RawRows raw_;
};

}  // namespace qlift::io
