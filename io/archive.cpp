// The qlift HDF5 archive: see io/archive.hpp for the layout (the contract) and the API.
//
// Implementation notes
// - Every HDF5 identifier is owned by an h5::Handle; every HDF5 call is checked and a failure
//   becomes an ArchiveError "<file>: clip '<clip>', dataset '<dataset>': <message>" carrying the
//   innermost message of the HDF5 error stack. The library's automatic error printing is turned
//   off by an h5::SilenceErrors guard in every public entry point (the previous setting is
//   restored afterwards, so other HDF5 users in the process are not affected).
// - The HDF5 C library of Debian is built without thread safety: one archive object must not
//   be used from two threads at once, and no two archive objects concurrently.
// - Strings (root format, wavelet scheme, string datasets) are variable-length UTF-8, which
//   h5py returns as str.
// - Datasets of at least kChunkMinElements values are chunked ([min(frames, K), joints, 4]
//   with about kChunkTargetElements values per chunk) and compressed with shuffle + deflate
//   level 1; smaller ones are contiguous.

#include "io/archive.hpp"

#include "io/hdf5_handle.hpp"
#include "io/chunks.hpp"
#include "io/interrupt.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <locale>
#include <random>
#include <sstream>
#include <system_error>
#include <type_traits>

namespace qlift::io {

std::string_view precision_name(Precision p) noexcept {
    return p == Precision::f64 ? "float64" : "float32";
}

namespace {

using h5::Handle;
using h5::SilenceErrors;
namespace fs = std::filesystem;

/// Values per chunk of a chunked dataset (256 KiB of float32, 512 KiB of float64: both fit
/// the default 1 MiB chunk cache).
constexpr std::size_t kChunkTargetElements = std::size_t{1} << 16;
/// Datasets smaller than this are stored contiguous and uncompressed.
constexpr std::size_t kChunkMinElements = 4096;
constexpr unsigned kDeflateLevel = 1;

// ---- error reporting ---------------------------------------------------------------------

/// Where a failure happened: the file, and optionally the clip and the dataset (or group).
struct Where {
    std::string file;
    std::string clip;
    std::string object;             ///< dataset (or group) path inside the clip
    const char* kind = "dataset";   ///< "dataset" | "group"

