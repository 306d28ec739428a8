#include "engine/api/errors.hpp"

#include <exception>
#include <stdexcept>

#include "engine/jobs/archive_transform.hpp"
#include "engine/jobs/common.hpp"
#include "engine/transform.hpp"
#include "io/archive.hpp"
#include "io/bvh.hpp"
#include "io/bvh_write.hpp"

namespace qlift::api {

void rethrow_public() {
    try {
        throw;
    } catch (const InputError&) {
        throw;
    } catch (const FileError&) {
        throw;
    } catch (const OutOfMemory&) {
        throw;
    } catch (const jobs::OutOfMemory& e) {
        throw OutOfMemory(e.what());
    } catch (const std::bad_alloc&) {
        throw OutOfMemory("out of memory");
    } catch (const io::ArchiveError& e) {
        throw FileError(e.what());
    } catch (const io::BvhError& e) {
        throw FileError(e.what());
    } catch (const jobs::UserError& e) {
        throw FileError(e.what());
    } catch (const std::invalid_argument& e) {  // TransformError, bad $QLIFT_ARCH-like arguments
        throw InputError(e.what());
    } catch (const std::system_error& e) {
        throw FileError(e.what());
    } catch (const std::exception& e) {
        throw FileError(e.what());
    }
}

}  // namespace qlift::api
