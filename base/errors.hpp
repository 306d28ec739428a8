#pragma once
// The library's errors, thrown by every layer and caught by the front ends (cli/, python/).
// Two families, as the public API promises: InputError (bad data or arguments) and FileError (a
// file that cannot be read or written, or whose contents are malformed), plus OutOfMemory and
// Cancelled. The structured kinds below carry data, so that each front end phrases them in its
// own vocabulary (the command line's `--force`, Python's `overwrite=True`): a message thrown
// below cli/ never names a command-line option. what() is one printable line that names the
// file, clip and dataset where they apply, in the library's words.

#include <cstddef>
#include <filesystem>
#include <new>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace qlift {

/// Bad input data or arguments: a shape, a non-finite or non-unit quaternion, too many levels,
/// an option out of range, an architecture the CPU lacks.
class InputError : public std::invalid_argument {
public:
    using std::invalid_argument::invalid_argument;
};

/// A file that cannot be read or written, or whose contents are malformed (a missing file, not
/// a qlift archive, a bad BVH line, an existing output): what() names the file.
class FileError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

/// Memory ran out; what() says what was being done (the file, clip and block size).
class OutOfMemory : public std::bad_alloc {
public:
    explicit OutOfMemory(std::string what, std::size_t block_frames = 0)
        : block_frames(block_frames), what_(std::move(what)) {}
    const char* what() const noexcept override { return what_.c_str(); }

    /// The frames per block of the work that ran out (0: not processed in blocks): a smaller
    /// block needs less memory.
    std::size_t block_frames;
    /// Whether fewer threads need less memory (work of several clips or blocks was in flight at
    /// once); a front end suggests fewer threads only then.
    bool fewer_threads_help = true;

private:
    std::string what_;
};

/// A job stopped by its cancellation flag; what() names the job's output.
class Cancelled : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

/// The options whose values a job checks only once it knows a clip (a level count that depends
/// on its length, a shift count bounded by 2^levels): named here so that each front end can say
/// which of its own options to change.
enum class Option {
    levels,
    shifts,
    zero,
    tau,
    threads,
    block_frames,
    rate,
    window,
    hop,
    clips,
    strict,
    renormalize,
    compression,
    arch,
    overwrite,
    frame,
    max_bvh_bytes,
    precision,
    shell,
    unit,
    max_angle,
    gains,
    joints,
    coarse_gain,
};

/// The API's name of an option ("levels", "block_frames"): the field of the options struct and
/// the Python keyword.
constexpr const char* option_name(Option o) noexcept {
    switch (o) {
        case Option::levels: return "levels";
        case Option::shifts: return "shifts";
        case Option::zero: return "zero";
        case Option::tau: return "tau";
        case Option::threads: return "threads";
        case Option::block_frames: return "block_frames";
        case Option::rate: return "rate";
        case Option::window: return "window";
        case Option::hop: return "hop";
        case Option::clips: return "clips";
        case Option::strict: return "strict";
        case Option::renormalize: return "renormalize";
        case Option::compression: return "compression";
        case Option::arch: return "arch";
        case Option::overwrite: return "overwrite";
        case Option::frame: return "frame";
        case Option::max_bvh_bytes: return "max_bvh_bytes";
        case Option::precision: return "precision";
        case Option::shell: return "shell";
        case Option::unit: return "unit";
        case Option::max_angle: return "max_angle";
        case Option::gains: return "gains";
        case Option::joints: return "joints";
        case Option::coarse_gain: return "coarse_gain";
    }
    return "?";
}

/// One line of text that names options in it ("...; renormalize accepts it"), kept in pieces so
/// that each front end names the options its own way. api() names them as the API does.
class Phrase {
public:
    Phrase() = default;
    Phrase(std::string text) { add(std::move(text)); }  // NOLINT: a plain line is a phrase
    Phrase(const char* text) : Phrase(std::string(text)) {}

