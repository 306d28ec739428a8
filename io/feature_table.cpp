// io/feature_table.hpp: a feature table as HDF5 or CSV, through AtomicFile.

#include "io/feature_table.hpp"

#include "base/quote.hpp"

#include <fcntl.h>
#include <unistd.h>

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

void check_shape(const FeatureTable& t, const std::string& file) {
    const std::size_t rows = t.clip.size();
    if (t.start_frame.size() != rows || t.end_frame.size() != rows || t.values.size() != rows * t.columns.size())
        throw ArchiveError(file + ": feature table of inconsistent shape");
}

void write_strings(hid_t loc, const char* name, const std::vector<std::string>& values, const Where& w) {
    for (std::size_t i = 0; i < values.size(); ++i) check_string_value(values[i], w.in(name), "string " + num(i));
    create_strings(loc, name, values, w.in(name));
}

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

}  // namespace

void write_feature_table_h5(const fs::path& dest, const FeatureTable& t, bool overwrite) {
    SilenceErrors quiet;
    const std::string file = dest.string();
    check_shape(t, file);
    const Where w{file, {}, {}, "dataset"};
    std::optional<AtomicFile> out;
    try {
        out.emplace(dest, overwrite, not_an_h5_feature_table);
        out->create();
        out->close_fd();
    } catch (const OptionHint&) {  // a line in pieces: kept whole
        throw;
    } catch (const AtomicFileError& e) {
        throw ArchiveError(e.what());
    }
    {
        Handle fapl;
        file_access_plist(w, fapl, true);
        Handle fid = check_id(H5Fcreate(out->temp().c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl.get()), w,
                              "H5Fcreate of the temporary file");
        const hid_t f = fid.get();
        const hsize_t rows = t.clip.size(), cols = t.columns.size();
        create_and_write(f, "features", file_type<float>(), native_type<float>(), {rows, cols}, t.values.data(), rows * cols > 4096,
                         w.in("features"));
        write_strings(f, "columns", t.columns, w);
        write_strings(f, "clip", t.clip, w);
        create_and_write(f, "start_frame", file_type<std::int64_t>(), native_type<std::int64_t>(), {rows}, t.start_frame.data(),
                         false, w.in("start_frame"));
        create_and_write(f, "end_frame", file_type<std::int64_t>(), native_type<std::int64_t>(), {rows}, t.end_frame.data(),
                         false, w.in("end_frame"));
        for (const auto& [k, v] : t.text_params) write_string_attr(f, k.c_str(), v, w);
        for (const auto& [k, v] : t.number_params)
            write_scalar_attr<double>(f, k.c_str(), H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, v, w);
        check(H5Fflush(f, H5F_SCOPE_GLOBAL), w, "H5Fflush");
        fid.reset();
    }
    try {
        out->commit();
    } catch (const OptionHint&) {  // a line in pieces: kept whole
        throw;
    } catch (const AtomicFileError& e) {
        throw ArchiveError(e.what());
    }
}

void write_feature_table_csv(const fs::path& dest, const FeatureTable& t, bool overwrite) {
    const std::string file = dest.string();
    check_shape(t, file);
    auto quoted = [](const std::string& s) {
        if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
        std::string q = "\"";
        for (char c : s) {
            if (c == '"') q.push_back('"');
            q.push_back(c);
        }
        q.push_back('"');
        return q;
    };
    std::string text;
    auto line = [&](const std::string& k, const std::string& v) {
        // One line each whatever the value holds (a path with a newline): escaped as messages are.
        text.append("# ").append(escaped(k)).append(": ").append(escaped(v)).append("\n");
    };
    for (const auto& [k, v] : t.text_params) line(k, v);
    char buf[64];
    for (const auto& [k, v] : t.number_params) {
        std::snprintf(buf, sizeof buf, "%.17g", v);
        line(k, buf);
    }
    text += "clip,start_frame,end_frame";
    for (const auto& c : t.columns) text.append(",").append(quoted(c));
    text += "\n";
    const std::size_t cols = t.columns.size();
    for (std::size_t r = 0; r < t.clip.size(); ++r) {
        text.append(quoted(t.clip[r])).append(",").append(std::to_string(t.start_frame[r]));
        text.append(",").append(std::to_string(t.end_frame[r]));
        for (std::size_t c = 0; c < cols; ++c) {
            std::snprintf(buf, sizeof buf, ",%.9g", double(t.values[r * cols + c]));
            text += buf;
        }
        text += "\n";
    }
    try {
        AtomicFile out(dest, overwrite, not_a_csv_feature_table);
        const int fd = out.create();
        for (std::size_t done = 0; done < text.size();) {
            const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
            if (n < 0 && errno == EINTR) continue;
            if (n <= 0) throw ArchiveError(file + ": write failed: " + std::strerror(errno));
            done += std::size_t(n);
        }
        out.commit();
    } catch (const OptionHint&) {  // a line in pieces: kept whole
        throw;
    } catch (const AtomicFileError& e) {
        throw ArchiveError(e.what());
    }
}

void check_feature_table_dest(const fs::path& dest, bool csv, bool overwrite) {
    try {
        const AtomicFile probe(dest, overwrite, csv ? not_a_csv_feature_table : not_an_h5_feature_table);  // creates nothing
    } catch (const AtomicFileError& e) {
        throw ArchiveError(e.what());
    }
}

}  // namespace qlift::io
