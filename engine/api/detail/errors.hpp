#pragma once
// The API boundary (engine/api/qlift.hpp): the layers throw base/errors.hpp's types; here memory
// running out becomes OutOfMemory with the job's words. Internal to the library.

#include <locale>
#include <new>
#include <sstream>
#include <string>

#include "base/text.hpp"
#include "engine/api/qlift.hpp"

namespace qlift::api {

/// Runs f, rethrowing a std::bad_alloc as OutOfMemory (and the standard library's exceptions as
/// InputError or FileError).
template <class F>
decltype(auto) translated(F&& f);

/// Rethrows the exception being handled as a public one (call from a catch block); a plain
/// std::bad_alloc becomes OutOfMemory("out of memory while running qlift <job>"), or "out of
/// memory" without a job.
[[noreturn]] void rethrow_public(const char* job = nullptr);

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
