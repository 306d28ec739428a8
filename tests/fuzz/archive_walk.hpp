#pragma once
// What the archive fuzz targets (fuzz_archive: any bytes; fuzz_schema: archives built from the
// input) ask of an ArchiveReader, and the contract (io/archive.hpp) they hold its answers to:
// clips(), info(clip), rotations<float|double>(clip) (strict and off-unit), wavelet<float|double>(clip),
// the raw-chunk path (rotations_layout, read_rotation_chunks, decode_chunks, check_rotations;
// checked against HDF5's own decoding), the frame-block path (rotation_frames, wavelet_rows,
// read_rotation_chunks + decode_chunks of a range, checked against the whole reads), the generic
// readers (has_dataset, read_dataset, read_strings) on the datasets qlift import writes, a
// compressed clip's reads through its stream, and (walk_raw, for a reader on disk) the raw path.
// The only expected rejection is qlift::io::ArchiveError; a violation aborts (a finding).

#include "base/levels.hpp"
#include "io/archive.hpp"
#include "io/chunks.hpp"
#include "io/raw_rows.hpp"
#include "io/rotation_io.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace qlift::fuzz {

using qlift::io::ArchiveError;
using qlift::io::ArchiveReader;

inline bool g_unfiltered_seen = false;  // this input has a clip whose rotations raw reads could move
inline std::size_t g_raw_inputs = 0, g_raw_reads = 0;  // inputs through walk_raw; clips read raw

[[noreturn]] inline void violated(const std::string& what) {
    std::fprintf(stderr, "fuzz: contract violated: %s\n", what.c_str());
    std::abort();
}

template <class T>
void check_rotations(const qlift::io::QuatArray<T>& q, const qlift::io::ClipInfo& info) {
    if (q.frames != info.frames || q.joints != info.joints) violated("rotations shape differs from info()");
    if (q.data.size() != q.frames * q.joints * 4) violated("rotations data size");
    for (std::size_t i = 0; i < q.data.size(); i += 4) {
        double n2 = 0;
        for (int c = 0; c < 4; ++c) {
            const double v = q.data[i + c];
            if (!std::isfinite(v)) violated("rotations: non-finite value returned");
            n2 += v * v;
        }
        if (!(std::abs(std::sqrt(n2) - 1.0) <= qlift::io::unit_tolerance * 1.0001))
            violated("rotations: quaternion off unit norm returned");
    }
}

template <class T>
void check_part(const qlift::io::QuatArray<T>& q, std::size_t rows, std::size_t joints, const char* what) {
    if (q.frames != rows || q.joints != joints || q.data.size() != rows * joints * 4)
        violated(std::string("wavelet: wrong shape of ") + what);
    for (std::size_t i = 0; i < q.data.size(); i += 4) {
        double n2 = 0;
        for (int c = 0; c < 4; ++c) {
            const double v = q.data[i + c];
            if (!std::isfinite(v)) violated(std::string("wavelet: non-finite value in ") + what);
            n2 += v * v;
        }
        if (!(std::abs(std::sqrt(n2) - 1.0) <= qlift::io::unit_tolerance * 1.0001))
            violated(std::string("wavelet: coefficient off unit norm returned in ") + what);
    }
}

template <class T>
void check_wavelet(const qlift::io::WaveletArrays<T>& w, const qlift::io::ClipInfo& info) {
    if (!info.wavelet) violated("wavelet() succeeded but info() reported none");
    const auto& m = *info.wavelet;
    if (w.meta.scheme != m.scheme || w.meta.levels != m.levels || w.meta.frames != m.frames)
        violated("wavelet meta differs from info()");
    if (m.frames != info.frames || m.levels < 1 || m.levels > qlift::max_levels(m.frames))
        violated("wavelet meta frames/levels");
    if (m.scheme != qlift::Scheme::haar && m.scheme != qlift::Scheme::linear) violated("wavelet: unknown scheme accepted");
    if (w.details.size() != static_cast<std::size_t>(m.levels)) violated("wavelet: details.size() != levels");
    for (int j = 1; j <= m.levels; ++j)
        check_part(w.details[static_cast<std::size_t>(j - 1)], qlift::detail_length(m.frames, j), info.joints, "detail");
    check_part(w.coarse, qlift::level_length(m.frames, m.levels), info.joints, "coarse");
}

template <class T>
bool same_rows(const qlift::io::QuatArray<T>& part, const qlift::io::QuatArray<T>& whole, std::size_t first) {
    return part.joints == whole.joints && part.data.size() == part.frames * part.joints * 4 &&
           std::memcmp(part.data.data(), whole.data.data() + first * whole.joints * 4, part.data.size() * sizeof(T)) == 0;
}
inline std::pair<std::size_t, std::size_t> middle(std::size_t rows) { return {rows / 3, rows - rows / 3 - rows / 4}; }

