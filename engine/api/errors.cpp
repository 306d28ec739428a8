#include "engine/api/detail/errors.hpp"

#include <cstring>
#include <exception>
#include <string>
#include <utility>
#include <stdexcept>

#include "engine/jobs/archive_transform.hpp"
#include "engine/jobs/common.hpp"
#include "engine/transform/transform.hpp"
#include "io/archive.hpp"
#include "io/bvh.hpp"
#include "io/bvh_write.hpp"

namespace qlift::api {
namespace {

// The library's wording for the few messages io/ and the jobs phrase for the command line: the
// API's option is `overwrite` (Python: overwrite=True), not --force; the jobs' "--shifts 9 must
// be ..." is "shifts 9 must be ...". (The CLI does not go through here and keeps its hints.)
std::string api_wording(std::string m) {
    static const std::pair<const char*, const char*> replacements[] = {
        {"(use --force to overwrite)", "(overwrite replaces it)"},
        {"never replaced, even with --force", "never replaced, even with overwrite"},
        {"(use --force to replace without that check)", "(overwrite replaces it without that check)"},
        {": --shifts ", ": shifts "},
        {": --zero ", ": zero "},
        {" and --levels ", " and levels "},
        {"(--strict: nothing imported)", "(strict: nothing imported)"},
    };
    for (const auto& [from, to] : replacements)
        for (std::size_t at = m.find(from); at != std::string::npos; at = m.find(from, at + std::strlen(to)))
            m.replace(at, std::strlen(from), to);
    return m;
}

}  // namespace

void rethrow_public(bool command_line) {
    auto words = [command_line](const char* m) { return command_line ? std::string(m) : api_wording(m); };
    try {
        throw;
    } catch (const InputError&) {
        throw;
    } catch (const FileError&) {
        throw;
    } catch (const OutOfMemory&) {
        throw;
    } catch (const Cancelled&) {
        throw;
    } catch (const jobs::OutOfMemory& e) {
        throw OutOfMemory(e.what());
    } catch (const std::bad_alloc&) {
        if (command_line) throw;
        throw OutOfMemory("out of memory");
    } catch (const io::ArchiveError& e) {
        throw FileError(words(e.what()));
    } catch (const io::BvhError& e) {
        throw FileError(words(e.what()));
    } catch (const jobs::UserError& e) {
        throw FileError(words(e.what()));
    } catch (const std::invalid_argument& e) {  // TransformError, bad $QLIFT_ARCH-like arguments
        throw InputError(words(e.what()));
    } catch (const std::system_error& e) {
        throw FileError(words(e.what()));
    } catch (const std::exception& e) {
        throw FileError(words(e.what()));
    }
}

}  // namespace qlift::api
