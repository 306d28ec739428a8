// The reader and the writers of rotations and wavelet bands (io/rotation_io.hpp): the storage
// kind chosen from the layout, the paths of io/raw_rows.hpp, io/chunks.hpp and ArchiveReader /
// ArchiveWriter behind one type each.

#include "io/rotation_io.hpp"

#include <algorithm>
#include <stdexcept>
#include <utility>

namespace qlift::io {
namespace {

// "<file>: clip '<clip>'" as every message of the reader and the writer begins.
std::string clip_where(const std::filesystem::path& file, const std::string& clip) {
    return file.string() + ": clip '" + clip + "'";
}

std::string band_name(int part) {
    return part == 0 ? std::string("wavelet/coarse") : "wavelet/detail_" + std::to_string(part);
}

}  // namespace

// ---- reading ----------------------------------------------------------------------------------

template <class T>
RotationReader<T>::RotationReader(const ArchiveReader& in, const std::string& clip, StorageOptions options)
    : in_(&in), clip_(clip), layout_(in.rotations_layout(clip)) {
    if (layout_.codec) {
        stream_ = in.stream(clip);
        kind_ = Kind::codec;
        return;
    }
    const bool own_precision = layout_.element_size == sizeof(T);
    if (layout_.unfiltered() && own_precision && options.raw_reads) raw_ = in.raw_rotations(clip);
    if (raw_.valid()) kind_ = Kind::raw;
    else if (layout_.direct && own_precision) kind_ = Kind::chunks;
    else kind_ = Kind::hdf5;
}

template <class T>
FetchedRotations<T> RotationReader<T>::fetch(std::size_t first, std::size_t count) const {
    FetchedRotations<T> f;
    f.reader_ = this;
    f.first_ = first, f.count_ = count;
    switch (kind_) {
    case Kind::raw: break;  // read by decode(), on its thread
    case Kind::chunks: f.chunks_ = in_->read_rotation_chunks(clip_, first, count); break;
    case Kind::hdf5: f.values_ = in_->rotation_frames<T>(clip_, first, count); break;
    case Kind::codec: {
        std::pair<std::size_t, std::size_t> range;
        try {
            range = stream_->bytes_for(first, count);
        } catch (const codec::CodecError& e) {
            throw ArchiveError(clip_where(in_->path(), clip_) + ", dataset 'compressed': " + e.what());
        }
        f.bytes_ = in_->stream_bytes(clip_, range.first, range.second);
        f.bytes_begin_ = range.first;
        break;
    }
    }
    return f;
}

template <class T>
QuatArray<T> FetchedRotations<T>::decode(std::size_t from, std::size_t n, std::size_t* off_unit) {
    if (reader_ == nullptr) throw std::logic_error("FetchedRotations::decode: nothing fetched");
    const RotationReader<T>& r = *reader_;
    QuatArray<T> values;
    try {
        switch (r.kind_) {
        case RotationReader<T>::Kind::raw: values = read_raw_rows<T>(r.raw_, first_, count_); break;
        case RotationReader<T>::Kind::chunks:
            values = decode_chunks<T>(r.layout_, chunks_, first_, count_);
            chunks_ = {};
            break;
        case RotationReader<T>::Kind::hdf5: values = std::move(values_); break;
        case RotationReader<T>::Kind::codec:  // ArchiveError naming dataset 'compressed'
            values = r.in_->template decode_stream<T>(r.clip_, *r.stream_, bytes_, bytes_begin_, first_, count_);
            bytes_ = {};
            break;
        }
    } catch (const ArchiveError&) {
        throw;
    } catch (const std::runtime_error& e) {
        throw ArchiveError(clip_where(r.in_->path(), r.clip_) + ", dataset 'rotations': " + e.what());
    }
    r.in_->check_rotations(r.clip_, values, off_unit, first_, from - first_, n);
    return values;
}

// ---- writing ----------------------------------------------------------------------------------

template <class T>
PendingRows<T> RowsWriter<T>::prepare(std::size_t first, QuatArray<T>&& values) const {
    PendingRows<T> p;
    p.first_ = first;
    const std::size_t chunk = layout_.chunk_rows;
    const bool whole_chunks = kind_ == Kind::chunks && chunk > 0 && first % chunk == 0 &&
                              (values.frames % chunk == 0 || first + values.frames == layout_.rows);
    if (whole_chunks) p.chunks_ = encode_chunks(layout_, values, first);
    else p.values_ = std::move(values);
    return p;
}

template <class T>
void RowsWriter<T>::write_raw(std::size_t first, const T* data, std::size_t count) const {
    try {
        write_raw_rows(raw_, first, data, count);
    } catch (const std::runtime_error& e) {
        throw ArchiveError(clip_where(w_->dest(), clip_) + ": " + e.what());
    }
}

template <class T>
void RowsWriter<T>::write(PendingRows<T>&& rows) const {
    if (kind_ == Kind::none || rows.empty()) return;
    if (!rows.chunks_.empty()) {
        std::unique_lock<std::mutex> lock;
        if (lock_) lock = std::unique_lock(*lock_);
        w_->write_chunks(clip_, part_ < 0 ? std::string("rotations") : band_name(part_), layout_, rows.chunks_);
    } else {
        write(rows.first_, rows.values_);
    }
    rows = {};
}

template <class T>
void RowsWriter<T>::write(std::size_t first, const QuatArray<T>& q) const {
    if (kind_ == Kind::none) return;
    if (kind_ == Kind::raw) return write_raw(first, q.data.data(), q.frames);
    std::unique_lock<std::mutex> lock;
    if (lock_) lock = std::unique_lock(*lock_);
    if (part_ < 0) w_->overwrite_rotation_frames(clip_, first, q);
    else w_->write_wavelet_rows(clip_, part_, first, q);
}

template <class T>
void RowsWriter<T>::write(std::size_t first, const T* data, std::size_t count) const {
    if (kind_ == Kind::none) return;
    if (kind_ == Kind::raw) return write_raw(first, data, count);
    std::unique_lock<std::mutex> lock;
    if (lock_) lock = std::unique_lock(*lock_);
    w_->write_rows(clip_, part_ < 0 ? std::string("rotations") : band_name(part_), first, data, count);
}

template <class T>
RowsWriter<T> create_rotations(ArchiveWriter& w, const ArchiveReader& from, const std::string& clip, Compression c,
                               std::size_t chunk_rows, StorageOptions options, std::mutex* hdf5_lock) {
    RowsWriter<T> out;
    out.w_ = &w, out.lock_ = hdf5_lock, out.clip_ = clip, out.part_ = -1;
    w.set_raw_allocation(options.raw_writes);
    out.layout_ = w.create_rotations_like(from, clip, c, chunk_rows);
    out.kind_ = RowsWriter<T>::Kind::hdf5;
    if (chunk_rows == 0) return out;  // HDF5's chunks: blocks need not fill them
    const ChunkLayout& made = out.layout_;
    if (made.unfiltered() && made.element_size == sizeof(T) && options.raw_writes) out.raw_ = w.raw_rows(clip, "rotations");
    // A chunk longer than the clip (a resizable dataset's) is made as long as the clip.
    if (!made.direct || made.chunk_rows != std::min(chunk_rows, made.rows) || made.deflate_level != c.deflate_level ||
        made.shuffle != (c.deflate_level >= 0))
        throw ArchiveError(clip_where(w.dest(), clip) + ", dataset 'rotations': not stored as " + c.name() +
                           " asked (internal error)");
    if (out.raw_.valid()) out.kind_ = RowsWriter<T>::Kind::raw;
    else if (made.element_size == sizeof(T)) out.kind_ = RowsWriter<T>::Kind::chunks;
    return out;
}

template <class T>
RowsWriter<T> copy_clip_for_rows(ArchiveWriter& w, const ArchiveReader& from, const std::string& clip,
                                 const ChunkLayout& stored, StorageOptions options, std::mutex* hdf5_lock) {
    RowsWriter<T> out;
    out.w_ = &w, out.lock_ = hdf5_lock, out.clip_ = clip, out.part_ = -1;
    w.set_raw_allocation(options.raw_writes);
    if (stored.codec) {
        // A compressed clip: the copy holds ordinary rotations (default storage), written from
        // the values the caller decodes for its transform, and decoded translations.
        w.copy_clip(from, clip, /*drop_wavelet=*/true, /*drop_rotations=*/true);
        out.layout_ = w.create_rotations_like(from, clip, kDefaultQuatCompression, 0);
        out.kind_ = RowsWriter<T>::Kind::hdf5;
        return out;
    }
    // Uncompressed chunks of T (unfiltered, or with only their checksum) are made anew and
    // written from the values read: raw where the new chunks are unfiltered, else encoded
    // (values and checksum) on the compute threads. Anything else HDF5 copies.
    const bool uncompressed = stored.direct && !stored.shuffle && stored.deflate_level < 0 && stored.chunk_rows > 0;
    if (!(uncompressed && stored.element_size == sizeof(T) && options.raw_writes)) {
        w.copy_clip(from, clip, /*drop_wavelet=*/true);
        return out;  // kind none: HDF5 copied the rotations
    }
    w.copy_clip(from, clip, /*drop_wavelet=*/true, /*drop_rotations=*/true);
    out.layout_ = w.create_rotations_like(from, clip, Compression{-1}, stored.chunk_rows);
    if (out.layout_.unfiltered()) out.raw_ = w.raw_rows(clip, "rotations");
    if (out.raw_.valid()) {
        out.kind_ = RowsWriter<T>::Kind::raw;
    } else if (out.layout_.direct && out.layout_.chunk_rows == std::min(stored.chunk_rows, out.layout_.rows) &&
               out.layout_.element_size == sizeof(T)) {
        out.kind_ = RowsWriter<T>::Kind::chunks;
    } else {
        throw ArchiveError(clip_where(w.dest(), clip) + ", dataset 'rotations': not made in the input's chunks "
                           "(internal error)");
    }
    return out;
}

template <class T>
std::vector<RowsWriter<T>> create_wavelet_bands(ArchiveWriter& w, const std::string& clip, const WaveletMeta& meta,
                                                std::size_t joints, Precision p, Compression c,
                                                StorageOptions options, std::mutex* hdf5_lock) {
    w.set_raw_allocation(options.raw_writes);
    w.set_quaternion_compression(c);
    w.create_wavelet(clip, meta, joints, p);
    std::vector<RowsWriter<T>> bands(std::size_t(meta.levels) + 1);
    for (int j = 0; j <= meta.levels; ++j) {
        RowsWriter<T>& b = bands[std::size_t(j)];
        b.w_ = &w, b.lock_ = hdf5_lock, b.clip_ = clip, b.part_ = j;
        b.kind_ = RowsWriter<T>::Kind::hdf5;
    }
    // Raw only when every band can be: a band is then never half written by HDF5.
    if (c.deflate_level < 0 && options.raw_writes) {
        std::vector<RawRows> raw;
        for (int j = 0; j <= meta.levels; ++j) {
            raw.push_back(w.raw_rows(clip, band_name(j)));
            if (!raw.back().valid() || raw.back().element_size != sizeof(T)) return bands;
        }
        for (std::size_t j = 0; j < bands.size(); ++j) {
            bands[j].raw_ = std::move(raw[j]);
            bands[j].kind_ = RowsWriter<T>::Kind::raw;
        }
    }
    return bands;
}

#define QLIFT_INSTANTIATE(T)                                                                                        \
    template class RotationReader<T>;                                                                               \
    template class FetchedRotations<T>;                                                                             \
    template class RowsWriter<T>;                                                                                   \
    template RowsWriter<T> create_rotations<T>(ArchiveWriter&, const ArchiveReader&, const std::string&, Compression, \
                                               std::size_t, StorageOptions, std::mutex*);                          \
    template RowsWriter<T> copy_clip_for_rows<T>(ArchiveWriter&, const ArchiveReader&, const std::string&,           \
                                                 const ChunkLayout&, StorageOptions, std::mutex*);                 \
    template std::vector<RowsWriter<T>> create_wavelet_bands<T>(ArchiveWriter&, const std::string&, const WaveletMeta&, \
                                                                std::size_t, Precision, Compression, StorageOptions, \
                                                                std::mutex*);
QLIFT_INSTANTIATE(float)
QLIFT_INSTANTIATE(double)
#undef QLIFT_INSTANTIATE

}  // namespace qlift::io
