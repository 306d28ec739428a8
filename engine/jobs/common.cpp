#include "engine/jobs/common.hpp"

#include <cstdio>
#include <set>

#include <tbb/info.h>

namespace qlift::jobs {

std::string where(const fs::path& file, const std::string& clip) {
    return file.string() + ": clip '" + clip + "'";
}

std::vector<std::string> selected_clips(const io::ArchiveReader& in, const std::vector<std::string>& names) {
    const std::vector<std::string> all = in.clips();
    if (names.empty()) {
        if (all.empty()) throw FileError(in.path().string() + ": the archive holds no clips");
        return all;
    }
    const std::set<std::string> have(all.begin(), all.end());
    std::set<std::string> seen;
    for (const auto& c : names) {
        if (!seen.insert(c).second) throw FileError(in.path().string() + ": clip '" + c + "' is selected twice");
        if (!have.count(c)) {
            std::string list;
            for (const auto& a : all) {
                if (!list.empty()) list += ", ";
                list += a;
            }
            throw FileError(in.path().string() + ": no clip '" + c + "' (clips: " + (list.empty() ? "none" : list) + ")");
        }
    }
    return names;
}

void check_room(const fs::path& out, const std::vector<fs::path>& inputs, double factor) {
    std::error_code ec;
    double needed = 0;
    for (const auto& in : inputs) {
        const auto size = fs::file_size(in, ec);
        if (!ec) needed += double(size);
    }
    needed *= factor;
    const fs::path dir = out.has_parent_path() ? out.parent_path() : fs::path(".");
    const fs::space_info room = fs::space(dir, ec);
    if (ec || double(room.available) >= needed) return;
    auto gb = [](double b) {
        char buf[32];
        if (b >= 1e9) std::snprintf(buf, sizeof buf, "%.2f GB", b / 1e9);
        else std::snprintf(buf, sizeof buf, "%.1f MB", b / 1e6);
        return std::string(buf);
    };
    throw FileError(out.string() + ": its folder has " + gb(double(room.available)) + " free, and this output needs about " +
                    gb(needed) + " (an estimate from the input's size); free some space or write it elsewhere");
}

int thread_count(int requested) {
    return requested > 0 ? requested : tbb::info::default_concurrency();
}

}  // namespace qlift::jobs