    Where in(std::string obj, const char* k = "dataset") const {
        return Where{file, clip, std::move(obj), k};
    }
};

std::string single_line(std::string s) {
    for (char& c : s)
        if (c == '\n' || c == '\r') c = ' ';
    while (!s.empty() && s.back() == ' ') s.pop_back();
    return s;
}

std::string message(const Where& w, const std::string& what) {
    std::string s = w.file;
    if (!w.clip.empty()) s += ": clip '" + w.clip + "'";
    if (!w.object.empty()) s += std::string(w.clip.empty() ? ": " : ", ") + w.kind + " '" + w.object + "'";
    return single_line(s + ": " + what);
}

[[noreturn]] void fail(const Where& w, const std::string& what) {
    throw ArchiveError(message(w, what));
}

/// The innermost description on the HDF5 error stack (the most specific one), or "".
std::string hdf5_detail() {
    std::string out;
    auto walk = [](unsigned n, const H5E_error2_t* e, void* data) -> herr_t {
        if (n == 0 && e != nullptr && e->desc != nullptr) *static_cast<std::string*>(data) = e->desc;
        return 0;
    };
    H5Ewalk2(H5E_DEFAULT, H5E_WALK_UPWARD, walk, &out);
    return out;
}

/// `text` followed by the HDF5 error stack's description, if any.
std::string with_detail(std::string text) {
    const std::string d = hdf5_detail();
    if (!d.empty()) text += " (HDF5: " + d + ")";
    return text;
}

[[noreturn]] void fail_h5(const Where& w, const std::string& what) { fail(w, with_detail(what + " failed")); }

Handle check_id(hid_t id, const Where& w, const char* what) {
    if (id < 0) fail_h5(w, what);
    return Handle(id);
}
void check(herr_t rc, const Where& w, const char* what) {
    if (rc < 0) fail_h5(w, what);
}
bool check_tri(htri_t rc, const Where& w, const char* what) {
    if (rc < 0) fail_h5(w, what);
    return rc > 0;
}

template <class V>
std::string num(V v) {
    std::ostringstream os;
    os.imbue(std::locale::classic());
    os << v;
    return os.str();
}

std::string shape_str(const std::vector<hsize_t>& dims) {
    std::string s = "[";
    for (std::size_t i = 0; i < dims.size(); ++i) s += (i ? ", " : "") + num(dims[i]);
    return s + "]";
}

/// A short description of a datatype for messages: float32, int64, uint8, string, ...
std::string type_str(hid_t type) {
    const H5T_class_t cls = H5Tget_class(type);
    const std::size_t bits = H5Tget_size(type) * 8;
    switch (cls) {
        case H5T_FLOAT: return "float" + num(bits);
        case H5T_INTEGER: return (H5Tget_sign(type) == H5T_SGN_NONE ? "uint" : "int") + num(bits);
        case H5T_STRING: return H5Tis_variable_str(type) > 0 ? "variable-length string" : "fixed-length string";
        case H5T_COMPOUND: return "compound";
        case H5T_ENUM: return "enum";
        case H5T_ARRAY: return "array";
        case H5T_VLEN: return "variable-length sequence";
        case H5T_REFERENCE: return "reference";
        case H5T_OPAQUE: return "opaque";
        case H5T_BITFIELD: return "bitfield";
        case H5T_TIME: return "time";
        default: return "unknown type";
    }
}

// ---- small helpers -----------------------------------------------------------------------

std::size_t checked_mul(std::size_t a, std::size_t b, const Where& w) {
    if (a != 0 && b > std::numeric_limits<std::size_t>::max() / a) fail(w, "size overflows");
    return a * b;
}

std::size_t element_count(const std::vector<hsize_t>& dims, const Where& w) {
    std::size_t n = 1;
    for (hsize_t d : dims) {
        if (d > std::numeric_limits<std::size_t>::max()) fail(w, "size overflows");
        n = checked_mul(n, static_cast<std::size_t>(d), w);
    }
    return n;
}

/// Clip and dataset names are single link names: no '/', not empty, not ".".
void check_link_name(const std::string& name, const Where& w, const char* what) {
    if (name.empty()) fail(w, std::string(what) + " name is empty");
    if (name == "." || name.find('/') != std::string::npos)
        fail(w, std::string(what) + " name '" + name + "' is not a single HDF5 link name (no '/', not '.')");
    if (name.find('\0') != std::string::npos) fail(w, std::string(what) + " name contains a NUL byte");
}

bool valid_utf8(std::string_view s) {
    std::size_t i = 0;
    while (i < s.size()) {
        const auto c = static_cast<unsigned char>(s[i]);
        std::size_t len = 0;
        std::uint32_t cp = 0;
        if (c < 0x80) { ++i; continue; }
        if ((c >> 5) == 0x6) { len = 2; cp = c & 0x1F; }
        else if ((c >> 4) == 0xE) { len = 3; cp = c & 0x0F; }
        else if ((c >> 3) == 0x1E) { len = 4; cp = c & 0x07; }
        else return false;
        if (i + len > s.size()) return false;
        for (std::size_t k = 1; k < len; ++k) {
            const auto cc = static_cast<unsigned char>(s[i + k]);
            if ((cc >> 6) != 0x2) return false;
            cp = (cp << 6) | (cc & 0x3F);
        }
        if ((len == 2 && cp < 0x80) || (len == 3 && cp < 0x800) || (len == 4 && cp < 0x10000) ||
            cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF))
            return false;
        i += len;
    }
    return true;
}

void check_string_value(const std::string& s, const Where& w, const std::string& what) {
    if (s.find('\0') != std::string::npos) fail(w, what + " contains a NUL byte");
    if (!valid_utf8(s)) fail(w, what + " is not valid UTF-8");
}

bool link_exists(hid_t loc, const std::string& name, const Where& w) {
    return check_tri(H5Lexists(loc, name.c_str(), H5P_DEFAULT), w, ("H5Lexists('" + name + "')").c_str());
}

bool attr_exists(hid_t obj, const char* name, const Where& w) {
    return check_tri(H5Aexists(obj, name), w, (std::string("H5Aexists('") + name + "')").c_str());
}

/// Opens the object at `name` (group or dataset) and returns it with its kind.
Handle open_object(hid_t loc, const std::string& name, const Where& w, H5I_type_t& kind) {
    Handle h = check_id(H5Oopen(loc, name.c_str(), H5P_DEFAULT), w, ("H5Oopen('" + name + "')").c_str());
    kind = H5Iget_type(h.get());
    return h;
}

const char* kind_str(H5I_type_t kind) {
    switch (kind) {
        case H5I_GROUP: return "a group";
        case H5I_DATASET: return "a dataset";
        case H5I_DATATYPE: return "a committed datatype";
        default: return "an object of another kind";
    }
}

Handle open_group(hid_t loc, const std::string& name, const Where& w) {
    H5I_type_t kind{};
    Handle h = open_object(loc, name, w, kind);
    if (kind != H5I_GROUP) fail(w, "expected '" + name + "' to be a group, found " + kind_str(kind));
    return h;
}

Handle open_dataset(hid_t loc, const std::string& name, const Where& w) {
    H5I_type_t kind{};
    Handle h = open_object(loc, name, w, kind);
    if (kind != H5I_DATASET) fail(w, std::string("expected a dataset, found ") + kind_str(kind));
    return h;
}

/// Names of the links of a group, in the order of `index` (ascending).
std::vector<std::string> link_names(hid_t group, const Where& w, H5_index_t index = H5_INDEX_NAME) {
    H5G_info_t gi{};
    check(H5Gget_info(group, &gi), w, "H5Gget_info");
    std::vector<std::string> names;
    names.reserve(static_cast<std::size_t>(gi.nlinks));
    for (hsize_t i = 0; i < gi.nlinks; ++i) {
        const ssize_t n = H5Lget_name_by_idx(group, ".", index, H5_ITER_INC, i, nullptr, 0, H5P_DEFAULT);
        if (n < 0) fail_h5(w, "H5Lget_name_by_idx");
        std::string s(static_cast<std::size_t>(n) + 1, '\0');
        if (H5Lget_name_by_idx(group, ".", index, H5_ITER_INC, i, s.data(), s.size(), H5P_DEFAULT) < 0)
            fail_h5(w, "H5Lget_name_by_idx");
        s.resize(static_cast<std::size_t>(n));
        names.push_back(std::move(s));
    }
    return names;
}

/// Dimensions of a dataspace; nullopt for a null dataspace, {} for a scalar.
std::optional<std::vector<hsize_t>> extent(hid_t space, const Where& w) {
    const H5S_class_t cls = H5Sget_simple_extent_type(space);
    if (cls == H5S_NO_CLASS) fail_h5(w, "H5Sget_simple_extent_type");
    if (cls == H5S_NULL) return std::nullopt;
    const int rank = H5Sget_simple_extent_ndims(space);
    if (rank < 0) fail_h5(w, "H5Sget_simple_extent_ndims");
    std::vector<hsize_t> dims(static_cast<std::size_t>(rank));
    if (rank > 0 && H5Sget_simple_extent_dims(space, dims.data(), nullptr) < 0)
        fail_h5(w, "H5Sget_simple_extent_dims");
    return dims;
}

std::string extent_str(const std::optional<std::vector<hsize_t>>& dims) {
    if (!dims) return "an empty (null) dataspace";
    if (dims->empty()) return "a scalar";
    return shape_str(*dims);
}

hid_t file_access_plist(const Where& w, Handle& holder, bool strong_close) {
    holder = check_id(H5Pcreate(H5P_FILE_ACCESS), w, "H5Pcreate(file access)");
    if (strong_close) check(H5Pset_fclose_degree(holder.get(), H5F_CLOSE_STRONG), w, "H5Pset_fclose_degree");
#if H5_VERSION_GE(1, 12, 1) || (H5_VERS_MAJOR == 1 && H5_VERS_MINOR == 10 && H5_VERS_RELEASE >= 7)
    // Lock as usual, but do not fail on file systems without locking support.
    check(H5Pset_file_locking(holder.get(), true, true), w, "H5Pset_file_locking");
#endif
    return holder.get();
}

// ---- attributes --------------------------------------------------------------------------

struct OpenAttr {
    Handle attr;
    Handle type;
    H5T_class_t cls = H5T_NO_CLASS;
};

/// Opens an attribute holding exactly one value (a scalar or a one-element array).
OpenAttr open_single_attr(hid_t obj, const char* name, const Where& w) {
    const std::string a = std::string("attribute '") + name + "'";
    OpenAttr r;
    r.attr = check_id(H5Aopen(obj, name, H5P_DEFAULT), w, ("H5Aopen(" + a + ")").c_str());
    r.type = check_id(H5Aget_type(r.attr.get()), w, ("H5Aget_type(" + a + ")").c_str());
    r.cls = H5Tget_class(r.type.get());
    if (r.cls == H5T_NO_CLASS) fail_h5(w, "H5Tget_class(" + a + ")");
    Handle space = check_id(H5Aget_space(r.attr.get()), w, ("H5Aget_space(" + a + ")").c_str());
    const auto dims = extent(space.get(), w);
    if (!dims || H5Sget_simple_extent_npoints(space.get()) != 1)
        fail(w, a + ": expected a single value, found " + extent_str(dims));
    return r;
}

double read_real_attr(hid_t obj, const char* name, const Where& w) {
    OpenAttr a = open_single_attr(obj, name, w);
    if (a.cls != H5T_FLOAT && a.cls != H5T_INTEGER)
        fail(w, std::string("attribute '") + name + "': expected a number, found " + type_str(a.type.get()));
    double v = 0;
    check(H5Aread(a.attr.get(), H5T_NATIVE_DOUBLE, &v), w, (std::string("H5Aread('") + name + "')").c_str());
    return v;
}

std::int64_t read_int_attr(hid_t obj, const char* name, const Where& w) {
    OpenAttr a = open_single_attr(obj, name, w);
    if (a.cls != H5T_INTEGER)
        fail(w, std::string("attribute '") + name + "': expected an integer, found " + type_str(a.type.get()));
    std::int64_t v = 0;
    check(H5Aread(a.attr.get(), H5T_NATIVE_INT64, &v), w, (std::string("H5Aread('") + name + "')").c_str());
    return v;
}

/// Reads a string attribute, fixed- or variable-length, in any character set.
/// Returns nullopt if the attribute is not a string.
std::optional<std::string> read_string_attr(hid_t obj, const char* name, const Where& w) {
    const StallGuard guard("reading a string attribute");
    OpenAttr a = open_single_attr(obj, name, w);
    if (a.cls != H5T_STRING) return std::nullopt;
    const std::string what = std::string("H5Aread('") + name + "')";
    const htri_t is_var = H5Tis_variable_str(a.type.get());
    if (is_var < 0) fail_h5(w, "H5Tis_variable_str");
    if (is_var > 0) {
        Handle mem = check_id(H5Tcopy(H5T_C_S1), w, "H5Tcopy");
        check(H5Tset_size(mem.get(), H5T_VARIABLE), w, "H5Tset_size");
        check(H5Tset_cset(mem.get(), H5Tget_cset(a.type.get())), w, "H5Tset_cset");
        char* p = nullptr;
        check(H5Aread(a.attr.get(), mem.get(), &p), w, what.c_str());
        std::string s = p != nullptr ? std::string(p) : std::string();
        if (p != nullptr) H5free_memory(p);
        return s;
    }
    const std::size_t size = H5Tget_size(a.type.get());
    if (size == 0) fail_h5(w, "H5Tget_size");
    std::string buf(size, '\0');
    check(H5Aread(a.attr.get(), a.type.get(), buf.data()), w, what.c_str());
    if (const auto nul = buf.find('\0'); nul != std::string::npos) buf.resize(nul);
    if (H5Tget_strpad(a.type.get()) == H5T_STR_SPACEPAD)
        while (!buf.empty() && buf.back() == ' ') buf.pop_back();
    return buf;
}

Handle utf8_string_type(const Where& w) {
    Handle t = check_id(H5Tcopy(H5T_C_S1), w, "H5Tcopy");
    check(H5Tset_size(t.get(), H5T_VARIABLE), w, "H5Tset_size");
    check(H5Tset_cset(t.get(), H5T_CSET_UTF8), w, "H5Tset_cset");
    return t;
}

void write_string_attr(hid_t obj, const char* name, const std::string& value, const Where& w) {
    check_string_value(value, w, std::string("attribute '") + name + "'");
    Handle type = utf8_string_type(w);
    Handle space = check_id(H5Screate(H5S_SCALAR), w, "H5Screate");
    Handle attr = check_id(H5Acreate2(obj, name, type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT), w,
                           (std::string("H5Acreate2('") + name + "')").c_str());
    const char* p = value.c_str();
    check(H5Awrite(attr.get(), type.get(), &p), w, (std::string("H5Awrite('") + name + "')").c_str());
}

template <class V>
void write_scalar_attr(hid_t obj, const char* name, hid_t file_type, hid_t mem_type, V value, const Where& w) {
    Handle space = check_id(H5Screate(H5S_SCALAR), w, "H5Screate");
    Handle attr = check_id(H5Acreate2(obj, name, file_type, space.get(), H5P_DEFAULT, H5P_DEFAULT), w,
                           (std::string("H5Acreate2('") + name + "')").c_str());
    check(H5Awrite(attr.get(), mem_type, &value), w, (std::string("H5Awrite('") + name + "')").c_str());
}

/// Releases the variable-length parts of a buffer read with `type` (a no-op without any).
void reclaim(hid_t type, hid_t space, void* buf) noexcept {
#if H5_VERSION_GE(1, 12, 0)
    H5Treclaim(type, space, H5P_DEFAULT, buf);
#else
    H5Dvlen_reclaim(type, space, H5P_DEFAULT, buf);
#endif
}

/// Copies every attribute of `src` onto `dst` (same name, datatype, dataspace and values).
void copy_attributes(hid_t src, hid_t dst, H5_index_t index, const Where& w) {
    struct Collect {
        std::vector<std::string> names;
        bool failed = false;
    } collect;
    auto cb = [](hid_t, const char* name, const H5A_info_t*, void* data) -> herr_t {
        auto* c = static_cast<Collect*>(data);
        try {
            c->names.emplace_back(name);
        } catch (...) {
            c->failed = true;
            return -1;
        }
        return 0;
    };
    hsize_t idx = 0;
    if (H5Aiterate2(src, index, H5_ITER_INC, &idx, cb, &collect) < 0 || collect.failed)
        fail_h5(w, "H5Aiterate2 (listing the attributes)");

    for (const std::string& name : collect.names) {
        const std::string a = "attribute '" + name + "'";
        Handle attr = check_id(H5Aopen(src, name.c_str(), H5P_DEFAULT), w, ("H5Aopen(" + a + ")").c_str());
        Handle type = check_id(H5Aget_type(attr.get()), w, ("H5Aget_type(" + a + ")").c_str());
        Handle space = check_id(H5Aget_space(attr.get()), w, ("H5Aget_space(" + a + ")").c_str());
        if (check_tri(H5Tdetect_class(type.get(), H5T_REFERENCE), w, "H5Tdetect_class"))
            fail(w, a + " holds object references, which cannot be copied to another file");
        // A committed datatype lives in the source file: use a transient copy of it.
        if (check_tri(H5Tcommitted(type.get()), w, "H5Tcommitted"))
            type = check_id(H5Tcopy(type.get()), w, "H5Tcopy");
        Handle acpl = check_id(H5Aget_create_plist(attr.get()), w, "H5Aget_create_plist");
        Handle out = check_id(H5Acreate2(dst, name.c_str(), type.get(), space.get(), acpl.get(), H5P_DEFAULT), w,
                              ("H5Acreate2(" + a + ")").c_str());
        const hssize_t points = H5Sget_simple_extent_npoints(space.get());
        if (points < 0) fail_h5(w, "H5Sget_simple_extent_npoints(" + a + ")");
        const std::size_t size = H5Tget_size(type.get());
        if (size == 0) fail_h5(w, "H5Tget_size(" + a + ")");
        if (points == 0) continue;
        // The type from H5Aget_type is a memory type, so the values move through unconverted.
        std::vector<unsigned char> buf(checked_mul(static_cast<std::size_t>(points), size, w));
        {
            const StallGuard guard("copying an attribute");
            check(H5Aread(attr.get(), type.get(), buf.data()), w, ("H5Aread(" + a + ")").c_str());
        }
        const herr_t rc = H5Awrite(out.get(), type.get(), buf.data());
        reclaim(type.get(), space.get(), buf.data());
        check(rc, w, ("H5Awrite(" + a + ")").c_str());
    }
}

// ---- datasets ----------------------------------------------------------------------------

template <class T> hid_t native_type();
template <> hid_t native_type<float>() { return H5T_NATIVE_FLOAT; }
template <> hid_t native_type<double>() { return H5T_NATIVE_DOUBLE; }
template <> hid_t native_type<std::int32_t>() { return H5T_NATIVE_INT32; }
template <> hid_t native_type<std::int64_t>() { return H5T_NATIVE_INT64; }

template <class T> hid_t file_type();
template <> hid_t file_type<float>() { return H5T_IEEE_F32LE; }
template <> hid_t file_type<double>() { return H5T_IEEE_F64LE; }
template <> hid_t file_type<std::int32_t>() { return H5T_STD_I32LE; }
template <> hid_t file_type<std::int64_t>() { return H5T_STD_I64LE; }

hid_t file_type(Precision p) { return p == Precision::f64 ? H5T_IEEE_F64LE : H5T_IEEE_F32LE; }

/// True for the four IEEE 754 binary32/binary64 types (either byte order). A float type of the
/// same size with other fields (exponent position, normalization, padding) is not one of them.
bool is_ieee_float(hid_t type) {
    for (hid_t ieee : {H5T_IEEE_F32LE, H5T_IEEE_F32BE, H5T_IEEE_F64LE, H5T_IEEE_F64BE})
        if (H5Tequal(type, ieee) > 0) return true;
    return false;
}

/// Chunk shape of about `target` values: the leading dimensions are split into blocks, the
/// trailing ones are covered whole ([min(frames, K), joints, 4] for rotations).
std::vector<hsize_t> chunk_shape(const std::vector<hsize_t>& dims, std::size_t target) {
    std::vector<hsize_t> chunk(dims.size(), 1);
    for (std::size_t i = 0; i < dims.size(); ++i) {
        hsize_t rest = 1;
        for (std::size_t j = i + 1; j < dims.size(); ++j) rest *= dims[j];
        if (rest <= target) {
            chunk[i] = std::clamp<hsize_t>(target / rest, 1, dims[i]);
            for (std::size_t j = i + 1; j < dims.size(); ++j) chunk[j] = dims[j];
            break;
        }
    }
    return chunk;
}

/// Creates a dataset; `compress` allows chunked, shuffled, deflated storage for large ones.
Handle create_dataset(hid_t loc, const std::string& name, hid_t ftype, const std::vector<hsize_t>& dims,
                      bool compress, const Where& w) {
    if (link_exists(loc, name, w)) fail(w, "already exists");
    Handle space = dims.empty() ? check_id(H5Screate(H5S_SCALAR), w, "H5Screate")
                                : check_id(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr),
                                           w, "H5Screate_simple");
    Handle dcpl = check_id(H5Pcreate(H5P_DATASET_CREATE), w, "H5Pcreate(dataset create)");
    const std::size_t count = element_count(dims, w);
    if (compress && !dims.empty() && count >= kChunkMinElements) {
        const std::vector<hsize_t> chunk = chunk_shape(dims, kChunkTargetElements);
        check(H5Pset_chunk(dcpl.get(), static_cast<int>(chunk.size()), chunk.data()), w, "H5Pset_chunk");
        if (check_tri(H5Zfilter_avail(H5Z_FILTER_DEFLATE), w, "H5Zfilter_avail")) {
            check(H5Pset_shuffle(dcpl.get()), w, "H5Pset_shuffle");
            check(H5Pset_deflate(dcpl.get(), kDeflateLevel), w, "H5Pset_deflate");
        }
    }
    return check_id(H5Dcreate2(loc, name.c_str(), ftype, space.get(), H5P_DEFAULT, dcpl.get(), H5P_DEFAULT), w,
                    "H5Dcreate2");
}

