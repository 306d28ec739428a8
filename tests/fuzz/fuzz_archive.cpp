// libFuzzer target: bytes -> HDF5 file -> qlift::io::ArchiveReader, walked as archive_walk.hpp
// says (every read a reader can be asked, held to its contract).
//
// Each input is opened from memory (ArchiveReader::from_image: HDF5's core driver on a copy of the
// bytes), with no file in between. An input with a clip whose rotations are stored unfiltered is
// then also written to one file in a private temporary folder (under $TMPDIR, else /dev/shm, else
// /tmp; made at start-up, removed at exit) and opened from there, for the raw path (io/raw_rows.hpp:
// raw_rotations, read_raw_rows by pread at the chunks' offsets, checked against HDF5's reads),
// which only a reader on disk takes. QLIFT_FUZZ_FILE=1 opens every input from that file instead,
// as the target did before (for comparison; about as fast).
// Any exception other than qlift::io::ArchiveError escaping is a finding (libFuzzer reports it as
// a crash), as are sanitizer reports, leaks, time-outs, allocations past -malloc_limit_mb and
// contract violations. After every input no HDF5 identifier may still be open: a leaked
// identifier would keep the file open, and HDF5 would then serve the next input from the stale
// open file. fuzz_schema.cpp builds valid archives instead, to reach the schema's checks.
//
// Crashes inside libhdf5 itself (Debian's 1.10, not instrumented) show up as SEGV with frames in
// libhdf5.so: those are HDF5 findings, not qlift's (docs/robustness.md).

#include "tests/fuzz/archive_walk.hpp"

#include <hdf5.h>
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <system_error>

namespace fs = std::filesystem;
using qlift::io::ArchiveError;
using qlift::io::ArchiveReader;
using namespace qlift::fuzz;

namespace {

fs::path g_dir;
fs::path g_file;

std::uint64_t le(const std::uint8_t* p, int bytes) {
    std::uint64_t v = 0;
    for (int i = bytes - 1; i >= 0; --i) v = (v << 8) | p[i];
    return v;
}

/// True if Debian's libhdf5 1.10.8 would loop forever on this input. H5HG__cache_heap_deserialize
/// walks the objects of a global heap collection ("GCOL", where variable-length strings live)
/// with `p = begin + need`, need = 16 + align8(size) for an object (index > 0) and need = size
/// for the free space (index 0), in unchecked size_t arithmetic: a free-space object of size 0
/// does not advance at all, and a size near 2^64 wraps `p` backwards into the objects already
/// read. Every "GCOL" in the bytes is checked (HDF5 only reads the ones an object points at), so
/// this over-approximates.
///
/// Not coverage-instrumented, and no memcmp/memmem: a call per byte offset goes through the ASan
/// interceptor and libFuzzer's comparison hooks (a memcmp per offset was 13% of a fuzzing
/// profile), and those hooks would also steer the mutations towards the bytes of this filter,
/// which is no part of what is tested.
__attribute__((no_sanitize("coverage"))) bool hdf5_global_heap_hang(const std::uint8_t* data, std::size_t size) {
    constexpr std::size_t kHeader = 16;  // "GCOL", version, 3 reserved, 8-byte collection size
    constexpr std::size_t kObject = 16;  // index(2) refcount(2) reserved(4) size(8)
    for (std::size_t o = 0; o + kHeader <= size; ++o) {
        if (data[o] != 'G' || data[o + 1] != 'C' || data[o + 2] != 'O' || data[o + 3] != 'L') continue;
        const std::uint64_t length = le(data + o + 8, 8);
        if (length > size - o) continue;  // HDF5 cannot load it: no loop
        const std::size_t end = o + static_cast<std::size_t>(length);
        std::size_t p = o + kHeader;
        while (p < end && p + kObject <= end) {
            const std::uint64_t index = le(data + p, 2);
            const std::uint64_t object = le(data + p + 8, 8);
            // Unsigned, so it wraps exactly as HDF5's size_t arithmetic does.
            const std::uint64_t need = index > 0 ? kObject + ((object + 7) / 8) * 8 : object;
            if (need == 0 || need >= (std::uint64_t{1} << 63)) return true;
            if (need >= end - p) break;
            p += static_cast<std::size_t>(need);
        }
    }
    return false;
}

void remove_dir() {
    std::fprintf(stderr, "fuzz_archive: raw path: %zu inputs opened from a file, %zu clip reads by pread\n", g_raw_inputs,
                 g_raw_reads);
    std::error_code ec;
    if (!g_dir.empty()) fs::remove_all(g_dir, ec);
}

}  // namespace

