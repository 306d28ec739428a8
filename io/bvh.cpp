#include "io/bvh.hpp"
#include "io/decimal.hpp"
#include "io/euler.hpp"
#include "base/quote.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <charconv>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <system_error>
#include <unordered_map>
#include <utility>

namespace qlift::io {

namespace {

constexpr std::array<std::string_view, 6> channel_names{"Xposition", "Yposition", "Zposition",
                                                        "Xrotation", "Yrotation", "Zrotation"};

constexpr std::string_view channel_list = "Xposition|Yposition|Zposition|Xrotation|Yrotation|Zrotation";

// A joint has at most one of each channel, so CHANNELS can never list more than this.
constexpr std::uint64_t max_channels_per_joint = channel_names.size();

// '\n' is not blank here: line structure matters (one frame per line, arguments on their
// keyword's line), so callers handle it themselves.
bool is_blank(char c) noexcept { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

bool is_brace(std::string_view token) noexcept { return token == "{" || token == "}"; }

// Words that start a statement end the argument list of the one before, so that a whole
// joint may sit on one line ("JOINT B { OFFSET 0 1 0 End Site { OFFSET 0 1 0 } }").
bool is_keyword(std::string_view token) noexcept {
    return token == "OFFSET" || token == "CHANNELS" || token == "JOINT" || token == "End" || token == "ROOT" ||
           token == "MOTION";
}

// from_chars rejects a leading '+' that some exporters write, but must not be allowed to
// accept "+-1", hence the explicit check after stripping.
std::string_view strip_plus(std::string_view s) noexcept {
    if (s.size() > 1 && s[0] == '+' && s[1] != '-' && s[1] != '+') s.remove_prefix(1);
    return s;
}

/// The whole token as a finite double; std::nullopt for "1.2.3", "inf", "1e999", "" etc.
std::optional<double> to_double(std::string_view token) noexcept {
    const std::string_view s = strip_plus(token);
    double v = 0;
    const auto [end, ec] = read_double(s.data(), s.data() + s.size(), v);
    if (ec != std::errc{} || end != s.data() + s.size() || !std::isfinite(v)) return std::nullopt;
    return v;
}

/// The whole token as a non-negative integer.
std::optional<std::uint64_t> to_count(std::string_view token) noexcept {
    const std::string_view s = strip_plus(token);
    std::uint64_t v = 0;
    const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
    if (ec != std::errc{} || end != s.data() + s.size()) return std::nullopt;
    return v;
}

struct Token {
    std::string_view text;  ///< empty at end of input
    std::size_t line = 0;
};

std::string describe(const Token& t) { return t.text.empty() ? "end of file" : in_quotes(t.text); }

/// One parse of one text. The hierarchy is read as tokens (braces are tokens even when glued
/// to a word); the motion section is read line by line because a frame is exactly one line.
class Parser {
public:
    Parser(std::string_view text, const std::string& source) : text_(text), source_(source) {
        // Some Windows exporters start the file with a UTF-8 byte order mark.
        if (text_.starts_with("\xEF\xBB\xBF")) pos_ = 3;
    }

    BvhMotion parse() {
        // UTF-16 (and UTF-32) text would otherwise read as binary noise with NUL bytes.
        if (text_.starts_with("\xFF\xFE") || text_.starts_with("\xFE\xFF"))
            fail(1, "UTF-16 is not supported (the file starts with a UTF-16 byte order mark): save it as UTF-8 or ASCII");
        if (text_.starts_with(std::string_view("H\0", 2)) || text_.starts_with(std::string_view("\0H", 2)))
            fail(1, "UTF-16 is not supported (the file starts with 'H' and a NUL byte, as UTF-16 text does): save it "
                    "as UTF-8 or ASCII");
        expect(next(), "HIERARCHY", "expected HIERARCHY");
        Token t = next();
        if (t.text != "ROOT") fail(t.line, "expected ROOT, found " + describe(t));
        while (t.text == "ROOT") {
            parse_root(t);
            t = next();
        }
        if (t.text != "MOTION") fail(t.line, "expected ROOT or MOTION, found " + describe(t));
        parse_motion();
        return std::move(m_);
    }

private:
    // A ROOT or JOINT whose body is being read. Parsing is iterative so that absurdly deep
    // nesting cannot overflow the stack.
    struct OpenJoint {
        std::size_t joint;
        std::size_t brace_line;
        bool has_offset = false;
        bool has_channels = false;
        bool has_children = false;
    };

    [[noreturn]] void fail(std::size_t line, const std::string& message) const {
        throw BvhError(source_, line, message);
    }

    // The line of the last character: an end-of-file error should point at the file's last
    // line, not at the empty "line" after a final newline.
    std::size_t eof_line() const noexcept {
        return (!text_.empty() && text_.back() == '\n' && line_ > 1) ? line_ - 1 : line_;
    }

    Token scan() {
        while (pos_ < text_.size()) {
            const char c = text_[pos_];
            if (c == '\n') {
                ++line_;
            } else if (!is_blank(c)) {
                break;
            }
            ++pos_;
        }
        if (pos_ == text_.size()) return {{}, eof_line()};
        const std::size_t start = pos_;
        if (text_[pos_] == '{' || text_[pos_] == '}') {
            ++pos_;
        } else {
            while (pos_ < text_.size() && text_[pos_] != '\n' && !is_blank(text_[pos_]) && text_[pos_] != '{' &&
                   text_[pos_] != '}')
                ++pos_;
        }
        return {text_.substr(start, pos_ - start), line_};
    }

    Token next() {
        if (peeked_) return *std::exchange(peeked_, std::nullopt);
        return scan();
    }

    const Token& peek() {
        if (!peeked_) peeked_ = scan();
        return *peeked_;
    }

    /// The next token if it is an argument on `line` (not a brace or keyword, not past the
    /// line end).
    std::optional<Token> next_argument_on(std::size_t line) {
        const Token& t = peek();
        if (t.text.empty() || t.line != line || is_brace(t.text) || is_keyword(t.text)) return std::nullopt;
        return next();
    }

    void expect(const Token& t, std::string_view word, const std::string& expectation) {
        if (t.text != word) fail(t.line, expectation + ", found " + describe(t));
    }

    std::string joint_label(std::size_t joint) const { return "joint " + in_quotes(m_.joints[joint].name); }

    // Names are the rest of the keyword's line up to a brace; a few exporters put spaces in
    // names, so the words are kept, joined by single spaces.
    std::string read_name(const Token& keyword) {
        std::string name;
        while (const auto word = next_argument_on(keyword.line)) {
            if (!name.empty()) name += ' ';
            name += word->text;
        }
        if (name.empty()) fail(keyword.line, "expected a joint name after " + std::string(keyword.text));
        // The archive stores names as UTF-8 strings, and export writes them back as they are.
        for (const char ch : name)
            if (const auto c = static_cast<unsigned char>(ch); c < 0x20 || c == 0x7F)
                fail(keyword.line, "joint name " + in_quotes(name) + " contains a control character");
        if (!is_valid_utf8(name)) fail(keyword.line, "joint name " + in_quotes(name) + " is not valid UTF-8");
        return name;
    }

    std::array<double, 3> read_offset(const Token& keyword, const std::string& owner) {
        std::array<double, 3> offset{};
        std::size_t found = 0;
        while (const auto arg = next_argument_on(keyword.line)) {
            if (found < offset.size()) {
                const auto v = to_double(arg->text);
                if (!v) fail(arg->line, "bad number " + in_quotes(arg->text) + " in OFFSET of " + owner);
                offset[found] = *v;
            }
            ++found;
        }
        if (found != offset.size())
            fail(keyword.line, "OFFSET of " + owner + " has " + std::to_string(found) + " values, expected 3");
        return offset;
    }

    void read_channels(const Token& keyword, std::size_t joint) {
        const auto count_token = next_argument_on(keyword.line);
        const auto count = count_token ? to_count(count_token->text) : std::nullopt;
        if (!count || *count > max_channels_per_joint)
            fail(keyword.line, "expected a channel count 0..6 after CHANNELS in " + joint_label(joint) + ", found " +
                                   (count_token ? describe(*count_token) : std::string("end of line")));
        std::vector<Token> names;
        while (const auto name = next_argument_on(keyword.line)) names.push_back(*name);
        if (names.size() != *count)
            fail(keyword.line, "CHANNELS says " + std::to_string(*count) + " but " + std::to_string(names.size()) +
                                   " channel names follow in " + joint_label(joint));
        auto& channels = m_.joints[joint].channels;
        for (const Token& name : names) {
            const auto channel = parse_channel_name(name.text);
            if (!channel)
                fail(name.line,
                     "unknown channel " + in_quotes(name.text) + " (expected " + std::string(channel_list) + ")");
            // Repeating an axis is the only way to get more than 3 rotation (or position)
            // channels, so this also rules those out.
            if (std::find(channels.begin(), channels.end(), *channel) != channels.end())
                fail(name.line, "duplicate channel " + in_quotes(name.text) + " in " + joint_label(joint));
            channels.push_back(*channel);
        }
    }

    void read_end_site(const Token& end_keyword, std::size_t joint) {
        const Token site = next();
        expect(site, "Site", "expected 'Site' after 'End'");
        if (m_.joints[joint].end_site) fail(end_keyword.line, joint_label(joint) + " has a second End Site");
        const std::string owner = "End Site of " + joint_label(joint);
        expect(next(), "{", "expected '{' after " + owner);
        const Token offset = next();
        expect(offset, "OFFSET", "expected OFFSET in " + owner);
        m_.joints[joint].end_site = read_offset(offset, owner);
        expect(next(), "}", "expected '}' closing " + owner);
    }

    void open_joint(const Token& keyword, int parent, std::vector<OpenJoint>& open) {
        if (open.size() >= max_bvh_depth)
            fail(keyword.line, "the hierarchy is deeper than " + std::to_string(max_bvh_depth) +
                                   " joints (real skeletons have fewer than 100 levels)");
        BvhJoint joint;
        joint.name = read_name(keyword);
        // Joints are looked up by name (joint_names in the archive, every BVH tool): two joints
        // of one name make that ambiguous.
        if (const auto [it, fresh] = name_lines_.emplace(joint.name, keyword.line); !fresh)
            fail(keyword.line, "joint name " + in_quotes(joint.name) + " is already used on line " +
                                   std::to_string(it->second) + " (joint names must be distinct)");
        joint.parent = parent;
        m_.joints.push_back(std::move(joint));
        const std::size_t index = m_.joints.size() - 1;
        const Token brace = next();
        expect(brace, "{", "expected '{' after " + std::string(keyword.text) + " " + in_quotes(m_.joints[index].name));
        open.push_back({index, brace.line});
    }

    void parse_root(const Token& root_keyword) {
        std::vector<OpenJoint> open;
        open_joint(root_keyword, -1, open);
        while (!open.empty()) {
            const Token t = next();
            OpenJoint& top = open.back();
            if (t.text == "}") {
                if (!top.has_offset) fail(t.line, joint_label(top.joint) + " has no OFFSET");
                open.pop_back();
            } else if (t.text == "OFFSET") {
                if (top.has_offset) fail(t.line, joint_label(top.joint) + " has a second OFFSET");
                top.has_offset = true;
                m_.joints[top.joint].offset = read_offset(t, joint_label(top.joint));
            } else if (t.text == "CHANNELS") {
                if (top.has_channels) fail(t.line, joint_label(top.joint) + " has a second CHANNELS");
                // Motion values are stored joint by joint in file order; a CHANNELS after a
                // child would make that order ambiguous.
                if (top.has_children)
                    fail(t.line, "CHANNELS of " + joint_label(top.joint) + " must come before its children");
                top.has_channels = true;
                read_channels(t, top.joint);
            } else if (t.text == "JOINT") {
                top.has_children = true;
                open_joint(t, static_cast<int>(top.joint), open);  // invalidates `top`
            } else if (t.text == "End") {
                top.has_children = true;
                read_end_site(t, top.joint);
            } else if (t.text.empty() || t.text == "MOTION" || t.text == "ROOT") {
                fail(t.line, "expected '}' closing " + joint_label(top.joint) + " (opened on line " +
                                 std::to_string(top.brace_line) + "), found " + describe(t));
            } else {
                fail(t.line, "expected OFFSET, CHANNELS, JOINT, End Site or '}' in " + joint_label(top.joint) +
                                 ", found " + describe(t));
            }
        }
    }

    /// [pos_, end of line) and moves pos_ past the line's '\n'.
    std::string_view take_line() {
        const std::size_t start = pos_;
        const char* nl = static_cast<const char*>(std::memchr(text_.data() + start, '\n', text_.size() - start));
        const std::size_t end = nl ? static_cast<std::size_t>(nl - text_.data()) : text_.size();
        pos_ = nl ? end + 1 : end;
        if (nl) ++line_;
        return text_.substr(start, end - start);
    }

    static std::string_view first_word(std::string_view line) {
        std::size_t b = 0;
        while (b < line.size() && is_blank(line[b])) ++b;
        std::size_t e = b;
        while (e < line.size() && !is_blank(line[e])) ++e;
        return line.substr(b, e - b);
    }

    void parse_motion() {
        expect(next(), "Frames:", "expected 'Frames:' after MOTION");
        const Token frames_token = next();
        const auto frames = to_count(frames_token.text);
        if (!frames)
            fail(frames_token.line, "expected a non-negative integer after 'Frames:', found " + describe(frames_token));
        expect(next(), "Frame", "expected 'Frame Time:'");
        expect(next(), "Time:", "expected 'Frame Time:'");
        const Token time_token = next();
        const auto frame_time = to_double(time_token.text);
        if (!frame_time || *frame_time <= 0)
            fail(time_token.line, "expected a finite Frame Time > 0, found " + describe(time_token));
        // A subnormal time parses but its rate, 1 / Frame Time, is infinite: refused here, with
        // the line, rather than by the archive writer (which would end the whole import).
        if (!std::isfinite(1.0 / *frame_time))
            fail(time_token.line, "Frame Time " + describe(time_token) + " is too small: its rate, 1 / Frame Time, is not finite");
        m_.frames = *frames;
        m_.frame_time = *frame_time;

        // The tokenizer stopped right after the Frame Time value (nothing was peeked), so the
        // rest of its line must be empty before frame lines start.
        if (const std::string_view rest = first_word(take_line()); !rest.empty())
            fail(time_token.line, "expected end of line after Frame Time, found " + in_quotes(rest));

        const std::size_t channels = m_.channel_count();
        // Without values nothing in the file backs the frame count, and it sizes every
        // per-frame array derived from this motion.
        if (channels == 0 && *frames > 0)
            fail(frames_token.line, "Frames: " + std::to_string(*frames) + " but no joint has channels");
        // A file claiming more frames than it could possibly hold (a value is at least a digit
        // and a separator) must not make us allocate for them.
        if (channels > 0) {
            const std::size_t frames_that_fit = (text_.size() - pos_) / (2 * channels) + 1;
            m_.values.reserve(std::min<std::uint64_t>(*frames, frames_that_fit) * channels);
        }
        std::uint64_t done = 0;
        while (pos_ < text_.size()) {
            const std::size_t line_number = line_;
            const std::string_view line = take_line();
            if (first_word(line).empty()) continue;
            if (done == *frames)
                fail(line_number, "expected end of file after " + std::to_string(done) + " frames, found " +
                                      in_quotes(first_word(line)));
            read_frame(line, line_number, done + 1, channels);
            ++done;
        }
        if (done < *frames)
            fail(eof_line(), "file ends after " + std::to_string(done) + " of " + std::to_string(*frames) + " frames");
    }

    // Frames are numbered from 1 in messages, like lines.
    void read_frame(std::string_view line, std::size_t line_number, std::uint64_t frame, std::size_t channels) {
        std::size_t found = 0;
        std::size_t i = 0;
        while (true) {
            while (i < line.size() && is_blank(line[i])) ++i;
            if (i == line.size()) break;
            const std::size_t start = i;
            // Past the expected count the values are only counted, for the error message.
            if (found < channels) {
                // One pass: read_double reads the number where the token starts, and the token is
                // good when the number ends where the token does (as to_double decides it).
                std::size_t from = start;
                if (line[from] == '+' && from + 1 < line.size() && line[from + 1] != '-' && line[from + 1] != '+') ++from;
                double v = 0;
                const auto [end, ec] = read_double(line.data() + from, line.data() + line.size(), v);
                i = std::size_t(end - line.data());
                if (ec != std::errc{} || (i < line.size() && !is_blank(line[i])) || !std::isfinite(v) || from == i) {
                    i = start;
                    while (i < line.size() && !is_blank(line[i])) ++i;
                    const std::string_view token = line.substr(start, i - start);
                    fail(line_number, "bad number " + in_quotes(token) + " in frame " + std::to_string(frame) +
                                          " (value " + std::to_string(found + 1) + " of " +
                                          std::to_string(channels) + ")");
                }
                m_.values.push_back(v);
            } else {
                while (i < line.size() && !is_blank(line[i])) ++i;
            }
            ++found;
        }
        if (found != channels)
            fail(line_number, "frame " + std::to_string(frame) + " has " + std::to_string(found) +
                                  " values, expected " + std::to_string(channels));
    }

    std::string_view text_;
    const std::string& source_;
    std::size_t pos_ = 0;
    std::size_t line_ = 1;
    std::optional<Token> peeked_;
    std::unordered_map<std::string, std::size_t> name_lines_;  // each joint name's line
    BvhMotion m_;
};

// The motion may have been built by hand rather than parsed; reading past `values` would be
// silent memory corruption.
std::size_t checked_channel_count(const BvhMotion& m, const char* caller) {
    const std::size_t channels = m.channel_count();
    if (m.values.size() != m.frames * channels)
        throw std::invalid_argument(std::string(caller) + ": values has " + std::to_string(m.values.size()) +
                                    " entries, expected frames x channels = " + std::to_string(m.frames) + " x " +
                                    std::to_string(channels));
    return channels;
}

void check_frame_range(const BvhMotion& m, std::size_t first, std::size_t count, const char* caller) {
    if (first > m.frames || count > m.frames - first)
        throw std::invalid_argument(std::string(caller) + ": frames " + std::to_string(first) + " to " +
                                    std::to_string(first + count) + " asked for, the motion has " + std::to_string(m.frames));
}

}  // namespace

std::string_view channel_name(BvhChannel c) noexcept {
    const auto i = static_cast<std::size_t>(c);
    return i < channel_names.size() ? channel_names[i] : std::string_view{};
}

std::optional<BvhChannel> parse_channel_name(std::string_view s) noexcept {
    for (std::size_t i = 0; i < channel_names.size(); ++i)
        if (channel_names[i] == s) return static_cast<BvhChannel>(i);
    return std::nullopt;
}

std::uint8_t position_axes(const std::vector<BvhChannel>& channels) noexcept {
    std::uint8_t axes = 0;
    for (const BvhChannel c : channels) {
        if (c == BvhChannel::Xposition) axes |= 1;
        if (c == BvhChannel::Yposition) axes |= 2;
        if (c == BvhChannel::Zposition) axes |= 4;
    }
    return axes;
}

std::size_t BvhMotion::channel_count() const noexcept {
    std::size_t n = 0;
    for (const BvhJoint& j : joints) n += j.channels.size();
    return n;
}

BvhError::BvhError(const std::string& file, std::size_t line, const std::string& message)
    : FileError(escaped(file) + (line > 0 ? ":" + std::to_string(line) : std::string()) + ": " + message),
      file_(file),
      line_(line) {}

namespace {

std::string file_type_name(mode_t mode) {
    if (S_ISDIR(mode)) return "a folder";
    if (S_ISFIFO(mode)) return "a FIFO";
    if (S_ISCHR(mode)) return "a character device";
    if (S_ISBLK(mode)) return "a block device";
    if (S_ISSOCK(mode)) return "a socket";
    return "not a regular file";
}

std::string limit_text(std::uint64_t bytes) {
    if (bytes % (std::uint64_t(1) << 20) != 0) return std::to_string(bytes) + " bytes";
    return std::to_string(bytes >> 20) + " MiB";
}

// The refusal of a file larger than max_bytes, naming the option that raises the limit.
[[noreturn]] void too_large(const std::string& file, std::uint64_t max_bytes, const std::string& how_large) {
    const Phrase why = Phrase("the file is " + how_large + ", more than the " + limit_text(max_bytes) +
                              " a BVH file may have (")
                           .add(Option::max_bvh_bytes)
                           .add(" raises the limit)");
    throw Hinted<BvhError>(Phrase(escaped(file) + ": ").add(why), BvhError(file, 0, why.api()));
}

}  // namespace

BvhMotion read_bvh(const std::filesystem::path& path, std::uint64_t max_bytes) {
    const std::string name = path.string();
    auto errno_text = [] { return std::generic_category().message(errno); };
    // O_NONBLOCK: opening a FIFO without a writer would otherwise wait forever; it changes
    // nothing for a regular file.
    const int fd = ::open(name.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
    if (fd < 0) throw BvhError(name, 0, "cannot open file (" + errno_text() + ")");
    struct Closer {
        int fd;
        ~Closer() { ::close(fd); }
    } closer{fd};
    struct stat st {};
    if (::fstat(fd, &st) != 0) throw BvhError(name, 0, "cannot read file (" + errno_text() + ")");
    if (!S_ISREG(st.st_mode))
        throw BvhError(name, 0, "is " + file_type_name(st.st_mode) + ", not a regular file (a BVH file is read whole)");
    const auto size = static_cast<std::uint64_t>(st.st_size);
    if (size > max_bytes) too_large(name, max_bytes, std::to_string(size) + " bytes");
    std::string text;
    text.reserve(size);
    // Read to EOF rather than trusting the size (the file may change), but never past the limit.
    char buffer[1 << 16];
    while (true) {
        const ssize_t n = ::read(fd, buffer, sizeof buffer);
        if (n < 0) {
            if (errno == EINTR) continue;
            throw BvhError(name, 0, "cannot read file (" + errno_text() + ")");
        }
        if (n == 0) break;
        if (static_cast<std::uint64_t>(n) > max_bytes - text.size())
            too_large(name, max_bytes, "growing while being read, and now larger");
        text.append(buffer, static_cast<std::size_t>(n));
    }
    return parse_bvh(text, name);
}

BvhMotion parse_bvh(std::string_view text, const std::string& source_name) {
    return Parser(text, source_name).parse();
}

void bvh_rotations(const BvhMotion& m, std::size_t first, std::size_t count, const double* previous, double* out) {
    const std::size_t joints = m.joints.size();
    const std::size_t channels = checked_channel_count(m, "bvh_rotations");
    check_frame_range(m, first, count, "bvh_rotations");
    for (std::size_t f = 0; f < count; ++f) {
        const double* values = m.values.data() + (first + f) * channels;
        double* frame_out = out + f * joints * 4;
        const double* prev_frame = f > 0 ? frame_out - joints * 4 : previous;
        for (std::size_t j = 0; j < joints; ++j) {
            Quat<double> q = identity<double>();
            for (const BvhChannel c : m.joints[j].channels) {
                if (is_rotation_channel(c)) q = q * channel_rotation(c, *values);
                ++values;
            }
            double* o = frame_out + j * 4;
            bool flip = q.w < 0;
            if (prev_frame) {
                const double* prev = prev_frame + j * 4;
                flip = dot(q, Quat<double>{prev[0], prev[1], prev[2], prev[3]}) < 0;
            }
            const Quat<double> r = q * ((flip ? -1.0 : 1.0) / norm(q));
            o[0] = r.w;
            o[1] = r.x;
            o[2] = r.y;
            o[3] = r.z;
        }
    }
}

std::vector<double> bvh_rotations(const BvhMotion& m) {
    std::vector<double> out(m.frames * m.joints.size() * 4);
    bvh_rotations(m, 0, m.frames, nullptr, out.data());
    return out;
}

void bvh_translations(const BvhMotion& m, std::size_t first, std::size_t count, double* out) {
    const std::size_t joints = m.joints.size();
    const std::size_t channels = checked_channel_count(m, "bvh_translations");
    check_frame_range(m, first, count, "bvh_translations");
    std::fill(out, out + count * joints * 3, 0.0);
    for (std::size_t f = 0; f < count; ++f) {
        const double* values = m.values.data() + (first + f) * channels;
        double* frame_out = out + f * joints * 3;
        for (std::size_t j = 0; j < joints; ++j) {
            for (const BvhChannel c : m.joints[j].channels) {
                if (!is_rotation_channel(c)) frame_out[j * 3 + static_cast<std::size_t>(c)] = *values;
                ++values;
            }
        }
    }
}

std::vector<double> bvh_translations(const BvhMotion& m) {
    std::vector<double> out(m.frames * m.joints.size() * 3);
    bvh_translations(m, 0, m.frames, out.data());
    return out;
}

}  // namespace qlift::io
