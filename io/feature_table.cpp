// io/feature_table.hpp: a feature table as HDF5 or CSV, streamed through AtomicFile.

#include "io/feature_table.hpp"

#include "base/quote.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <optional>

#include "io/atomic_file.hpp"
#include "io/hdf5_attr.hpp"
#include "io/hdf5_checked.hpp"
#include "io/hdf5_dataset.hpp"

namespace qlift::io {

using namespace detail;
namespace fs = std::filesystem;

namespace {

/// CSV text is written out whenever this much is buffered.
constexpr std::size_t kCsvBlockBytes = std::size_t(1) << 16;
/// clip, start_frame and end_frame stay one chunk up to this size (as a table written whole has
/// them), and are split into chunks of this size beyond: a chunk being filled then always fits
/// HDF5's default chunk cache (1 MiB), so that each chunk is filtered and written once.
constexpr std::size_t kColumnChunkBytes = std::size_t(1) << 18;

/// Why an existing `p` must not be replaced by an HDF5 feature table ("" if it may): only a
/// feature table (a regular HDF5 file with root datasets features and columns) is replaced.
std::string not_an_h5_feature_table(const fs::path& p) {
    SilenceErrors quiet;
    std::error_code ec;
    if (!fs::is_regular_file(p, ec)) return "is not a feature table (not a regular file)";
    if (H5Fis_hdf5(p.c_str()) <= 0) return "is not a feature table (not an HDF5 file)";
    const hid_t f = H5Fopen(p.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    if (f < 0) return "is not a feature table (HDF5 cannot open it)";
    const bool table = H5Lexists(f, "features", H5P_DEFAULT) > 0 && H5Lexists(f, "columns", H5P_DEFAULT) > 0;
    H5Fclose(f);
    return table ? "" : "is not a feature table (no datasets features and columns)";
}

/// The same for a CSV feature table: a regular file whose first line that is not a "# " comment
/// is the header qlift writes ("clip,start_frame,end_frame,...").
std::string not_a_csv_feature_table(const fs::path& p) {
    std::error_code ec;
    if (!fs::is_regular_file(p, ec)) return "is not a feature table (not a regular file)";
    const int fd = ::open(p.c_str(), O_RDONLY | O_CLOEXEC | O_NOFOLLOW);
    if (fd < 0) return "is not a feature table (cannot be read)";
    std::string head(1 << 16, '\0');
    std::size_t got = 0;
    while (got < head.size()) {
        const ssize_t n = ::read(fd, head.data() + got, head.size() - got);
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) break;
        got += std::size_t(n);
    }
    ::close(fd);
    head.resize(got);
    std::size_t at = 0;
    while (head.compare(at, 2, "# ") == 0) {
        const std::size_t end = head.find('\n', at);
        if (end == std::string::npos) break;
        at = end + 1;
    }
    return head.compare(at, 26, "clip,start_frame,end_frame") == 0 ? "" : "is not a feature table (no qlift header row)";
}

/// AtomicFile's failures as the writers' ArchiveError (a line in pieces, OptionHint, kept whole).
template <class F>
auto atomically(F&& f) {
    try {
        return f();
    } catch (const OptionHint&) {
        throw;
    } catch (const AtomicFileError& e) {
        throw ArchiveError(e.what());
    }
}

std::string csv_quoted(const std::string& s) {
    if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
    std::string q = "\"";
    for (char c : s) {
        if (c == '"') q.push_back('"');
        q.push_back(c);
    }
    q.push_back('"');
    return q;
}

}  // namespace

struct FeatureTableWriter::Impl {
    explicit Impl(const fs::path& dest, FeatureTableHead h) : file(dest.string()), head(std::move(h)) {}
    virtual ~Impl() = default;
    virtual void add(const std::string& clip, std::size_t rows, const std::int64_t* start, const std::int64_t* end,
                     const float* values) = 0;
    virtual void commit() = 0;

    void count(std::size_t rows) {
        if (rows > head.rows - added)
            throw ArchiveError(file + ": more rows than the " + num(head.rows) + " declared (internal error)");
        added += rows;
    }
    void check_complete() const {
        if (added != head.rows)
            throw ArchiveError(file + ": " + num(added) + " rows written of the " + num(head.rows) + " declared (internal error)");
    }

    std::string file;
    FeatureTableHead head;
    std::size_t added = 0;
};

namespace {

class CsvTable final : public FeatureTableWriter::Impl {
public:
    CsvTable(const fs::path& dest, bool overwrite, FeatureTableHead h)
        : Impl(dest, std::move(h)), out_(atomically([&] { return std::make_unique<AtomicFile>(dest, overwrite, not_a_csv_feature_table); })) {
        fd_ = atomically([&] { return out_->create(); });
        auto line = [&](const std::string& k, const std::string& v) {
            // One line each whatever the value holds (a path with a newline): escaped as messages are.
            text_.append("# ").append(escaped(k)).append(": ").append(escaped(v)).append("\n");
        };
        for (const auto& [k, v] : head.text_params) line(k, v);
        char buf[64];
        for (const auto& [k, v] : head.number_params) {
            std::snprintf(buf, sizeof buf, "%.17g", v);
            line(k, buf);
        }
        text_ += "clip,start_frame,end_frame";
        for (const auto& c : head.columns) text_.append(",").append(csv_quoted(c));
        text_ += "\n";
        if (text_.size() >= kCsvBlockBytes) flush();
    }

