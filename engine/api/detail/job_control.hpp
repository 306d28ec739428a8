#pragma once
// What every archive job of the API does around the jobs layer (engine/api/jobs.hpp): the
// cancellation check and the translation of internal exceptions in the job's wording. Internal
// to the library.

#include <filesystem>

#include "engine/api/detail/errors.hpp"
#include "engine/api/qlift.hpp"

namespace qlift::api {

/// Throws Cancelled if the job's CancelFlag is raised; `out` is the job's output.
void check_cancelled(const JobControl& c, const std::filesystem::path& out);

/// Runs the job f: cancelled before it starts if asked, its exceptions made public ones in the
/// job's wording (a Cancelled passes as it is).
template <class F>
decltype(auto) run_job(const JobControl& c, const std::filesystem::path& out, F&& f) {
    try {
        check_cancelled(c, out);
        return f();
    } catch (...) {
        rethrow_public(c.wording == Wording::command_line);
    }
}

}  // namespace qlift::api
