// ArchiveWriter (io/archive.hpp): a new archive written to an AtomicFile (io/atomic_file.hpp) and
// committed whole — clips copied or created, datasets, rotations, wavelet groups, rows for frame
// blocks, raw chunks.

#include "io/archive_reader_impl.hpp"
#include "io/atomic_file.hpp"
#include "io/compression.hpp"
#include "io/hdf5_attr.hpp"
#include "io/raw_rows.hpp"
#include "io/sharded_archive.hpp"
#include "base/blocks.hpp"

#include <algorithm>
#include <fcntl.h>
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <exception>
#include <optional>
#include <system_error>
#include <utility>

namespace qlift::io {

using namespace detail;
namespace fs = std::filesystem;

namespace {
/// Why an existing `p` must not be replaced ("" if it may): qlift replaces only its own archives.
std::string not_a_qlift_archive(const fs::path& p) {
    SilenceErrors quiet;
    std::error_code ec;
    if (!fs::is_regular_file(p, ec)) return "is not a qlift archive (not a regular file)";
    if (H5Fis_hdf5(p.c_str()) <= 0) return "is not a qlift archive (not an HDF5 file)";
    const Where w{p.string(), {}, {}, "dataset"};
    Handle fapl;
    try {
        Handle f(H5Fopen(p.c_str(), H5F_ACC_RDONLY, file_access_plist(w, fapl, false)));
        if (!f) return "is not a qlift archive (HDF5 cannot open it)";
        if (attr_exists(f.get(), "format", w)) {
            const std::optional<std::string> format = read_string_attr(f.get(), "format", w);
            if (format && *format == "qlift") return "";
        }
    } catch (const ArchiveError&) {
    }
    return "is not a qlift archive (no root attribute format = \"qlift\")";
}
}  // namespace

namespace {
/// Follows every soft and external link of a clip (at any depth of its own groups), refusing
/// one that dangles or loops with one line naming it (open_object).
void check_clip_links(hid_t clip_group, const Where& clip) {
    struct Found {
        std::vector<std::string> links;
        bool failed = false;
    } found;
    auto cb = [](hid_t, const char* name, const H5L_info_t* info, void* data) -> herr_t {
        auto* f = static_cast<Found*>(data);
        try {
            if (info->type == H5L_TYPE_SOFT || info->type == H5L_TYPE_EXTERNAL) f->links.emplace_back(name);
        } catch (...) {
            f->failed = true;
            return -1;
        }
        return 0;
    };
    if (H5Lvisit(clip_group, H5_INDEX_NAME, H5_ITER_INC, cb, &found) < 0 || found.failed)
        fail_h5(clip, "H5Lvisit (listing the links of the clip)");
    for (const std::string& name : found.links) {
        H5I_type_t kind{};
        (void)open_object(clip_group, name, clip.in(name), kind);
    }
}

/// Whether a dataset's values live outside its own file's storage: a virtual dataset (a mapping
/// onto other datasets) or one with external raw storage. H5Ocopy copies both as mappings.
bool mapped_storage(hid_t dataset, const Where& w) {
    Handle dcpl = check_id(H5Dget_create_plist(dataset), w, "H5Dget_create_plist");
    const H5D_layout_t layout = H5Pget_layout(dcpl.get());
    if (layout < 0) fail_h5(w, "H5Pget_layout");
    const int external = H5Pget_external_count(dcpl.get());
    if (external < 0) fail_h5(w, "H5Pget_external_count");
    return layout == H5D_VIRTUAL || external > 0;
}

/// The datasets (paths inside the clip, any depth) of a clip as written, whose storage is mapped.
std::vector<std::string> mapped_datasets(hid_t clip_group, const Where& clip) {
    struct Found {
        hid_t group;
        const Where* clip;
        std::vector<std::string> paths;
        std::exception_ptr error;
    } found{clip_group, &clip, {}, {}};
    auto cb = [](hid_t, const char* name, const H5L_info_t* info, void* data) -> herr_t {
        auto* f = static_cast<Found*>(data);
        try {
            if (info->type != H5L_TYPE_HARD) return 0;
            H5I_type_t kind{};
            const Where w = f->clip->in(name);
            Handle obj = open_object(f->group, name, w, kind);
            if (kind == H5I_DATASET && mapped_storage(obj.get(), w)) f->paths.emplace_back(name);
        } catch (...) {
            f->error = std::current_exception();
            return -1;
        }
        return 0;
    };
    if (H5Lvisit(clip_group, H5_INDEX_NAME, H5_ITER_INC, cb, &found) < 0) {
        if (found.error) std::rethrow_exception(found.error);
        fail_h5(clip, "H5Lvisit (listing the datasets of the clip)");
    }
    return found.paths;
}

/// Replaces dataset `path` of the copy (dst_clip) by one that holds the values of the source's
/// (src_clip, where the mapping resolves; `from` names it in errors): the same type, shape,
/// maximum shape and attributes, chunked storage, written in slabs of at most 64 MiB along the
/// first dimension.
void write_as_data(hid_t src_clip, hid_t dst_clip, const std::string& path, const Where& from, const Where& w) {
    Handle src = open_dataset(src_clip, path, from);
    Handle type = check_id(H5Dget_type(src.get()), w, "H5Dget_type");
    Handle space = check_id(H5Dget_space(src.get()), w, "H5Dget_space");
    const int rank = H5Sget_simple_extent_ndims(space.get());
    if (rank < 0) fail_h5(w, "H5Sget_simple_extent_ndims");
    const auto n_dims = static_cast<std::size_t>(rank);
    std::vector<hsize_t> dims(n_dims), maxdims(n_dims);
    if (rank > 0 && H5Sget_simple_extent_dims(space.get(), dims.data(), maxdims.data()) < 0)
        fail_h5(w, "H5Sget_simple_extent_dims");
    const std::size_t element = H5Tget_size(type.get());
    if (element == 0) fail_h5(w, "H5Tget_size");
    Handle dcpl = check_id(H5Pcreate(H5P_DATASET_CREATE), w, "H5Pcreate(dataset create)");
    std::size_t row_bytes = element;  // of one index of the first dimension
    for (int i = 1; i < rank; ++i) row_bytes = checked_mul(row_bytes, std::max<std::size_t>(1, std::size_t(dims[std::size_t(i)])), w);
    if (rank > 0) {
        // Chunks of about 1 MiB: whole rows, as many as fit (at least one).
        std::vector<hsize_t> chunk(dims);
        for (hsize_t& c : chunk) c = std::max<hsize_t>(c, 1);
        chunk[0] = std::clamp<hsize_t>((std::size_t(1) << 20) / row_bytes, 1, chunk[0]);
        check(H5Pset_chunk(dcpl.get(), rank, chunk.data()), w, "H5Pset_chunk");
    }
    check(H5Ldelete(dst_clip, path.c_str(), H5P_DEFAULT), w, "H5Ldelete (the copied mapping)");
    Handle dst = check_id(H5Dcreate2(dst_clip, path.c_str(), type.get(), space.get(), H5P_DEFAULT, dcpl.get(), H5P_DEFAULT), w,
                          "H5Dcreate2");
    copy_attributes(src.get(), dst.get(), H5_INDEX_NAME, w);
    const std::size_t rows = rank == 0 ? 1 : std::size_t(dims[0]);
    const std::size_t step = rank == 0 ? 1 : std::max<std::size_t>(1, (std::size_t(64) << 20) / row_bytes);
    std::vector<unsigned char> buf;
    for (std::size_t first = 0; first < rows; first += step) {
        const std::size_t count = std::min(step, rows - first);
        buf.assign(checked_mul(count, row_bytes, w), 0);
        Handle file_space = check_id(H5Scopy(space.get()), w, "H5Scopy");
        Handle mem_space;
        if (rank > 0) {
            std::vector<hsize_t> start(std::size_t(rank), 0), n(dims);
            start[0] = first;
            n[0] = count;
            check(H5Sselect_hyperslab(file_space.get(), H5S_SELECT_SET, start.data(), nullptr, n.data(), nullptr), w,
                  "H5Sselect_hyperslab");
            mem_space = check_id(H5Screate_simple(rank, n.data(), nullptr), w, "H5Screate_simple");
        } else {
            mem_space = check_id(H5Screate(H5S_SCALAR), w, "H5Screate");
        }
        check(H5Dread(src.get(), type.get(), mem_space.get(), file_space.get(), H5P_DEFAULT, buf.data()), from,
              "H5Dread (through the mapping)");
        const herr_t wrote = H5Dwrite(dst.get(), type.get(), mem_space.get(), file_space.get(), H5P_DEFAULT, buf.data());
        if (H5Tdetect_class(type.get(), H5T_VLEN) > 0 || H5Tis_variable_str(type.get()) > 0)
            reclaim(type.get(), mem_space.get(), buf.data());
        check(wrote, w, "H5Dwrite");
    }
}

/// Every dataset of the copy of a clip whose storage is a mapping, written as data: OUT holds
/// its values, not a path to files that may be moved or deleted (the mapping's own files are
/// read, never written).
void write_mapped_as_data(hid_t src_clip, hid_t dst_clip, const Where& from, const Where& w) {
    for (const std::string& path : mapped_datasets(dst_clip, w)) write_as_data(src_clip, dst_clip, path, from.in(path), w.in(path));
}
}  // namespace

struct ArchiveWriter::Impl {
    fs::path dest;
    std::string file;  ///< dest as shown in messages
    std::optional<AtomicFile> out;
    Handle fid;
    Compression quats = kDefaultQuatCompression;  ///< rotations and wavelet datasets created
    int writeback_fd = -1;        ///< the temporary, read-only, for write-behind (wrote())
    std::size_t unsynced = 0;     ///< bytes of values written since the last write-behind
    bool raw_allocation = false;  ///< set_raw_allocation
    bool checksums = true;        ///< set_checksums
    bool version_2 = false;       ///< format_version set to 2 (a compressed clip written)
    std::size_t decode_block_frames = 0;  ///< set_decode_block_frames
    /// The archive this one replaces is sharded (links into dest's shards folder): commit()
    /// removes that folder unless this archive links into it too (the sharded writer's own).
    bool replaces_shards = false;
    bool links_to_shards = false;  ///< link_clip made a link into dest's shards folder
    bool deflate_available = false;  ///< H5Zfilter_avail(H5Z_FILTER_DEFLATE), asked once, for planned_rows_layout

