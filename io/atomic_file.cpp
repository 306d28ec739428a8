// The atomic output file (io/atomic_file.hpp): a temporary beside the destination, made the
// destination on commit without ever replacing a file it was not allowed to replace.

#include "io/atomic_file.hpp"

#include "io/interrupt.hpp"

#include <dirent.h>
#include <fcntl.h>
#include <signal.h>
#include <stdio.h>
#include <unistd.h>

#include <sys/stat.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdint>
#include <cstdlib>
#include <random>
#include <sstream>
#include <system_error>
#include <utility>
#include <vector>

namespace qlift::io {

namespace fs = std::filesystem;

namespace {

std::string errno_text(int err) { return std::generic_category().message(err); }

/// link() failures that mean "this file system has no hard links" (not "the name is taken").
bool no_hard_links(int err) {
    return err == EPERM || err == ENOTSUP || err == EOPNOTSUPP || err == EMLINK || err == ENOSYS || err == EXDEV;
}

/// The pid in a temporary's name ".<name>.tmp-<pid>-<hex>" (`prefix` is ".<name>.tmp-"), or 0 if
/// `entry` is not one.
pid_t temporary_pid(const std::string& entry, const std::string& prefix) {
    if (entry.compare(0, prefix.size(), prefix) != 0) return 0;
    std::size_t i = prefix.size();
    long long pid = 0;
    const std::size_t digits_from = i;
    while (i < entry.size() && entry[i] >= '0' && entry[i] <= '9' && i - digits_from < 10) pid = pid * 10 + (entry[i++] - '0');
    if (i == digits_from || i >= entry.size() || entry[i] != '-' || i + 1 == entry.size()) return 0;
    for (std::size_t k = i + 1; k < entry.size(); ++k)
        if (!((entry[k] >= '0' && entry[k] <= '9') || (entry[k] >= 'a' && entry[k] <= 'f'))) return 0;
    return pid > 0 && pid <= 0x7fffffff ? static_cast<pid_t>(pid) : 0;
}

/// ".<name>" + `kind` + "<pid>-<random hex>"; kind ".tmp-" for temporaries.
std::string unique_name(const std::string& name, const char* kind) {
    static std::atomic<std::uint64_t> counter{0};
    std::random_device rd;
    std::mt19937_64 rng((std::uint64_t{rd()} << 32) ^ rd() ^ static_cast<std::uint64_t>(::getpid()) ^
                        (counter.fetch_add(1) << 48));
    std::ostringstream o;
    o << '.' << name << kind << ::getpid() << '-' << std::hex << rng();
    return o.str();
}

/// Removes the temporaries of `name` in `dir` that processes no longer alive left behind (files,
/// or with `folders` staging folders and their files; never through a symbolic link). Those of
/// live processes, and of this one, are kept.
void remove_stale(const fs::path& dir, const std::string& name, bool folders) noexcept {
    // Appended piecewise: a one-expression concatenation trips a false -Wrestrict in GCC 12.
    std::string prefix = ".";
    prefix += name;
    prefix += ".tmp-";
    std::vector<std::string> stale;
    DIR* d = ::opendir(dir.c_str());
    if (d == nullptr) return;
    while (const dirent* e = ::readdir(d)) {
        const pid_t pid = temporary_pid(e->d_name, prefix);
        if (pid == 0 || pid == ::getpid()) continue;
        // ESRCH: no such process. EPERM (another user's live process) and success keep it.
        if (::kill(pid, 0) == 0 || errno != ESRCH) continue;
        stale.emplace_back(e->d_name);
    }
    ::closedir(d);
    for (const std::string& entry : stale) {
        std::error_code ec;
        const fs::path p = dir / entry;
        const fs::file_status st = fs::symlink_status(p, ec);
        if (fs::is_directory(st)) {
            if (folders) fs::remove_all(p, ec);
        } else if (!folders) {
            ::unlink(p.c_str());
        }
    }
}

void sync_folder(const fs::path& dir) noexcept {
    const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (dfd >= 0) {
        ::fsync(dfd);
        ::close(dfd);
    }
}

fs::path folder_of(const fs::path& p) { return p.has_parent_path() ? p.parent_path() : fs::path("."); }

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
    remove_stale(dir_, dest_.filename().string(), false);
}

int AtomicFile::create() {
    if (!temp_.empty()) fail("the temporary file was already created (internal error)");
    remove_stale_temporaries();
    for (int attempt = 0;; ++attempt) {
        const fs::path candidate = dir_ / unique_name(dest_.filename().string(), ".tmp-");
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

    sync_folder(dir_);  // persist the new directory entry (best effort)
}

// ---- a folder of files ------------------------------------------------------------------------

void AtomicFolder::fail(const std::string& what) const { throw AtomicFileError(dest_.string() + ": " + what); }

AtomicFolder::AtomicFolder(fs::path dest, bool overwrite) : dest_(std::move(dest)), overwrite_(overwrite) {
    if (dest_.filename().empty() && dest_.has_parent_path()) dest_ = dest_.parent_path();  // "a/out/" is "a/out"
    const fs::path name = dest_.filename();
    if (name.empty() || name == "." || name == "..") fail("not a folder name");
    std::error_code ec;
    const fs::file_status st = fs::status(dest_, ec);
    if (fs::exists(st) && !fs::is_directory(st)) fail("exists and is not a folder");
    parent_ = folder_of(dest_);
    fs::create_directories(parent_, ec);
    if (ec) fail("cannot create the folder '" + parent_.string() + "' (" + ec.message() + ")");
    remove_stale(parent_, name.string(), true);
    for (int attempt = 0; staging_.empty(); ++attempt) {
        const fs::path candidate = parent_ / unique_name(name.string(), ".tmp-");
        if (candidate.native().size() >= 4096) fail("the path is too long");
        // Registered first: a signal arriving at any moment after the folder exists removes it.
        register_temporary_folder(candidate, dest_);
        if (::mkdir(candidate.c_str(), 0777) == 0) {
            staging_ = candidate;
        } else {
            const int err = errno;
            unregister_temporary(candidate);
            if (err != EEXIST || attempt >= 8)
                fail("cannot create the folder '" + candidate.string() + "' (" + errno_text(err) + ")");
        }
    }
}

AtomicFolder::~AtomicFolder() {
    if (!committed_ && !staging_.empty()) {
        std::error_code ec;
        fs::remove_all(staging_, ec);
    }
    if (!staging_.empty()) unregister_temporary(staging_);
}

void AtomicFolder::commit() {
    if (committed_) return;
    sync_folder(staging_);
    if (::renameat2(AT_FDCWD, staging_.c_str(), AT_FDCWD, dest_.c_str(), RENAME_NOREPLACE) == 0) {
        committed_ = one_step_ = true;
        unregister_temporary(staging_);
        sync_folder(parent_);
        return;
    }
    const int err = errno;
    if (err != EEXIST && err != ENOTEMPTY && err != EINVAL && err != ENOSYS)
        fail("cannot rename the folder '" + staging_.string() + "' to it (" + errno_text(err) + ")");
    std::error_code ec;
    if ((err == EINVAL || err == ENOSYS) && !fs::exists(fs::symlink_status(dest_, ec))) {
        // No RENAME_NOREPLACE on this file system: check, then rename.
        fs::rename(staging_, dest_, ec);
        if (ec) fail("cannot rename the folder '" + staging_.string() + "' to it (" + ec.message() + ")");
        committed_ = one_step_ = true;
        unregister_temporary(staging_);
        sync_folder(parent_);
        return;
    }
    if (!fs::is_directory(fs::symlink_status(dest_, ec))) fail("exists and is not a folder");

    // An existing folder. Refuse before anything changes.
    std::vector<std::string> staged;
    for (auto it = fs::directory_iterator(staging_, ec); !ec && it != fs::directory_iterator(); it.increment(ec))
        staged.push_back(it->path().filename().string());
    if (ec) fail("cannot list the folder '" + staging_.string() + "' (" + ec.message() + ")");
    std::sort(staged.begin(), staged.end());
    for (const std::string& n : staged) {
        const fs::file_status there = fs::symlink_status(dest_ / n, ec);
        if (!fs::exists(there)) continue;
        if (fs::is_directory(there)) throw OutputExists(dest_ / n, false, "a folder");
        if (!overwrite_) throw OutputExists(dest_ / n, true);
    }
    if (!exchange_into_existing(staged)) move_into_existing(staged);
    committed_ = true;
    unregister_temporary(staging_);
}

bool AtomicFolder::exchange_into_existing(const std::vector<std::string>& staged) {
    std::error_code ec;
    auto is_staged = [&](const std::string& n) { return std::binary_search(staged.begin(), staged.end(), n); };

    // dest's other entries into the staging folder: files as hard links, symbolic links as copies.
    std::vector<std::string> carried;
    auto undo = [&] {
        for (const std::string& n : carried) ::unlink((staging_ / n).c_str());
        return false;
    };
    for (auto it = fs::directory_iterator(dest_, ec); !ec && it != fs::directory_iterator(); it.increment(ec)) {
        const std::string n = it->path().filename().string();
        if (is_staged(n)) continue;
        std::error_code sec;
        const fs::file_status st = it->symlink_status(sec);
        if (sec) return undo();
        const fs::path to = staging_ / n;
        if (fs::is_symlink(st)) {
            const fs::path target = fs::read_symlink(it->path(), sec);
            if (sec || ::symlink(target.c_str(), to.c_str()) != 0) return undo();
        } else if (fs::is_regular_file(st)) {
            if (::link(it->path().c_str(), to.c_str()) != 0) return undo();
        } else {
            return undo();  // a folder or a special file: cannot be carried in one step
        }
        carried.push_back(n);
    }
    if (ec) return undo();
    struct stat dst {};
    if (::stat(dest_.c_str(), &dst) == 0) ::chmod(staging_.c_str(), dst.st_mode & 07777);
    sync_folder(staging_);
    if (::renameat2(AT_FDCWD, staging_.c_str(), AT_FDCWD, dest_.c_str(), RENAME_EXCHANGE) != 0) return undo();
    one_step_ = true;
    sync_folder(parent_);

    // staging_ now names the old folder: remove what the new one holds (the carried entries are
    // links to the same files; the staged names' old files were replaced with overwrite).
    std::sort(carried.begin(), carried.end());
    std::vector<std::string> left;
    for (auto it = fs::directory_iterator(staging_, ec); !ec && it != fs::directory_iterator(); it.increment(ec)) {
        const std::string n = it->path().filename().string();
        // A staged name's old file goes only with overwrite: without it, one there now appeared
        // after the check, and is kept like anything else that appeared meanwhile.
        if (std::binary_search(carried.begin(), carried.end(), n) || (overwrite_ && is_staged(n)))
            ::unlink(it->path().c_str());
        else
            left.push_back(n);
    }
    for (const std::string& n : left)
        if (::renameat2(AT_FDCWD, (staging_ / n).c_str(), AT_FDCWD, (dest_ / n).c_str(), RENAME_NOREPLACE) != 0) break;
    if (::rmdir(staging_.c_str()) != 0) {
        // Something could not be moved: keep the old folder under a name no cleanup removes.
        ::rename(staging_.c_str(), (parent_ / unique_name(dest_.filename().string(), ".left-")).c_str());
    }
    sync_folder(dest_);
    sync_folder(parent_);
    return true;
}

void AtomicFolder::move_into_existing(const std::vector<std::string>& staged) {
    std::error_code ec;
    for (const std::string& n : staged) {
        const fs::path f = staging_ / n, to = dest_ / n;
        if (overwrite_) {
            fs::rename(f, to, ec);
            if (ec) fail("cannot move '" + f.string() + "' to '" + to.string() + "' (" + ec.message() + ")");
        } else {
            // link() fails with EEXIST if the destination appeared meanwhile: no clobbering.
            if (::link(f.c_str(), to.c_str()) != 0) {
                const int err = errno;
                if (err == EEXIST) throw OutputExists(to, true);  // it appeared meanwhile
                fail("cannot link '" + f.string() + "' to '" + to.string() + "' (" + errno_text(err) + ")");
            }
            ::unlink(f.c_str());
        }
    }
    sync_folder(dest_);
    fs::remove_all(staging_, ec);
}

}  // namespace qlift::io