    void add(const std::string& clip, std::size_t rows, const std::int64_t* start, const std::int64_t* end,
             const float* values) override {
        count(rows);
        const std::string name = csv_quoted(clip);
        const std::size_t cols = head.columns.size();
        char buf[64];
        for (std::size_t r = 0; r < rows; ++r) {
            text_.append(name).append(",").append(std::to_string(start[r]));
            text_.append(",").append(std::to_string(end[r]));
            for (std::size_t c = 0; c < cols; ++c) {
                std::snprintf(buf, sizeof buf, ",%.9g", double(values[r * cols + c]));
                text_ += buf;
            }
            text_ += "\n";
            if (text_.size() >= kCsvBlockBytes) flush();
        }
    }

    void commit() override {
        check_complete();
        flush();
        atomically([&] { out_->commit(); });
    }

private:
    void flush() {
        for (std::size_t done = 0; done < text_.size();) {
            const ssize_t n = ::write(fd_, text_.data() + done, text_.size() - done);
            if (n < 0 && errno == EINTR) continue;
            if (n <= 0) throw ArchiveError(file + ": write failed: " + std::strerror(errno));
            done += std::size_t(n);
        }
        text_.clear();
    }

    std::unique_ptr<AtomicFile> out_;
    int fd_ = -1;
    std::string text_;
};

class H5Table final : public FeatureTableWriter::Impl {
public:
    H5Table(const fs::path& dest, bool overwrite, FeatureTableHead h)
        : Impl(dest, std::move(h)), w_{file, {}, {}, "dataset"},
          out_(atomically([&] { return std::make_unique<AtomicFile>(dest, overwrite, not_an_h5_feature_table); })) {
        SilenceErrors quiet;
        atomically([&] {
            out_->create();
            out_->close_fd();
        });
        for (std::size_t i = 0; i < head.columns.size(); ++i)
            check_string_value(head.columns[i], w_.in("columns"), "string " + num(i));
        Handle fapl;
        file_access_plist(w_, fapl, true);
        fid_ = check_id(H5Fcreate(out_->temp().c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl.get()), w_,
                        "H5Fcreate of the temporary file");
        const hid_t f = fid_.get();
        const hsize_t rows = head.rows, cols = head.columns.size();
        cols_ = cols;
        {
            // The storage of a table written whole; reopened without a chunk cache: rows are
            // buffered here a chunk at a time, and each chunk goes to the file when it is full.
            const Where wf = w_.in("features");
            Handle made = create_dataset(f, "features", file_type<float>(), {rows, cols}, rows * cols > 4096, wf);
            Handle dcpl = check_id(H5Dget_create_plist(made.get()), wf, "H5Dget_create_plist");
            hsize_t chunk[2] = {1, 1};
            check(H5Pget_chunk(dcpl.get(), 2, chunk), wf, "H5Pget_chunk");
            block_rows_ = std::size_t(std::max<hsize_t>(chunk[0], 1));
            made.reset();
            Handle dapl = check_id(H5Pcreate(H5P_DATASET_ACCESS), wf, "H5Pcreate(dataset access)");
            check(H5Pset_chunk_cache(dapl.get(), H5D_CHUNK_CACHE_NSLOTS_DEFAULT, 0, H5D_CHUNK_CACHE_W0_DEFAULT), wf,
                  "H5Pset_chunk_cache");
            features_ = check_id(H5Dopen2(f, "features", dapl.get()), wf, "H5Dopen2");
        }
        create_strings(f, "columns", head.columns, w_.in("columns"));
        clip_type_ = check_id(H5Tcopy(H5T_C_S1), w_.in("clip"), "H5Tcopy");
        name_bytes_ = std::max<std::size_t>(head.longest_clip_name, 1);
        check(H5Tset_size(clip_type_.get(), name_bytes_), w_.in("clip"), "H5Tset_size");
        check(H5Tset_strpad(clip_type_.get(), H5T_STR_NULLPAD), w_.in("clip"), "H5Tset_strpad");
        check(H5Tset_cset(clip_type_.get(), H5T_CSET_UTF8), w_.in("clip"), "H5Tset_cset");
        clip_ = column(f, "clip", clip_type_.get(), name_bytes_);
        start_ = column(f, "start_frame", file_type<std::int64_t>(), 8);
        end_ = column(f, "end_frame", file_type<std::int64_t>(), 8);
    }

