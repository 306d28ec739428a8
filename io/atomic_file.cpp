// The atomic output file (io/atomic_file.hpp): a temporary beside the destination, made the
// destination on commit without ever replacing a file it was not allowed to replace.

#include "io/atomic_file.hpp"

#include "io/interrupt.hpp"

#include <dirent.h>
#include <fcntl.h>
#include <signal.h>
#include <stdio.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstdlib>
#include <random>
#include <sstream>
#include <system_error>
#include <utility>

namespace qlift::io {

namespace fs = std::filesystem;

namespace {

std::string errno_text(int err) { return std::generic_category().message(err); }

/// link() failures that mean "this file system has no hard links" (not "the name is taken").
bool no_hard_links(int err) {
    return err == EPERM || err == ENOTSUP || err == EOPNOTSUPP || err == EMLINK || err == ENOSYS || err == EXDEV;
}

/// The pid in a temporary's name ".<name>.tmp-<pid>-<random>", or 0 if `entry` is not one.
pid_t temporary_pid(const std::string& entry, const std::string& prefix) {
    if (entry.compare(0, prefix.size(), prefix) != 0) return 0;
    std::size_t i = prefix.size();
    long long pid = 0;
    const std::size_t digits_from = i;
    while (i < entry.size() && entry[i] >= '0' && entry[i] <= '9' && i - digits_from < 10) pid = pid * 10 + (entry[i++] - '0');
    if (i == digits_from || i >= entry.size() || entry[i] != '-' || i + 1 == entry.size()) return 0;
    return pid > 0 && pid <= 0x7fffffff ? static_cast<pid_t>(pid) : 0;
}

}  // namespace

void AtomicFile::fail(const std::string& what) const { throw AtomicFileError(dest_.string() + ": " + what); }

AtomicFile::AtomicFile(fs::path dest, bool overwrite, ReplaceCheck may_replace)
    : dest_(std::move(dest)), may_replace_(std::move(may_replace)), overwrite_(overwrite) {
    const fs::path name = dest_.filename();
    if (name.empty() || name == "." || name == "..") fail("not a file name");
    std::error_code ec;
    const fs::file_status st = fs::status(dest_, ec);
    if (fs::exists(st)) {
        if (fs::is_directory(st)) fail("is a directory");
        check_replaceable();
        if (!overwrite_) throw OutputExists(dest_, true);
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

void AtomicFile::check_replaceable() const {
    if (!may_replace_) return;
    const std::string why = may_replace_(dest_);
    if (!why.empty()) throw OutputExists(dest_, false, why);
}

void AtomicFile::remove_stale_temporaries() const noexcept {
    // Appended piecewise: a one-expression concatenation trips a false -Wrestrict in GCC 12.
    std::string prefix = ".";
    prefix += dest_.filename().string();
    prefix += ".tmp-";
    DIR* d = ::opendir(dir_.c_str());
    if (d == nullptr) return;
    while (const dirent* e = ::readdir(d)) {
        const pid_t pid = temporary_pid(e->d_name, prefix);
        if (pid == 0 || pid == ::getpid()) continue;
        // ESRCH: no such process. EPERM (another user's live process) and success keep it.
        if (::kill(pid, 0) == 0 || errno != ESRCH) continue;
        ::unlinkat(::dirfd(d), e->d_name, 0);
    }
    ::closedir(d);
}

int AtomicFile::create() {
    if (!temp_.empty()) fail("the temporary file was already created (internal error)");
    remove_stale_temporaries();
    std::random_device rd;
    std::mt19937_64 rng((std::uint64_t{rd()} << 32) ^ rd() ^ static_cast<std::uint64_t>(::getpid()));
    for (int attempt = 0;; ++attempt) {
        std::ostringstream name;
        name << '.' << dest_.filename().string() << ".tmp-" << ::getpid() << '-' << std::hex << rng();
        const fs::path candidate = dir_ / name.str();
        // Registered first: a signal arriving at any moment after the file exists removes it.
        register_temporary(candidate, dest_);
        const int fd = ::open(candidate.c_str(), O_RDWR | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
        const int err = errno;
        if (fd >= 0) {
            fd_ = fd;
            temp_ = candidate;
            return fd_;
        }
        unregister_temporary(candidate);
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

    // Durable before it becomes visible.
    if (fd_ < 0) {
        fd_ = ::open(temp_.c_str(), O_RDONLY | O_CLOEXEC);
        if (fd_ < 0) fail("cannot sync the temporary file '" + temp_.string() + "' (" + errno_text(errno) + ")");
    }
    if (::fsync(fd_) != 0) {
        const int err = errno;
        fail("cannot sync the temporary file '" + temp_.string() + "' (" + errno_text(err) + ")");
    }
    close_fd();

    const auto appeared = [this] {
        throw OutputExists(dest_, true, "was created by another program while this one was being written; left untouched");
    };
    if (overwrite_) {
        std::error_code ec;
        if (fs::exists(fs::symlink_status(dest_, ec))) check_replaceable();
        if (::rename(temp_.c_str(), dest_.c_str()) != 0)
            fail("cannot rename the temporary file '" + temp_.string() + "' onto it (" + errno_text(errno) + ")");
        committed_ = true;
        unregister_temporary(temp_);
    } else if (::link(temp_.c_str(), dest_.c_str()) == 0) {
        // dest is complete; the temporary's own name goes (a failure leaves only a stray name).
        committed_ = true;
        ::unlink(temp_.c_str());
        unregister_temporary(temp_);
    } else {
        const int err = errno;
        if (err == EEXIST) appeared();
        if (!no_hard_links(err))
            fail("cannot link the temporary file '" + temp_.string() + "' to it (" + errno_text(err) + ")");
        // No hard links here: a rename that refuses to replace.
        if (::renameat2(AT_FDCWD, temp_.c_str(), AT_FDCWD, dest_.c_str(), RENAME_NOREPLACE) != 0) {
            const int err2 = errno;
            if (err2 == EEXIST) appeared();
            if (err2 == EINVAL || err2 == ENOSYS)
                throw Hinted<AtomicFileError>(Phrase(dest_.string() +
                                                     ": cannot be created without the risk of replacing a file made "
                                                     "meanwhile: this file system supports neither hard links nor "
                                                     "RENAME_NOREPLACE (use ")
                                                  .add(Option::overwrite)
                                                  .add(" to replace without that check)"));
            fail("cannot rename the temporary file '" + temp_.string() + "' to it (" + errno_text(err2) + ")");
        }
        committed_ = true;
        unregister_temporary(temp_);
    }

    // Persist the new directory entry (best effort).
    const int dfd = ::open(dir_.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (dfd >= 0) {
        ::fsync(dfd);
        ::close(dfd);
    }
}

}  // namespace qlift::io