    /// The deflate level create_rows_dataset gives a dataset of this name (-1: none).
    int rows_deflate_level(const std::string& name) const noexcept {
        return name == "rotations" ? quats.deflate_level : int(kDeflateLevel);
    }
    std::unique_ptr<RawFile> raw; ///< the temporary, open for raw_rows' writes

    ~Impl() {
        // Never throws: closing, then (out's destructor) removing the temporary if not committed.
        SilenceErrors quiet;
        fid.reset();
        if (writeback_fd >= 0) ::close(writeback_fd);
        if (raw && raw->fd >= 0) ::close(raw->fd);
    }

    /// Write-behind: every 32 MiB of values written, the kernel is asked to start writing the
    /// temporary's dirty pages to the disk (sync_file_range, SYNC_FILE_RANGE_WRITE: no wait), so
    /// the disk works while the job computes and commit()'s fsync finds little left to do.
    /// Only a hint: failures are ignored (commit() syncs and checks).
    void wrote(std::size_t bytes) noexcept {
        unsynced += bytes;
        if (unsynced < (std::size_t(32) << 20) || !out) return;
        unsynced = 0;
        if (writeback_fd < 0) writeback_fd = ::open(out->temp().c_str(), O_RDONLY | O_CLOEXEC);
        if (writeback_fd >= 0) (void)::sync_file_range(writeback_fd, 0, 0, SYNC_FILE_RANGE_WRITE);
    }

    Where where(const std::string& clip = {}) const { return Where{file, clip, {}, "dataset"}; }

    hid_t file_id(const Where& w) const {
        if (out && out->committed()) fail(w, "the archive was already committed");
        if (!fid) fail(w, "the archive is not open (a previous commit failed)");
        return fid.get();
    }

