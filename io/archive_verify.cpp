// ArchiveReader::verify (io/archive.hpp): every dataset of a clip read whole, so that HDF5 checks
// each chunk's checksum, and a compressed clip's stream decoded.

#include "io/archive_reader_impl.hpp"

#include "io/fletcher32.hpp"
#include "io/hdf5_dataset.hpp"

#include <algorithm>

namespace qlift::io {

using namespace detail;

namespace {

/// Bytes read per H5Dread at most (rounded to whole chunks along the first dimension).
constexpr std::size_t kSlabBytes = std::size_t{16} << 20;
/// Groups nested deeper than this inside a clip are refused (a soft link may loop back).
constexpr int kMaxDepth = 32;

/// The place of the Fletcher-32 filter in a chunked dataset's pipeline, or -1.
int fletcher32_index(hid_t dcpl) {
    if (H5Pget_layout(dcpl) != H5D_CHUNKED) return -1;
    const int n = H5Pget_nfilters(dcpl);
    for (int i = 0; i < n; ++i) {
        unsigned flags = 0, cd[8] = {};
        std::size_t ncd = 8;
        if (H5Pget_filter2(dcpl, unsigned(i), &flags, &ncd, cd, 0, nullptr, nullptr) == H5Z_FILTER_FLETCHER32) return i;
    }
    return -1;
}
bool has_fletcher32(hid_t dcpl) { return fletcher32_index(dcpl) >= 0; }

/// With Fletcher-32 last in the pipeline, its checksum covers the stored bytes: every stored
/// chunk read as it is (H5Dread_chunk, no inflating) and its checksum checked is the check
/// HDF5's read would make, at a fraction of the cost. False if the checksum is not last (then
/// the dataset is read through HDF5).
bool check_stored_chunks(hid_t ds, hid_t dcpl, const Where& w) {
    const int f = fletcher32_index(dcpl);
    if (f < 0 || f + 1 != H5Pget_nfilters(dcpl)) return false;
    Handle space = check_id(H5Dget_space(ds), w, "H5Dget_space");
    hsize_t n = 0;
    check(H5Dget_num_chunks(ds, space.get(), &n), w, "H5Dget_num_chunks");
    std::vector<unsigned char> buf;
    std::vector<hsize_t> offset(std::size_t(std::max(1, H5Sget_simple_extent_ndims(space.get()))));
    for (hsize_t i = 0; i < n; ++i) {
        unsigned mask = 0;
        haddr_t addr = HADDR_UNDEF;
        hsize_t size = 0;
        check(H5Dget_chunk_info(ds, space.get(), i, offset.data(), &mask, &addr, &size), w, "H5Dget_chunk_info");
        if (mask & (1u << f)) continue;  // stored without its checksum (HDF5 skipped the filter)
        buf.resize(std::size_t(size));
        std::uint32_t read_mask = 0;
        check(H5Dread_chunk(ds, H5P_DEFAULT, offset.data(), &read_mask, buf.data()), w, "H5Dread_chunk");
        if (!chunk_checksum_ok(buf.data(), buf.size()))
            fail(w, "checksum mismatch: the stored data is damaged (the chunk at " + num(offset[0]) +
                        " along the first dimension fails its Fletcher-32 checksum)");
    }
    return true;
}

/// Reads the dataset whole, slab by slab along its first dimension, in its own type (no
/// conversion; variable-length data reclaimed after each slab).
void read_whole(hid_t ds, hid_t dcpl, const Where& w) {
    Handle ftype = check_id(H5Dget_type(ds), w, "H5Dget_type");
    Handle mtype = check_id(H5Tget_native_type(ftype.get(), H5T_DIR_DEFAULT), w, "H5Tget_native_type");
    const bool vlen = H5Tdetect_class(mtype.get(), H5T_VLEN) > 0 || H5Tis_variable_str(mtype.get()) > 0;
    const std::size_t element = std::max<std::size_t>(H5Tget_size(mtype.get()), 1);
    Handle space = check_id(H5Dget_space(ds), w, "H5Dget_space");
    const auto dims = extent(space.get(), w);
    if (!dims) return;  // a null dataspace holds nothing
    const std::size_t count = element_count(*dims, w);
    if (count == 0) return;
    check_declared_size(ds, double(count) * double(H5Tget_size(ftype.get())), w);
    std::size_t row_values = 1;
    for (std::size_t i = 1; i < dims->size(); ++i) row_values = checked_mul(row_values, std::size_t((*dims)[i]), w);
    const std::size_t rows = dims->empty() ? 1 : std::size_t((*dims)[0]);
    std::size_t slab_rows = std::max<std::size_t>(1, kSlabBytes / std::max<std::size_t>(1, checked_mul(row_values, element, w)));
    if (H5Pget_layout(dcpl) == H5D_CHUNKED && !dims->empty()) {
        std::vector<hsize_t> chunk(dims->size());
        if (H5Pget_chunk(dcpl, int(chunk.size()), chunk.data()) == int(chunk.size()) && chunk[0] > 0)
            slab_rows = std::max<std::size_t>(1, slab_rows / chunk[0]) * chunk[0];
    }
    slab_rows = std::min(slab_rows, rows);
    check_fits_in_memory(slab_rows, row_values, element, w);
    std::vector<unsigned char> buf(checked_mul(checked_mul(slab_rows, row_values, w), element, w));
    for (std::size_t first = 0; first < rows; first += slab_rows) {
        const std::size_t n = std::min(slab_rows, rows - first);
        Handle file_space = check_id(H5Dget_space(ds), w, "H5Dget_space");
        Handle mem_space = dims->empty() ? check_id(H5Screate(H5S_SCALAR), w, "H5Screate")
                                         : select_rows(file_space.get(), *dims, first, n, w);
        check(H5Dread(ds, mtype.get(), mem_space.get(), dims->empty() ? H5S_ALL : file_space.get(), H5P_DEFAULT,
                      buf.data()),
              w, "H5Dread");
        if (vlen) H5Dvlen_reclaim(mtype.get(), mem_space.get(), H5P_DEFAULT, buf.data());
    }
}

}  // namespace

namespace detail {
void read_all_datasets(hid_t g, const std::string& prefix, const Where& clip_where, int depth,
                       const std::vector<std::string>& skip, std::vector<std::string>* unchecked, std::size_t* count) {
    if (depth > kMaxDepth)
        fail(clip_where.in(prefix, "group"), "nested more than " + num(kMaxDepth) + " groups deep (a link loop?)");
    for (const std::string& name : link_names(g, prefix.empty() ? clip_where : clip_where.in(prefix, "group"))) {
        if (depth == 0 && std::find(skip.begin(), skip.end(), name) != skip.end()) continue;
        const std::string path = prefix.empty() ? name : prefix + "/" + name;
        const Where w = clip_where.in(path);
        H5I_type_t kind{};
        Handle obj = open_object(g, name, w, kind);
        if (kind == H5I_GROUP) {
            read_all_datasets(obj.get(), path, clip_where, depth + 1, skip, unchecked, count);
        } else if (kind == H5I_DATASET) {
            Handle dcpl = check_id(H5Dget_create_plist(obj.get()), w, "H5Dget_create_plist");
            if (unchecked && !has_fletcher32(dcpl.get())) unchecked->push_back(path);
            if (!check_stored_chunks(obj.get(), dcpl.get(), w)) read_whole(obj.get(), dcpl.get(), w);
            if (count) ++*count;
        }
    }
}
}  // namespace detail

ArchiveReader::ClipChecksums ArchiveReader::verify(const std::string& clip) const {
    SilenceErrors quiet;
    const ClipInfo i = info(clip);  // the schema, as every reader checks it
    const Impl& r = *impl_;
    ClipChecksums out;
    {
        Handle g = r.open_clip(clip);
        read_all_datasets(g.get(), "", r.where(clip), 0, {}, &out.unchecked, &out.datasets);
    }
    if (i.compressed) {  // the stream decoded, in frame blocks: the codec's own checks
        const auto s = stream(clip);
        constexpr std::size_t block = std::size_t{1} << 16;
        std::vector<double> translations;
        for (std::size_t first = 0; first < i.frames; first += block) {
            const std::size_t n = std::min(block, i.frames - first);
            std::pair<std::size_t, std::size_t> range;
            try {
                range = s->bytes_for(first, n);
            } catch (const codec::CodecError& e) {
                fail(r.where(clip).in(kCompressedName), e.what());
            }
            const auto [begin, end] = range;
            const std::vector<std::uint8_t> bytes = stream_bytes(clip, begin, end);
            (void)decode_stream<float>(clip, *s, bytes, begin, first, n, i.compressed->translations ? &translations : nullptr);
        }
    }
    return out;
}

}  // namespace qlift::io
