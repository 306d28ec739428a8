#pragma once
// A table of features (one row per clip or per window) written atomically as HDF5 or CSV, row
// block by row block as the rows are computed (FeatureTableWriter): what is held in memory is
// one block of rows, whatever the table's length, and a write that fails (a full disk, a file-size
// limit) fails when that block is written, not after all the work.
//
// HDF5 (h5py-readable): root datasets features [rows, columns] float32, columns [columns]
// (UTF-8 strings), clip [rows] (strings), start_frame and end_frame [rows] int64; the
// parameters as root attributes (strings and float64). No format = "qlift" attribute: it is
// not an archive. The datasets are sized up front (the writer is told the row count; the
// features job knows it from the clips' lengths before any work) with the storage a table
// written whole would have: features chunked (shuffle, deflate) when it holds more than 4,096
// values, else one chunk; clip, start_frame and end_frame in one chunk up to 256 KiB each, split
// into chunks of 256 KiB beyond; every dataset with its Fletcher-32 checksum.
// CSV: comment lines "# name: value" for the parameters, then a header row
// "clip,start_frame,end_frame,<columns...>", then one line per row (%.9g).

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace qlift::io {

/// A whole table in memory (what a rank of a sharded run sends rank 0).
struct FeatureTable {
    std::vector<std::string> columns;
    std::vector<std::string> clip;  ///< per row
    std::vector<std::int64_t> start_frame, end_frame;  ///< per row, frames of the input clip [start, end)
    std::vector<float> values;      ///< rows x columns, row-major
    std::vector<std::pair<std::string, std::string>> text_params;
    std::vector<std::pair<std::string, double>> number_params;
};

/// What is known of a table before its rows: its columns, its parameters, and (for the HDF5
/// datasets, sized up front) how many rows will come and the longest clip name among them.
struct FeatureTableHead {
    std::vector<std::string> columns;
    std::vector<std::pair<std::string, std::string>> text_params;
    std::vector<std::pair<std::string, double>> number_params;
    std::size_t rows = 0;              ///< exactly the rows add_rows will be given
    std::size_t longest_clip_name = 0; ///< bytes of the longest clip name of those rows
};

/// Writes a feature table to a temporary beside dest (io/atomic_file.hpp) as its rows are added,
/// and makes it dest on commit(). Destroyed without commit() (an error, a cancelled job), the
/// temporary is removed and dest is left as it was; a signal removes it too (io/interrupt.hpp).
/// Memory: rows are buffered in blocks (HDF5: one chunk of the features dataset, at most 256 KiB
/// of values; CSV: 64 KiB of text) and written when a block is full.
/// Every call throws ArchiveError (one line naming the file, and the dataset for HDF5) on failure.
class FeatureTableWriter {
public:
    /// `csv`: CSV, else HDF5. Throws ArchiveError (OutputExists) if dest exists and !overwrite, or
    /// exists and is not a feature table of that kind (never replaced, even with overwrite).
    FeatureTableWriter(const std::filesystem::path& dest, bool csv, bool overwrite, FeatureTableHead head);
    ~FeatureTableWriter();
    FeatureTableWriter(const FeatureTableWriter&) = delete;
    FeatureTableWriter& operator=(const FeatureTableWriter&) = delete;

    /// Appends `rows` rows of one clip: start[rows], end[rows], values[rows x columns]. More rows
    /// than the head declared, or a longer clip name, is an error.
    void add_rows(const std::string& clip, std::size_t rows, const std::int64_t* start, const std::int64_t* end,
                  const float* values);
    /// Writes what is buffered and makes dest the table. An error unless exactly head.rows rows
    /// were added.
    void commit();

    struct Impl;

private:
    std::unique_ptr<Impl> impl_;
};

/// A whole table through FeatureTableWriter.
void write_feature_table(const std::filesystem::path& dest, const FeatureTable& t, bool csv, bool overwrite);
/// The writers' checks of an existing dest, made before any work (ArchiveError as they throw it).
void check_feature_table_dest(const std::filesystem::path& dest, bool csv, bool overwrite);

}  // namespace qlift::io