    Handle clips_group(const Where& w) const { return open_group(file_id(w), "clips", w); }

    Handle clip_group(const std::string& clip) const {
        const Where w = where(clip);
        check_link_name(clip, w, "clip");
        Handle clips = clips_group(w);
        if (!link_exists(clips.get(), clip, w))
            fail(w, "no such clip in the archive being written (create_clip or copy_clip it first)");
        return open_group(clips.get(), clip, w);
    }

    /// An existing float dataset of a clip being written, to write values into; `if_missing`
    /// ends the error when there is none.
    Handle float_dataset(const std::string& clip, const std::string& name, const char* if_missing) const {
        const Where w = where(clip).in(name);
        Handle g = clip_group(clip);
        if (!link_exists(g.get(), name, w)) fail(w, std::string("missing (") + if_missing + ")");
        Handle ds = own_dataset(g.get(), name, w);
        Handle type = check_id(H5Dget_type(ds.get()), w, "H5Dget_type");
        if (H5Tget_class(type.get()) != H5T_FLOAT) fail(w, "expected float32 or float64, found " + type_str(type.get()));
        return ds;
    }

    /// Opens a dataset to write into, refusing one that lives in another file (reached through
    /// an external link): every write goes to this archive's own file.
    Handle own_dataset(hid_t loc, const std::string& name, const Where& w) const {
        Handle ds = open_dataset(loc, name, w);
        if (file_number(ds.get(), w) != file_number(file_id(w), w))
            fail(w, "lives in another file (reached through an external link); qlift writes only " + file);
        return ds;
    }
};

ArchiveWriter::ArchiveWriter(const std::filesystem::path& dest, bool overwrite) : impl_(std::make_unique<Impl>()) {
    SilenceErrors quiet;
    Impl& m = *impl_;
    m.dest = dest;
    m.file = dest.string();
    const Where w = m.where();
    try {
        m.out.emplace(dest, overwrite, not_a_qlift_archive);
        m.replaces_shards = overwrite && links_into_own_shards(dest);
        m.out->create();
        m.out->close_fd();
    } catch (const OptionHint&) {  // a line in pieces: kept whole
        throw;
    } catch (const AtomicFileError& e) {
        throw ArchiveError(e.what());
    }
    Handle fapl;
    file_access_plist(w, fapl, true);  // strong close: H5Fclose closes every object still open
    // The temporary was created exclusively and is empty: HDF5 makes it an HDF5 file.
    m.fid = check_id(H5Fcreate(m.out->temp().c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl.get()), w,
                     ("H5Fcreate of the temporary file '" + m.out->temp().string() + "'").c_str());
    write_string_attr(m.fid.get(), "format", "qlift", w);
    write_scalar_attr<std::int32_t>(m.fid.get(), "format_version", H5T_STD_I32LE, H5T_NATIVE_INT32, 1, w);
    check_id(H5Gcreate2(m.fid.get(), "clips", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), w, "H5Gcreate2('clips')");
    m.deflate_available = check_tri(H5Zfilter_avail(H5Z_FILTER_DEFLATE), w, "H5Zfilter_avail");
}

ArchiveWriter::~ArchiveWriter() = default;

const std::filesystem::path& ArchiveWriter::dest() const noexcept { return impl_->dest; }

void ArchiveWriter::copy_clip(const ArchiveReader& from, const std::string& clip, bool drop_wavelet) {
    copy_clip(from, clip, drop_wavelet, false);
}

void ArchiveWriter::copy_clip(const ArchiveReader& from, const std::string& clip, bool drop_wavelet,
                              bool drop_rotations) {
    std::vector<std::string> skip;
    if (drop_wavelet) skip.push_back("wavelet");
    if (drop_rotations) skip.push_back("rotations");
    copy_clip_without(from, clip, skip);
}

void ArchiveWriter::set_quaternion_compression(Compression c) noexcept { impl_->quats = c; }
void ArchiveWriter::set_decode_block_frames(std::size_t frames) noexcept { impl_->decode_block_frames = frames; }

ChunkLayout ArchiveWriter::create_rotations_like(const ArchiveReader& from, const std::string& clip, Compression cz,
                                                 std::size_t chunk_rows) {
    SilenceErrors quiet;
    Impl& m = *impl_;
    const Where w = m.where(clip).in("rotations");
    const ArchiveReader::Impl& r = from.impl();
    Handle src_clip = r.open_clip(clip);
    if (const auto c = r.compressed(src_clip.get(), clip)) {  // the decoded shape and precision; no attributes
        const std::size_t rows = c->reader->info().frames, joints = c->reader->info().joints;
        Handle g = m.clip_group(clip);
        Handle ds = create_dataset(g.get(), "rotations", file_type(c->info.precision), {rows, joints, 4}, true,
                                   cz.deflate_level, chunk_rows, w, m.raw_allocation, m.checksums);
        return layout_of(ds.get(), rows, joints, w);
    }
    const QuatDataset src = r.open_rotations(src_clip.get(), clip);
    Handle g = m.clip_group(clip);
    Handle ds = create_dataset(g.get(), "rotations", file_type(src.precision), {src.rows, src.joints, 4}, true,
                               cz.deflate_level, chunk_rows, w, m.raw_allocation, m.checksums);
    try {
        Handle plist = check_id(H5Dget_create_plist(src.ds.get()), w, "H5Dget_create_plist");
        unsigned attr_order = 0;
        check(H5Pget_attr_creation_order(plist.get(), &attr_order), w, "H5Pget_attr_creation_order");
        copy_attributes(src.ds.get(), ds.get(), (attr_order & H5P_CRT_ORDER_TRACKED) ? H5_INDEX_CRT_ORDER : H5_INDEX_NAME, w);
        return layout_of(ds.get(), src.rows, src.joints, w);
    } catch (...) {
        ds.reset();
        H5Ldelete(g.get(), "rotations", H5P_DEFAULT);
        throw;
    }
}

namespace {
/// A compressed clip's rotations (when `rotations`) and translations (when `translations`) written
/// decoded into the new clip group `dst`, in frame blocks: rotations in the stream's precision
/// with the writer's quaternion compression, checked as the reader checks them; translations
/// float64 as import stores them.
void write_decoded(const ArchiveReader& from, const std::string& clip, const CompressedClip& c, hid_t dst,
                   const Where& w, int quat_deflate, std::size_t block_frames, bool rotations, bool translations) {
    if (!rotations && !translations) return;
    const ArchiveReader::Impl& r = from.impl();
    Handle src = r.open_clip(clip);
    const codec::StreamReader& s = *c.reader;
    const std::size_t frames = s.info().frames, joints = s.info().joints;
    const Precision p = c.info.precision;
    Handle rot, trans;
    if (rotations)
        rot = create_dataset(dst, "rotations", file_type(p), {frames, joints, 4}, true, quat_deflate, 0, w.in("rotations"));
    if (translations)
        trans = create_dataset(dst, "translations", H5T_IEEE_F64LE, {frames, joints, 3}, true, int(kDeflateLevel), 0,
                               w.in("translations"));
    const std::size_t block = block_frames ? block_frames : default_block_frames(joints * 7 * sizeof(double));
    std::vector<double> t;
    for (std::size_t first = 0; first < frames; first += block) {
        const std::size_t count = std::min(block, frames - first);
        std::pair<std::size_t, std::size_t> range;
        try {
            range = s.bytes_for(first, count);
        } catch (const codec::CodecError& e) {
            fail(r.where(clip).in(kCompressedName), e.what());
        }
        const std::vector<std::uint8_t> bytes = read_stream_bytes(src.get(), r.where(clip), range.first, range.second);
        auto put = [&]<class T>(const QuatArray<T>& q) {
            if (rotations) {
                from.check_rotations(clip, q, nullptr, first);
                write_rows_raw(rot.get(), first, count, native_type<T>(), q.data.data(), w.in("rotations"));
            }
            if (translations) write_rows_raw(trans.get(), first, count, H5T_NATIVE_DOUBLE, t.data(), w.in("translations"));
        };
        if (p == Precision::f64)
            put(decode_stream_frames<double>(r.file, clip, s, bytes, range.first, first, count, translations ? &t : nullptr));
        else
            put(decode_stream_frames<float>(r.file, clip, s, bytes, range.first, first, count, translations ? &t : nullptr));
    }
}
}  // namespace

void ArchiveWriter::copy_clip_without(const ArchiveReader& from, const std::string& clip,
                                      const std::vector<std::string>& skip_asked) {
    SilenceErrors quiet;
    Impl& m = *impl_;
    const Where w = m.where(clip);
    if (from.path().empty()) throw ArchiveError(m.file + ": copy_clip from an ArchiveReader that was moved from");
    const ArchiveReader::Impl& r = from.impl();
    Handle src = r.open_clip(clip);  // errors name the source file
    // A compressed clip's copy holds its values decoded, never the stream.
    const auto compressed = r.compressed(src.get(), clip);
    std::vector<std::string> skip = skip_asked;
    if (compressed) skip.push_back(kCompressedName);
    auto skipped = [&](const char* name) { return std::find(skip.begin(), skip.end(), name) != skip.end(); };
    Handle dst_clips = m.clips_group(w);
    if (link_exists(dst_clips.get(), clip, w)) fail(w, "already exists in the archive being written");

    // Links are followed for reading and what they point to is copied as data: the copy holds
    // no soft or external link, so nothing written into it can reach another file (qlift
    // writes only the file it was asked to write). A link that dangles or loops is refused
    // first, naming it. The objects a carried dataset's object or region references point to
    // are copied with it (without that, HDF5 makes them null references), and datasets whose
    // storage is a mapping are written as data (write_mapped_as_data).
    check_clip_links(src.get(), r.where(clip));
    Handle ocpypl = check_id(H5Pcreate(H5P_OBJECT_COPY), w, "H5Pcreate(object copy)");
    check(H5Pset_copy_object(ocpypl.get(),
                             H5O_COPY_EXPAND_EXT_LINK_FLAG | H5O_COPY_EXPAND_SOFT_LINK_FLAG | H5O_COPY_EXPAND_REFERENCE_FLAG),
          w, "H5Pset_copy_object");
    bool skips_any = false;
    for (const std::string& name : skip) skips_any = skips_any || link_exists(src.get(), name, r.where(clip));
    // H5Ocopy copies stored chunks as they are, without checking their checksums: every dataset
    // copied is read first, so that a damaged one is refused naming it (in the source) instead
    // of being carried into the output.
    read_all_datasets(src.get(), "", r.where(clip), 0, skip);
    if (!skips_any) {
        Handle src_clips = open_group(r.fid.get(), "clips", r.where(clip));
        check(H5Ocopy(src_clips.get(), clip.c_str(), dst_clips.get(), clip.c_str(), ocpypl.get(), H5P_DEFAULT), w,
              ("H5Ocopy of the clip from '" + r.file + "'").c_str());
        try {
            Handle dst = open_group(dst_clips.get(), clip, w);
            write_mapped_as_data(src.get(), dst.get(), r.where(clip), w);
        } catch (...) {
            H5Ldelete(dst_clips.get(), clip.c_str(), H5P_DEFAULT);
            throw;
        }
        return;
    }

    // Without the wavelet: a new group with the source's creation properties and attributes,
    // then every other member copied one by one (no unreachable space left in the file).
    Handle gcpl = check_id(H5Gget_create_plist(src.get()), w, "H5Gget_create_plist");
    Handle dst = check_id(H5Gcreate2(dst_clips.get(), clip.c_str(), H5P_DEFAULT, gcpl.get(), H5P_DEFAULT), w,
                          "H5Gcreate2");
    try {
        unsigned link_order = 0, attr_order = 0;
        check(H5Pget_link_creation_order(gcpl.get(), &link_order), w, "H5Pget_link_creation_order");
        check(H5Pget_attr_creation_order(gcpl.get(), &attr_order), w, "H5Pget_attr_creation_order");
        copy_attributes(src.get(), dst.get(), (attr_order & H5P_CRT_ORDER_TRACKED) ? H5_INDEX_CRT_ORDER : H5_INDEX_NAME,
                        w);
        const auto names =
            link_names(src.get(), r.where(clip), (link_order & H5P_CRT_ORDER_TRACKED) ? H5_INDEX_CRT_ORDER : H5_INDEX_NAME);
        for (const std::string& name : names) {
            if (std::find(skip.begin(), skip.end(), name) != skip.end()) continue;
            const Where wn = w.in(name);
            H5L_info_t li{};
            check(H5Lget_info(src.get(), name.c_str(), &li, H5P_DEFAULT), wn, "H5Lget_info");
            if (li.type != H5L_TYPE_HARD && li.type != H5L_TYPE_SOFT && li.type != H5L_TYPE_EXTERNAL)
                fail(wn, "cannot copy a user-defined link");
            // H5Ocopy follows a soft or external source link and copies its target as data.
            check(H5Ocopy(src.get(), name.c_str(), dst.get(), name.c_str(), ocpypl.get(), H5P_DEFAULT), wn, "H5Ocopy");
        }
        write_mapped_as_data(src.get(), dst.get(), r.where(clip), w);
        if (compressed)
            write_decoded(from, clip, *compressed, dst.get(), w, m.quats.deflate_level, m.decode_block_frames, !skipped("rotations"),
                          compressed->info.translations && !skipped("translations"));
    } catch (...) {
        dst.reset();
        H5Ldelete(dst_clips.get(), clip.c_str(), H5P_DEFAULT);
        throw;
    }
}

void ArchiveWriter::set_frame_rate(const std::string& clip, double frame_rate) {
    SilenceErrors quiet;
    Impl& m = *impl_;
    const Where w = m.where(clip);
    if (!std::isfinite(frame_rate) || frame_rate <= 0)
        fail(w, "frame_rate must be finite and > 0, got " + num(frame_rate));
    Handle g = m.clip_group(clip);
    if (attr_exists(g.get(), "frame_rate", w)) check(H5Adelete(g.get(), "frame_rate"), w, "H5Adelete('frame_rate')");
    write_scalar_attr<double>(g.get(), "frame_rate", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, frame_rate, w);
}

void ArchiveWriter::create_clip(const std::string& clip, double frame_rate) {
    SilenceErrors quiet;
    Impl& m = *impl_;
    const Where w = m.where(clip);
    check_link_name(clip, w, "clip");
    if (!std::isfinite(frame_rate) || frame_rate <= 0)
        fail(w, "frame_rate must be finite and > 0, got " + num(frame_rate));
    Handle clips = m.clips_group(w);
    if (link_exists(clips.get(), clip, w)) fail(w, "already exists in the archive being written");
    Handle g = check_id(H5Gcreate2(clips.get(), clip.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), w, "H5Gcreate2");
    write_scalar_attr<double>(g.get(), "frame_rate", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, frame_rate, w);
}

void ArchiveWriter::write_compressed(const std::string& clip, std::span<const std::uint8_t> stream, bool translations) {
    SilenceErrors quiet;
    Impl& m = *impl_;
    const Where w = m.where(clip);
    Handle g = m.clip_group(clip);
    for (const char* name : {"rotations", "wavelet"})
        if (link_exists(g.get(), name, w)) fail(w.in(kCompressedName), std::string("the clip holds '") + name +
                                                                          "' (a compressed clip has none; internal error)");
    if (translations && link_exists(g.get(), "translations", w))
        fail(w.in(kCompressedName), "the clip holds 'translations' as well as the stream's (internal error)");
    detail::write_compressed(g.get(), w, stream, translations);
    impl_->wrote(stream.size());
    mark_version_2();  // the archive holds a compressed clip: format_version 2 (io/archive.hpp)
}

void ArchiveWriter::mark_version_2() {
    SilenceErrors quiet;
    Impl& m = *impl_;
    if (m.version_2) return;
    const Where root = m.where();
    Handle a = check_id(H5Aopen(m.file_id(root), "format_version", H5P_DEFAULT), root, "H5Aopen('format_version')");
    const std::int32_t two = 2;
    check(H5Awrite(a.get(), H5T_NATIVE_INT32, &two), root, "H5Awrite('format_version')");
    m.version_2 = true;
}

void ArchiveWriter::link_clip(const std::string& clip, const std::string& file) {
    SilenceErrors quiet;
    Impl& m = *impl_;
    const Where w = m.where(clip);
    check_link_name(clip, w, "clip name");
    Handle clips = m.clips_group(w);
    if (link_exists(clips.get(), clip, w)) fail(w, "already exists in the archive being written (two shards hold it)");
    check(H5Lcreate_external(file.c_str(), ("/clips/" + clip).c_str(), clips.get(), clip.c_str(), H5P_DEFAULT, H5P_DEFAULT),
          w, ("H5Lcreate_external to '" + file + "'").c_str());
    if (std::string_view(file).starts_with(shard_link_prefix(m.dest))) m.links_to_shards = true;
}

void ArchiveWriter::copy_clip_as_stored(const ArchiveReader& from, const std::string& clip) {
    SilenceErrors quiet;
    Impl& m = *impl_;
    const Where w = m.where(clip);
    const ArchiveReader::Impl& r = from.impl();
    Handle src = r.open_clip(clip);  // errors name the source file, a dangling link among them
    const bool compressed = r.compressed(src.get(), clip) != nullptr;
    check_clip_links(src.get(), r.where(clip));
    Handle dst_clips = m.clips_group(w);
    if (link_exists(dst_clips.get(), clip, w)) fail(w, "already exists in the archive being written");
    read_all_datasets(src.get(), "", r.where(clip), 0, {});  // H5Ocopy does not check checksums
    Handle ocpypl = check_id(H5Pcreate(H5P_OBJECT_COPY), w, "H5Pcreate(object copy)");
    check(H5Pset_copy_object(ocpypl.get(), H5O_COPY_EXPAND_EXT_LINK_FLAG | H5O_COPY_EXPAND_SOFT_LINK_FLAG), w,
          "H5Pset_copy_object");
    Handle src_clips = open_group(r.fid.get(), "clips", r.where(clip));
    // The source name may itself be an external link (a sharded archive's clip): H5Ocopy follows it.
    check(H5Ocopy(src_clips.get(), clip.c_str(), dst_clips.get(), clip.c_str(), ocpypl.get(), H5P_DEFAULT), w,
          ("H5Ocopy of the clip from '" + r.file + "'").c_str());
    if (compressed) mark_version_2();
}

template <class T>
void ArchiveWriter::write_dataset(const std::string& clip, const std::string& name, const T* data,
                                  const std::vector<std::size_t>& shape) {
    SilenceErrors quiet;
    const Where w = impl_->where(clip).in(name);
    check_link_name(name, w, "dataset");
    Handle g = impl_->clip_group(clip);
    const std::vector<hsize_t> dims(shape.begin(), shape.end());
    if (element_count(dims, w) > 0 && data == nullptr) fail(w, "no data given for shape " + shape_str(dims));
    create_and_write(g.get(), name, file_type<T>(), native_type<T>(), dims, data, true, w);
}

void ArchiveWriter::write_strings(const std::string& clip, const std::string& name,
                                  const std::vector<std::string>& values) {
    SilenceErrors quiet;
    const Where w = impl_->where(clip).in(name);
    check_link_name(name, w, "dataset");
    for (std::size_t i = 0; i < values.size(); ++i) check_string_value(values[i], w, "string " + num(i));
    Handle g = impl_->clip_group(clip);
    create_strings(g.get(), name, values, w);
}


template <class T>
void ArchiveWriter::write_rotations(const std::string& clip, const QuatArray<T>& q, Precision p) {
    SilenceErrors quiet;
    const Where w = impl_->where(clip).in("rotations");
    if (q.frames < 1 || q.joints < 1)
        fail(w, "expected at least 1 frame and 1 joint, found [" + num(q.frames) + ", " + num(q.joints) + ", 4]");
    check_quats(q, w, "frames");
    Handle g = impl_->clip_group(clip);
    Handle ds = create_dataset(g.get(), "rotations", file_type(p), {q.frames, q.joints, 4}, true,
                               impl_->quats.deflate_level, 0, w, false, impl_->checksums);
    try {
        check(H5Dwrite(ds.get(), native_type<T>(), H5S_ALL, H5S_ALL, H5P_DEFAULT, q.data.data()), w, "H5Dwrite");
    } catch (...) {
        ds.reset();
        H5Ldelete(g.get(), "rotations", H5P_DEFAULT);
        throw;
    }
}

template <class T>
void ArchiveWriter::overwrite_rotations(const std::string& clip, const QuatArray<T>& q) {
    SilenceErrors quiet;
    const Where w = impl_->where(clip).in("rotations");
    check_quats(q, w, "frames");
    Handle ds = impl_->float_dataset(clip, "rotations", "nothing to overwrite");
    Handle space = check_id(H5Dget_space(ds.get()), w, "H5Dget_space");
    const auto dims = extent(space.get(), w);
    const std::vector<hsize_t> want{q.frames, q.joints, 4};
    if (!dims || *dims != want)
        fail(w, "expected shape " + shape_str(want) + " (the new values), found " + extent_str(dims));
    write_quat_rows(ds.get(), 0, q, w);
}

void ArchiveWriter::write_chunks(const std::string& clip, const std::string& name, const ChunkLayout& layout,
                                 const std::vector<EncodedChunk>& chunks) {
    SilenceErrors quiet;
    const Where w = impl_->where(clip).in(name);
    Handle g = impl_->clip_group(clip);
    if (!link_exists(g.get(), name, w)) fail(w, "missing (nothing to overwrite)");
    Handle ds = impl_->own_dataset(g.get(), name, w);
    const ChunkLayout have = layout_of(ds.get(), layout.rows, layout.joints, w, layout.components);
    Handle space = check_id(H5Dget_space(ds.get()), w, "H5Dget_space");
    const auto dims = extent(space.get(), w);
    const std::vector<hsize_t> want{layout.rows, layout.joints, layout.components};
    if (!dims || *dims != want) fail(w, "expected shape " + shape_str(want) + ", found " + extent_str(dims));
    if (!have.direct || have != layout)
        fail(w, "stored differently from the chunks written to it (internal error)");
    for (const EncodedChunk& c : chunks) {
        const hsize_t offset[3] = {c.first_row, 0, 0};
        check(H5Dwrite_chunk(ds.get(), H5P_DEFAULT, 0, offset, c.bytes.size(), c.bytes.data()), w, "H5Dwrite_chunk");
        impl_->wrote(c.bytes.size());
    }
}


void ArchiveWriter::create_rows_dataset(const std::string& clip, const std::string& name,
                                        const std::vector<std::size_t>& shape, Precision p) {
    SilenceErrors quiet;
    const Where w = impl_->where(clip).in(name);
    check_link_name(name, w, "dataset");
    if (shape.empty()) fail(w, "expected at least one dimension");
    Handle g = impl_->clip_group(clip);
    const std::vector<hsize_t> dims(shape.begin(), shape.end());
    create_dataset(g.get(), name, file_type(p), dims, true, impl_->rows_deflate_level(name), 0, w, false, impl_->checksums);
}

ChunkLayout ArchiveWriter::planned_rows_layout(const std::string& name, std::size_t rows, std::size_t joints,
                                               std::size_t components, Precision p) const noexcept {
    return planned_layout(rows, joints, components, p == Precision::f64 ? 8 : 4, true, impl_->rows_deflate_level(name), 0,
                          impl_->deflate_available, impl_->checksums);
}

template <class T>
void ArchiveWriter::write_rows(const std::string& clip, const std::string& name, std::size_t first, const T* data,
                               std::size_t rows) {
    SilenceErrors quiet;
    Handle ds = impl_->float_dataset(clip, name, "create_rows_dataset it first");
    write_rows_raw(ds.get(), first, rows, native_type<T>(), data, impl_->where(clip).in(name));
    Handle space = check_id(H5Dget_space(ds.get()), impl_->where(clip).in(name), "H5Dget_space");
    const auto dims = extent(space.get(), impl_->where(clip).in(name));
    std::size_t row_values = 1;
    if (dims)
        for (std::size_t i = 1; i < dims->size(); ++i) row_values *= std::size_t((*dims)[i]);
    impl_->wrote(rows * row_values * sizeof(T));
}

template <class T>
void ArchiveWriter::overwrite_rotation_frames(const std::string& clip, std::size_t first, const QuatArray<T>& q) {
    SilenceErrors quiet;
    Handle ds = impl_->float_dataset(clip, "rotations", "nothing to overwrite");
    write_quat_rows(ds.get(), first, q, impl_->where(clip).in("rotations"));
    impl_->wrote(q.data.size() * sizeof(T));
}

void ArchiveWriter::create_wavelet(const std::string& clip, const WaveletMeta& meta, std::size_t joints, Precision p) {
    SilenceErrors quiet;
    Impl& m = *impl_;
    const Where wg = m.where(clip).in("wavelet", "group");
    check_wavelet_meta(meta, joints, wg);

    Handle g = m.clip_group(clip);
    if (link_exists(g.get(), "rotations", m.where(clip))) {
        const Where wr = m.where(clip).in("rotations");
        Handle rot = open_dataset(g.get(), "rotations", wr);
        Handle space = check_id(H5Dget_space(rot.get()), wr, "H5Dget_space");
        Handle type = check_id(H5Dget_type(rot.get()), wr, "H5Dget_type");
        const auto dims = extent(space.get(), wr);
        if (dims && dims->size() == 3 && ((*dims)[0] != meta.frames || (*dims)[1] != joints))
            fail(wg, "expected frames and joints of rotations " + shape_str(*dims) + ", found " + num(meta.frames) +
                         " frames and " + num(joints) + " joints");
        const std::size_t size = H5Tget_size(type.get());
        if (H5Tget_class(type.get()) == H5T_FLOAT && (size == 4 || size == 8) &&
            (size == 8) != (p == Precision::f64))
            fail(wg, "expected the precision of rotations (" + std::string(size == 8 ? "float64" : "float32") +
                         "), found " + std::string(precision_name(p)));
    }

    if (link_exists(g.get(), "wavelet", m.where(clip)))
        check(H5Ldelete(g.get(), "wavelet", H5P_DEFAULT), wg, "H5Ldelete (replacing the wavelet group)");
    Handle wgrp = check_id(H5Gcreate2(g.get(), "wavelet", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), wg, "H5Gcreate2");
    try {
        write_string_attr(wgrp.get(), "scheme", std::string(scheme_name(meta.scheme)), wg);
        write_scalar_attr<std::int32_t>(wgrp.get(), "levels", H5T_STD_I32LE, H5T_NATIVE_INT32, meta.levels, wg);
        write_scalar_attr<std::int64_t>(wgrp.get(), "frames", H5T_STD_I64LE, H5T_NATIVE_INT64,
                                        static_cast<std::int64_t>(meta.frames), wg);
        // The same shape rules as the reader, so the writer never produces what it cannot read.
        for (int j = 1; j <= meta.levels + 1; ++j) {
            const int part = j > meta.levels ? 0 : j;  // detail_1 ... detail_<levels>, then coarse
            const std::string name = wavelet_part_name(part);
            create_dataset(wgrp.get(), name, file_type(p), {wavelet_part_rows(meta.frames, meta.levels, part), joints, 4},
                           true, m.quats.deflate_level, 0, m.where(clip).in("wavelet/" + name), m.raw_allocation,
                           m.checksums);
        }
    } catch (...) {
        wgrp.reset();
        H5Ldelete(g.get(), "wavelet", H5P_DEFAULT);
        throw;
    }
}

template <class T>
void ArchiveWriter::write_wavelet_rows(const std::string& clip, int part, std::size_t first, const QuatArray<T>& q) {
    SilenceErrors quiet;
    const std::string name = "wavelet/" + wavelet_part_name(part);
    const Where w = impl_->where(clip).in(name);
    Handle g = impl_->clip_group(clip);
    if (!link_exists(g.get(), "wavelet", impl_->where(clip)))
        fail(impl_->where(clip).in("wavelet", "group"), "missing (create_wavelet it first)");
    Handle wgrp = open_group(g.get(), "wavelet", impl_->where(clip));
    if (!link_exists(wgrp.get(), wavelet_part_name(part), w)) fail(w, "missing (create_wavelet it first)");
    Handle ds = impl_->own_dataset(wgrp.get(), wavelet_part_name(part), w);
    write_quat_rows(ds.get(), first, q, w);
    impl_->wrote(q.data.size() * sizeof(T));
}

template <class T>
void ArchiveWriter::write_wavelet(const std::string& clip, const WaveletArrays<T>& wa, Precision p) {
    SilenceErrors quiet;
    Impl& m = *impl_;
    const Where wg = m.where(clip).in("wavelet", "group");
    const WaveletMeta& meta = wa.meta;
    check_wavelet_meta(meta, wa.coarse.joints, wg);
    if (wa.details.size() != static_cast<std::size_t>(meta.levels))
        fail(wg, "expected " + num(meta.levels) + " detail arrays for levels = " + num(meta.levels) + ", found " +
                     num(wa.details.size()));
    const std::size_t joints = wa.coarse.joints;
    auto check_part = [&](const QuatArray<T>& q, const std::string& name, std::size_t rows) {
        const Where w = m.where(clip).in("wavelet/" + name);
        check_quats(q, w, "rows");
        if (q.joints != joints || joints < 1)
            fail(w, "expected " + num(joints) + " joints (as coarse, at least 1), found " + num(q.joints));
        if (q.frames != rows)
            fail(w, "expected " + num(rows) + (rows == 1 ? " row" : " rows") + " for " + num(meta.frames) +
                        " frames and " + num(meta.levels) + " levels, found " + num(q.frames));
    };
    for (int j = 1; j <= meta.levels; ++j)
        check_part(wa.details[static_cast<std::size_t>(j - 1)], wavelet_part_name(j),
                   wavelet_part_rows(meta.frames, meta.levels, j));
    check_part(wa.coarse, "coarse", wavelet_part_rows(meta.frames, meta.levels, 0));
    create_wavelet(clip, meta, joints, p);
    write_wavelet_rows(clip, 0, 0, wa.coarse);
    for (int j = 1; j <= meta.levels; ++j) write_wavelet_rows(clip, j, 0, wa.details[std::size_t(j - 1)]);
}

void ArchiveWriter::set_raw_allocation(bool on) noexcept { impl_->raw_allocation = on; }
void ArchiveWriter::set_checksums(bool on) noexcept { impl_->checksums = on; }

RawRows ArchiveWriter::raw_rows(const std::string& clip, const std::string& name) {
    SilenceErrors quiet;
    Impl& m = *impl_;
    const Where w = m.where(clip).in(name);
    Handle g = m.clip_group(clip);
    Handle parent;
    std::string leaf = name;
    if (const auto slash = name.find('/'); slash != std::string::npos) {
        parent = open_group(g.get(), name.substr(0, slash), m.where(clip));
        leaf = name.substr(slash + 1);
    }
    const hid_t loc = parent ? parent.get() : g.get();
    if (!link_exists(loc, leaf, w)) fail(w, "missing (internal error)");
    Handle ds = m.own_dataset(loc, leaf, w);
    Handle space = check_id(H5Dget_space(ds.get()), w, "H5Dget_space");
    const auto dims = extent(space.get(), w);
    RawRows r;
    if (!dims || dims->size() != 3 || (*dims)[2] != 4) return r;
    const ChunkLayout l = layout_of(ds.get(), std::size_t((*dims)[0]), std::size_t((*dims)[1]), w);
    if (!l.unfiltered()) return r;
    auto offsets = raw_chunk_offsets(ds.get(), l);
    if (!offsets) return r;  // not allocated as raw_allocation makes it: HDF5 writes it
    if (!m.raw) {
        auto f = std::make_unique<RawFile>();
        f->fd = ::open(m.out->temp().c_str(), O_WRONLY | O_CLOEXEC);
        if (f->fd < 0)
            fail(w, "cannot open the temporary file '" + m.out->temp().string() + "' for writing (" +
                        std::generic_category().message(errno) + ")");
        m.raw = std::move(f);
    }
    r.file = m.raw.get();
    r.rows = l.rows, r.joints = l.joints, r.chunk_rows = l.chunk_rows, r.element_size = l.element_size;
    r.chunk_offsets = std::move(*offsets);
    return r;
}

void ArchiveWriter::commit() {
    SilenceErrors quiet;
    Impl& m = *impl_;
    const Where w = m.where();
    m.file_id(w);  // throws if already committed or not open
    if (m.raw) {  // values written raw: synced and checked here (write errors may surface only now)
        const int fd = std::exchange(m.raw->fd, -1);
        const bool synced = ::fsync(fd) == 0;
        const int err = errno;
        ::close(fd);
        if (!synced) fail(w, "cannot sync the values written to '" + m.out->temp().string() + "' (" +
                                 std::generic_category().message(err) + ")");
    }
    // Strong close degree: this closes anything still open in the file, then the file.
    if (H5Fclose(m.fid.release()) < 0) fail_h5(w, "H5Fclose of the temporary file '" + m.out->temp().string() + "'");
    try {
        m.out->commit();
    } catch (const OptionHint&) {  // a line in pieces: kept whole
        throw;
    } catch (const AtomicFileError& e) {
        throw ArchiveError(e.what());
    }
    if (m.replaces_shards && !m.links_to_shards) {
        // The replaced archive's shards, which nothing links to any more: moved aside in one
        // rename (so no half-removed folder keeps the name), then removed. Best effort: the new
        // archive is committed and complete whatever happens here.
        const fs::path shards = shards_folder(m.dest);
        const fs::path aside =
            m.dest.parent_path() / ("." + m.dest.filename().string() + ".shards.old-" + std::to_string(::getpid()));
        std::error_code ec;
        fs::rename(shards, aside, ec);
        fs::remove_all(ec ? shards : aside, ec);
    }
}

template void ArchiveWriter::write_dataset<float>(const std::string&, const std::string&, const float*,
                                                  const std::vector<std::size_t>&);
template void ArchiveWriter::write_dataset<double>(const std::string&, const std::string&, const double*,
                                                   const std::vector<std::size_t>&);
template void ArchiveWriter::write_dataset<std::int32_t>(const std::string&, const std::string&, const std::int32_t*,
                                                         const std::vector<std::size_t>&);
template void ArchiveWriter::write_dataset<std::int64_t>(const std::string&, const std::string&, const std::int64_t*,
                                                         const std::vector<std::size_t>&);
template void ArchiveWriter::write_rotations<float>(const std::string&, const QuatArray<float>&, Precision);
template void ArchiveWriter::write_rotations<double>(const std::string&, const QuatArray<double>&, Precision);
template void ArchiveWriter::overwrite_rotations<float>(const std::string&, const QuatArray<float>&);
template void ArchiveWriter::overwrite_rotations<double>(const std::string&, const QuatArray<double>&);
template void ArchiveWriter::write_wavelet<float>(const std::string&, const WaveletArrays<float>&, Precision);
template void ArchiveWriter::write_wavelet<double>(const std::string&, const WaveletArrays<double>&, Precision);
template void ArchiveWriter::overwrite_rotation_frames<float>(const std::string&, std::size_t, const QuatArray<float>&);
template void ArchiveWriter::overwrite_rotation_frames<double>(const std::string&, std::size_t, const QuatArray<double>&);
template void ArchiveWriter::write_rows<float>(const std::string&, const std::string&, std::size_t, const float*, std::size_t);
template void ArchiveWriter::write_rows<double>(const std::string&, const std::string&, std::size_t, const double*, std::size_t);
template void ArchiveWriter::write_wavelet_rows<float>(const std::string&, int, std::size_t, const QuatArray<float>&);
template void ArchiveWriter::write_wavelet_rows<double>(const std::string&, int, std::size_t, const QuatArray<double>&);

}  // namespace qlift::io
