// HDF5 datasets (io/hdf5_dataset.hpp): creation, the hostile-header limits, rows of quaternion
// datasets, the chunk layout direct chunk I/O needs.

#include "io/hdf5_dataset.hpp"

#include <unistd.h>

#include <algorithm>

namespace qlift::io::detail {

bool is_ieee_float(hid_t type) {
    for (hid_t ieee : {H5T_IEEE_F32LE, H5T_IEEE_F32BE, H5T_IEEE_F64LE, H5T_IEEE_F64BE})
        if (H5Tequal(type, ieee) > 0) return true;
    return false;
}

namespace {
/// Chunk shape of about `target` values: the leading dimensions are split into blocks, the
/// trailing ones are covered whole ([min(frames, K), joints, 4] for rotations).
std::vector<hsize_t> chunk_shape(const std::vector<hsize_t>& dims, std::size_t target) {
    std::vector<hsize_t> chunk(dims.size(), 1);
    for (std::size_t i = 0; i < dims.size(); ++i) {
        hsize_t rest = 1;
        for (std::size_t j = i + 1; j < dims.size(); ++j) rest *= dims[j];
        if (rest <= target) {
            chunk[i] = std::clamp<hsize_t>(target / rest, 1, dims[i]);
            // Edge chunks are stored full size: split dimension i into chunks of even size instead,
            // a multiple of 64 (so that blocks of 2^levels frames, levels <= 6, hold whole chunks)
            // — an unfiltered clip of 1.2 chunks then takes 1.2 chunks, not 2.
            if (chunk[i] >= 64 && chunk[i] < dims[i]) {
                const hsize_t n = (dims[i] + chunk[i] - 1) / chunk[i];
                chunk[i] = std::min<hsize_t>(((dims[i] + n - 1) / n + 63) / 64 * 64, dims[i]);
            }
            for (std::size_t j = i + 1; j < dims.size(); ++j) chunk[j] = dims[j];
            break;
        }
    }
    return chunk;
}

/// The chunk shape create_dataset gives, or nothing for contiguous storage (a scalar: HDF5 cannot
/// chunk it). Every other dataset is chunked, for its Fletcher-32 checksum (a filter, and filters
/// need chunks): a small one, or one not to be split, in one chunk of its own shape.
/// Split into chunks (and so compressed where asked): chunked and large, or chunk_rows given.
bool split(std::size_t count, bool chunked, std::size_t chunk_rows) {
    return chunked && (count >= kChunkMinElements || chunk_rows > 0);
}

std::optional<std::vector<hsize_t>> chunk_dims(const std::vector<hsize_t>& dims, std::size_t count, bool chunked,
                                               std::size_t chunk_rows, bool checksum) {
    if (dims.empty()) return std::nullopt;
    if (!split(count, chunked, chunk_rows)) {
        if (!checksum) return std::nullopt;  // contiguous, as before checksums
        std::vector<hsize_t> whole(dims);
        for (hsize_t& d : whole) d = std::max<hsize_t>(d, 1);  // a chunk dimension is at least 1
        return whole;
    }
    std::vector<hsize_t> chunk = chunk_shape(dims, kChunkTargetElements);
    if (chunk_rows > 0) chunk[0] = std::min<hsize_t>(chunk_rows, dims[0]);
    return chunk;
}

}  // namespace

Handle create_dataset(hid_t loc, const std::string& name, hid_t ftype, const std::vector<hsize_t>& dims,
                      bool compress, const Where& w) {
    if (!compress) return create_dataset(loc, name, ftype, dims, false, -1, 0, w);
    return create_dataset(loc, name, ftype, dims, true, int(kDeflateLevel), 0, w);
}

Handle create_dataset(hid_t loc, const std::string& name, hid_t ftype, const std::vector<hsize_t>& dims, bool chunked,
                      int deflate_level, std::size_t chunk_rows, const Where& w, bool allocate_early, bool checksum) {
    if (link_exists(loc, name, w)) fail(w, "already exists");
    Handle space = dims.empty() ? check_id(H5Screate(H5S_SCALAR), w, "H5Screate")
                                : check_id(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr),
                                           w, "H5Screate_simple");
    Handle dcpl = check_id(H5Pcreate(H5P_DATASET_CREATE), w, "H5Pcreate(dataset create)");
    const std::size_t count = element_count(dims, w);
    if (const auto chunk = chunk_dims(dims, count, chunked, chunk_rows, checksum)) {
        check(H5Pset_chunk(dcpl.get(), static_cast<int>(chunk->size()), chunk->data()), w, "H5Pset_chunk");
        const bool deflate = split(count, chunked, chunk_rows) && deflate_level >= 0 && check_tri(H5Zfilter_avail(H5Z_FILTER_DEFLATE), w, "H5Zfilter_avail");
        if (deflate) {
            check(H5Pset_shuffle(dcpl.get()), w, "H5Pset_shuffle");
            check(H5Pset_deflate(dcpl.get(), unsigned(deflate_level)), w, "H5Pset_deflate");
        }
        if (checksum) {
            // Last in the pipeline: the checksum of the bytes stored, checked first on read
            // (docs/archive-format.md#checksums).
            check(H5Pset_fletcher32(dcpl.get()), w, "H5Pset_fletcher32");
        } else if (!deflate && allocate_early) {
            check(H5Pset_alloc_time(dcpl.get(), H5D_ALLOC_TIME_EARLY), w, "H5Pset_alloc_time");
            check(H5Pset_fill_time(dcpl.get(), H5D_FILL_TIME_NEVER), w, "H5Pset_fill_time");
        }
    }
    return check_id(H5Dcreate2(loc, name.c_str(), ftype, space.get(), H5P_DEFAULT, dcpl.get(), H5P_DEFAULT), w,
                    "H5Dcreate2");
}

