#pragma once
// A table of features (one row per clip or per window) written atomically as HDF5 or CSV.
//
// HDF5 (h5py-readable): root datasets features [rows, columns] float32, columns [columns]
// (UTF-8 strings), clip [rows] (strings), start_frame and end_frame [rows] int64; the
// parameters as root attributes (strings and float64). No format = "qlift" attribute: it is
// not an archive.
// CSV: comment lines "# name: value" for the parameters, then a header row
// "clip,start_frame,end_frame,<columns...>", then one line per row (%.9g).

#include <cstdint>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

namespace qlift::io {

struct FeatureTable {
    std::vector<std::string> columns;
    std::vector<std::string> clip;  ///< per row
    std::vector<std::int64_t> start_frame, end_frame;  ///< per row, frames of the input clip [start, end)
    std::vector<float> values;      ///< rows x columns, row-major
    std::vector<std::pair<std::string, std::string>> text_params;
    std::vector<std::pair<std::string, double>> number_params;
};

/// Throws ArchiveError (one line naming the file) if dest exists and !overwrite, or exists and is
/// not a feature table of that kind (never replaced, even with overwrite), or on failure; nothing
/// is left at dest then.
void write_feature_table_h5(const std::filesystem::path& dest, const FeatureTable& t, bool overwrite);
void write_feature_table_csv(const std::filesystem::path& dest, const FeatureTable& t, bool overwrite);
/// The writers' checks of an existing dest, made before any work (ArchiveError as they throw it).
void check_feature_table_dest(const std::filesystem::path& dest, bool csv, bool overwrite);

}  // namespace qlift::io
