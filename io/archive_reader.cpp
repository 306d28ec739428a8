// ArchiveReader (io/archive.hpp): opening an archive read-only and reading its clips — the
// checked rotations and wavelet groups, parts of them for frame blocks, raw chunks, and the
// generic datasets BVH export reads.

#include "io/archive_reader_impl.hpp"

#include "io/hdf5_attr.hpp"
#include "io/interrupt.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <system_error>
#include <type_traits>

namespace qlift::io {

using namespace detail;
namespace fs = std::filesystem;

std::vector<std::string> ArchiveReader::Impl::clip_names() const {
    const Where w = where();
    if (!link_exists(fid.get(), "clips", w)) return {};
    Handle clips = open_group(fid.get(), "clips", w);
    std::vector<std::string> out;
    for (std::string& name : link_names(clips.get(), w)) {
        H5I_type_t kind{};
        Handle obj = open_object(clips.get(), name, where(name), kind);
        if (kind == H5I_GROUP) out.push_back(std::move(name));
    }
    std::sort(out.begin(), out.end());
    return out;
}

Handle ArchiveReader::Impl::open_clip(const std::string& clip) const {
    const Where w = where(clip);
    check_link_name(clip, w, "clip");
    auto missing = [&] {
        std::vector<std::string> names = clip_names();
        std::string list;
        for (std::size_t i = 0; i < names.size() && i < 10; ++i) list += (i ? ", " : "") + names[i];
        if (names.size() > 10) list += ", ...";
        fail(w, names.empty() ? std::string("no such clip (the archive has no clips)")
                              : "no such clip (the archive has: " + list + ")");
    };
    if (!link_exists(fid.get(), "clips", w)) missing();
    Handle clips = open_group(fid.get(), "clips", w);
    if (!link_exists(clips.get(), clip, w)) missing();
    H5I_type_t kind{};
    Handle g = open_object(clips.get(), clip, w, kind);
    if (kind != H5I_GROUP) fail(w, std::string("expected a group, found ") + kind_str(kind));
    return g;
}

std::shared_ptr<const CompressedClip> ArchiveReader::Impl::compressed(hid_t clip_group, const std::string& clip) const {
    if (auto c = cached_compressed(clip)) return c;
    if (!link_exists(clip_group, kCompressedName, where(clip))) return nullptr;
    auto c = std::make_shared<const CompressedClip>(open_compressed(clip_group, where(clip)));
    const std::lock_guard lock(streams_lock);
    return streams.emplace(clip, std::move(c)).first->second;
}

WaveletLayout ArchiveReader::Impl::required_wavelet(hid_t clip_group, const std::string& clip) const {
    if (compressed(clip_group, clip))
        fail(where(clip).in("wavelet", "group"), "missing (a compressed clip has no wavelet decomposition)");
    const QuatDataset rot = open_rotations(clip_group, clip);
    if (!link_exists(clip_group, "wavelet", where(clip)))
        fail(where(clip).in("wavelet", "group"), "missing (the clip has no wavelet decomposition)");
    return open_wavelet(clip_group, rot, where(clip));
}

ArchiveReader::ArchiveReader(const std::filesystem::path& path) : impl_(std::make_unique<Impl>()) {
    SilenceErrors quiet;
    impl_->path = path;
    impl_->file = path.string();
    register_input(path);  // named if HDF5 crashes on it (io/interrupt.hpp)
    try {
        open_checked();
    } catch (...) {
        unregister_input(path);
        throw;
    }
}

void ArchiveReader::open_checked() {
    const Where w = impl_->where();

    std::error_code ec;
    const fs::file_status st = fs::status(impl_->path, ec);
    if (!fs::exists(st)) fail(w, "no such file");
    if (fs::is_directory(st)) fail(w, "is a directory, not an HDF5 file");
    const htri_t is_h5 = H5Fis_hdf5(impl_->file.c_str());
    if (is_h5 == 0) fail(w, "not an HDF5 file");
    if (is_h5 < 0) {
        const int fd = ::open(impl_->file.c_str(), O_RDONLY);
        if (fd < 0) fail(w, "cannot be opened for reading (" + std::generic_category().message(errno) + ")");
        ::close(fd);
        fail(w, "not an HDF5 file");
    }
    Handle fapl;
    impl_->fid = check_id(H5Fopen(impl_->file.c_str(), H5F_ACC_RDONLY, file_access_plist(w, fapl, false)), w,
                          "H5Fopen (read-only)");
    check_format();
}

ArchiveReader::ArchiveReader(std::unique_ptr<Impl> impl) noexcept : impl_(std::move(impl)) {}

ArchiveReader ArchiveReader::from_image(const void* data, std::size_t size, const std::string& name) {
    SilenceErrors quiet;
    auto impl = std::make_unique<Impl>();
    impl->path = name;
    impl->file = name;
    impl->on_disk = false;
    const Where w = impl->where();
    // Without an image the core driver would open `name` from disk: refuse an empty one first.
    if (data == nullptr || size == 0) fail(w, "not an HDF5 file (no bytes)");
    Handle fapl;
    file_access_plist(w, fapl, false);
    check(H5Pset_fapl_core(fapl.get(), std::size_t{1} << 16, /*backing_store=*/0), w, "H5Pset_fapl_core");
    check(H5Pset_file_image(fapl.get(), const_cast<void*>(data), size), w, "H5Pset_file_image");
    const hid_t id = H5Fopen(name.c_str(), H5F_ACC_RDONLY, fapl.get());
    if (id < 0) fail(w, with_detail("not an HDF5 file (H5Fopen of the image failed)"));
    impl->fid = Handle(id);
    register_input(impl->path);  // named if HDF5 crashes on it (io/interrupt.hpp)
    ArchiveReader r(std::move(impl));  // unregisters on destruction, also when check_format throws
    r.check_format();
    return r;
}

void ArchiveReader::check_format() const {
    const Where w = impl_->where();
    const hid_t root = impl_->fid.get();
    const char* not_qlift = "not a qlift archive (root attribute format = \"qlift\" missing)";
    if (!attr_exists(root, "format", w)) fail(w, not_qlift);
    std::optional<std::string> format;
    try {
        format = read_string_attr(root, "format", w);
    } catch (const ArchiveError&) {
        format.reset();  // e.g. an array of strings: not ours either
    }
    if (!format) fail(w, not_qlift);
    if (*format != "qlift")
        fail(w, "not a qlift archive (root attribute format is \"" + *format + "\", expected \"qlift\")");
    if (!attr_exists(root, "format_version", w)) fail(w, "root attribute format_version missing (expected 1)");
    const OpenAttr ver = open_single_attr(root, "format_version", w);
    if (ver.cls != H5T_INTEGER)
        fail(w, "root attribute format_version: expected an integer, found " + type_str(ver.type.get()));
    const std::int64_t version = read_int_attr(root, "format_version", w);
    if (version != 1 && version != 2)
        fail(w, "unsupported format_version " + num(version) + " (this build reads format_versions 1 and 2)");
}

ArchiveReader::~ArchiveReader() {
    if (impl_) {
        unregister_input(impl_->path);
        SilenceErrors quiet;
        impl_->fid.reset();
    }
}
ArchiveReader::ArchiveReader(ArchiveReader&&) noexcept = default;
ArchiveReader& ArchiveReader::operator=(ArchiveReader&& o) noexcept {
    if (this != &o) {
        if (impl_) {
            unregister_input(impl_->path);
            SilenceErrors quiet;
            impl_->fid.reset();
        }
        impl_ = std::move(o.impl_);
    }
    return *this;
}

const std::filesystem::path& ArchiveReader::path() const noexcept {
    static const fs::path empty;
    return impl_ ? impl_->path : empty;
}

namespace {
const ArchiveReader::Impl& reader_impl(const std::unique_ptr<ArchiveReader::Impl>& p) {
    if (!p) throw ArchiveError("ArchiveReader: used after being moved from");
    return *p;
}
/// Frames [first, first + count) of a compressed clip: their bytes read, decoded.
template <class T>
QuatArray<T> compressed_frames(const ArchiveReader::Impl& r, hid_t g, const std::string& clip, const CompressedClip& c,
                               std::size_t first, std::size_t count, std::vector<double>* translations) {
    const codec::StreamReader& s = *c.reader;
    const std::size_t frames = s.info().frames;
    if (first > frames || count > frames - first)
        fail(r.where(clip).in(kCompressedName),
             "frames " + num(first) + " to " + num(first + count) + " asked for, the clip has " + num(frames));
    check_fits_in_memory(count, s.info().joints, sizeof(T) + (translations ? 6 : 0), r.where(clip).in(kCompressedName));
    if (count == 0) return decode_stream_frames<T>(r.file, clip, s, {}, 0, first, 0, translations);
    std::pair<std::size_t, std::size_t> range;
    try {
        range = s.bytes_for(first, count);
    } catch (const codec::CodecError& e) {
        fail(r.where(clip).in(kCompressedName), e.what());
    }
    const std::vector<std::uint8_t> bytes = read_stream_bytes(g, r.where(clip), range.first, range.second);
    return decode_stream_frames<T>(r.file, clip, s, bytes, range.first, first, count, translations);
}
}  // namespace

std::vector<std::string> ArchiveReader::clips() const {
    SilenceErrors quiet;
    return reader_impl(impl_).clip_names();
}

ClipInfo ArchiveReader::info(const std::string& clip) const {
    SilenceErrors quiet;
    const Impl& r = reader_impl(impl_);
    Handle g = r.open_clip(clip);
    ClipInfo out;
    out.name = clip;
    if (const auto c = r.compressed(g.get(), clip)) {
        const codec::StreamInfo& s = c->reader->info();
        out.frames = s.frames;
        out.joints = s.joints;
        out.precision = c->info.precision;
        out.frame_rate = read_frame_rate(g.get(), r.where(clip));
        out.compressed = c->info;
        return out;
    }
    const QuatDataset rot = r.open_rotations(g.get(), clip);
    out.frames = rot.rows;
    out.joints = rot.joints;
    out.precision = rot.precision;
    out.frame_rate = read_frame_rate(g.get(), rot, r.where(clip));
    if (link_exists(g.get(), "wavelet", r.where(clip))) out.wavelet = open_wavelet(g.get(), rot, r.where(clip)).meta;
    return out;
}

ChunkLayout ArchiveReader::rotations_layout(const std::string& clip) const {
    SilenceErrors quiet;
    const Impl& r = reader_impl(impl_);
    Handle g = r.open_clip(clip);
    if (const auto c = r.compressed(g.get(), clip)) {
        ChunkLayout l;
        l.codec = true;
        l.rows = c->reader->info().frames;
        l.joints = c->reader->info().joints;
        l.element_size = c->info.precision == Precision::f64 ? 8 : 4;
        return l;
    }
    const QuatDataset rot = r.open_rotations(g.get(), clip);
    return layout_of(rot.ds.get(), rot.rows, rot.joints, r.where(clip).in("rotations"));
}

template <class T>
QuatArray<T> ArchiveReader::rotations(const std::string& clip, std::size_t* off_unit) const {
    SilenceErrors quiet;
    const Impl& r = reader_impl(impl_);
    Handle g = r.open_clip(clip);
    if (const auto c = r.compressed(g.get(), clip)) {
        const std::size_t frames = c->reader->info().frames;
        QuatArray<T> q = rotation_frames<T>(clip, 0, frames);
        check_rotations(clip, q, off_unit);
        return q;
    }
    const QuatDataset rot = r.open_rotations(g.get(), clip);
    QuatArray<T> q = read_quats<T>(rot, r.where(clip).in("rotations"));
    check_rotations(clip, q, off_unit);
    return q;
}

std::shared_ptr<const codec::StreamReader> ArchiveReader::stream(const std::string& clip) const {
    SilenceErrors quiet;
    const Impl& r = reader_impl(impl_);
    Handle g = r.open_clip(clip);
    const auto c = r.compressed(g.get(), clip);
    return c ? c->reader : nullptr;
}

std::vector<std::uint8_t> ArchiveReader::stream_bytes(const std::string& clip, std::size_t begin, std::size_t end) const {
    SilenceErrors quiet;
    const Impl& r = reader_impl(impl_);
    Handle g = r.open_clip(clip);
    if (!r.compressed(g.get(), clip)) fail(r.where(clip).in(kCompressedName), "missing (the clip is not compressed)");
    return read_stream_bytes(g.get(), r.where(clip), begin, end);
}

template <class T>
QuatArray<T> ArchiveReader::decode_stream(const std::string& clip, const codec::StreamReader& s,
                                          std::span<const std::uint8_t> bytes, std::size_t begin, std::size_t first,
                                          std::size_t count, std::vector<double>* translations) const {
    return decode_stream_frames<T>(reader_impl(impl_).file, clip, s, bytes, begin, first, count, translations);
}

template <class T>
void ArchiveReader::check_rotations(const std::string& clip, const QuatArray<T>& q, std::size_t* off_unit,
                                    std::size_t first_frame, std::size_t rows_first, std::size_t rows_count) const {
    const Impl& r = reader_impl(impl_);
    // Decoded rotations are named by the dataset they came from.
    const char* dataset = r.cached_compressed(clip) ? kCompressedName : "rotations";
    check_unit_quats(q, r.where(clip).in(dataset), "frame", first_frame, off_unit, "", rows_first, rows_count);
}

std::vector<EncodedChunk> ArchiveReader::read_rotation_chunks(const std::string& clip) const {
    return read_rotation_chunks(clip, 0, std::size_t(-1));
}

std::vector<EncodedChunk> ArchiveReader::read_rotation_chunks(const std::string& clip, std::size_t first,
                                                              std::size_t count) const {
    SilenceErrors quiet;
    const Impl& r = reader_impl(impl_);
    Handle g = r.open_clip(clip);
    const QuatDataset rot = r.open_rotations(g.get(), clip);
    const Where w = r.where(clip).in("rotations");
    const ChunkLayout layout = layout_of(rot.ds.get(), rot.rows, rot.joints, w);
    if (!layout.direct) fail(w, "not stored in chunks qlift can decode (internal error)");
    if (count == std::size_t(-1) && first <= layout.rows) count = layout.rows - first;  // to the end
    if (first > layout.rows || count > layout.rows - first)
        fail(w, "rows " + num(first) + " to " + num(first + count) + " asked for, but the dataset has " + num(layout.rows));
    check_fits_in_memory(count, layout.joints, layout.element_size, w);
    check_chunks_written(rot.ds.get(), w);
    std::vector<EncodedChunk> chunks;
    for (std::size_t row = first / layout.chunk_rows * layout.chunk_rows; row < first + count; row += layout.chunk_rows) {
        const hsize_t offset[3] = {row, 0, 0};
        hsize_t size = 0;
        check(H5Dget_chunk_storage_size(rot.ds.get(), offset, &size), w, "H5Dget_chunk_storage_size");
        if (size == 0) fail(w, "the chunk holding frame " + num(row) + " was never written");
        EncodedChunk c{row, std::vector<unsigned char>(size), 0};
        std::uint32_t mask = 0;
        check(H5Dread_chunk(rot.ds.get(), H5P_DEFAULT, offset, &mask, c.bytes.data()), w, "H5Dread_chunk");
        c.filter_mask = mask;
        chunks.push_back(std::move(c));
    }
    return chunks;
}

RawRows ArchiveReader::raw_rotations(const std::string& clip) const {
    SilenceErrors quiet;
    const Impl& r = reader_impl(impl_);
    Handle g = r.open_clip(clip);
    if (r.compressed(g.get(), clip)) return {};
    const QuatDataset rot = r.open_rotations(g.get(), clip);
    const Where w = r.where(clip).in("rotations");
    const ChunkLayout l = layout_of(rot.ds.get(), rot.rows, rot.joints, w);
    RawRows out;
    if (!r.on_disk || !l.unfiltered()) return out;
    std::call_once(r.raw_opened, [&] {
        auto f = std::make_unique<RawFile>();
        f->fd = ::open(r.file.c_str(), O_RDONLY | O_CLOEXEC);
        struct stat st {};
        if (f->fd >= 0 && ::fstat(f->fd, &st) == 0 && S_ISREG(st.st_mode)) f->size = std::uint64_t(st.st_size);
        else if (f->fd >= 0) ::close(f->fd), f->fd = -1;
        r.raw = std::move(f);
    });
    if (!r.raw || r.raw->fd < 0) return out;
    auto offsets = raw_chunk_offsets(rot.ds.get(), l, r.raw->size);
    if (!offsets) return out;
    out.file = r.raw.get();
    out.rows = l.rows, out.joints = l.joints, out.chunk_rows = l.chunk_rows, out.element_size = l.element_size;
    out.chunk_offsets = std::move(*offsets);
    return out;
}

template <class T>
WaveletArrays<T> ArchiveReader::wavelet(const std::string& clip, std::size_t* off_unit) const {
    SilenceErrors quiet;
    const Impl& r = reader_impl(impl_);
    Handle g = r.open_clip(clip);
    const WaveletLayout layout = r.required_wavelet(g.get(), clip);
    WaveletArrays<T> out;
    out.meta = layout.meta;
    {
        const Where w = r.where(clip).in("wavelet/coarse");
        out.coarse = read_quats<T>(layout.coarse, w);
        check_unit_quats(out.coarse, w, "row", 0, off_unit, "reconstruct ");
    }
    for (std::size_t i = 0; i < layout.details.size(); ++i) {
        const Where w = r.where(clip).in("wavelet/detail_" + num(i + 1));
        out.details.push_back(read_quats<T>(layout.details[i], w));
        check_unit_quats(out.details.back(), w, "row", 0, off_unit, "reconstruct ");
    }
    return out;
}

template <class T>
QuatArray<T> ArchiveReader::rotation_frames(const std::string& clip, std::size_t first, std::size_t count) const {
    SilenceErrors quiet;
    const Impl& r = reader_impl(impl_);
    Handle g = r.open_clip(clip);
    if (const auto c = r.compressed(g.get(), clip)) return compressed_frames<T>(r, g.get(), clip, *c, first, count, nullptr);
    const QuatDataset rot = r.open_rotations(g.get(), clip);
    return read_quat_rows<T>(rot, first, count, r.where(clip).in("rotations"));
}

template <class T>
QuatArray<T> ArchiveReader::wavelet_rows(const std::string& clip, int part, std::size_t first, std::size_t count,
                                         std::size_t* off_unit) const {
    SilenceErrors quiet;
    const Impl& r = reader_impl(impl_);
    Handle g = r.open_clip(clip);
    const WaveletLayout layout = r.required_wavelet(g.get(), clip);
    if (part < 0 || part > layout.meta.levels)
        fail(r.where(clip).in("wavelet", "group"), "no part " + num(part) + " (internal error)");
    const Where w = r.where(clip).in(part == 0 ? std::string("wavelet/coarse") : "wavelet/detail_" + num(part));
    QuatArray<T> q = read_quat_rows<T>(part == 0 ? layout.coarse : layout.details[std::size_t(part - 1)], first, count, w);
    check_unit_quats(q, w, "row", first, off_unit, "reconstruct ");
    return q;
}

template QuatArray<float> ArchiveReader::decode_stream<float>(const std::string&, const codec::StreamReader&,
                                                             std::span<const std::uint8_t>, std::size_t, std::size_t,
                                                             std::size_t, std::vector<double>*) const;
template QuatArray<double> ArchiveReader::decode_stream<double>(const std::string&, const codec::StreamReader&,
                                                               std::span<const std::uint8_t>, std::size_t, std::size_t,
                                                               std::size_t, std::vector<double>*) const;
template QuatArray<float> ArchiveReader::rotations<float>(const std::string&, std::size_t*) const;
template QuatArray<double> ArchiveReader::rotations<double>(const std::string&, std::size_t*) const;
template void ArchiveReader::check_rotations<float>(const std::string&, const QuatArray<float>&, std::size_t*,
                                                    std::size_t, std::size_t, std::size_t) const;
template void ArchiveReader::check_rotations<double>(const std::string&, const QuatArray<double>&, std::size_t*,
                                                     std::size_t, std::size_t, std::size_t) const;
template QuatArray<float> ArchiveReader::rotation_frames<float>(const std::string&, std::size_t, std::size_t) const;
template QuatArray<double> ArchiveReader::rotation_frames<double>(const std::string&, std::size_t, std::size_t) const;
template QuatArray<float> ArchiveReader::wavelet_rows<float>(const std::string&, int, std::size_t, std::size_t,
                                                              std::size_t*) const;
template QuatArray<double> ArchiveReader::wavelet_rows<double>(const std::string&, int, std::size_t, std::size_t,
                                                                std::size_t*) const;
template WaveletArrays<float> ArchiveReader::wavelet<float>(const std::string&, std::size_t*) const;
template WaveletArrays<double> ArchiveReader::wavelet<double>(const std::string&, std::size_t*) const;

// ---- generic dataset access (BVH export) --------------------------------------------------

namespace {
/// The dataset `name` of a clip group, with its dimensions; "missing" if there is none.
struct OpenedDataset {
    Handle ds;
    Handle type;
    H5T_class_t cls = H5T_NO_CLASS;
    std::vector<hsize_t> dims;
    std::size_t count = 0;
};

OpenedDataset open_clip_dataset(hid_t clip_group, const std::string& name, const Where& w) {
    check_link_name(name, w, "dataset");
    if (!link_exists(clip_group, name, w)) fail(w, "missing");
    OpenedDataset d;
    d.ds = open_dataset(clip_group, name, w);
    d.type = check_id(H5Dget_type(d.ds.get()), w, "H5Dget_type");
    d.cls = H5Tget_class(d.type.get());
    if (d.cls == H5T_NO_CLASS) fail_h5(w, "H5Tget_class");
    Handle space = check_id(H5Dget_space(d.ds.get()), w, "H5Dget_space");
    const auto dims = extent(space.get(), w);
    if (!dims) fail(w, "expected values, found " + extent_str(dims));
    d.dims = *dims;
    d.count = element_count(d.dims, w);
    if (d.cls == H5T_FLOAT && !is_ieee_float(d.type.get()))
        fail(w, "expected IEEE 754 floats, found a " + num(H5Tget_size(d.type.get()) * 8) +
                    "-bit float with another bit layout");
    check_declared_size(d.ds.get(), double(d.count) * double(H5Tget_size(d.type.get())), w);
    // As in read_quats: a header may declare any size; refuse what this machine could never
    // hold (8 bytes per value is what the readers below allocate at most, strings aside).
    const double bytes = double(d.count) * 8.0;
    const double memory = double(::sysconf(_SC_PHYS_PAGES)) * double(::sysconf(_SC_PAGE_SIZE));
    if (memory > 0 && bytes > memory)
        fail(w, shape_str(d.dims) + " needs " + num(bytes / double(1ull << 30)) + " GiB, more than this machine's " +
                    num(memory / double(1ull << 30)) + " GiB of memory");
    return d;
}

template <class T>
constexpr const char* type_word() {
    if constexpr (std::is_same_v<T, float>) return "float32";
    else if constexpr (std::is_same_v<T, double>) return "float64";
    else if constexpr (std::is_same_v<T, std::int32_t>) return "int32";
    else return "int64";
}

/// Whether `name` of the clip is one a compressed clip's stream stands for ("rotations", and
/// "translations" when the stream holds them): then its stream, else nullptr.
std::shared_ptr<const CompressedClip> decoded_dataset(const ArchiveReader::Impl& r, hid_t g, const std::string& clip,
                                                      const std::string& name) {
    if (name != "rotations" && name != "translations") return nullptr;
    auto c = r.compressed(g, clip);
    if (!c || (name == "translations" && !c->info.translations)) return nullptr;
    return c;
}

/// Rows [first, first + count) of a dataset a compressed clip's stream stands for, decoded, as
/// read_rows returns them; shape: the whole dataset's.
template <class T>
std::vector<T> decoded_rows(const ArchiveReader::Impl& r, hid_t g, const std::string& clip, const CompressedClip& c,
                            const std::string& name, std::size_t first, std::size_t count, std::vector<std::size_t>* shape) {
    const Where w = r.where(clip).in(name);
    const std::size_t frames = c.reader->info().frames, joints = c.reader->info().joints;
    const std::size_t width = name == "rotations" ? 4 : 3;
    if constexpr (!std::is_floating_point_v<T>) {
        fail(w, std::string("expected integers (to read as ") + type_word<T>() + "), found " +
                    (name == "rotations" ? std::string(precision_name(c.info.precision)) : "float64") +
                    " (decoded from dataset 'compressed')");
    } else {
        if (first > frames || count > frames - first)
            fail(w, "rows " + num(first) + " to " + num(first + count) + " asked for, but its shape is " +
                        shape_str({frames, joints, width}));
        std::vector<T> out;
        if (name == "rotations") {
            QuatArray<T> q = compressed_frames<T>(r, g, clip, c, first, count, nullptr);
            out = std::move(q.data);
        } else {
            std::vector<double> t;
            (void)compressed_frames<float>(r, g, clip, c, first, count, &t);
            out.assign(t.begin(), t.end());
        }
        if (shape != nullptr) *shape = {frames, joints, width};
        return out;
    }
}
}  // namespace

bool ArchiveReader::has_dataset(const std::string& clip, const std::string& name) const {
    SilenceErrors quiet;
    const Impl& r = reader_impl(impl_);
    Handle g = r.open_clip(clip);
    const Where w = r.where(clip).in(name);
    check_link_name(name, w, "dataset");
    return decoded_dataset(r, g.get(), clip, name) != nullptr || link_exists(g.get(), name, w);
}

template <class T>
std::vector<T> ArchiveReader::read_dataset(const std::string& clip, const std::string& name,
                                           std::vector<std::size_t>* shape) const {
    SilenceErrors quiet;
    const Impl& r = reader_impl(impl_);
    Handle g = r.open_clip(clip);
    const Where w = r.where(clip).in(name);
    if (const auto c = decoded_dataset(r, g.get(), clip, name))
        return decoded_rows<T>(r, g.get(), clip, *c, name, 0, c->reader->info().frames, shape);
    OpenedDataset d = open_clip_dataset(g.get(), name, w);
    std::vector<T> out(d.count);
    if constexpr (std::is_floating_point_v<T>) {
        if (d.cls != H5T_FLOAT && d.cls != H5T_INTEGER)
            fail(w, std::string("expected numbers (to read as ") + type_word<T>() + "), found " + type_str(d.type.get()));
        if (d.count > 0)
            check(H5Dread(d.ds.get(), native_type<T>(), H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()), w, "H5Dread");
    } else {
        if (d.cls != H5T_INTEGER)
            fail(w, std::string("expected integers (to read as ") + type_word<T>() + "), found " + type_str(d.type.get()));
        // Read wide, then range-check: HDF5's own conversion would clamp out-of-range values
        // silently. Unsigned 64-bit data is read as such so that large values are not clamped.
        const bool wide_unsigned = H5Tget_sign(d.type.get()) == H5T_SGN_NONE && H5Tget_size(d.type.get()) >= 8;
        if (wide_unsigned) {
            std::vector<std::uint64_t> buf(d.count);
            if (d.count > 0)
                check(H5Dread(d.ds.get(), H5T_NATIVE_UINT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf.data()), w, "H5Dread");
            for (std::size_t i = 0; i < d.count; ++i) {
                if (buf[i] > static_cast<std::uint64_t>(std::numeric_limits<T>::max()))
                    fail(w, "value " + num(buf[i]) + " at index " + num(i) + " is out of the range of " + type_word<T>());
                out[i] = static_cast<T>(buf[i]);
            }
        } else {
            std::vector<std::int64_t> buf(d.count);
            if (d.count > 0)
                check(H5Dread(d.ds.get(), H5T_NATIVE_INT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf.data()), w, "H5Dread");
            for (std::size_t i = 0; i < d.count; ++i) {
                if (buf[i] < std::numeric_limits<T>::min() || buf[i] > std::numeric_limits<T>::max())
                    fail(w, "value " + num(buf[i]) + " at index " + num(i) + " is out of the range of " + type_word<T>());
                out[i] = static_cast<T>(buf[i]);
            }
        }
    }
    if (shape != nullptr) shape->assign(d.dims.begin(), d.dims.end());
    return out;
}

template <class T>
std::vector<T> ArchiveReader::read_rows(const std::string& clip, const std::string& name, std::size_t first,
                                        std::size_t count, std::vector<std::size_t>* shape) const {
    SilenceErrors quiet;
    const Impl& r = reader_impl(impl_);
    Handle g = r.open_clip(clip);
    const Where w = r.where(clip).in(name);
    if (const auto c = decoded_dataset(r, g.get(), clip, name)) return decoded_rows<T>(r, g.get(), clip, *c, name, first, count, shape);
    OpenedDataset d = open_clip_dataset(g.get(), name, w);
    if (d.cls != H5T_FLOAT && d.cls != H5T_INTEGER)
        fail(w, std::string("expected numbers (to read as ") + type_word<T>() + "), found " + type_str(d.type.get()));
    if (d.dims.empty() || first > d.dims[0] || count > d.dims[0] - first)
        fail(w, "rows " + num(first) + " to " + num(first + count) + " asked for, but its shape is " + shape_str(d.dims));
    std::size_t n = count;
    for (std::size_t i = 1; i < d.dims.size(); ++i) n = checked_mul(n, std::size_t(d.dims[i]), w);
    std::vector<T> out(n);
    if (n > 0) {
        Handle file_space = check_id(H5Dget_space(d.ds.get()), w, "H5Dget_space");
        Handle mem_space = select_rows(file_space.get(), d.dims, first, count, w);
        check(H5Dread(d.ds.get(), native_type<T>(), mem_space.get(), file_space.get(), H5P_DEFAULT, out.data()), w,
              "H5Dread");
    }
    if (shape != nullptr) shape->assign(d.dims.begin(), d.dims.end());
    return out;
}

std::size_t ArchiveReader::storage_bytes(const std::string& clip, const std::string& name) const {
    SilenceErrors quiet;
    const Impl& r = reader_impl(impl_);
    Handle g = r.open_clip(clip);
    const Where w = r.where(clip).in(name);
    check_link_name(name, w, "dataset");
    if (!link_exists(g.get(), name, w)) return 0;
    H5I_type_t kind{};
    Handle obj = open_object(g.get(), name, w, kind);
    if (kind != H5I_DATASET) return 0;
    return std::size_t(H5Dget_storage_size(obj.get()));
}

std::vector<std::string> ArchiveReader::read_strings(const std::string& clip, const std::string& name) const {
    SilenceErrors quiet;
    const Impl& r = reader_impl(impl_);
    Handle g = r.open_clip(clip);
    const Where w = r.where(clip).in(name);
    OpenedDataset d = open_clip_dataset(g.get(), name, w);
    if (d.cls != H5T_STRING) fail(w, "expected strings, found " + type_str(d.type.get()));
    if (d.dims.size() != 1) fail(w, "expected a 1-D dataset of strings, found shape " + shape_str(d.dims));
    std::vector<std::string> out;
    out.reserve(d.count);
    if (d.count == 0) return out;
    const StallGuard guard("reading strings");
    const htri_t is_var = H5Tis_variable_str(d.type.get());
    if (is_var < 0) fail_h5(w, "H5Tis_variable_str");
    if (is_var > 0) {
        Handle mem = check_id(H5Tcopy(H5T_C_S1), w, "H5Tcopy");
        check(H5Tset_size(mem.get(), H5T_VARIABLE), w, "H5Tset_size");
        check(H5Tset_cset(mem.get(), H5Tget_cset(d.type.get())), w, "H5Tset_cset");
        std::vector<char*> ptrs(d.count, nullptr);
        check(H5Dread(d.ds.get(), mem.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, ptrs.data()), w, "H5Dread");
        Handle space = check_id(H5Dget_space(d.ds.get()), w, "H5Dget_space");
        try {
            for (const char* p : ptrs) out.emplace_back(p != nullptr ? p : "");
        } catch (...) {
            reclaim(mem.get(), space.get(), ptrs.data());
            throw;
        }
        reclaim(mem.get(), space.get(), ptrs.data());
        return out;
    }
    const std::size_t size = H5Tget_size(d.type.get());
    if (size == 0) fail_h5(w, "H5Tget_size");
    std::string buf(checked_mul(d.count, size, w), '\0');
    check(H5Dread(d.ds.get(), d.type.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, buf.data()), w, "H5Dread");
    const bool space_pad = H5Tget_strpad(d.type.get()) == H5T_STR_SPACEPAD;
    for (std::size_t i = 0; i < d.count; ++i) {
        std::string s = buf.substr(i * size, size);
        if (const auto nul = s.find('\0'); nul != std::string::npos) s.resize(nul);
        if (space_pad)
            while (!s.empty() && s.back() == ' ') s.pop_back();
        out.push_back(std::move(s));
    }
    return out;
}

template std::vector<float> ArchiveReader::read_rows<float>(const std::string&, const std::string&, std::size_t,
                                                          std::size_t, std::vector<std::size_t>*) const;
template std::vector<double> ArchiveReader::read_rows<double>(const std::string&, const std::string&, std::size_t,
                                                            std::size_t, std::vector<std::size_t>*) const;
template std::vector<float> ArchiveReader::read_dataset<float>(const std::string&, const std::string&,
                                                               std::vector<std::size_t>*) const;
template std::vector<double> ArchiveReader::read_dataset<double>(const std::string&, const std::string&,
                                                                 std::vector<std::size_t>*) const;
template std::vector<std::int32_t> ArchiveReader::read_dataset<std::int32_t>(const std::string&, const std::string&,
                                                                             std::vector<std::size_t>*) const;
template std::vector<std::int64_t> ArchiveReader::read_dataset<std::int64_t>(const std::string&, const std::string&,
                                                                             std::vector<std::size_t>*) const;

}  // namespace qlift::io