void create_and_write(hid_t loc, const std::string& name, hid_t ftype, hid_t mtype, const std::vector<hsize_t>& dims,
                      const void* data, bool compress, const Where& w) {
    Handle ds = create_dataset(loc, name, ftype, dims, compress, w);
    try {
        const std::size_t count = element_count(dims, w);
        if (count > 0) {
            // A conversion (variable-length strings always need one) allocates and zeroes
            // buffers of H5Pset_buffer's size, 1 MiB unless told: small datasets (an import
            // writes two per clip) then cost a megabyte of memset each. Sized to the data
            // here (at least one element of either type, 16 bytes for a stored variable-length
            // string), and never above the default.
            Handle dxpl = check_id(H5Pcreate(H5P_DATASET_XFER), w, "H5Pcreate(dataset transfer)");
            const std::size_t element = std::max({H5Tget_size(ftype), H5Tget_size(mtype), std::size_t(16)});
            const std::size_t default_bytes = std::size_t(1) << 20;
            check(H5Pset_buffer(dxpl.get(), std::max(element, std::min(count * element, default_bytes)), nullptr, nullptr),
                  w, "H5Pset_buffer");
            check(H5Dwrite(ds.get(), mtype, H5S_ALL, H5S_ALL, dxpl.get(), data), w, "H5Dwrite");
        }
    } catch (...) {
        ds.reset();
        H5Ldelete(loc, name.c_str(), H5P_DEFAULT);
        throw;
    }
}

void create_strings(hid_t loc, const std::string& name, const std::vector<std::string>& values, const Where& w) {
    std::size_t size = 1;
    for (const std::string& v : values) size = std::max(size, v.size());
    Handle type = check_id(H5Tcopy(H5T_C_S1), w, "H5Tcopy");
    check(H5Tset_size(type.get(), size), w, "H5Tset_size");
    check(H5Tset_strpad(type.get(), H5T_STR_NULLPAD), w, "H5Tset_strpad");
    check(H5Tset_cset(type.get(), H5T_CSET_UTF8), w, "H5Tset_cset");
    std::vector<char> buf(checked_mul(values.size(), size, w), '\0');
    for (std::size_t i = 0; i < values.size(); ++i) std::copy(values[i].begin(), values[i].end(), buf.begin() + std::ptrdiff_t(i * size));
    create_and_write(loc, name, type.get(), type.get(), {hsize_t(values.size())}, buf.data(), false, w);
}

// A header may declare any size (chunked storage need not back it): refuse what this machine
// could never hold instead of dying in the allocator.
void check_fits_in_memory(std::size_t rows, std::size_t joints, std::size_t value_size, const Where& w) {
    const double bytes = double(rows) * double(joints) * 4 * double(value_size);
    const double memory = double(::sysconf(_SC_PHYS_PAGES)) * double(::sysconf(_SC_PAGE_SIZE));
    if (memory > 0 && bytes > memory)
        fail(w, "[" + num(rows) + ", " + num(joints) + ", 4] needs " + num(bytes / double(1ull << 30)) +
                    " GiB, more than this machine's " + num(memory / double(1ull << 30)) + " GiB of memory");
}