/// Creates a dataset and writes it; on failure the half-made dataset is unlinked again.
void create_and_write(hid_t loc, const std::string& name, hid_t ftype, hid_t mtype, const std::vector<hsize_t>& dims,
                      const void* data, bool compress, const Where& w) {
    Handle ds = create_dataset(loc, name, ftype, dims, compress, w);
    try {
        if (element_count(dims, w) > 0)
            check(H5Dwrite(ds.get(), mtype, H5S_ALL, H5S_ALL, H5P_DEFAULT, data), w, "H5Dwrite");
    } catch (...) {
        ds.reset();
        H5Ldelete(loc, name.c_str(), H5P_DEFAULT);
        throw;
    }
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

/// Selects rows [first, first + count) (along the first dimension) of a dataset of shape `dims`
/// in its file space, and returns the matching memory space.
Handle select_rows(hid_t file_space, std::vector<hsize_t> dims, std::size_t first, std::size_t count, const Where& w) {
    std::vector<hsize_t> start(dims.size(), 0);
    start[0] = first;
    dims[0] = count;
    check(H5Sselect_hyperslab(file_space, H5S_SELECT_SET, start.data(), nullptr, dims.data(), nullptr), w,
          "H5Sselect_hyperslab");
    return check_id(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr), w, "H5Screate_simple");
}

