// BVH reading, archive reading and writing, and the archive jobs (engine/api/qlift.hpp), over io/ and
// engine/jobs/.

#include <cstdint>
#include <string>
#include <string_view>
#include <utility>

#include "base/quote.hpp"
#include "engine/api/detail/codec_bound.hpp"
#include "engine/api/detail/errors.hpp"
#include "engine/api/detail/skeleton_check.hpp"
#include "engine/jobs/common.hpp"
#include "engine/api/qlift.hpp"
#include "io/archive.hpp"
#include "io/bvh.hpp"

namespace qlift {
namespace {

io::Precision to_io(Precision p) noexcept { return p == Precision::f32 ? io::Precision::f32 : io::Precision::f64; }

template <class T>
QuatArray<T> contiguous_copy(QuatView<const T> v) {
    if (v.is_contiguous()) return {v.frames, v.joints, std::vector<T>(v.data, v.data + v.frames * v.joints * 4)};
    QuatArray<T> a{v.frames, v.joints, std::vector<T>(v.frames * v.joints * 4)};
    for (std::size_t f = 0; f < v.frames; ++f)
        for (std::size_t j = 0; j < v.joints; ++j)
            for (std::size_t c = 0; c < 4; ++c) a.data[(f * v.joints + j) * 4 + c] = v(f, j, c);
    return a;
}

}  // namespace

// ---- BVH -----------------------------------------------------------------------------------

BvhClip read_bvh(const std::filesystem::path& path, std::uint64_t max_bytes) {
    return api::translated([&] {
        const io::BvhMotion m = io::read_bvh(path, max_bytes);
        BvhClip c;
        c.frames = m.frames;
        c.joints = m.joints.size();
        c.frame_rate = 1.0 / m.frame_time;
        c.rotations = io::bvh_rotations(m);
        c.translations = io::bvh_translations(m);
        for (const io::BvhJoint& j : m.joints) {
            c.joint_names.push_back(j.name);
            c.parents.push_back(j.parent);
            c.offsets.insert(c.offsets.end(), j.offset.begin(), j.offset.end());
            std::vector<std::string> ch;
            for (io::BvhChannel k : j.channels) ch.emplace_back(io::channel_name(k));
            c.channels.push_back(std::move(ch));
        }
        return c;
    });
}

// ---- reading archives ---------------------------------------------------------------------

struct Archive::Impl {
    io::ArchiveReader reader;
};

Archive::Archive(const std::filesystem::path& path)
    : impl_(api::translated([&] { return std::make_unique<Impl>(Impl{io::ArchiveReader(path)}); })) {}
Archive::~Archive() = default;
Archive::Archive(Archive&&) noexcept = default;
Archive& Archive::operator=(Archive&&) noexcept = default;

const std::filesystem::path& Archive::path() const noexcept { return impl_->reader.path(); }

std::vector<std::string> Archive::clips() const {
    return api::translated([&] { return impl_->reader.clips(); });
}

ClipInfo Archive::info(const std::string& clip) const {
    return api::translated([&] {
        const io::ClipInfo i = impl_->reader.info(clip);
        ClipInfo c{i.name, i.frames, i.joints, i.precision == io::Precision::f32 ? Precision::f32 : Precision::f64,
                   i.frame_rate, false, Scheme::linear, 0, false, 0, {}};
        if (i.compressed) {
            c.compressed = true;
            c.stored_bytes = i.compressed->stored_bytes;
            const io::codec::Bound& b = i.compressed->bound;
            c.bound = api::clip_bound(b);
        }
        if (i.wavelet) {
            c.has_decomposition = true;
            c.scheme = i.wavelet->scheme;
            c.levels = i.wavelet->levels;
        }
        return c;
    });
}

template <class T>
QuatArray<T> Archive::rotations(const std::string& clip) const {
    return api::translated([&] { return impl_->reader.rotations<T>(clip); });
}

template <class T>
Decomposition<T> Archive::decomposition(const std::string& clip) const {
    return api::translated([&] {
        io::WaveletArrays<T> w = impl_->reader.wavelet<T>(clip);
        Decomposition<T> d;
        d.scheme = w.meta.scheme;
        d.levels = w.meta.levels;
        d.frames = w.meta.frames;
        d.joints = w.coarse.joints;
        d.coarse = std::move(w.coarse);
        d.details = std::move(w.details);
        return d;
    });
}

bool Archive::has_dataset(const std::string& clip, const std::string& name) const {
    return api::translated([&] { return impl_->reader.has_dataset(clip, name); });
}

std::vector<double> Archive::dataset(const std::string& clip, const std::string& name,
                                     std::vector<std::size_t>* shape) const {
    return api::translated([&] { return impl_->reader.read_dataset<double>(clip, name, shape); });
}

std::vector<std::string> Archive::strings(const std::string& clip, const std::string& name) const {
    return api::translated([&] { return impl_->reader.read_strings(clip, name); });
}

Archive::Verified Archive::verify(const std::string& clip) const {
    return api::translated([&] {
        io::ArchiveReader::ClipChecksums c = impl_->reader.verify(clip);
        return Verified{c.datasets, std::move(c.unchecked)};
    });
}

// ---- writing archives ---------------------------------------------------------------------

struct ArchiveOutput::Impl {
    io::ArchiveWriter writer;
    Impl(const std::filesystem::path& p, bool overwrite) : writer(p, overwrite) {}
};

ArchiveOutput::ArchiveOutput(const std::filesystem::path& path, bool overwrite)
    : impl_(api::translated([&] { return std::make_unique<Impl>(path, overwrite); })) {}
ArchiveOutput::~ArchiveOutput() = default;
ArchiveOutput::ArchiveOutput(ArchiveOutput&&) noexcept = default;
ArchiveOutput& ArchiveOutput::operator=(ArchiveOutput&&) noexcept = default;

template <class T>
void ArchiveOutput::add_clip(const std::string& clip, QuatView<const T> rotations, double frame_rate,
                             Precision precision, const std::vector<std::string>& joint_names,
                             const std::vector<int>& parents) {
    api::translated([&] {
        if (rotations.frames == 0 || rotations.joints == 0)
            throw InputError("clip '" + clip + "': the rotations array is empty (expected at least one frame and one joint)");
        check_unit(rotations, false, "clip '" + clip + "': ");
        if (!joint_names.empty() && joint_names.size() != rotations.joints)
            throw InputError("clip '" + clip + "': " + std::to_string(joint_names.size()) + " joint names for " +
                             std::to_string(rotations.joints) + " joints");
        if (!parents.empty() && parents.size() != rotations.joints)
            throw InputError("clip '" + clip + "': " + std::to_string(parents.size()) + " parents for " +
                             std::to_string(rotations.joints) + " joints");
        check_skeleton("clip " + in_quotes(clip) + ": ", joint_names, parents);
        io::ArchiveWriter& w = impl_->writer;
        w.create_clip(clip, frame_rate);
        w.write_rotations(clip, contiguous_copy(rotations), to_io(precision));
        if (!joint_names.empty()) w.write_strings(clip, "joint_names", joint_names);
        if (!parents.empty()) {
            const std::vector<std::int32_t> p(parents.begin(), parents.end());
            w.write_dataset(clip, "parents", p.data(), {p.size()});
        }
    });
}

template <class T>
void ArchiveOutput::add_decomposition(const std::string& clip, const DecompositionView<T>& d, Precision precision) {
    api::translated([&] {
        io::WaveletArrays<T> w;
        w.meta = {d.scheme, d.levels, d.frames};
        w.coarse = contiguous_copy(d.coarse);
        for (const auto& v : d.details) w.details.push_back(contiguous_copy(v));
        impl_->writer.write_wavelet(clip, w, to_io(precision));
    });
}

void ArchiveOutput::copy_clip(const Archive& from, const std::string& clip) {
    api::translated([&] { impl_->writer.copy_clip(from.impl_->reader, clip, false); });
}

void ArchiveOutput::commit() {
    api::translated([&] { impl_->writer.commit(); });
}

// ---- selecting clips (the jobs' rule and messages) -----------------------------------------

std::vector<std::string> select_clips(const Archive& archive, const std::vector<std::string>& names) {
    return api::translated([&] { return jobs::selected_clips(archive.impl_->reader, names); });
}

#define QLIFT_INSTANTIATE(T)                                                                                       \
    template QuatArray<T> Archive::rotations<T>(const std::string&) const;                                         \
    template Decomposition<T> Archive::decomposition<T>(const std::string&) const;                                 \
    template void ArchiveOutput::add_clip<T>(const std::string&, QuatView<const T>, double, Precision,              \
                                             const std::vector<std::string>&, const std::vector<int>&);            \
    template void ArchiveOutput::add_decomposition<T>(const std::string&, const DecompositionView<T>&, Precision);
QLIFT_INSTANTIATE(float)
QLIFT_INSTANTIATE(double)
#undef QLIFT_INSTANTIATE

}  // namespace qlift
