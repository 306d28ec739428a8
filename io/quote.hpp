#pragma once
// Private to io/: how readers and writers quote a name or token in an error message.

#include <string>
#include <string_view>

namespace qlift::io {

/// 's' with single quotes. Appended piecewise: `"'" + std::string(s) + "'"` trips a false
/// -Wrestrict in GCC 12.
inline std::string in_quotes(std::string_view s) {
    std::string out;
    out.reserve(s.size() + 2);
    out += '\'';
    out += s;
    out += '\'';
    return out;
}

}  // namespace qlift::io
