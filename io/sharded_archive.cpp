#include "io/sharded_archive.hpp"

#include "io/archive_reader_impl.hpp"
#include "io/hdf5_attr.hpp"
#include "io/hdf5_checked.hpp"

namespace qlift::io {

using namespace detail;

std::filesystem::path shards_folder(const std::filesystem::path& out) {
    std::filesystem::path p = out;
    p += ".shards";
    return p;
}

std::string shard_link_name(const std::filesystem::path& out, int rank) {
    return out.filename().string() + ".shards/" + std::to_string(rank) + ".h5";
}

std::vector<std::string> link_shard(ArchiveWriter& w, const std::filesystem::path& stored, const std::string& link) {
    const ArchiveReader shard(stored);  // checks format and format_version
    std::int64_t version = 1;
    {
        SilenceErrors quiet;
        const ArchiveReader::Impl& r = shard.impl();
        version = read_int_attr(r.fid.get(), "format_version", r.where());
    }
    if (version == 2) w.mark_version_2();
    std::vector<std::string> clips = shard.clips();
    for (const std::string& c : clips) w.link_clip(c, link);
    return clips;
}

std::size_t repack_archive(const std::filesystem::path& in, const std::filesystem::path& out, bool overwrite) {
    const ArchiveReader r(in);
    const std::vector<std::string> clips = r.clips();
    ArchiveWriter w(out, overwrite);
    for (const std::string& c : clips) w.copy_clip_as_stored(r, c);
    w.commit();
    return clips.size();
}

}  // namespace qlift::io
