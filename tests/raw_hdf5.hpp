#pragma once
// Raw HDF5 attribute writers for tests that build archives by hand (hostile or hand-made
// files the archive layer must read or refuse): the HDF5 C library directly, not the code
// under test.

#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <hdf5.h>

#include "io/hdf5_handle.hpp"

namespace qlift::testing {

/// A scalar variable-length UTF-8 string attribute, as the archive writer stores text.
inline void write_string_attr(hid_t obj, const char* name, const std::string& value) {
    using io::h5::Handle;
    Handle t(H5Tcopy(H5T_C_S1));
    H5Tset_size(t.get(), H5T_VARIABLE);
    H5Tset_cset(t.get(), H5T_CSET_UTF8);
    Handle s(H5Screate(H5S_SCALAR));
    Handle a(H5Acreate2(obj, name, t.get(), s.get(), H5P_DEFAULT, H5P_DEFAULT));
    ASSERT_TRUE(a.valid());
    const char* p = value.c_str();
    ASSERT_GE(H5Awrite(a.get(), t.get(), &p), 0);
}

/// `values` as an attribute of file type `ftype` (written from memory type `mtype`): a scalar
/// (one value) or, with scalar false, a 1-D array.
template <class V>
void write_attr(hid_t obj, const char* name, hid_t ftype, hid_t mtype, const std::vector<V>& values, bool scalar = true) {
    using io::h5::Handle;
    const hsize_t n = values.size();
    Handle s(scalar ? H5Screate(H5S_SCALAR) : H5Screate_simple(1, &n, nullptr));
    Handle a(H5Acreate2(obj, name, ftype, s.get(), H5P_DEFAULT, H5P_DEFAULT));
    ASSERT_TRUE(a.valid());
    ASSERT_GE(H5Awrite(a.get(), mtype, values.data()), 0);
}

/// One scalar number attribute.
template <class V>
void write_num_attr(hid_t obj, const char* name, hid_t ftype, hid_t mtype, V value) {
    write_attr<V>(obj, name, ftype, mtype, std::vector<V>{value});
}

}  // namespace qlift::testing