/// An opened dataset of quaternions [n, joints, 4] in float32 or float64.
struct QuatDataset {
    Handle ds;
    std::size_t rows = 0;
    std::size_t joints = 0;
    Precision precision = Precision::f32;
};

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

const char* const kComponent[4] = {"w", "x", "y", "z"};

/// Throws at the first quaternion holding a non-finite value (rows are called `row_word`;
/// q's row 0 is row `first_row` of its dataset).
template <class T>
void check_finite(const QuatArray<T>& q, const Where& w, const char* row_word, std::size_t first_row = 0) {
    const T* p = q.data.data();
    for (std::size_t f = 0; f < q.frames; ++f)
        for (std::size_t j = 0; j < q.joints; ++j, p += 4)
            for (int c = 0; c < 4; ++c)
                if (!std::isfinite(p[c]))
                    fail(w, std::string("non-finite value at ") + row_word + " " + num(first_row + f) + ", joint " + num(j) +
                                " (" + kComponent[c] + " = " + num(p[c]) + ")");
}

// ---- clips -------------------------------------------------------------------------------

struct WaveletLayout {
    WaveletMeta meta;
    QuatDataset coarse;
    std::vector<QuatDataset> details;
};

}  // namespace

void skip_hdf5_cleanup_at_exit() noexcept { H5dont_atexit(); }

// ==== ArchiveReader ========================================================================

struct ArchiveReader::Impl {
    fs::path path;
    std::string file;  ///< path as shown in messages
    Handle fid;

    Where where(const std::string& clip = {}) const { return Where{file, clip, {}, "dataset"}; }