// qlift writes every chunk of a dataset; a chunked dataset with unwritten chunks is a header
// declaring more than the file holds (fill values would read as zero quaternions anyway), so
// refuse it before allocating for its declared size.
void check_chunks_written(hid_t ds, const Where& w) {
    Handle dcpl = check_id(H5Dget_create_plist(ds), w, "H5Dget_create_plist");
    if (H5Pget_layout(dcpl.get()) != H5D_CHUNKED) return;
    const int rank = H5Pget_chunk(dcpl.get(), 0, nullptr);
    if (rank <= 0 || rank > 8) return;
    const auto n = static_cast<std::size_t>(rank);
    std::vector<hsize_t> chunk(n), dims(n);
    check(H5Pget_chunk(dcpl.get(), rank, chunk.data()), w, "H5Pget_chunk");
    Handle space = check_id(H5Dget_space(ds), w, "H5Dget_space");
    check(H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr), w, "H5Sget_simple_extent_dims");
    hsize_t expected = 1, written = 0;
    for (int i = 0; i < rank; ++i) {
        if (chunk[std::size_t(i)] == 0) return;
        expected *= (dims[std::size_t(i)] + chunk[std::size_t(i)] - 1) / chunk[std::size_t(i)];
    }
    check(H5Dget_num_chunks(ds, space.get(), &written), w, "H5Dget_num_chunks");
    if (written < expected)
        fail(w, "only " + num(written) + " of its " + num(expected) + " chunks are written (the header declares more data than the file holds)");
}

// A dataset's header may declare more data than its file can hold: refuse it before allocating
// for it. Unfiltered data takes its full size in the file; deflate packs at most 1032 bytes into
// one, so a file of S bytes holds at most about 1032 S of deflated data. Chunks never written
// are refused first (check_chunks_written). Other filters and external storage are not bounded.
void check_declared_size(hid_t ds, double bytes, const Where& w) {
    check_chunks_written(ds, w);
    hsize_t file_size = 0;
    Handle file = check_id(H5Iget_file_id(ds), w, "H5Iget_file_id");
    check(H5Fget_filesize(file.get(), &file_size), w, "H5Fget_filesize");
    Handle dcpl = check_id(H5Dget_create_plist(ds), w, "H5Dget_create_plist");
    const H5D_layout_t layout = H5Pget_layout(dcpl.get());
    if (layout == H5D_VIRTUAL || H5Pget_external_count(dcpl.get()) > 0) return;
    double ratio = 1;
    if (layout == H5D_CHUNKED) {
        const int filters = H5Pget_nfilters(dcpl.get());
        for (int i = 0; i < filters; ++i) {
            unsigned flags = 0, cd[8] = {};
            std::size_t ncd = 8;
            const H5Z_filter_t f = H5Pget_filter2(dcpl.get(), unsigned(i), &flags, &ncd, cd, 0, nullptr, nullptr);
            if (f == H5Z_FILTER_DEFLATE) ratio = 1032;
            else if (f != H5Z_FILTER_SHUFFLE && f != H5Z_FILTER_FLETCHER32) return;
        }
    }
    if (bytes > ratio * double(file_size) + 65536)
        fail(w, "declares " + num(bytes / 1e6) + " MB of data, more than a file of " + num(double(file_size) / 1e6) +
                    " MB can hold" + (ratio > 1 ? " even deflated" : "") + " (a damaged header)");
}

Handle select_rows(hid_t file_space, std::vector<hsize_t> dims, std::size_t first, std::size_t count, const Where& w) {
    std::vector<hsize_t> start(dims.size(), 0);
    start[0] = first;
    dims[0] = count;
    check(H5Sselect_hyperslab(file_space, H5S_SELECT_SET, start.data(), nullptr, dims.data(), nullptr), w,
          "H5Sselect_hyperslab");
    return check_id(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr), w, "H5Screate_simple");
}

QuatDataset open_quat_dataset(hid_t loc, const std::string& name, const Where& w, const char* rows_word) {
    if (!link_exists(loc, name, w)) fail(w, "missing");
    QuatDataset q;
    q.ds = open_dataset(loc, name, w);
    Handle space = check_id(H5Dget_space(q.ds.get()), w, "H5Dget_space");
    const auto dims = extent(space.get(), w);
    if (!dims || dims->size() != 3 || (*dims)[2] != 4)
        fail(w, std::string("expected shape [") + rows_word + ", joints, 4], found " + extent_str(dims));
    Handle type = check_id(H5Dget_type(q.ds.get()), w, "H5Dget_type");
    const std::size_t size = H5Tget_size(type.get());
    if (H5Tget_class(type.get()) != H5T_FLOAT || (size != 4 && size != 8))
        fail(w, "expected float32 or float64, found " + type_str(type.get()));
    if (!is_ieee_float(type.get()))
        fail(w, "expected IEEE 754 float32 or float64, found a " + num(size * 8) +
                    "-bit float with another bit layout (HDF5 converts such types inconsistently)");
    q.precision = size == 8 ? Precision::f64 : Precision::f32;
    if ((*dims)[0] > std::numeric_limits<std::size_t>::max() || (*dims)[1] > std::numeric_limits<std::size_t>::max())
        fail(w, "size overflows");
    q.rows = static_cast<std::size_t>((*dims)[0]);
    q.joints = static_cast<std::size_t>((*dims)[1]);
    check_declared_size(q.ds.get(), double(element_count(*dims, w)) * double(size), w);
    return q;
}

