#pragma once
// Private to qlift_io: HDF5 attributes — reading single values (numbers, integers, strings of any
// kind), writing scalars and UTF-8 strings, and copying every attribute of one object to another.

#include "io/hdf5_checked.hpp"

#include <cstdint>
#include <optional>
#include <string>

namespace qlift::io::detail {

struct OpenAttr {
    Handle attr;
    Handle type;
    H5T_class_t cls = H5T_NO_CLASS;
};

/// Opens an attribute holding exactly one value (a scalar or a one-element array).
OpenAttr open_single_attr(hid_t obj, const char* name, const Where& w);
/// A single number (integer or float), as double.
double read_real_attr(hid_t obj, const char* name, const Where& w);
/// A single integer (of any integer type), as int64 (an unsigned value above INT64_MAX reads
/// as INT64_MAX); `as_text`, if given, receives the value as stored, for messages.
std::int64_t read_int_attr(hid_t obj, const char* name, const Where& w, std::string* as_text = nullptr);
/// Reads a string attribute, fixed- or variable-length, in any character set.
/// Returns nullopt if the attribute is not a string.
std::optional<std::string> read_string_attr(hid_t obj, const char* name, const Where& w);
/// read_string_attr, throwing if the attribute is missing or not a string.
std::string read_string_attr_required(hid_t obj, const char* name, const Where& w);
/// read_int_attr, throwing if the attribute is missing.
std::int64_t read_int_attr_required(hid_t obj, const char* name, const Where& w, std::string* as_text = nullptr);

/// A variable-length UTF-8 string type (as h5py writes str).
Handle utf8_string_type(const Where& w);
void write_string_attr(hid_t obj, const char* name, const std::string& value, const Where& w);

template <class V>
void write_scalar_attr(hid_t obj, const char* name, hid_t file_type, hid_t mem_type, V value, const Where& w) {
    Handle space = check_id(H5Screate(H5S_SCALAR), w, "H5Screate");
    Handle attr = check_id(H5Acreate2(obj, name, file_type, space.get(), H5P_DEFAULT, H5P_DEFAULT), w,
                           (std::string("H5Acreate2('") + name + "')").c_str());
    check(H5Awrite(attr.get(), mem_type, &value), w, (std::string("H5Awrite('") + name + "')").c_str());
}

/// Releases the variable-length parts of a buffer read with `type` (a no-op without any).
void reclaim(hid_t type, hid_t space, void* buf) noexcept;

/// Copies every attribute of `src` onto `dst` (same name, datatype, dataspace and values).
void copy_attributes(hid_t src, hid_t dst, H5_index_t index, const Where& w);

}  // namespace qlift::io::detail
