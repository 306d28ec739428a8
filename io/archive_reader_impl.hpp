#pragma once
// Private to qlift_io: the state of an ArchiveReader (the open file), shared with the writer's
// copy_clip, which copies from it.

#include "io/archive_schema.hpp"
#include "io/compressed_clip.hpp"
#include "io/raw_rows.hpp"

#include <unistd.h>

#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

namespace qlift::io {

struct ArchiveReader::Impl {
    std::filesystem::path path;
    std::string file;  ///< path as shown in messages
    detail::Handle fid;
    bool on_disk = true;  ///< false for an image in memory (from_image): no raw reads
    mutable std::once_flag raw_opened;
    mutable std::unique_ptr<RawFile> raw;  ///< the file, read-only, for raw_rotations (fd -1: could not open)
    /// Compressed clips whose stream header was read (once per clip), guarded by streams_lock:
    /// check_rotations looks clips up from compute threads.
    mutable std::mutex streams_lock;
    mutable std::map<std::string, std::shared_ptr<const detail::CompressedClip>> streams;

    ~Impl() {
        if (raw && raw->fd >= 0) ::close(raw->fd);
    }

    detail::Where where(const std::string& clip = {}) const { return detail::Where{file, clip, {}, "dataset"}; }

    /// Names of the groups in /clips, sorted.
    std::vector<std::string> clip_names() const;
    /// /clips/<clip>, which must be a group ("no such clip" lists the clips there are).
    detail::Handle open_clip(const std::string& clip) const;
    detail::QuatDataset open_rotations(hid_t clip_group, const std::string& clip) const {
        return detail::open_rotations(clip_group, where(clip));
    }
    /// The clip's compressed stream (opened and checked once, then cached); nullptr for a clip
    /// without a `compressed` dataset.
    std::shared_ptr<const detail::CompressedClip> compressed(hid_t clip_group, const std::string& clip) const;
    /// The cached stream of a clip opened before, with no HDF5 call; nullptr otherwise.
    std::shared_ptr<const detail::CompressedClip> cached_compressed(const std::string& clip) const {
        const std::lock_guard lock(streams_lock);
        const auto it = streams.find(clip);
        return it == streams.end() ? nullptr : it->second;
    }
    /// The clip's wavelet group, which must exist.
    detail::WaveletLayout required_wavelet(hid_t clip_group, const std::string& clip) const;
};

}  // namespace qlift::io
