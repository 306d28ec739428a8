#include "engine/jobs/common.hpp"

#include <sstream>

#include "io/bvh.hpp"

#include "base/quote.hpp"
#include "engine/parallel/exec.hpp"

#include <iterator>
#include <cstdio>
#include <set>

#include <tbb/info.h>

namespace qlift::jobs {

std::string where(const fs::path& file, const std::string& clip) {
    return escaped(file.string()) + ": clip " + in_quotes(clip);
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
        if (!seen.insert(c).second) throw FileError(escaped(in.path().string()) + ": clip " + in_quotes(c) + " is selected twice");
        if (!have.count(c)) {
            std::string list;
            for (const auto& a : all) {
                if (!list.empty()) list += ", ";
                list += bare_or_quoted(a);
            }
            throw FileError(escaped(in.path().string()) + ": no clip " + in_quotes(c) + " (clips: " + (list.empty() ? "none" : list) + ")");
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
    throw FileError(out.string() + ": its folder has " + size_text(double(room.available)) +
                    " free, and this output needs about " + size_text(needed) +
                    " (an estimate from the input's size); free some space or write it elsewhere");
}

std::string size_text(double bytes) {
    static const char* const units[] = {"B", "kB", "MB", "GB", "TB", "PB", "EB"};
    std::size_t u = 0;
    while (u + 1 < std::size(units) && bytes >= 999.5) bytes /= 1000, ++u;
    char buf[64];
    if (u == 0) std::snprintf(buf, sizeof buf, "%.0f B", bytes);
    else if (bytes < 999.5) std::snprintf(buf, sizeof buf, "%.3g %s", bytes, units[u]);
    else std::snprintf(buf, sizeof buf, "%.2e %s", bytes, units[u]);
    return buf;
}

int thread_count(int requested) {
    check_threads(requested);
    return requested > 0 ? requested : tbb::info::default_concurrency();
}

// Which translation components each joint has position channels for (bit 0 x, 1 y, 2 z); a clip
// without channel lists codes every component (as the public API's compress_clip does).
std::vector<std::uint8_t> position_axes(const io::ArchiveReader& in, const std::string& clip, std::size_t joints) {
    if (!in.has_dataset(clip, "channels")) return std::vector<std::uint8_t>(joints, 7);
    std::vector<std::uint8_t> axes(joints, 0);
    const std::vector<std::string> lists = in.read_strings(clip, "channels");
    if (lists.size() != joints)
        throw FileError(where(in.path(), clip) + ", dataset 'channels': expected " + std::to_string(joints) +
                        " channel lists (one per joint), found " + std::to_string(lists.size()));
    for (std::size_t j = 0; j < joints; ++j) {
        std::istringstream words(lists[j]);
        std::string word;
        std::vector<io::BvhChannel> channels;
        while (words >> word)
            if (const auto c = io::parse_channel_name(word)) channels.push_back(*c);
        axes[j] = io::position_axes(channels);
    }
    return axes;
}

}  // namespace qlift::jobs