/// The raw path, valid only for a reader on disk: the whole clip and a middle range read by pread
/// must be what HDF5 reads (when HDF5 accepted the rotations).
template <class T>
void check_raw(const ArchiveReader& r, const std::string& clip, const qlift::io::ClipInfo& info,
               const std::optional<qlift::io::QuatArray<T>>& through_hdf5) {
    try {
        const qlift::io::RawRows raw = r.raw_rotations(clip);
        if (!raw.valid()) return;
        if (raw.rows != info.frames || raw.joints != info.joints) violated("raw_rotations: shape differs from info()");
        if (raw.element_size != sizeof(T)) return;
        try {
            const auto whole = qlift::io::read_raw_rows<T>(raw, 0, info.frames);
            const auto [first, count] = middle(info.frames);
            const auto part = qlift::io::read_raw_rows<T>(raw, first, count);
            ++g_raw_reads;
            if (whole.frames != info.frames || part.frames != count) violated("read_raw_rows: wrong number of rows");
            if (through_hdf5 && (!same_rows(whole, *through_hdf5, 0) || !same_rows(part, *through_hdf5, first)))
                violated("read_raw_rows differs from HDF5's read of the same rows");
        } catch (const ArchiveError&) {
            throw;
        } catch (const std::runtime_error&) {
            // documented (io/raw_rows.hpp): a chunk outside the file, a short read
        }
    } catch (const ArchiveError&) {
    }
}

template <class T>
std::optional<qlift::io::QuatArray<T>> strict_rotations(const ArchiveReader& r, const std::string& clip) {
    try {
        return r.rotations<T>(clip);
    } catch (const ArchiveError&) {
        return std::nullopt;
    }
}

/// The raw path over every clip of a reader opened from the input's file.
inline void walk_raw(const ArchiveReader& r) {
    ++g_raw_inputs;
    for (const std::string& clip : r.clips()) {
        qlift::io::ClipInfo info;
        try {
            info = r.info(clip);
        } catch (const ArchiveError&) {
            continue;
        }
        check_raw<float>(r, clip, info, strict_rotations<float>(r, clip));
        check_raw<double>(r, clip, info, strict_rotations<double>(r, clip));
    }
}

template <class T>
void walk_precision(const ArchiveReader& r, const std::string& clip, const qlift::io::ClipInfo& info) {
    std::optional<qlift::io::QuatArray<T>> through_hdf5;
    try {
        through_hdf5 = r.rotations<T>(clip);
        check_rotations(*through_hdf5, info);
    } catch (const ArchiveError&) {
    }
    try {  // the --renormalize path: off-unit quaternions counted, not refused
        std::size_t off_unit = 0;
        const auto q = r.rotations<T>(clip, &off_unit);
        if (q.frames != info.frames || q.joints != info.joints || q.data.size() != q.frames * q.joints * 4)
            violated("rotations(off_unit): shape differs from info()");
        if (off_unit > q.frames * q.joints) violated("rotations(off_unit): more off-unit quaternions than there are");
        if (through_hdf5 && off_unit != 0) violated("rotations() accepted what rotations(off_unit) counts as off unit");
        for (T v : q.data)
            if (!std::isfinite(v)) violated("rotations(off_unit): non-finite value returned");
    } catch (const ArchiveError&) {
    }
    std::optional<qlift::io::WaveletArrays<T>> wavelet;
    try {
        wavelet = r.wavelet<T>(clip);
        check_wavelet(*wavelet, info);
    } catch (const ArchiveError&) {
    }
    // The frame-block path: a middle range of rows must read as that part of the whole read.
    try {
        const auto [first, count] = middle(info.frames);
        const auto q = r.rotation_frames<T>(clip, first, count);
        std::size_t off_unit = 0;
        r.check_rotations(clip, q, &off_unit, first, 0, count);
        if (through_hdf5 && (off_unit != 0 || !same_rows(q, *through_hdf5, first)))
            violated("rotation_frames differs from the rows of rotations()");
    } catch (const ArchiveError&) {
    }
    // A compressed clip (/clips/<c>/compressed): the same range through the rotation reader's codec
    // kind (its stream's bytes fetched, then decoded), and the translations of that range.
    try {
        const qlift::io::ChunkLayout layout = r.rotations_layout(clip);
        if (layout.codec) {
            if (!info.compressed || layout.rows != info.frames || layout.joints != info.joints)
                violated("rotations_layout of a compressed clip differs from info()");
            const qlift::io::RotationReader<T> reader(r, clip);
            const auto [first, count] = middle(info.frames);
            const auto q = reader.fetch(first, count).decode(first, count);
            if (through_hdf5 && !same_rows(q, *through_hdf5, first))
                violated("the codec reader's range differs from the rows of rotations()");
            if (r.has_dataset(clip, "translations")) {
                const std::vector<double> whole = r.read_dataset<double>(clip, "translations");
                const std::vector<double> part = r.read_rows<double>(clip, "translations", first, count);
                if (whole.size() != info.frames * info.joints * 3 ||
                    !std::equal(part.begin(), part.end(), whole.begin() + long(first * info.joints * 3)))
                    violated("decoded translations of a range differ from the whole decode's");
            }
        } else if (info.compressed) {
            violated("info() reports a compressed clip, rotations_layout() does not");
        }
    } catch (const ArchiveError&) {
    }
    try {  // the same range through qlift's chunk decoding
        const qlift::io::ChunkLayout layout = r.rotations_layout(clip);
        g_unfiltered_seen = g_unfiltered_seen || layout.unfiltered();
        if (layout.direct && layout.element_size == sizeof(T)) {
            const auto [first, count] = middle(info.frames);
            const auto chunks = r.read_rotation_chunks(clip, first, count);
            try {
                const auto q = qlift::io::decode_chunks<T>(layout, chunks, first, count);
                if (q.frames != count || (through_hdf5 && !same_rows(q, *through_hdf5, first)))
                    violated("decode_chunks of a range differs from the rows of rotations()");
            } catch (const std::runtime_error& e) {
                if (dynamic_cast<const ArchiveError*>(&e)) throw;
            }
        }
    } catch (const ArchiveError&) {
    }
    if (wavelet) {
        for (int part = 0; part <= wavelet->meta.levels; ++part) {
            const auto& whole = part == 0 ? wavelet->coarse : wavelet->details[std::size_t(part - 1)];
            const auto [first, count] = middle(whole.frames);
            try {
                if (!same_rows(r.wavelet_rows<T>(clip, part, first, count), whole, first))
                    violated("wavelet_rows differs from the rows of wavelet()");
            } catch (const ArchiveError&) {
                violated("wavelet_rows refused what wavelet() read");
            }
        }
    }
    // The parallel read path (qlift's own inflate + unshuffle of the raw chunks). Where both
    // it and HDF5's filters decode the data, they must agree bit for bit.
    try {
        const qlift::io::ChunkLayout layout = r.rotations_layout(clip);
        if (!layout.direct || layout.element_size != sizeof(T)) return;
        if (layout.rows != info.frames || layout.joints != info.joints) violated("rotations_layout: shape differs");
        const std::vector<qlift::io::EncodedChunk> chunks = r.read_rotation_chunks(clip);
        qlift::io::QuatArray<T> q;
        try {
            q = qlift::io::decode_chunks<T>(layout, chunks);
        } catch (const ArchiveError&) {
            return;
        } catch (const std::runtime_error&) {
            return;  // documented: a chunk that does not decode to its full size
        }
        if (q.frames != info.frames || q.joints != info.joints || q.data.size() != q.frames * q.joints * 4)
            violated("decode_chunks: shape differs from info()");
        if (through_hdf5 && std::memcmp(through_hdf5->data.data(), q.data.data(), q.data.size() * sizeof(T)) != 0)
            violated("decode_chunks and HDF5's filters decode the same chunks differently");
        r.check_rotations(clip, q);
    } catch (const ArchiveError&) {
    }
}

