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

std::string shard_link_prefix(const std::filesystem::path& out) { return out.filename().string() + ".shards/"; }

std::string shard_link_name(const std::filesystem::path& out, int rank) {
    return shard_link_prefix(out) + std::to_string(rank) + ".h5";
}

bool links_into_own_shards(const std::filesystem::path& archive) noexcept {
    try {
        SilenceErrors quiet;
        std::error_code ec;
        if (!std::filesystem::is_regular_file(archive, ec)) return false;
        const std::string prefix = shard_link_prefix(archive);
        const Handle fid(H5Fopen(archive.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT));
        if (fid.get() < 0) return false;
        const Handle clips(H5Gopen2(fid.get(), "clips", H5P_DEFAULT));
        if (clips.get() < 0) return false;
        struct Scan {
            const std::string* prefix;
            bool found = false;
        } scan{&prefix};
        const auto visit = [](hid_t group, const char* name, const H5L_info_t* info, void* data) -> herr_t {
            try {  // no exception may cross HDF5's C frames
                auto& sc = *static_cast<Scan*>(data);
                if (info->type != H5L_TYPE_EXTERNAL) return 0;
                const auto target = external_link_target(group, name, info->u.val_size);
                if (target && target->file.starts_with(*sc.prefix)) {
                    sc.found = true;
                    return 1;  // stop: one is enough
                }
                return 0;
            } catch (...) {
                return -1;
            }
        };
        hsize_t at = 0;
        H5Literate(clips.get(), H5_INDEX_NAME, H5_ITER_NATIVE, &at, visit, &scan);
        return scan.found;
    } catch (...) {
        return false;
    }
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