/// QLIFT_FUZZ_FILE=1: each input goes through a file on disk (the path constructor).
bool g_through_file = false;

extern "C" int LLVMFuzzerInitialize(int*, char***) {
    H5open();
    const char* e = std::getenv("QLIFT_FUZZ_FILE");
    g_through_file = e != nullptr && std::string(e) == "1";
    // $TMPDIR if set (scripts/fuzz points it into its own work folder, so that files of
    // crashed runs are removed with it), else /dev/shm (memory, fast), else /tmp.
    std::string base = fs::is_directory("/dev/shm") ? "/dev/shm" : "/tmp";
    if (const char* t = std::getenv("TMPDIR"); t != nullptr && *t != '\0') base = t;
    std::string templ = base + "/qlift-fuzz-archive-XXXXXX";
    if (::mkdtemp(templ.data()) == nullptr) {
        std::perror("fuzz_archive: mkdtemp");
        std::exit(1);
    }
    g_dir = templ;
    g_file = g_dir / "input.h5";
    std::atexit(remove_dir);
    return 0;
}

// Debian's libhdf5 1.10.8 leaks small metadata-cache blocks on some corrupted files (object
// header deserialization failing inside H5Fopen/H5Oopen; a pure-HDF5 reproducer, without qlift,
// leaks the same way: docs/robustness.md). Those are HDF5 findings, not ours, and they
// would stop every run within seconds, so leaks allocated inside libhdf5 are suppressed. qlift's
// own share, leaking an HDF5 identifier of an open file (file, group, dataset, datatype,
// attribute), is still caught by the H5Fget_obj_count check below, and leaks of memory that
// qlift itself allocates are still reported by LeakSanitizer.
extern "C" const char* __lsan_default_suppressions() { return "leak:libhdf5\n"; }

void write_input(const std::uint8_t* data, std::size_t size) {
    std::FILE* f = std::fopen(g_file.c_str(), "wb");
    if (f == nullptr || std::fwrite(data, 1, size, f) != size || std::fclose(f) != 0) {
        std::perror("fuzz_archive: writing the input file");
        std::abort();
    }
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    // A documented limit, not a qlift fix: the HDF5 hang above (an HDF5 finding, see
    // docs/robustness.md) costs a full -timeout per hit and is found again within
    // seconds, so such inputs are rejected (-1: not added to the corpus) unless
    // QLIFT_FUZZ_HDF5_HANGS=1 asks to see them.
    static const bool keep_hangs = [] {
        const char* e = std::getenv("QLIFT_FUZZ_HDF5_HANGS");
        return e != nullptr && std::string(e) == "1";
    }();
    if (!keep_hangs && hdf5_global_heap_hang(data, size)) return -1;
    try {
        g_unfiltered_seen = false;
        if (g_through_file) {
            write_input(data, size);
            const ArchiveReader r(g_file);
            walk(r);
            walk_raw(r);
        } else {
            walk(ArchiveReader::from_image(data, size, "input.h5"));
        }
    } catch (const ArchiveError&) {
    }
    if (g_unfiltered_seen && !g_through_file) {
        try {
            write_input(data, size);
            walk_raw(ArchiveReader(g_file));
        } catch (const ArchiveError&) {
        }
    }
    if (const ssize_t open = H5Fget_obj_count(H5F_OBJ_ALL, H5F_OBJ_ALL); open != 0)
        violated("HDF5 objects left open after the reader was destroyed: " + std::to_string(open));
    return 0;
}