    void add(const std::string& clip, std::size_t rows, const std::int64_t* start, const std::int64_t* end,
             const float* values) override {
        SilenceErrors quiet;
        check_string_value(clip, w_.in("clip"), "string " + num(added));
        if (clip.size() > name_bytes_)
            throw ArchiveError(file + ": clip name longer than the " + num(name_bytes_) + " bytes declared (internal error)");
        count(rows);
        for (std::size_t r = 0; r < rows;) {
            const std::size_t n = std::min(rows - r, block_rows_ - pending_);
            values_.insert(values_.end(), values + r * cols_, values + (r + n) * cols_);
            starts_.insert(starts_.end(), start + r, start + r + n);
            ends_.insert(ends_.end(), end + r, end + r + n);
            for (std::size_t i = 0; i < n; ++i) {
                names_.insert(names_.end(), clip.begin(), clip.end());
                names_.resize(names_.size() + (name_bytes_ - clip.size()), '\0');
            }
            pending_ += n;
            r += n;
            if (pending_ == block_rows_) flush();
        }
    }

    void commit() override {
        SilenceErrors quiet;
        check_complete();
        flush();
        const hid_t f = fid_.get();
        for (const auto& [k, v] : head.text_params) write_string_attr(f, k.c_str(), v, w_);
        for (const auto& [k, v] : head.number_params)
            write_scalar_attr<double>(f, k.c_str(), H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, v, w_);
        // Closing writes the chunks still cached (clip, start_frame, end_frame): checked.
        for (Handle* d : {&features_, &clip_, &start_, &end_})
            if (!d->close()) fail_h5(w_, "closing a dataset");
        check(H5Fflush(f, H5F_SCOPE_GLOBAL), w_, "H5Fflush");
        if (!fid_.close()) fail_h5(w_, "H5Fclose");
        atomically([&] { out_->commit(); });
    }

private:
    // A [rows] dataset of elements of `bytes` bytes: one chunk up to kColumnChunkBytes, chunks of
    // that size beyond (no deflate, as a table written whole has none there).
    Handle column(hid_t f, const char* name, hid_t type, std::size_t bytes) {
        const hsize_t rows = head.rows;
        if (rows * bytes <= kColumnChunkBytes) return create_dataset(f, name, type, {rows}, false, w_.in(name));
        return create_dataset(f, name, type, {rows}, true, -1, std::max<std::size_t>(1, kColumnChunkBytes / bytes), w_.in(name));
    }

    void flush() {
        if (pending_ == 0) return;
        write_rows_raw(features_.get(), written_, pending_, native_type<float>(), values_.data(), w_.in("features"));
        write_rows_raw(clip_.get(), written_, pending_, clip_type_.get(), names_.data(), w_.in("clip"));
        write_rows_raw(start_.get(), written_, pending_, native_type<std::int64_t>(), starts_.data(), w_.in("start_frame"));
        write_rows_raw(end_.get(), written_, pending_, native_type<std::int64_t>(), ends_.data(), w_.in("end_frame"));
        written_ += pending_;
        pending_ = 0;
        values_.clear(), starts_.clear(), ends_.clear(), names_.clear();
    }

    Where w_;
    // Declared first, destroyed last: the HDF5 objects are closed before the temporary is removed.
    std::unique_ptr<AtomicFile> out_;
    Handle fid_, features_, clip_type_, clip_, start_, end_;
    std::size_t cols_ = 0, name_bytes_ = 1, block_rows_ = 1, pending_ = 0, written_ = 0;
    std::vector<float> values_;
    std::vector<std::int64_t> starts_, ends_;
    std::vector<char> names_;
};

}  // namespace

FeatureTableWriter::FeatureTableWriter(const fs::path& dest, bool csv, bool overwrite, FeatureTableHead head) {
    if (csv) impl_ = std::make_unique<CsvTable>(dest, overwrite, std::move(head));
    else impl_ = std::make_unique<H5Table>(dest, overwrite, std::move(head));
}

FeatureTableWriter::~FeatureTableWriter() = default;

void FeatureTableWriter::add_rows(const std::string& clip, std::size_t rows, const std::int64_t* start,
                                  const std::int64_t* end, const float* values) {
    impl_->add(clip, rows, start, end, values);
}

void FeatureTableWriter::commit() { impl_->commit(); }

void write_feature_table(const fs::path& dest, const FeatureTable& t, bool csv, bool overwrite) {
    const std::size_t rows = t.clip.size(), cols = t.columns.size();
    if (t.start_frame.size() != rows || t.end_frame.size() != rows || t.values.size() != rows * cols)
        throw ArchiveError(dest.string() + ": feature table of inconsistent shape");
    FeatureTableHead head{t.columns, t.text_params, t.number_params, rows, 0};
    for (const auto& c : t.clip) head.longest_clip_name = std::max(head.longest_clip_name, c.size());
    FeatureTableWriter out(dest, csv, overwrite, std::move(head));
    for (std::size_t r = 0; r < rows; ++r)
        out.add_rows(t.clip[r], 1, &t.start_frame[r], &t.end_frame[r], t.values.data() + r * cols);
    out.commit();
}

void check_feature_table_dest(const fs::path& dest, bool csv, bool overwrite) {
    atomically([&] {
        const AtomicFile probe(dest, overwrite, csv ? not_a_csv_feature_table : not_an_h5_feature_table);  // creates nothing
    });
}

}  // namespace qlift::io
