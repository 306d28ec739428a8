// HDF5 attributes (io/hdf5_attr.hpp): reading single values, writing scalars and strings,
// copying attributes between objects.

#include "io/hdf5_attr.hpp"

#include "io/interrupt.hpp"

#include <limits>
#include <vector>

namespace qlift::io::detail {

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

std::int64_t read_int_attr(hid_t obj, const char* name, const Where& w, std::string* as_text) {
    OpenAttr a = open_single_attr(obj, name, w);
    if (a.cls != H5T_INTEGER)
        fail(w, std::string("attribute '") + name + "': expected an integer, found " + type_str(a.type.get()));
    const std::string what = std::string("H5Aread('") + name + "')";
    if (H5Tget_sign(a.type.get()) == H5T_SGN_NONE) {
        // Read unsigned as such: HDF5's conversion would clamp a value above INT64_MAX silently.
        std::uint64_t u = 0;
        check(H5Aread(a.attr.get(), H5T_NATIVE_UINT64, &u), w, what.c_str());
        if (as_text != nullptr) *as_text = num(u);
        return u > std::uint64_t(std::numeric_limits<std::int64_t>::max()) ? std::numeric_limits<std::int64_t>::max()
                                                                           : std::int64_t(u);
    }
    std::int64_t v = 0;
    check(H5Aread(a.attr.get(), H5T_NATIVE_INT64, &v), w, what.c_str());
    if (as_text != nullptr) *as_text = num(v);
    return v;
}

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
std::string read_string_attr_required(hid_t obj, const char* name, const Where& w) {
    if (!attr_exists(obj, name, w)) fail(w, std::string("attribute '") + name + "' missing (expected a string)");
    auto s = read_string_attr(obj, name, w);
    if (!s) {
        OpenAttr a = open_single_attr(obj, name, w);
        fail(w, std::string("attribute '") + name + "': expected a string, found " + type_str(a.type.get()));
    }
    return *s;
}

std::int64_t read_int_attr_required(hid_t obj, const char* name, const Where& w, std::string* as_text) {
    if (!attr_exists(obj, name, w)) fail(w, std::string("attribute '") + name + "' missing (expected an integer)");
    return read_int_attr(obj, name, w, as_text);
}

void reclaim(hid_t type, hid_t space, void* buf) noexcept {
#if H5_VERSION_GE(1, 12, 0)
    H5Treclaim(type, space, H5P_DEFAULT, buf);
#else
    H5Dvlen_reclaim(type, space, H5P_DEFAULT, buf);
#endif
}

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

}  // namespace qlift::io::detail