void write_rows_raw(hid_t ds, std::size_t first, std::size_t rows, hid_t mem_type, const void* data, const Where& w) {
    Handle file_space = check_id(H5Dget_space(ds), w, "H5Dget_space");
    const auto dims = extent(file_space.get(), w);
    if (!dims || dims->empty() || first > (*dims)[0] || rows > (*dims)[0] - first)
        fail(w, "cannot hold rows " + num(first) + " to " + num(first + rows) + ": its shape is " + extent_str(dims));
    if (rows == 0) return;
    Handle mem_space = select_rows(file_space.get(), *dims, first, rows, w);
    check(H5Dwrite(ds, mem_type, mem_space.get(), file_space.get(), H5P_DEFAULT, data), w, "H5Dwrite");
}

ChunkLayout planned_layout(std::size_t rows, std::size_t joints, std::size_t components, std::size_t value_size,
                           bool chunked, int deflate_level, std::size_t chunk_rows, bool deflate_available,
                           bool checksum) {
    ChunkLayout l;
    l.rows = rows, l.joints = joints, l.components = components, l.element_size = value_size;
    const auto chunk = chunk_dims({rows, joints, components}, rows * joints * components, chunked, chunk_rows,
                                  checksum);
    if (!chunk || (*chunk)[1] != joints || (*chunk)[2] != components) return l;
    l.chunk_rows = (*chunk)[0];
    if (split(rows * joints * components, chunked, chunk_rows) && deflate_level >= 0 && deflate_available)
        l.shuffle = true, l.deflate_level = deflate_level;
    l.fletcher32 = checksum;
    l.direct = true;
    return l;
}

ChunkLayout layout_of(hid_t ds, std::size_t rows, std::size_t joints, const Where& w, std::size_t components) {
    ChunkLayout l;
    l.rows = rows, l.joints = joints, l.components = components;
    Handle type = check_id(H5Dget_type(ds), w, "H5Dget_type");
    l.element_size = H5Tget_size(type.get());
    if (H5Tget_order(type.get()) != H5T_ORDER_LE) return l;
    Handle dcpl = check_id(H5Dget_create_plist(ds), w, "H5Dget_create_plist");
    if (H5Pget_layout(dcpl.get()) != H5D_CHUNKED) return l;
    hsize_t chunk[3] = {0, 0, 0};
    if (H5Pget_chunk(dcpl.get(), 3, chunk) != 3 || chunk[1] != joints || chunk[2] != components || chunk[0] == 0)
        return l;
    l.chunk_rows = chunk[0];
    const int filters = H5Pget_nfilters(dcpl.get());
    int position = 0;  // shuffle before deflate before fletcher32
    for (int i = 0; i < filters; ++i) {
        unsigned flags = 0, cd[8] = {};
        std::size_t ncd = 8;
        const H5Z_filter_t f = H5Pget_filter2(dcpl.get(), unsigned(i), &flags, &ncd, cd, 0, nullptr, nullptr);
        if (f == H5Z_FILTER_SHUFFLE && position == 0) {
            l.shuffle = true, position = 1;
        } else if (f == H5Z_FILTER_DEFLATE && position < 2 && ncd >= 1) {
            l.deflate_level = int(cd[0]), position = 2;
        } else if (f == H5Z_FILTER_FLETCHER32 && position < 3) {
            l.fletcher32 = true, position = 3;
        } else {
            return l;  // another filter, or another order: let HDF5 apply it
        }
    }
    l.direct = true;
    return l;
}

std::optional<std::vector<std::uint64_t>> raw_chunk_offsets(hid_t ds, const ChunkLayout& l,
                                                            std::optional<std::uint64_t> file_size) {
    const std::uint64_t chunk_bytes = std::uint64_t(l.chunk_rows) * l.row_values() * l.element_size;
    std::vector<std::uint64_t> offsets;
    for (std::size_t row = 0; row < l.rows; row += l.chunk_rows) {
        const hsize_t offset[3] = {row, 0, 0};
        unsigned mask = 0;
        haddr_t addr = HADDR_UNDEF;
        hsize_t size = 0;
        if (H5Dget_chunk_info_by_coord(ds, offset, &mask, &addr, &size) < 0 || addr == HADDR_UNDEF ||
            size != chunk_bytes || mask != 0 || (file_size && (addr > *file_size || size > *file_size - addr)))
            return std::nullopt;
        offsets.push_back(std::uint64_t(addr));
    }
    return offsets;
}

}  // namespace qlift::io::detail
