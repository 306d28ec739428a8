#pragma once
// What every archive job of the API does around the jobs layer (engine/api/jobs.hpp): the
// cancellation check and memory running out said in the job's words. Internal to the library.

#include <filesystem>

#include "engine/api/detail/errors.hpp"
#include "engine/api/qlift.hpp"

namespace qlift::api {

/// Throws Cancelled if the job's CancelFlag is raised; `out` is the job's output.
void check_cancelled(const JobControl& c, const std::filesystem::path& out);

/// Runs the job f, named `job` ("denoise", as the command): cancelled before it starts if
/// asked, memory running out an OutOfMemory that names the job.
template <class F>
decltype(auto) run_job(const char* job, const JobControl& c, const std::filesystem::path& out, F&& f) {
    try {
        check_cancelled(c, out);
        return f();
    } catch (...) {
        rethrow_public(job);
    }
}

}  // namespace qlift::api
