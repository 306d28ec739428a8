// HDF5 error text and checked wrappers (io/hdf5_checked.hpp): one-line messages naming file,
// clip and dataset, and the checked helpers over links, objects and dataspaces.

#include "io/hdf5_checked.hpp"

#include <cstdlib>
#include <filesystem>
#include <limits>

// The read and write pipeline stages call HDF5 from two threads at once; HDF5 serializes them
// with its global lock only when built thread-safe (CMakeLists.txt refuses any other at
// configure time; this catches a build set up by other means).
#ifndef H5_HAVE_THREADSAFE
#error "qlift needs an HDF5 built thread-safe (H5_HAVE_THREADSAFE): the pipeline calls HDF5 from two threads"
#endif

namespace qlift::io::detail {

namespace {
std::string single_line(std::string s) {
    for (char& c : s)
        if (c == '\n' || c == '\r') c = ' ';
    while (!s.empty() && s.back() == ' ') s.pop_back();
    return s;
}
}  // namespace

std::string message(const Where& w, const std::string& what) {
    std::string s = w.file;
    if (!w.clip.empty()) s += ": clip '" + w.clip + "'";
    // A dataset is named "dataset 'wavelet/coarse'", a group "wavelet group".
    if (!w.object.empty())
        s += std::string(w.clip.empty() ? ": " : ", ") +
             (std::string_view(w.kind) == "group" ? w.object + " group" : std::string(w.kind) + " '" + w.object + "'");
    return single_line(s + ": " + what);
}

[[noreturn]] void fail(const Where& w, const std::string& what) {
    throw ArchiveError(message(w, what));
}

std::string hdf5_detail() {
    std::string out;
    auto walk = [](unsigned n, const H5E_error2_t* e, void* data) -> herr_t {
        if (n == 0 && e != nullptr && e->desc != nullptr) *static_cast<std::string*>(data) = e->desc;
        return 0;
    };
    H5Ewalk2(H5E_DEFAULT, H5E_WALK_UPWARD, walk, &out);
    return out;
}

std::string with_detail(std::string text) {
    const std::string d = hdf5_detail();
    if (!d.empty()) text += " (HDF5: " + d + ")";
    return text;
}

[[noreturn]] void fail_h5(const Where& w, const std::string& what) {
    // A chunk whose Fletcher-32 checksum fails: said as what it means, not as the call that met it.
    const std::string d = hdf5_detail();
    if (d.find("letcher32") != std::string::npos)
        fail(w, "checksum mismatch: the stored data is damaged (" + what + ": HDF5: " + d + ")");
    fail(w, with_detail(what + " failed"));
}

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

std::string shape_str(const std::vector<hsize_t>& dims) {
    std::string s = "[";
    for (std::size_t i = 0; i < dims.size(); ++i) s += (i ? ", " : "") + num(dims[i]);
    return s + "]";
}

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

std::optional<ExternalTarget> external_link_target(hid_t loc, const char* name, std::size_t val_size) {
    std::vector<char> val(val_size + 1, '\0');
    const char* file = nullptr;
    const char* obj = nullptr;
    if (H5Lget_val(loc, name, val.data(), val_size, H5P_DEFAULT) < 0 ||
        H5Lunpack_elink_val(val.data(), val_size, nullptr, &file, &obj) < 0)
        return std::nullopt;
    return ExternalTarget{file ? file : "", obj ? obj : ""};
}

namespace {
/// If `name` in `loc` is a soft or external link that cannot be followed, throws saying so
/// (`detail`: the HDF5 error of the failed attempt). Returns otherwise.
void refuse_broken_link(hid_t loc, const std::string& name, const Where& w, const std::string& detail) {
    H5L_info_t li{};
    if (H5Lget_info(loc, name.c_str(), &li, H5P_DEFAULT) < 0) return;
    std::string what;
    if (li.type == H5L_TYPE_SOFT) {
        std::vector<char> val(li.u.val_size + 1, '\0');
        if (H5Lget_val(loc, name.c_str(), val.data(), li.u.val_size, H5P_DEFAULT) < 0) return;
        what = "soft link to '" + std::string(val.data()) + "'";
    } else if (li.type == H5L_TYPE_EXTERNAL) {
        const auto target = external_link_target(loc, name.c_str(), li.u.val_size);
        if (!target) return;
        what = "external link to '" + target->object + "' in '" + target->file + "'";
    } else {
        return;
    }
    // HDF5 follows at most 16 links in a row (H5L_NUM_LINKS) and then reports "too many links".
    const bool loops = detail.find("too many links") != std::string::npos;
    // Named by its path in the clip where the caller knows it ("wavelet/coarse"), once.
    const Where at{w.file, w.clip, {}, "dataset"};
    fail(at, "link '" + (w.object.empty() ? name : w.object) + "' (" + what + ") " +
                (loops ? "loops (HDF5 gave up after following 16 links)"
                       : "dangles: it leads to nothing" + (detail.empty() ? std::string() : " (HDF5: " + detail + ")")));
}
}  // namespace

Handle open_object(hid_t loc, const std::string& name, const Where& w, H5I_type_t& kind) {
    const hid_t id = H5Oopen(loc, name.c_str(), H5P_DEFAULT);
    if (id < 0) {
        const std::string detail = hdf5_detail();
        refuse_broken_link(loc, name, w, detail);
        fail(w, "H5Oopen('" + name + "') failed" + (detail.empty() ? std::string() : " (HDF5: " + detail + ")"));
    }
    Handle h(id);
    kind = H5Iget_type(h.get());
    return h;
}

unsigned long file_number(hid_t obj, const Where& w) {
#if H5_VERSION_GE(1, 12, 0)
    H5O_info2_t info{};
    check(H5Oget_info3(obj, &info, H5O_INFO_BASIC), w, "H5Oget_info3");
#else
    H5O_info_t info{};
    check(H5Oget_info2(obj, &info, H5O_INFO_BASIC), w, "H5Oget_info2");
#endif
    return info.fileno;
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

namespace {

std::string text_of(ssize_t (*get)(hid_t, std::size_t, char*, std::size_t), hid_t plist, std::size_t i, const Where& w) {
    const ssize_t n = get(plist, i, nullptr, 0);
    if (n < 0) fail_h5(w, "reading a virtual dataset's mapping");
    std::string s(std::size_t(n) + 1, '\0');
    if (get(plist, i, s.data(), s.size()) < 0) fail_h5(w, "reading a virtual dataset's mapping");
    s.resize(std::size_t(n));
    return s;
}

/// Whether dataset `path` exists in the HDF5 file at `file` (opened read-only, briefly).
bool source_exists(const std::string& file, const std::string& path) {
    SilenceErrors quiet;
    if (H5Fis_hdf5(file.c_str()) <= 0) return false;
    Handle f(H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT));
    return f && H5Oexists_by_name(f.get(), path.c_str(), H5P_DEFAULT) > 0;
}

/// A virtual dataset reads the fill value wherever a source file or dataset is missing, silently:
/// each mapping's source is looked for where HDF5 looks (the name as given, then
/// $HDF5_VDS_PREFIX, then the virtual dataset's own folder) and a missing one is refused. Names
/// with printf-style block patterns (a '%') are left to HDF5.
void check_virtual_sources(hid_t dataset, const Where& w) {
    Handle dcpl = check_id(H5Dget_create_plist(dataset), w, "H5Dget_create_plist");
    if (H5Pget_layout(dcpl.get()) != H5D_VIRTUAL) return;
    std::size_t count = 0;
    check(H5Pget_virtual_count(dcpl.get(), &count), w, "H5Pget_virtual_count");
    const ssize_t own_n = H5Fget_name(dataset, nullptr, 0);
    std::string own(own_n > 0 ? std::size_t(own_n) + 1 : 1, '\0');
    if (own_n > 0) H5Fget_name(dataset, own.data(), own.size());
    own.resize(own_n > 0 ? std::size_t(own_n) : 0);
    const std::filesystem::path own_dir = std::filesystem::path(own).parent_path();
    for (std::size_t i = 0; i < count; ++i) {
        const std::string file = text_of(H5Pget_virtual_filename, dcpl.get(), i, w);
        const std::string path = text_of(H5Pget_virtual_dsetname, dcpl.get(), i, w);
        if (file.find('%') != std::string::npos || path.find('%') != std::string::npos) continue;
        bool found = false;
        if (file == ".") {
            found = source_exists(own, path);
        } else {
            std::vector<std::filesystem::path> candidates{file};
            if (std::filesystem::path(file).is_relative()) {
                if (const char* prefix = std::getenv("HDF5_VDS_PREFIX"); prefix && *prefix)
                    candidates.push_back(std::filesystem::path(prefix) / file);
                candidates.push_back(own_dir / file);
            }
            for (const auto& c : candidates) found = found || source_exists(c.string(), path);
        }
        if (!found)
            fail(w, "is a virtual dataset whose source '" + path + "' in '" + file +
                        "' cannot be found (HDF5 would read fill values in its place)");
    }
}

}  // namespace

Handle open_dataset(hid_t loc, const std::string& name, const Where& w) {
    H5I_type_t kind{};
    Handle h = open_object(loc, name, w, kind);
    if (kind != H5I_DATASET) fail(w, std::string("expected a dataset, found ") + kind_str(kind));
    check_virtual_sources(h.get(), w);
    return h;
}

std::vector<std::string> link_names(hid_t group, const Where& w, H5_index_t index) {
    // One H5Literate: HDF5 builds and sorts the group's table of links once. (Asking name by
    // name with H5Lget_name_by_idx rebuilds and sorts it on every call in a group of dense
    // storage, whose name index is keyed by hash: quadratic in the links, minutes at 10,000.)
    H5G_info_t gi{};
    check(H5Gget_info(group, &gi), w, "H5Gget_info");
    std::vector<std::string> names;
    names.reserve(static_cast<std::size_t>(gi.nlinks));
    const auto add = [](hid_t, const char* name, const H5L_info_t*, void* data) -> herr_t {
        try {
            static_cast<std::vector<std::string>*>(data)->emplace_back(name);
            return 0;
        } catch (...) {
            return -1;  // out of memory: H5Literate fails, and so does this call
        }
    };
    hsize_t at = 0;
    if (H5Literate(group, index, H5_ITER_INC, &at, add, &names) < 0) fail_h5(w, "H5Literate (listing the links)");
    return names;
}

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

}  // namespace qlift::io::detail
