// The hierarchy check of the API's entry points (engine/api/detail/skeleton_check.hpp).

#include "engine/api/detail/skeleton_check.hpp"

#include <string_view>
#include <unordered_map>

#include "base/errors.hpp"
#include "base/quote.hpp"

namespace qlift {

void check_skeleton(const std::string& at, const std::vector<std::string>& names, const std::vector<int>& parents) {
    const auto joint = [&](std::size_t j) {
        return names.empty() || names[j].empty() ? "joint " + std::to_string(j)
                                                 : "joint " + in_quotes(names[j]) + " (index " + std::to_string(j) + ")";
    };
    std::unordered_map<std::string_view, std::size_t> seen;
    for (std::size_t j = 0; j < names.size(); ++j) {
        const std::string& n = names[j];
        if (n.empty()) throw InputError(at + joint(j) + " has an empty name");
        for (const char ch : n)
            if (const auto c = static_cast<unsigned char>(ch); c < 0x20 || c == 0x7F)
                throw InputError(at + joint(j) + ": the name contains a control character");
        if (!is_valid_utf8(n)) throw InputError(at + joint(j) + ": the name is not valid UTF-8");
        if (const auto [it, fresh] = seen.emplace(n, j); !fresh)
            throw InputError(at + joint(j) + ": the name is also joint " + std::to_string(it->second) +
                             "'s (each joint is named once)");
    }
    for (std::size_t j = 0; j < parents.size(); ++j)
        if (const int p = parents[j]; p != -1 && (p < 0 || std::size_t(p) >= j))
            throw InputError(at + joint(j) + " has parent " + std::to_string(p) +
                             ": expected -1 (a root) or the index of an earlier joint");
}

}  // namespace qlift
