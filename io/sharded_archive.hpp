#pragma once
// Sharded archives (docs/archive-format.md#sharded-archives): OUT, whose /clips/<name> are HDF5
// external links into OUT.shards/<rank>.h5, each shard an ordinary archive. Every reader follows
// the links (HDF5 resolves a relative link from the linking file's folder), so OUT reads as one
// archive; repack_archive makes a self-contained copy.

#include <filesystem>
#include <string>
#include <vector>

#include "io/archive.hpp"

namespace qlift::io {

/// The folder of OUT's shards: "<OUT>.shards" beside it.
std::filesystem::path shards_folder(const std::filesystem::path& out);
/// What the file name of each of OUT's links starts with: "<OUT's file name>.shards/".
std::string shard_link_prefix(const std::filesystem::path& out);
/// The name OUT's links give shard `rank`: "<OUT's file name>.shards/<rank>.h5" (relative to OUT's folder).
std::string shard_link_name(const std::filesystem::path& out, int rank);

/// Whether the archive at `archive` is a sharded one: a /clips member that is an external link
/// into its own shards folder (shard_link_name). False for anything that cannot be read so.
bool links_into_own_shards(const std::filesystem::path& archive) noexcept;

/// Links every clip of the shard archive stored at `stored` into `w` (ArchiveWriter::link_clip)
/// under the file name `link`; a shard of format_version 2 makes `w` version 2. Returns the
/// clips, sorted. ArchiveError if the shard is not a qlift archive or a clip is linked already.
std::vector<std::string> link_shard(ArchiveWriter& w, const std::filesystem::path& stored, const std::string& link);

/// Writes `out` (atomically, as ArchiveWriter) with every clip of `in` copied as stored
/// (ArchiveWriter::copy_clip_as_stored: links followed, compressed streams kept). Returns the clips.
std::size_t repack_archive(const std::filesystem::path& in, const std::filesystem::path& out, bool overwrite);

}  // namespace qlift::io