    std::vector<std::string> clip_names() const {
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

    Handle open_clip(const std::string& clip) const {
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

    QuatDataset open_rotations(hid_t clip_group, const std::string& clip) const {
        const Where w = where(clip).in("rotations");
        QuatDataset q = open_quat_dataset(clip_group, "rotations", w, "frames");
        if (q.rows < 1 || q.joints < 1)
            fail(w, "expected at least 1 frame and 1 joint, found shape [" + num(q.rows) + ", " + num(q.joints) + ", 4]");
        return q;
    }

    double frame_rate(hid_t clip_group, const QuatDataset& rot, const std::string& clip) const {
        Where w = where(clip);
        double rate = 0;
        if (attr_exists(clip_group, "frame_rate", w)) {
            rate = read_real_attr(clip_group, "frame_rate", w);
        } else if (attr_exists(rot.ds.get(), "frame_rate", w.in("rotations"))) {
            w = w.in("rotations");
            rate = read_real_attr(rot.ds.get(), "frame_rate", w);
        } else {
            fail(w, "attribute 'frame_rate' missing (expected a float64 attribute on the clip group)");
        }
        if (!std::isfinite(rate) || rate <= 0)
            fail(w, "attribute 'frame_rate': expected a finite value > 0, found " + num(rate));
        return rate;
    }

    WaveletLayout open_wavelet(hid_t clip_group, const QuatDataset& rot, const std::string& clip) const {
        const Where wg = where(clip).in("wavelet", "group");
        Handle g = open_group(clip_group, "wavelet", where(clip));
        WaveletLayout out;

        const auto scheme = read_string_attr_required(g.get(), "scheme", wg);
        out.meta.scheme = scheme;
        const std::int64_t levels = read_int_attr_required(g.get(), "levels", wg);
        if (levels < 1 || levels > std::numeric_limits<int>::max())
            fail(wg, "attribute 'levels': expected an integer >= 1, found " + num(levels));
        out.meta.levels = static_cast<int>(levels);
        const std::int64_t frames = read_int_attr_required(g.get(), "frames", wg);
        if (frames < 1) fail(wg, "attribute 'frames': expected an integer >= 1, found " + num(frames));
        if (static_cast<std::uint64_t>(frames) != rot.rows)
            fail(wg, "attribute 'frames': expected " + num(rot.rows) + " (the frames of rotations), found " +
                         num(frames));
        out.meta.frames = static_cast<std::size_t>(frames);

        auto open_part = [&](const std::string& name, std::size_t expected_rows, const std::string& why) {
            const Where w = where(clip).in("wavelet/" + name);
            QuatDataset q = open_quat_dataset(g.get(), name, w, "n");
            if (q.joints != rot.joints)
                fail(w, "expected " + num(rot.joints) + " joints (as rotations), found shape [" + num(q.rows) +
                            ", " + num(q.joints) + ", 4]");
            if (q.precision != rot.precision)
                fail(w, std::string("expected ") + std::string(precision_name(rot.precision)) +
                            " (the precision of rotations), found " + std::string(precision_name(q.precision)));
            if (q.rows != expected_rows)
                fail(w, "expected " + num(expected_rows) + (expected_rows == 1 ? " row" : " rows") + " (" + why +
                            "), found shape [" + num(q.rows) + ", " + num(q.joints) + ", 4]");
            return q;
        };
        std::size_t n = out.meta.frames;
        for (int j = 1; j <= out.meta.levels; ++j) {
            const std::string why = "floor(" + num(n) + " / 2) for level " + num(j) + " of " + num(out.meta.frames) +
                                    " frames";
            out.details.push_back(open_part("detail_" + num(j), n / 2, why));
            n = n - n / 2;
        }
        out.coarse = open_part("coarse", n,
                               "the length after " + num(out.meta.levels) + " levels of " + num(out.meta.frames) +
                                   " frames");
        return out;
    }

    WaveletLayout required_wavelet(hid_t clip_group, const std::string& clip) const {
        const QuatDataset rot = open_rotations(clip_group, clip);
        if (!link_exists(clip_group, "wavelet", where(clip)))
            fail(where(clip).in("wavelet", "group"), "missing (the clip has no wavelet decomposition)");
        return open_wavelet(clip_group, rot, clip);
    }

    static std::string read_string_attr_required(hid_t obj, const char* name, const Where& w) {
        if (!attr_exists(obj, name, w)) fail(w, std::string("attribute '") + name + "' missing (expected a string)");
        auto s = read_string_attr(obj, name, w);
        if (!s) {
            OpenAttr a = open_single_attr(obj, name, w);
            fail(w, std::string("attribute '") + name + "': expected a string, found " + type_str(a.type.get()));
        }
        return *s;
    }
    static std::int64_t read_int_attr_required(hid_t obj, const char* name, const Where& w) {
        if (!attr_exists(obj, name, w)) fail(w, std::string("attribute '") + name + "' missing (expected an integer)");
        return read_int_attr(obj, name, w);
    }
};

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
    if (version != 1)
        fail(w, "unsupported format_version " + num(version) + " (this build reads format_version 1)");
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
}  // namespace

std::vector<std::string> ArchiveReader::clips() const {
    SilenceErrors quiet;
    return reader_impl(impl_).clip_names();
}

ClipInfo ArchiveReader::info(const std::string& clip) const {
    SilenceErrors quiet;
    const Impl& r = reader_impl(impl_);
    Handle g = r.open_clip(clip);
    const QuatDataset rot = r.open_rotations(g.get(), clip);
    ClipInfo out;
    out.name = clip;
    out.frames = rot.rows;
    out.joints = rot.joints;
    out.precision = rot.precision;
    out.frame_rate = r.frame_rate(g.get(), rot, clip);
    if (link_exists(g.get(), "wavelet", r.where(clip))) out.wavelet = r.open_wavelet(g.get(), rot, clip).meta;
    return out;
}

namespace {
// What direct chunk writing needs to know of a [rows, joints, 4] dataset (io/chunks.hpp).
ChunkLayout layout_of(hid_t ds, std::size_t rows, std::size_t joints, const Where& w) {
    ChunkLayout l;
    l.rows = rows, l.joints = joints;
    Handle type = check_id(H5Dget_type(ds), w, "H5Dget_type");
    l.element_size = H5Tget_size(type.get());
    if (H5Tget_order(type.get()) != H5T_ORDER_LE) return l;
    Handle dcpl = check_id(H5Dget_create_plist(ds), w, "H5Dget_create_plist");
    if (H5Pget_layout(dcpl.get()) != H5D_CHUNKED) return l;
    hsize_t chunk[3] = {0, 0, 0};
    if (H5Pget_chunk(dcpl.get(), 3, chunk) != 3 || chunk[1] != joints || chunk[2] != 4 || chunk[0] == 0) return l;
    l.chunk_rows = chunk[0];
    const int filters = H5Pget_nfilters(dcpl.get());
    int position = 0;  // shuffle must come before deflate
    for (int i = 0; i < filters; ++i) {
        unsigned flags = 0, cd[8] = {};
        std::size_t ncd = 8;
        const H5Z_filter_t f = H5Pget_filter2(dcpl.get(), unsigned(i), &flags, &ncd, cd, 0, nullptr, nullptr);
        if (f == H5Z_FILTER_SHUFFLE && position == 0) {
            l.shuffle = true, position = 1;
        } else if (f == H5Z_FILTER_DEFLATE && position < 2 && ncd >= 1) {
            l.deflate_level = int(cd[0]), position = 2;
        } else {
            return l;  // another filter, or another order: let HDF5 apply it
        }
    }
    l.direct = true;
    return l;
}
}  // namespace

ChunkLayout ArchiveReader::rotations_layout(const std::string& clip) const {
    SilenceErrors quiet;
    const Impl& r = reader_impl(impl_);
    Handle g = r.open_clip(clip);
    const QuatDataset rot = r.open_rotations(g.get(), clip);
    return layout_of(rot.ds.get(), rot.rows, rot.joints, r.where(clip).in("rotations"));
}

template <class T>
QuatArray<T> ArchiveReader::rotations(const std::string& clip, std::size_t* off_unit) const {
    SilenceErrors quiet;
    const Impl& r = reader_impl(impl_);
    Handle g = r.open_clip(clip);
    const QuatDataset rot = r.open_rotations(g.get(), clip);
    QuatArray<T> q = read_quats<T>(rot, r.where(clip).in("rotations"));
    check_rotations(clip, q, off_unit);
    return q;
}

template <class T>
void ArchiveReader::check_rotations(const std::string& clip, const QuatArray<T>& q, std::size_t* off_unit,
                                    std::size_t first_frame, std::size_t rows_first, std::size_t rows_count) const {
    const Where w = reader_impl(impl_).where(clip).in("rotations");
    const std::size_t rows_end = rows_first + std::min(rows_count, q.frames - std::min(rows_first, q.frames));
    for (std::size_t f = rows_first; f < rows_end; ++f) {
        const T* p = q.data.data() + f * q.joints * 4;
        for (std::size_t j = 0; j < q.joints; ++j, p += 4) {
            for (int c = 0; c < 4; ++c)
                if (!std::isfinite(p[c]))
                    fail(w, "non-finite value at frame " + num(first_frame + f) + ", joint " + num(j) + " (" +
                                kComponent[c] + " = " + num(p[c]) + ")");
            const double n2 = double(p[0]) * double(p[0]) + double(p[1]) * double(p[1]) +
                              double(p[2]) * double(p[2]) + double(p[3]) * double(p[3]);
            const double norm = std::sqrt(n2);
            if (std::abs(norm - 1.0) <= unit_tolerance) continue;
            if (off_unit && norm >= 1e-6) {
                ++*off_unit;
                continue;
            }
            fail(w, "quaternion at frame " + num(first_frame + f) + ", joint " + num(j) + " has norm " + num(norm) +
                        (off_unit ? " (too small to renormalize)"
                                  : " (expected 1 within " + num(unit_tolerance) + "; --renormalize accepts it)"));
        }
    }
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

template <class T>
WaveletArrays<T> ArchiveReader::wavelet(const std::string& clip) const {
    SilenceErrors quiet;
    const Impl& r = reader_impl(impl_);
    Handle g = r.open_clip(clip);
    const WaveletLayout layout = r.required_wavelet(g.get(), clip);
    WaveletArrays<T> out;
    out.meta = layout.meta;
    {
        const Where w = r.where(clip).in("wavelet/coarse");
        out.coarse = read_quats<T>(layout.coarse, w);
        check_finite(out.coarse, w, "row");
    }
    for (std::size_t i = 0; i < layout.details.size(); ++i) {
        const Where w = r.where(clip).in("wavelet/detail_" + num(i + 1));
        out.details.push_back(read_quats<T>(layout.details[i], w));
        check_finite(out.details.back(), w, "row");
    }
    return out;
}

namespace {
// Rows [first, first + count) of a [rows, joints, 4] dataset, through a hyperslab.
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
}  // namespace

template <class T>
QuatArray<T> ArchiveReader::rotation_frames(const std::string& clip, std::size_t first, std::size_t count) const {
    SilenceErrors quiet;
    const Impl& r = reader_impl(impl_);
    Handle g = r.open_clip(clip);
    const QuatDataset rot = r.open_rotations(g.get(), clip);
    return read_quat_rows<T>(rot, first, count, r.where(clip).in("rotations"));
}

template <class T>
QuatArray<T> ArchiveReader::wavelet_rows(const std::string& clip, int part, std::size_t first, std::size_t count) const {
    SilenceErrors quiet;
    const Impl& r = reader_impl(impl_);
    Handle g = r.open_clip(clip);
    const WaveletLayout layout = r.required_wavelet(g.get(), clip);
    if (part < 0 || part > layout.meta.levels)
        fail(r.where(clip).in("wavelet", "group"), "no part " + num(part) + " (internal error)");
    const Where w = r.where(clip).in(part == 0 ? std::string("wavelet/coarse") : "wavelet/detail_" + num(part));
    QuatArray<T> q = read_quat_rows<T>(part == 0 ? layout.coarse : layout.details[std::size_t(part - 1)], first, count, w);
    check_finite(q, w, "row", first);
    return q;
}

template QuatArray<float> ArchiveReader::rotations<float>(const std::string&, std::size_t*) const;
template QuatArray<double> ArchiveReader::rotations<double>(const std::string&, std::size_t*) const;
template void ArchiveReader::check_rotations<float>(const std::string&, const QuatArray<float>&, std::size_t*,
                                                    std::size_t, std::size_t, std::size_t) const;
template void ArchiveReader::check_rotations<double>(const std::string&, const QuatArray<double>&, std::size_t*,
                                                     std::size_t, std::size_t, std::size_t) const;
template QuatArray<float> ArchiveReader::rotation_frames<float>(const std::string&, std::size_t, std::size_t) const;
template QuatArray<double> ArchiveReader::rotation_frames<double>(const std::string&, std::size_t, std::size_t) const;
template QuatArray<float> ArchiveReader::wavelet_rows<float>(const std::string&, int, std::size_t, std::size_t) const;
template QuatArray<double> ArchiveReader::wavelet_rows<double>(const std::string&, int, std::size_t, std::size_t) const;
template WaveletArrays<float> ArchiveReader::wavelet<float>(const std::string&) const;
template WaveletArrays<double> ArchiveReader::wavelet<double>(const std::string&) const;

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
}  // namespace

bool ArchiveReader::has_dataset(const std::string& clip, const std::string& name) const {
    SilenceErrors quiet;
    const Impl& r = reader_impl(impl_);
    Handle g = r.open_clip(clip);
    const Where w = r.where(clip).in(name);
    check_link_name(name, w, "dataset");
    return link_exists(g.get(), name, w);
}

template <class T>
std::vector<T> ArchiveReader::read_dataset(const std::string& clip, const std::string& name,
                                           std::vector<std::size_t>* shape) const {
    SilenceErrors quiet;
    const Impl& r = reader_impl(impl_);
    Handle g = r.open_clip(clip);
    const Where w = r.where(clip).in(name);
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

// ==== ArchiveWriter ========================================================================

struct ArchiveWriter::Impl {
    fs::path dest;
    fs::path tmp;
    std::string file;  ///< dest as shown in messages
    bool overwrite = false;
    bool committed = false;
    Handle fid;

    ~Impl() {
        // Never throws: closing, then removing the temporary if it was not committed.
        SilenceErrors quiet;
        fid.reset();
        if (!committed && !tmp.empty()) {
            std::error_code ec;
            fs::remove(tmp, ec);
            unregister_temporary(tmp);
        }
    }

    Where where(const std::string& clip = {}) const { return Where{file, clip, {}, "dataset"}; }

    hid_t file_id(const Where& w) const {
        if (committed) fail(w, "the archive was already committed");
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
        Handle ds = open_dataset(g.get(), name, w);
        Handle type = check_id(H5Dget_type(ds.get()), w, "H5Dget_type");
        if (H5Tget_class(type.get()) != H5T_FLOAT) fail(w, "expected float32 or float64, found " + type_str(type.get()));
        return ds;
    }
};

ArchiveWriter::ArchiveWriter(const std::filesystem::path& dest, bool overwrite) : impl_(std::make_unique<Impl>()) {
    SilenceErrors quiet;
    Impl& m = *impl_;
    m.dest = dest;
    m.file = dest.string();
    m.overwrite = overwrite;
    const Where w = m.where();

    if (dest.filename().empty() || dest.filename() == "." || dest.filename() == "..")
        fail(w, "not a file name");
    std::error_code ec;
    const fs::file_status st = fs::status(dest, ec);
    if (fs::exists(st)) {
        if (fs::is_directory(st)) fail(w, "is a directory");
        if (!overwrite) fail(w, "exists (use --force to overwrite)");
    }
    const fs::path dir = dest.has_parent_path() ? dest.parent_path() : fs::path(".");
    if (!fs::is_directory(dir, ec)) fail(w, "folder '" + dir.string() + "' does not exist");

    Handle fapl;
    file_access_plist(w, fapl, true);  // strong close: H5Fclose closes every object still open
    std::random_device rd;
    std::mt19937_64 rng((std::uint64_t{rd()} << 32) ^ rd() ^ static_cast<std::uint64_t>(::getpid()));
    for (int attempt = 0; !m.fid; ++attempt) {
        std::ostringstream name;
        name << '.' << dest.filename().string() << ".tmp-" << ::getpid() << '-' << std::hex << rng();
        const fs::path tmp = dir / name.str();
        if (fs::exists(tmp, ec)) continue;
        const hid_t id = H5Fcreate(tmp.string().c_str(), H5F_ACC_EXCL, H5P_DEFAULT, fapl.get());
        if (id >= 0) {
            m.fid = Handle(id);
            m.tmp = tmp;
            register_temporary(tmp, m.dest);
        } else if (attempt >= 8 || !fs::exists(tmp, ec)) {
            fail(w, with_detail("cannot create the temporary file '" + tmp.string() + "' (is the folder writable?)"));
        }
    }
    write_string_attr(m.fid.get(), "format", "qlift", w);
    write_scalar_attr<std::int32_t>(m.fid.get(), "format_version", H5T_STD_I32LE, H5T_NATIVE_INT32, 1, w);
    check_id(H5Gcreate2(m.fid.get(), "clips", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), w, "H5Gcreate2('clips')");
}

ArchiveWriter::~ArchiveWriter() = default;

const std::filesystem::path& ArchiveWriter::dest() const noexcept { return impl_->dest; }

void ArchiveWriter::copy_clip(const ArchiveReader& from, const std::string& clip, bool drop_wavelet) {
    SilenceErrors quiet;
    Impl& m = *impl_;
    const Where w = m.where(clip);
    if (from.path().empty()) throw ArchiveError(m.file + ": copy_clip from an ArchiveReader that was moved from");
    const ArchiveReader::Impl& r = from.impl();
    Handle src = r.open_clip(clip);  // errors name the source file
    Handle dst_clips = m.clips_group(w);
    if (link_exists(dst_clips.get(), clip, w)) fail(w, "already exists in the archive being written");

    Handle ocpypl = check_id(H5Pcreate(H5P_OBJECT_COPY), w, "H5Pcreate(object copy)");
    const bool has_wavelet = link_exists(src.get(), "wavelet", r.where(clip));
    if (!drop_wavelet || !has_wavelet) {
        Handle src_clips = open_group(r.fid.get(), "clips", r.where(clip));
        check(H5Ocopy(src_clips.get(), clip.c_str(), dst_clips.get(), clip.c_str(), ocpypl.get(), H5P_DEFAULT), w,
              ("H5Ocopy of the clip from '" + r.file + "'").c_str());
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
            if (name == "wavelet") continue;
            const Where wn = w.in(name);
            H5L_info_t li{};
            check(H5Lget_info(src.get(), name.c_str(), &li, H5P_DEFAULT), wn, "H5Lget_info");
            if (li.type == H5L_TYPE_HARD) {
                check(H5Ocopy(src.get(), name.c_str(), dst.get(), name.c_str(), ocpypl.get(), H5P_DEFAULT), wn,
                      "H5Ocopy");
            } else if (li.type == H5L_TYPE_SOFT || li.type == H5L_TYPE_EXTERNAL) {
                std::vector<char> val(li.u.val_size + 1, '\0');
                check(H5Lget_val(src.get(), name.c_str(), val.data(), li.u.val_size, H5P_DEFAULT), wn, "H5Lget_val");
                if (li.type == H5L_TYPE_SOFT) {
                    check(H5Lcreate_soft(val.data(), dst.get(), name.c_str(), H5P_DEFAULT, H5P_DEFAULT), wn,
                          "H5Lcreate_soft");
                } else {
                    const char* ext_file = nullptr;
                    const char* ext_obj = nullptr;
                    check(H5Lunpack_elink_val(val.data(), li.u.val_size, nullptr, &ext_file, &ext_obj), wn,
                          "H5Lunpack_elink_val");
                    check(H5Lcreate_external(ext_file, ext_obj, dst.get(), name.c_str(), H5P_DEFAULT, H5P_DEFAULT),
                          wn, "H5Lcreate_external");
                }
            } else {
                fail(wn, "cannot copy a user-defined link");
            }
        }
    } catch (...) {
        dst.reset();
        H5Ldelete(dst_clips.get(), clip.c_str(), H5P_DEFAULT);
        throw;
    }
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
    std::vector<const char*> ptrs;
    ptrs.reserve(values.size());
    for (std::size_t i = 0; i < values.size(); ++i) {
        check_string_value(values[i], w, "string " + num(i));
        ptrs.push_back(values[i].c_str());
    }
    Handle g = impl_->clip_group(clip);
    Handle type = utf8_string_type(w);
    // Variable-length strings are stored as heap references: compressing them gains nothing.
    create_and_write(g.get(), name, type.get(), type.get(), {static_cast<hsize_t>(values.size())}, ptrs.data(),
                     false, w);
}

namespace {
template <class T>
void check_quats(const QuatArray<T>& q, const Where& w, const char* rows_word) {
    const std::size_t expected = checked_mul(checked_mul(q.frames, q.joints, w), 4, w);
    if (q.data.size() != expected)
        fail(w, std::string("expected ") + num(expected) + " values for [" + num(q.frames) + " " + rows_word + ", " +
                    num(q.joints) + " joints, 4], found " + num(q.data.size()));
}
}  // namespace

template <class T>
void ArchiveWriter::write_rotations(const std::string& clip, const QuatArray<T>& q, Precision p) {
    SilenceErrors quiet;
    const Where w = impl_->where(clip).in("rotations");
    if (q.frames < 1 || q.joints < 1)
        fail(w, "expected at least 1 frame and 1 joint, found [" + num(q.frames) + ", " + num(q.joints) + ", 4]");
    check_quats(q, w, "frames");
    Handle g = impl_->clip_group(clip);
    create_and_write(g.get(), "rotations", file_type(p), native_type<T>(), {q.frames, q.joints, 4}, q.data.data(),
                     true, w);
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

void ArchiveWriter::write_rotation_chunks(const std::string& clip, const ChunkLayout& layout,
                                          const std::vector<EncodedChunk>& chunks) {
    SilenceErrors quiet;
    const Where w = impl_->where(clip).in("rotations");
    Handle g = impl_->clip_group(clip);
    if (!link_exists(g.get(), "rotations", w)) fail(w, "missing (nothing to overwrite)");
    Handle ds = open_dataset(g.get(), "rotations", w);
    const ChunkLayout have = layout_of(ds.get(), layout.rows, layout.joints, w);
    Handle space = check_id(H5Dget_space(ds.get()), w, "H5Dget_space");
    const auto dims = extent(space.get(), w);
    const std::vector<hsize_t> want{layout.rows, layout.joints, 4};
    if (!dims || *dims != want) fail(w, "expected shape " + shape_str(want) + ", found " + extent_str(dims));
    if (!have.direct || have.chunk_rows != layout.chunk_rows || have.element_size != layout.element_size ||
        have.shuffle != layout.shuffle || have.deflate_level != layout.deflate_level)
        fail(w, "stored differently from the chunks written to it (internal error)");
    for (const EncodedChunk& c : chunks) {
        const hsize_t offset[3] = {c.first_row, 0, 0};
        check(H5Dwrite_chunk(ds.get(), H5P_DEFAULT, 0, offset, c.bytes.size(), c.bytes.data()), w, "H5Dwrite_chunk");
    }
}

namespace {
// Writes `rows` rows (of the dataset's row shape) from data into rows [first, first + rows) of
// an opened dataset.
void write_rows_raw(hid_t ds, std::size_t first, std::size_t rows, hid_t mem_type, const void* data, const Where& w) {
    Handle file_space = check_id(H5Dget_space(ds), w, "H5Dget_space");
    const auto dims = extent(file_space.get(), w);
    if (!dims || dims->empty() || first > (*dims)[0] || rows > (*dims)[0] - first)
        fail(w, "cannot hold rows " + num(first) + " to " + num(first + rows) + ": its shape is " + extent_str(dims));
    if (rows == 0) return;
    Handle mem_space = select_rows(file_space.get(), *dims, first, rows, w);
    check(H5Dwrite(ds, mem_type, mem_space.get(), file_space.get(), H5P_DEFAULT, data), w, "H5Dwrite");
}

// Writes q into rows [first, first + q.frames) of an opened [rows, joints, 4] dataset.
template <class T>
void write_quat_rows(hid_t ds, std::size_t first, const QuatArray<T>& q, const Where& w) {
    check_quats(q, w, "rows");
    Handle space = check_id(H5Dget_space(ds), w, "H5Dget_space");
    const auto dims = extent(space.get(), w);
    if (!dims || dims->size() != 3 || (*dims)[1] != q.joints || (*dims)[2] != 4)
        fail(w, "cannot hold rows of " + num(q.joints) + " joints: its shape is " + extent_str(dims));
    write_rows_raw(ds, first, q.frames, native_type<T>(), q.data.data(), w);
}

std::string wavelet_part_name(int part) { return part == 0 ? std::string("coarse") : "detail_" + num(part); }
}  // namespace

void ArchiveWriter::create_rows_dataset(const std::string& clip, const std::string& name,
                                        const std::vector<std::size_t>& shape, Precision p) {
    SilenceErrors quiet;
    const Where w = impl_->where(clip).in(name);
    check_link_name(name, w, "dataset");
    if (shape.empty()) fail(w, "expected at least one dimension");
    Handle g = impl_->clip_group(clip);
    create_dataset(g.get(), name, file_type(p), std::vector<hsize_t>(shape.begin(), shape.end()), true, w);
}

template <class T>
void ArchiveWriter::write_rows(const std::string& clip, const std::string& name, std::size_t first, const T* data,
                               std::size_t rows) {
    SilenceErrors quiet;
    Handle ds = impl_->float_dataset(clip, name, "create_rows_dataset it first");
    write_rows_raw(ds.get(), first, rows, native_type<T>(), data, impl_->where(clip).in(name));
}

template <class T>
void ArchiveWriter::overwrite_rotation_frames(const std::string& clip, std::size_t first, const QuatArray<T>& q) {
    SilenceErrors quiet;
    Handle ds = impl_->float_dataset(clip, "rotations", "nothing to overwrite");
    write_quat_rows(ds.get(), first, q, impl_->where(clip).in("rotations"));
}

void ArchiveWriter::create_wavelet(const std::string& clip, const WaveletMeta& meta, std::size_t joints, Precision p) {
    SilenceErrors quiet;
    Impl& m = *impl_;
    const Where wg = m.where(clip).in("wavelet", "group");
    check_string_value(meta.scheme, wg, "attribute 'scheme'");
    if (meta.levels < 1) fail(wg, "levels: expected an integer >= 1, found " + num(meta.levels));
    if (meta.frames < 1) fail(wg, "frames: expected an integer >= 1, found " + num(meta.frames));
    if (joints < 1) fail(wg, "expected at least 1 joint, found 0");
    if (meta.frames > static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max()))
        fail(wg, "frames: too large");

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
        write_string_attr(wgrp.get(), "scheme", meta.scheme, wg);
        write_scalar_attr<std::int32_t>(wgrp.get(), "levels", H5T_STD_I32LE, H5T_NATIVE_INT32, meta.levels, wg);
        write_scalar_attr<std::int64_t>(wgrp.get(), "frames", H5T_STD_I64LE, H5T_NATIVE_INT64,
                                        static_cast<std::int64_t>(meta.frames), wg);
        // The same shape rules as the reader, so the writer never produces what it cannot read.
        std::size_t n = meta.frames;
        for (int part = 1; part <= meta.levels + 1; ++part) {
            const bool coarse = part > meta.levels;
            const std::size_t rows = coarse ? n : n / 2;
            const std::string name = wavelet_part_name(coarse ? 0 : part);
            create_dataset(wgrp.get(), name, file_type(p), {rows, joints, 4}, true, m.where(clip).in("wavelet/" + name));
            n -= n / 2;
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
    Handle ds = open_dataset(wgrp.get(), wavelet_part_name(part), w);
    write_quat_rows(ds.get(), first, q, w);
}

template <class T>
void ArchiveWriter::write_wavelet(const std::string& clip, const WaveletArrays<T>& wa, Precision p) {
    SilenceErrors quiet;
    Impl& m = *impl_;
    const Where wg = m.where(clip).in("wavelet", "group");
    const WaveletMeta& meta = wa.meta;
    if (meta.levels < 1) fail(wg, "levels: expected an integer >= 1, found " + num(meta.levels));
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
    std::size_t n = meta.frames;
    for (int j = 1; j <= meta.levels; ++j) {
        check_part(wa.details[static_cast<std::size_t>(j - 1)], "detail_" + num(j), n / 2);
        n -= n / 2;
    }
    check_part(wa.coarse, "coarse", n);
    create_wavelet(clip, meta, joints, p);
    write_wavelet_rows(clip, 0, 0, wa.coarse);
    for (int j = 1; j <= meta.levels; ++j) write_wavelet_rows(clip, j, 0, wa.details[std::size_t(j - 1)]);
}

void ArchiveWriter::commit() {
    SilenceErrors quiet;
    Impl& m = *impl_;
    const Where w = m.where();
    m.file_id(w);  // throws if already committed or not open
    // Strong close degree: this closes anything still open in the file, then the file.
    if (H5Fclose(m.fid.release()) < 0) fail_h5(w, "H5Fclose of the temporary file '" + m.tmp.string() + "'");

    // Make the data durable before the rename makes it visible.
    const int fd = ::open(m.tmp.c_str(), O_RDONLY);
    if (fd < 0 || ::fsync(fd) != 0) {
        const int err = errno;
        if (fd >= 0) ::close(fd);
        fail(w, "cannot sync the temporary file '" + m.tmp.string() + "' (" + std::generic_category().message(err) + ")");
    }
    ::close(fd);

    std::error_code ec;
    if (!m.overwrite && fs::exists(m.dest, ec)) fail(w, "exists (use --force to overwrite)");
    fs::rename(m.tmp, m.dest, ec);
    if (ec) fail(w, "cannot rename the temporary file '" + m.tmp.string() + "' onto it (" + ec.message() + ")");
    m.committed = true;
    unregister_temporary(m.tmp);

    // Persist the rename itself (best effort).
    const fs::path dir = m.dest.has_parent_path() ? m.dest.parent_path() : fs::path(".");
    const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY);
    if (dfd >= 0) {
        ::fsync(dfd);
        ::close(dfd);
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
