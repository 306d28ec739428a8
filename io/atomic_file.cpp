// The atomic output file (io/atomic_file.hpp): a temporary beside the destination, made the
// destination on commit.

#include "io/atomic_file.hpp"

#include "io/interrupt.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <random>
#include <sstream>
#include <system_error>
#include <utility>

namespace qlift::io {

namespace fs = std::filesystem;

namespace {
std::string errno_text(int err) { return std::generic_category().message(err); }
}  // namespace

void AtomicFile::fail(const std::string& what) const { throw AtomicFileError(dest_.string() + ": " + what); }

AtomicFile::AtomicFile(fs::path dest, bool overwrite) : dest_(std::move(dest)), overwrite_(overwrite) {
    const fs::path name = dest_.filename();
    if (name.empty() || name == "." || name == "..") fail("not a file name");
    std::error_code ec;
    const fs::file_status st = fs::status(dest_, ec);
    if (fs::exists(st)) {
        if (fs::is_directory(st)) fail("is a directory");
        if (!overwrite_) fail("exists (use --force to overwrite)");
    }
    dir_ = dest_.has_parent_path() ? dest_.parent_path() : fs::path(".");
    if (!fs::is_directory(dir_, ec)) fail("folder '" + dir_.string() + "' does not exist");
}

AtomicFile::~AtomicFile() {
    if (fd_ >= 0) ::close(fd_);
    if (!committed_ && !temp_.empty()) {
        ::unlink(temp_.c_str());
        unregister_temporary(temp_);  // after the unlink: no window without either
    }
}

int AtomicFile::create() {
    if (!temp_.empty()) fail("the temporary file was already created (internal error)");
    std::random_device rd;
    std::mt19937_64 rng((std::uint64_t{rd()} << 32) ^ rd() ^ static_cast<std::uint64_t>(::getpid()));
    for (int attempt = 0;; ++attempt) {
        std::ostringstream name;
        name << '.' << dest_.filename().string() << ".tmp-" << ::getpid() << '-' << std::hex << rng();
        const fs::path candidate = dir_ / name.str();
        const int fd = ::open(candidate.c_str(), O_RDWR | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
        const int err = errno;
        if (fd >= 0) {
            fd_ = fd;
            temp_ = candidate;
            register_temporary(temp_, dest_);
            return fd_;
        }
        if (err != EEXIST || attempt >= 8)
            fail("cannot create the temporary file '" + candidate.string() + "' (" + errno_text(err) + ")");
    }
}

void AtomicFile::close_fd() {
    if (fd_ < 0) return;
    if (::close(std::exchange(fd_, -1)) != 0)
        fail("cannot close the temporary file '" + temp_.string() + "' (" + errno_text(errno) + ")");
}

void AtomicFile::commit() {
    if (committed_) fail("already committed");
    if (temp_.empty()) fail("no temporary file to commit (internal error)");

    // Durable before the rename makes it visible.
    if (fd_ < 0) {
        fd_ = ::open(temp_.c_str(), O_RDONLY | O_CLOEXEC);
        if (fd_ < 0) fail("cannot sync the temporary file '" + temp_.string() + "' (" + errno_text(errno) + ")");
    }
    if (::fsync(fd_) != 0) {
        const int err = errno;
        fail("cannot sync the temporary file '" + temp_.string() + "' (" + errno_text(err) + ")");
    }
    close_fd();

    std::error_code ec;
    if (!overwrite_ && fs::exists(dest_, ec)) fail("exists (use --force to overwrite)");
    fs::rename(temp_, dest_, ec);
    if (ec) fail("cannot rename the temporary file '" + temp_.string() + "' onto it (" + ec.message() + ")");
    committed_ = true;
    unregister_temporary(temp_);

    // Persist the rename itself (best effort).
    const int dfd = ::open(dir_.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (dfd >= 0) {
        ::fsync(dfd);
        ::close(dfd);
    }
}

}  // namespace qlift::io