/// The generic readers (BVH export) on the datasets qlift import writes, and on rotations.
inline void walk_datasets(const ArchiveReader& r, const std::string& clip) {
    for (const char* name : {"joint_names", "channels"}) {
        try {
            if (r.has_dataset(clip, name)) (void)r.read_strings(clip, name);
        } catch (const ArchiveError&) {
        }
    }
    for (const char* name : {"parents", "end_site_joints", "offsets", "end_site_offsets", "translations", "rotations"}) {
        auto read = [&]<class T>() {
            try {
                std::vector<std::size_t> shape;
                const std::vector<T> v = r.read_dataset<T>(clip, name, &shape);
                std::size_t n = 1;
                for (std::size_t d : shape) n *= d;
                if (v.size() != n) violated(std::string("read_dataset: size differs from shape for ") + name);
            } catch (const ArchiveError&) {
            }
        };
        try {
            if (!r.has_dataset(clip, name)) continue;
        } catch (const ArchiveError&) {
            continue;
        }
        read.template operator()<std::int32_t>();
        read.template operator()<double>();
    }
}

inline void walk(const ArchiveReader& r) {
    const std::vector<std::string> clips = r.clips();
    for (std::size_t i = 1; i < clips.size(); ++i)
        if (!(clips[i - 1] < clips[i])) violated("clips() not sorted and unique");
    for (const std::string& clip : clips) {
        qlift::io::ClipInfo info;
        try {
            info = r.info(clip);
        } catch (const ArchiveError&) {
            // A clip whose metadata is bad may still be asked for its data: it must refuse too.
            try {
                (void)r.rotations<float>(clip);
            } catch (const ArchiveError&) {
            }
            continue;
        }
        if (info.name != clip || info.frames < 1 || info.joints < 1) violated("info(): name/frames/joints");
        if (!std::isfinite(info.frame_rate) || info.frame_rate <= 0) violated("info(): frame_rate");
        walk_precision<float>(r, clip, info);
        walk_precision<double>(r, clip, info);
        walk_datasets(r, clip);
    }
    // A clip that is not there must be refused, never crash.
    try {
        (void)r.info("no such clip");
        violated("info() of a missing clip succeeded");
    } catch (const ArchiveError&) {
    }
}

}  // namespace qlift::fuzz
