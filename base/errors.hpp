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
    explicit OutOfMemory(std::string what) : what_(std::move(what)) {}
    const char* what() const noexcept override { return what_.c_str(); }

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
    }
    return "?";
}

/// An option's value that cannot be used (out of range, or in conflict with another option or
/// with a clip). what() is "<where>: <option's API name> <value> <problem>", for example
/// "a.h5: clip 'walk': shifts 9 exceeds 2^levels = 8"; `where` may be empty. A front end
/// rebuilds the line from the fields with its own name for `option`.
class OptionError : public InputError {
public:
    OptionError(Option option, std::string value, std::string problem, std::string where = {})
        : InputError(compose(where, option_name(option), value, problem)),
          option(option), value(std::move(value)), problem(std::move(problem)), where(std::move(where)) {}

    /// The line with `name` in place of the option's API name.
    std::string phrased(const std::string& name) const { return compose(where, name, value, problem); }

    Option option;
    std::string value;    ///< as given ("9")
    std::string problem;  ///< "exceeds 2^levels = 8"
    std::string where;    ///< "<file>: clip '<clip>'", or empty

private:
    static std::string compose(const std::string& where, const std::string& name, const std::string& value,
                               const std::string& problem) {
        return (where.empty() ? std::string() : where + ": ") + name + " " + value + " " + problem;
    }
};

/// An output that exists. `replaceable`: a file of the kind the job writes (an archive, a BVH
/// file of the set, a feature table), which asking to overwrite replaces; otherwise it is never
/// replaced (a folder, a user's other file). what() is "<path>: exists" with, for a file that is
/// never replaced, why.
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
