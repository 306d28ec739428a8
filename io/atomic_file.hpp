#pragma once
// An output file that appears complete or not at all: written to a temporary beside its
// destination, then made the destination on commit(). For a file written through a descriptor
// (create() returns it) as well as for one a library creates by path (create(), close_fd(), then
// the library truncates and fills temp(): HDF5's H5Fcreate(temp(), H5F_ACC_TRUNC, ...)).
//
//   AtomicFile out(dest, overwrite);   // checks dest; creates nothing
//   const int fd = out.create();       // the temporary ".<name>.tmp-<pid>-<random>", exclusively
//   ... write to fd (or close_fd() and write temp() by path) ...
//   out.commit();                      // sync, make it dest, sync the folder
//
// Destroyed without commit() (an exception, an early return), it removes the temporary and
// leaves dest as it was. The temporary is registered with io/interrupt.hpp meanwhile, so
// SIGINT/SIGTERM/SIGHUP remove it as well.

#include <filesystem>
#include <stdexcept>

namespace qlift::io {

/// A failure of AtomicFile; what() is one line "<dest>: <what failed>".
class AtomicFileError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

class AtomicFile {
public:
    /// Throws AtomicFileError if dest is not a file name, is a directory, its folder does not
    /// exist, or it exists and !overwrite ("exists (use --force to overwrite)").
    AtomicFile(std::filesystem::path dest, bool overwrite);
    /// Without commit(): closes the descriptor and removes the temporary. Never throws.
    ~AtomicFile();
    AtomicFile(const AtomicFile&) = delete;
    AtomicFile& operator=(const AtomicFile&) = delete;

    const std::filesystem::path& dest() const noexcept { return dest_; }
    /// The temporary's path (empty before create()).
    const std::filesystem::path& temp() const noexcept { return temp_; }
    bool overwrite() const noexcept { return overwrite_; }
    bool committed() const noexcept { return committed_; }

    /// Creates the temporary (mode 0666 less the umask, open for writing) and returns its
    /// descriptor, which this object owns: commit() syncs and closes it. Once only.
    int create();
    /// Closes the descriptor (before a library opens temp() by path). commit() then syncs the
    /// file reopened by path.
    void close_fd();

    /// Syncs the temporary, makes it dest, syncs the folder. Throws AtomicFileError (the
    /// temporary is still removed by the destructor) if it cannot.
    void commit();

private:
    [[noreturn]] void fail(const std::string& what) const;

    std::filesystem::path dest_;
    std::filesystem::path dir_;
    std::filesystem::path temp_;
    bool overwrite_ = false;
    bool committed_ = false;
    int fd_ = -1;
};

}  // namespace qlift::io
