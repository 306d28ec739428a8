#pragma once
// Outputs that appear complete or not at all: one file (AtomicFile) or a folder of files
// (AtomicFolder), by one mechanism: a temporary beside the destination, named
// ".<name>.tmp-<pid>-<random>", registered with io/interrupt.hpp before it is created (so
// SIGINT/SIGTERM/SIGHUP remove it at any moment), synced, and made the destination in one step
// that never replaces what it was not allowed to; temporaries that dead processes left behind are
// removed by the next writer of the same destination.
//
// AtomicFile: an output file that appears complete or not at all: written to a temporary beside its
// destination, then made the destination on commit(). For a file written through a descriptor
// (create() returns it) as well as for one a library creates by path (create(), close_fd(), then
// the library truncates and fills temp(): HDF5's H5Fcreate(temp(), H5F_ACC_TRUNC, ...)).
//
//   AtomicFile out(dest, overwrite);   // checks dest; creates nothing
//   const int fd = out.create();       // the temporary ".<name>.tmp-<pid>-<random>", exclusively
//   ... write to fd (or close_fd() and write temp() by path) ...
//   out.commit();                      // sync, make it dest, sync the folder
//
// The temporary is registered with io/interrupt.hpp before it is created (so SIGINT/SIGTERM/
// SIGHUP remove it at any moment) and created with O_EXCL. create() first removes temporaries
// of the same dest that processes no longer alive left behind (".<name>.tmp-<pid>-*" whose pid
// does not exist); those of live processes are kept. Commit without overwrite never replaces a
// file: link() (EEXIST: refused, the file that appeared meanwhile is left untouched), or where
// the file system has no hard links renameat2(RENAME_NOREPLACE); never exists() + rename().
// Commit with overwrite is rename(). The file is synced before, the folder after.
// Destroyed without commit() (an exception, an early return), it removes the temporary and
// leaves dest as it was.

#include <filesystem>
#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

#include "base/errors.hpp"

namespace qlift::io {

/// A failure of AtomicFile; what() is one line "<dest>: <what failed>".
class AtomicFileError : public FileError {
public:
    using FileError::FileError;
};

class AtomicFile {
public:
    /// Says why an existing dest must never be replaced ("" if it may be), e.g. "not an HDF5
    /// file". Asked in the constructor and again in commit() when dest exists.
    using ReplaceCheck = std::function<std::string(const std::filesystem::path& dest)>;

    /// Throws AtomicFileError if dest is not a file name, is a directory or its folder does not
    /// exist; OutputExists if may_replace refuses it (not replaceable, `why` its reason) or it
    /// exists and !overwrite.
    AtomicFile(std::filesystem::path dest, bool overwrite, ReplaceCheck may_replace = {});
    /// Without commit(): closes the descriptor and removes the temporary. Never throws.
    ~AtomicFile();
    AtomicFile(const AtomicFile&) = delete;
    AtomicFile& operator=(const AtomicFile&) = delete;

    const std::filesystem::path& dest() const noexcept { return dest_; }
    /// The temporary's path (empty before create()).
    const std::filesystem::path& temp() const noexcept { return temp_; }
    bool overwrite() const noexcept { return overwrite_; }
    bool committed() const noexcept { return committed_; }

    /// Removes stale temporaries of dest (see above), then creates the temporary (mode 0666
    /// less the umask, open for reading and writing) and returns its descriptor, which this
    /// object owns: commit() syncs and closes it. Once only.
    int create();
    /// Closes the descriptor (before a library opens temp() by path). commit() then syncs the
    /// file reopened by path.
    void close_fd();

    /// Syncs the temporary, makes it dest, syncs the folder. Throws AtomicFileError (the
    /// temporary is still removed by the destructor) if it cannot, and OutputExists without
    /// overwrite if dest appeared meanwhile (`why`: "was created by another program while this
    /// one was being written; left untouched").
    void commit();

private:
    [[noreturn]] void fail(const std::string& what) const;
    void check_replaceable() const;
    void remove_stale_temporaries() const noexcept;

    std::filesystem::path dest_;
    std::filesystem::path dir_;
    std::filesystem::path temp_;
    ReplaceCheck may_replace_;
    bool overwrite_ = false;
    bool committed_ = false;
    int fd_ = -1;
};

/// A folder of files (`qlift export`'s OUTDIR) that appears whole or not at all. The files are
/// written into staging() (a folder beside dest, ".<name>.tmp-<pid>-<random>"; dest's missing
/// parents are created); commit() then makes them dest's in one step:
///  - dest missing: the staging folder becomes dest (renameat2 RENAME_NOREPLACE: a folder that
///    appeared meanwhile is never replaced, and is then treated as an existing one);
///  - dest an existing folder of files: the staging folder receives hard links of dest's other
///    files (and copies of its symbolic links) and dest's permission bits, and the two folders are
///    exchanged (renameat2 RENAME_EXCHANGE), so a reader sees the old set or the new one, never a
///    mix; then the old folder's names are removed (a file that appeared in it meanwhile is moved
///    into the new dest, or, if its name is taken, the old folder is kept beside dest as
///    ".<name>.left-<pid>-<random>", never deleted).
/// Before anything changes, commit() refuses a staged file whose name exists in dest without
/// overwrite, or names a folder there. Where the exchange cannot be made (dest holds folders or
/// special files, is a mount point, or the file system has no hard links or no RENAME_EXCHANGE),
/// the files are moved into dest one by one instead, each without replacing a file that appeared
/// meanwhile unless overwrite: the one case where a failure midway leaves part of the set.
/// Destroyed without commit(), the staging folder and its files are removed. Several sets may be
/// written at once. Throws AtomicFileError ("<dest>: ...").
class AtomicFolder {
public:
    AtomicFolder(std::filesystem::path dest, bool overwrite);
    ~AtomicFolder();
    AtomicFolder(const AtomicFolder&) = delete;
    AtomicFolder& operator=(const AtomicFolder&) = delete;

    const std::filesystem::path& dest() const noexcept { return dest_; }
    /// Where the set's files are written (flat: files only).
    const std::filesystem::path& staging() const noexcept { return staging_; }
    /// Puts the files in place; afterwards the destructor removes nothing.
    void commit();
    /// How the last commit() was made: true for one step (a new folder, or the exchange).
    bool committed_in_one_step() const noexcept { return one_step_; }

private:
    [[noreturn]] void fail(const std::string& what) const;
    // `staged`: the staging folder's file names, sorted.
    bool exchange_into_existing(const std::vector<std::string>& staged);
    void move_into_existing(const std::vector<std::string>& staged);

    std::filesystem::path dest_;
    std::filesystem::path parent_;
    std::filesystem::path staging_;
    bool overwrite_ = false;
    bool committed_ = false;
    bool one_step_ = false;
};

}  // namespace qlift::io