    Phrase& add(std::string text) {
        pieces_.push_back({std::move(text), false, Option::levels});
        return *this;
    }
    Phrase& add(const char* text) { return add(std::string(text)); }
    Phrase& add(Option option) {
        pieces_.push_back({{}, true, option});
        return *this;
    }
    Phrase& add(const Phrase& more) {
        pieces_.insert(pieces_.end(), more.pieces_.begin(), more.pieces_.end());
        return *this;
    }
    /// The line with name(option) for each option.
    template <class Name>
    std::string phrased(Name&& name) const {
        std::string s;
        for (const Piece& p : pieces_) s += p.is_option ? std::string(name(p.option)) : p.text;
        return s;
    }
    std::string api() const { return phrased(option_name); }

private:
    struct Piece {
        std::string text;
        bool is_option;
        Option option;
    };
    std::vector<Piece> pieces_;
};

/// The part of an error that names options as the remedy ("(strict: nothing imported)",
/// "use frame local"): caught as `const OptionHint&` by a front end that rebuilds the line.
struct OptionHint {
    Phrase line;
};

/// An error of kind Base (InputError, FileError or a type derived from them) whose what() is
/// hint.api(), its line kept in pieces for the front ends.
template <class Base>
class Hinted : public Base, public OptionHint {
public:
    explicit Hinted(Phrase phrase) : Base(phrase.api()), OptionHint{std::move(phrase)} {}
    /// `base` made by its own constructor; `phrase` its line in pieces (base.what() == phrase.api()).
    Hinted(Phrase phrase, Base base) : Base(std::move(base)), OptionHint{std::move(phrase)} {}
};

/// An option's value that cannot be used (out of range, or in conflict with another option or
/// with a clip). what() is "<where>: <option's API name> <value> <problem>", for example
/// "a.h5: clip 'walk': shifts 9 exceeds 2^levels = 8"; `where` may be empty. A front end
/// rebuilds the line from the fields with its own name for `option`.
class OptionError : public InputError {
public:
    /// `problem` may name other options ("must be between 0 and levels 2"): a Phrase.
    OptionError(Option option, std::string value, Phrase problem, std::string where = {})
        : InputError(compose(where, option_name(option), value, problem.api())),
          option(option), value(std::move(value)), problem(problem.api()), where(std::move(where)),
          problem_phrase(std::move(problem)) {}

    /// The line with `name` in place of the option's API name.
    std::string phrased(const std::string& name) const { return compose(where, name, value, problem); }
    /// The line with name(o) for this option and for those the problem names.
    template <class Name>
    std::string phrased_with(Name&& name) const {
        return compose(where, std::string(name(option)), value, problem_phrase.phrased(name));
    }

    Option option;
    std::string value;    ///< as given ("9")
    std::string problem;  ///< "exceeds 2^levels = 8"
    std::string where;    ///< "<file>: clip '<clip>'", or empty
    Phrase problem_phrase;  ///< `problem` in pieces

private:
    static std::string compose(const std::string& where, const std::string& name, const std::string& value,
                               const std::string& problem) {
        return (where.empty() ? std::string() : where + ": ") + name + " " + value + " " + problem;
    }
};

/// An output that exists. `replaceable`: a file of the kind the job writes (an archive, a BVH
/// file of the set, a feature table), which asking to overwrite replaces; otherwise it is never
/// replaced (a folder, a user's other file). what() is "<path>: exists" with why in parentheses:
/// for a file that is never replaced, why not; for a replaceable one, how it came to exist when
/// that is not the plain case ("was created by another program while this one was being written").
class OutputExists : public FileError {
public:
    OutputExists(std::filesystem::path path, bool replaceable, std::string why = {})
        : FileError(path.string() + ": exists" + (why.empty() ? std::string() : " (" + why + ")")),
          path(std::move(path)), replaceable(replaceable), why(std::move(why)) {}

    std::filesystem::path path;
    bool replaceable;
    std::string why;  ///< for a file never replaced: "not a qlift archive", "a directory"
};

}  // namespace qlift
