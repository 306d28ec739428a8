#pragma once
// Private to qlift_io: HDF5 error text and checked wrappers. Where names the file, clip and
// dataset of a failure; fail() throws ArchiveError with the one-line message; check*() turn a
// failed HDF5 call into such an error carrying the innermost HDF5 error-stack description; and
// the small checked helpers over links, objects and dataspaces every archive file uses.

#include "base/text.hpp"
#include "io/archive.hpp"
#include "io/hdf5_handle.hpp"

#include <hdf5.h>

#include <cstddef>
#include <locale>
#include <optional>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

namespace qlift::io::detail {

using h5::Handle;
using h5::SilenceErrors;

/// Where a failure happened: the file, and optionally the clip and the dataset (or group).
struct Where {
    std::string file;
    std::string clip;
    std::string object;             ///< dataset (or group) path inside the clip
    const char* kind = "dataset";   ///< "dataset" ("dataset 'name'") | "group" ("name group")

    Where in(std::string obj, const char* k = "dataset") const {
        return Where{file, clip, std::move(obj), k};
    }
};

/// "<file>: clip '<clip>', dataset '<object>': <what>" (a group: "<object> group") on one line.
std::string message(const Where& w, const std::string& what);
[[noreturn]] void fail(const Where& w, const std::string& what);

/// The innermost description on the HDF5 error stack (the most specific one), or "".
std::string hdf5_detail();
/// `text` followed by the HDF5 error stack's description, if any.
std::string with_detail(std::string text);
/// fail() with "<what> failed" and the HDF5 error stack's description.
[[noreturn]] void fail_h5(const Where& w, const std::string& what);

Handle check_id(hid_t id, const Where& w, const char* what);
void check(herr_t rc, const Where& w, const char* what);
bool check_tri(htri_t rc, const Where& w, const char* what);

using ::qlift::num;  // base/text.hpp

std::string shape_str(const std::vector<hsize_t>& dims);
/// A short description of a datatype for messages: float32, int64, uint8, string, ...
std::string type_str(hid_t type);

std::size_t checked_mul(std::size_t a, std::size_t b, const Where& w);
std::size_t element_count(const std::vector<hsize_t>& dims, const Where& w);

/// Clip and dataset names are single link names: no '/', not empty, not ".".
void check_link_name(const std::string& name, const Where& w, const char* what);
bool valid_utf8(std::string_view s);
/// Throws if `s` holds a NUL byte or is not valid UTF-8 (`what` names it).
void check_string_value(const std::string& s, const Where& w, const std::string& what);

bool link_exists(hid_t loc, const std::string& name, const Where& w);
bool attr_exists(hid_t obj, const char* name, const Where& w);
/// Opens the object at `name` (group or dataset), following soft and external links, and returns
/// it with its kind. A link that dangles or loops is refused with one line naming it and its
/// target.
Handle open_object(hid_t loc, const std::string& name, const Where& w, H5I_type_t& kind);
/// The number HDF5 gives the file an object (or a file) lives in: equal for objects of one file.
unsigned long file_number(hid_t obj, const Where& w);
/// "a group", "a dataset", ... for messages.
const char* kind_str(H5I_type_t kind);
Handle open_group(hid_t loc, const std::string& name, const Where& w);
Handle open_dataset(hid_t loc, const std::string& name, const Where& w);
/// Names of the links of a group, in the order of `index` (ascending).
std::vector<std::string> link_names(hid_t group, const Where& w, H5_index_t index = H5_INDEX_NAME);
/// The file and the object that the external link `name` in `loc` names (its value is
/// `val_size` bytes, H5L_info_t::u.val_size); nullopt if the value cannot be read or unpacked.
struct ExternalTarget {
    std::string file, object;
};
std::optional<ExternalTarget> external_link_target(hid_t loc, const char* name, std::size_t val_size);

/// Dimensions of a dataspace; nullopt for a null dataspace, {} for a scalar.
std::optional<std::vector<hsize_t>> extent(hid_t space, const Where& w);
std::string extent_str(const std::optional<std::vector<hsize_t>>& dims);

/// A file access property list (held by `holder`): file locking that does not fail where the
/// file system has none; with strong_close, closing the file closes everything still open in it.
hid_t file_access_plist(const Where& w, Handle& holder, bool strong_close);

}  // namespace qlift::io::detail
