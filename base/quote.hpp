#pragma once
// How every message echoes a name, token or path (readers, writers, jobs and the front ends alike).
//
// Input is hostile: a token may be 50 MB long, hold binary bytes, a newline or a terminal escape
// sequence (ESC ] 0 ; ... BEL retitles a terminal window). So an echo is always one line of
// printable text: valid UTF-8 is kept (except C0/C1 controls, DEL and the line and paragraph
// separators), everything else becomes an escape, and a long token is cut.

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

namespace qlift {

namespace quote_detail {

/// The length of the valid UTF-8 sequence starting at s[i] (1 to 4), 0 if there is none there
/// (a stray continuation byte, an overlong form, a surrogate, past U+10FFFF, or cut short).
/// `code` receives the code point.
inline std::size_t utf8_sequence(std::string_view s, std::size_t i, std::uint32_t& code) noexcept {
    const auto b0 = static_cast<unsigned char>(s[i]);
    if (b0 < 0x80) {
        code = b0;
        return 1;
    }
    std::size_t n = 0;
    std::uint32_t min = 0;
    if ((b0 & 0xE0) == 0xC0) {
        n = 2, code = b0 & 0x1F, min = 0x80;
    } else if ((b0 & 0xF0) == 0xE0) {
        n = 3, code = b0 & 0x0F, min = 0x800;
    } else if ((b0 & 0xF8) == 0xF0) {
        n = 4, code = b0 & 0x07, min = 0x10000;
    } else {
        return 0;
    }
    if (s.size() - i < n) return 0;
    for (std::size_t k = 1; k < n; ++k) {
        const auto b = static_cast<unsigned char>(s[i + k]);
        if ((b & 0xC0) != 0x80) return 0;
        code = (code << 6) | (b & 0x3F);
    }
    if (code < min || code > 0x10FFFF || (code >= 0xD800 && code <= 0xDFFF)) return 0;
    return n;
}

inline void append_hex_byte(std::string& out, unsigned char b) {
    static constexpr char digits[] = "0123456789abcdef";
    out += "\\x";
    out += digits[b >> 4];
    out += digits[b & 0xF];
}

/// Appends s escaped, stopping after `max_chars` characters (each escape counts as one).
/// Returns the number of bytes of s consumed.
inline std::size_t append_escaped(std::string& out, std::string_view s, std::size_t max_chars, bool quote) {
    std::size_t i = 0;
    for (std::size_t chars = 0; i < s.size() && chars < max_chars; ++chars) {
        std::uint32_t code = 0;
        const std::size_t n = utf8_sequence(s, i, code);
        if (n == 0) {  // not UTF-8: the byte itself
            append_hex_byte(out, static_cast<unsigned char>(s[i]));
            ++i;
            continue;
        }
        if (code == '\n') {
            out += "\\n";
        } else if (code == '\r') {
            out += "\\r";
        } else if (code == '\t') {
            out += "\\t";
        } else if (code == '\\' || (quote && code == '\'')) {
            out += '\\';
            out += static_cast<char>(code);
        } else if (code < 0x20 || code == 0x7F) {
            append_hex_byte(out, static_cast<unsigned char>(code));
        } else if ((code >= 0x80 && code <= 0x9F) || code == 0x2028 || code == 0x2029) {
            // C1 controls (U+009B is a CSI to some terminals) and the Unicode line breaks.
            static constexpr char digits[] = "0123456789abcdef";
            out += "\\u";
            for (int shift = 12; shift >= 0; shift -= 4) out += digits[(code >> shift) & 0xF];
        } else {
            out.append(s.data() + i, n);
        }
        i += n;
    }
    return i;
}

}  // namespace quote_detail

/// Tokens longer than this many characters are cut in messages.
inline constexpr std::size_t kQuotedMaxChars = 64;

/// Whether s is valid UTF-8 (ASCII included).
inline bool is_valid_utf8(std::string_view s) noexcept {
    for (std::size_t i = 0; i < s.size();) {
        std::uint32_t code = 0;
        const std::size_t n = quote_detail::utf8_sequence(s, i, code);
        if (n == 0) return false;
        i += n;
    }
    return true;
}

/// s as one line of printable text, whole: control characters as \n, \r, \t, \xHH or \uHHHH,
/// bytes that are not UTF-8 as \xHH, a backslash doubled. For a file path in a message.
inline std::string escaped(std::string_view s) {
    std::string out;
    out.reserve(s.size());
    quote_detail::append_escaped(out, s, s.size(), false);
    return out;
}

/// 's' with single quotes, escaped as by escaped() (and a quote inside as \'), cut after
/// kQuotedMaxChars characters: 'the first 64 characters'…(50000000 bytes).
inline std::string in_quotes(std::string_view s) {
    std::string out;
    out.reserve(std::min(s.size(), kQuotedMaxChars) + 2);
    out += '\'';
    const std::size_t used = quote_detail::append_escaped(out, s, kQuotedMaxChars, true);
    out += '\'';
    if (used < s.size()) {
        out += "\xE2\x80\xA6(";  // U+2026 HORIZONTAL ELLIPSIS
        out += std::to_string(s.size());
        out += " bytes)";
    }
    return out;
}

/// A name shown bare (a progress line, a table, a list): s itself when escaped() keeps it as it
/// is and it has at most kQuotedMaxChars bytes, otherwise in_quotes(s), escaped and cut.
inline std::string bare_or_quoted(std::string_view s) {
    if (s.size() <= kQuotedMaxChars && escaped(s) == s) return std::string(s);
    return in_quotes(s);
}

}  // namespace qlift
