#pragma once
// Private to qlift_io (and its tests): RAII ownership of HDF5 identifiers. Not included by any
// public header, so users of io/archive.hpp never see HDF5.

#include <hdf5.h>

#include <utility>

namespace qlift::io::h5 {

/// Owns one HDF5 identifier and closes it with the close function of its kind
/// (file, group, dataset, dataspace, datatype, attribute, property list). Never throws.
class Handle {
public:
    Handle() noexcept = default;
    explicit Handle(hid_t id) noexcept : id_(id) {}
    ~Handle() { reset(); }

    Handle(Handle&& o) noexcept : id_(std::exchange(o.id_, H5I_INVALID_HID)) {}
    Handle& operator=(Handle&& o) noexcept {
        if (this != &o) {
            reset();
            id_ = std::exchange(o.id_, H5I_INVALID_HID);
        }
        return *this;
    }
    Handle(const Handle&) = delete;
    Handle& operator=(const Handle&) = delete;

    hid_t get() const noexcept { return id_; }
    bool valid() const noexcept { return id_ >= 0; }
    explicit operator bool() const noexcept { return valid(); }
    hid_t release() noexcept { return std::exchange(id_, H5I_INVALID_HID); }

    /// Closes the identifier now; returns false if HDF5 reported a failure.
    bool close() noexcept {
        const hid_t id = std::exchange(id_, H5I_INVALID_HID);
        if (id < 0) return true;
        herr_t rc = -1;
        switch (H5Iget_type(id)) {
            case H5I_FILE: rc = H5Fclose(id); break;
            case H5I_GROUP: rc = H5Gclose(id); break;
            case H5I_DATASET: rc = H5Dclose(id); break;
            case H5I_DATASPACE: rc = H5Sclose(id); break;
            case H5I_DATATYPE: rc = H5Tclose(id); break;
            case H5I_ATTR: rc = H5Aclose(id); break;
            case H5I_GENPROP_LST: rc = H5Pclose(id); break;
            default: rc = H5Idec_ref(id) < 0 ? -1 : 0; break;
        }
        return rc >= 0;
    }
    void reset() noexcept { (void)close(); }

private:
    hid_t id_ = H5I_INVALID_HID;
};

/// Turns off HDF5's automatic error-stack printing for its lifetime and restores the previous
/// setting afterwards. The stack is still recorded, so failures can be described.
class SilenceErrors {
public:
    SilenceErrors() noexcept {
        saved_ok_ = H5Eget_auto2(H5E_DEFAULT, &func_, &data_) >= 0;
        H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
    }
    ~SilenceErrors() {
        if (saved_ok_) H5Eset_auto2(H5E_DEFAULT, func_, data_);
    }
    SilenceErrors(const SilenceErrors&) = delete;
    SilenceErrors& operator=(const SilenceErrors&) = delete;

private:
    H5E_auto2_t func_ = nullptr;
    void* data_ = nullptr;
    bool saved_ok_ = false;
};

}  // namespace qlift::io::h5
