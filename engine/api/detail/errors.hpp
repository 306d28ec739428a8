#pragma once
// The API boundary (engine/api/qlift.hpp): every internal exception becomes a public one with the
// same one-line message. Internal to the library.

#include <locale>
#include <new>
#include <sstream>
#include <string>

#include "base/text.hpp"
#include "engine/api/qlift.hpp"

namespace qlift::api {

/// Runs f, rethrowing internal exceptions as InputError, FileError or OutOfMemory.
template <class F>
decltype(auto) translated(F&& f);

/// Rethrows the exception being handled as a public one (call from a catch block). With
/// `command_line` (JobControl::wording) messages keep the command's option names and a plain
/// std::bad_alloc stays one.
[[noreturn]] void rethrow_public(bool command_line = false);

template <class F>
decltype(auto) translated(F&& f) {
    try {
        return f();
    } catch (...) {
        rethrow_public();
    }
}

using ::qlift::num;  // base/text.hpp

}  // namespace qlift::api
