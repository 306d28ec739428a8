#include "engine/api/detail/errors.hpp"

#include <exception>
#include <new>
#include <string>
#include <system_error>

namespace qlift::api {

// Every layer throws base/errors.hpp's types; what is left to translate is memory running out
// where no layer could say more, and the standard library's own exceptions.
void rethrow_public(const char* job) {
    try {
        throw;
    } catch (const OutOfMemory&) {
        throw;
    } catch (const std::bad_alloc&) {
        throw OutOfMemory(job ? std::string("out of memory while running qlift ") + job : std::string("out of memory"));
    } catch (const InputError&) {
        throw;
    } catch (const FileError&) {
        throw;
    } catch (const Cancelled&) {
        throw;
    } catch (const std::invalid_argument& e) {  // the standard library's (std::stoi and the like)
        throw InputError(e.what());
    } catch (const std::exception& e) {  // std::filesystem_error and other std::system_errors
        throw FileError(e.what());
    }
}

}  // namespace qlift::api
