#pragma once
// How messages print numbers: the one rule for io/'s and the public API's error lines.

#include <locale>
#include <sstream>
#include <string>

namespace qlift {

/// A number as messages print it: the C locale's shortest iostream form, whatever the user's
/// locale (no thousands separators, '.' as the decimal point).
template <class V>
std::string num(V v) {
    std::ostringstream os;
    os.imbue(std::locale::classic());
    os << v;
    return os.str();
}

}  // namespace qlift
