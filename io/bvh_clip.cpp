// The BVH-in-archive schema: what `qlift import` stores of a BVH file and what `qlift export`
// needs of a clip (see io/bvh_clip.hpp and docs/archive-format.md), and the quaternion -> channel values
// conversion between them.

#include "io/bvh_clip.hpp"

#include "io/bvh_checks.hpp"
#include "io/euler.hpp"
#include "base/blocks.hpp"
#include "base/quote.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace qlift::io {

using detail::channels_problem;
using detail::duplicate_name_problem;
using detail::hierarchy_problem;
using detail::joint_name_problem;

void set_motion_values(BvhMotion& m, std::span<const double> rotations, std::span<const double> translations) {
    std::vector<std::array<double, 3>> angles;
    set_motion_values(m, rotations, translations, angles);
}

void set_motion_values(BvhMotion& m, std::span<const double> rotations, std::span<const double> translations,
                       std::vector<std::array<double, 3>>& continued) {
    if (auto p = channels_problem(m.joints)) throw std::invalid_argument("set_motion_values: " + *p);
    const std::size_t joints = m.joints.size();
    const std::size_t frames = m.frames;
    bool any_rotation = false, any_position = false;
    for (const BvhJoint& b : m.joints)
        for (const BvhChannel c : b.channels) (is_rotation_channel(c) ? any_rotation : any_position) = true;
    auto check_size = [&](std::span<const double> s, std::size_t per, bool needed, const char* what) {
        const std::size_t expected = frames * joints * per;
        if ((needed || !s.empty()) && s.size() != expected)
            throw std::invalid_argument(std::string("set_motion_values: ") + what + " has " +
                                        std::to_string(s.size()) + " values, expected frames x joints x " +
                                        std::to_string(per) + " = " + std::to_string(expected));
    };
    check_size(rotations, 4, any_rotation, "rotations");
    check_size(translations, 3, any_position, "translations");

    const std::size_t channels = m.channel_count();
    std::vector<std::vector<BvhChannel>> axes(joints);
    std::vector<std::size_t> first_channel(joints);
    for (std::size_t j = 0, at = 0; j < joints; ++j) {
        first_channel[j] = at;
        at += m.joints[j].channels.size();
        for (const BvhChannel c : m.joints[j].channels)
            if (is_rotation_channel(c)) axes[j].push_back(c);
    }
    m.values.assign(frames * channels, 0.0);
    const bool continuing = continued.size() == joints;
    std::vector<std::array<double, 3>> previous = continuing ? continued : std::vector<std::array<double, 3>>(joints);
    for (std::size_t f = 0; f < frames; ++f) {
        double* row = m.values.data() + f * channels;
        for (std::size_t j = 0; j < joints; ++j) {
            std::array<double, 3> angles{};
            if (!axes[j].empty()) {
                const double* q = rotations.data() + (f * joints + j) * 4;
                angles = euler_from_quat({q[0], q[1], q[2], q[3]}, axes[j], f > 0 || continuing ? &previous[j] : nullptr);
                previous[j] = angles;
            }
            std::size_t r = 0;
            double* out = row + first_channel[j];
            for (const BvhChannel c : m.joints[j].channels) {
                if (is_rotation_channel(c))
                    *out++ = angles[r++];
                else
                    *out++ = translations[(f * joints + j) * 3 + static_cast<std::size_t>(c)];
            }
        }
    }
    if (frames > 0) continued = std::move(previous);
}

namespace {
void write_skeleton(ArchiveWriter& w, const std::string& name, const BvhMotion& m);
}

std::optional<BvhClipArrays> convert_bvh_clip(const BvhMotion& m, Precision precision, std::size_t max_bytes,
                                              const ArchiveWriter& w) {
    const std::size_t joints = m.joints.size();
    if (joints == 0 || m.frames > max_bytes / (joints * 7 * sizeof(double))) return std::nullopt;
    BvhClipArrays a;
    a.precision = precision;
    a.f64 = bvh_rotations(m);
    if (precision == Precision::f32) {
        a.f32.assign(a.f64.begin(), a.f64.end());  // rounded to nearest, as HDF5's conversion does
        a.f64 = {};
    }
    a.translations = bvh_translations(m);
    a.rotation_layout = w.planned_rows_layout("rotations", m.frames, joints, 4, precision);
    if (a.rotation_layout.direct) {
        if (precision == Precision::f32) a.rotation_chunks = encode_chunks<float>(a.rotation_layout, a.f32, 0);
        else a.rotation_chunks = encode_chunks<double>(a.rotation_layout, a.f64, 0);
        a.f32 = {}, a.f64 = {};
    }
    a.translation_layout = w.planned_rows_layout("translations", m.frames, joints, 3, Precision::f64);
    if (a.translation_layout.direct) {
        a.translation_chunks = encode_chunks<double>(a.translation_layout, a.translations, 0);
        a.translations = {};
    }
    return a;
}

void write_bvh_clip(ArchiveWriter& w, const std::string& name, const BvhMotion& m, const BvhClipArrays& a) {
    const std::size_t joints = m.joints.size();
    w.create_clip(name, 1.0 / m.frame_time);
    w.create_rows_dataset(name, "rotations", {m.frames, joints, 4}, a.precision);
    w.create_rows_dataset(name, "translations", {m.frames, joints, 3}, Precision::f64);
    if (a.rotation_layout.direct) w.write_chunks(name, "rotations", a.rotation_layout, a.rotation_chunks);
    else if (a.precision == Precision::f32) w.write_rows(name, "rotations", 0, a.f32.data(), m.frames);
    else w.write_rows(name, "rotations", 0, a.f64.data(), m.frames);
    if (a.translation_layout.direct) w.write_chunks(name, "translations", a.translation_layout, a.translation_chunks);
    else w.write_rows(name, "translations", 0, a.translations.data(), m.frames);
    write_skeleton(w, name, m);
}

void write_bvh_clip(ArchiveWriter& w, const std::string& name, const BvhMotion& m, Precision precision,
                    std::size_t block_frames) {
    const std::size_t joints = m.joints.size();
    w.create_clip(name, 1.0 / m.frame_time);
    if (block_frames == 0) block_frames = default_block_frames(joints * 7 * sizeof(double));
    w.create_rows_dataset(name, "rotations", {m.frames, joints, 4}, precision);
    w.create_rows_dataset(name, "translations", {m.frames, joints, 3}, Precision::f64);
    {
        const std::size_t rows = std::min(block_frames, m.frames);
        std::vector<double> rotations(rows * joints * 4), translations(rows * joints * 3), previous(joints * 4);
        for (std::size_t first = 0; first < m.frames; first += rows) {
            const std::size_t count = std::min(rows, m.frames - first);
            bvh_rotations(m, first, count, first > 0 ? previous.data() : nullptr, rotations.data());
            std::copy_n(rotations.data() + (count - 1) * joints * 4, joints * 4, previous.data());
            w.write_rows(name, "rotations", first, rotations.data(), count);
            bvh_translations(m, first, count, translations.data());
            w.write_rows(name, "translations", first, translations.data(), count);
        }
    }
    write_skeleton(w, name, m);
}

namespace {
void write_skeleton(ArchiveWriter& w, const std::string& name, const BvhMotion& m) {
    const std::size_t joints = m.joints.size();
    std::vector<std::string> joint_names, channels;
    std::vector<std::int32_t> parents, end_site_joints;
    std::vector<double> offsets, end_site_offsets;
    for (std::size_t j = 0; j < joints; ++j) {
        const BvhJoint& b = m.joints[j];
        joint_names.push_back(b.name);
        parents.push_back(b.parent);
        offsets.insert(offsets.end(), b.offset.begin(), b.offset.end());
        std::string list;
        for (auto c : b.channels) {
            if (!list.empty()) list += ' ';
            list += channel_name(c);
        }
        channels.push_back(list);
        if (b.end_site) {
            end_site_joints.push_back(std::int32_t(j));
            end_site_offsets.insert(end_site_offsets.end(), b.end_site->begin(), b.end_site->end());
        }
    }
    w.write_strings(name, "joint_names", joint_names);
    w.write_dataset(name, "parents", parents.data(), {joints});
    w.write_dataset(name, "offsets", offsets.data(), {joints, 3});
    w.write_strings(name, "channels", channels);
    w.write_dataset(name, "end_site_joints", end_site_joints.data(), {end_site_joints.size()});
    w.write_dataset(name, "end_site_offsets", end_site_offsets.data(), {end_site_joints.size(), 3});
}
}  // namespace

BvhMotion motion_from_clip(const ArchiveReader& archive, const std::string& clip) {
    std::vector<std::array<double, 3>> angles;
    return motion_from_clip(archive, clip, 0, archive.info(clip).frames, angles);
}

BvhMotion motion_from_clip(const ArchiveReader& archive, const std::string& clip, std::size_t first, std::size_t count,
                           std::vector<std::array<double, 3>>& angles) {
    const ClipInfo info = archive.info(clip);  // validates rotations and frame_rate
    const std::string file = archive.path().string();
    // The clip name comes from the archive: quoted and escaped like any name from a file.
    const std::string at_clip = escaped(file) + ": clip " + in_quotes(clip);
    auto at = [&](const std::string& dataset) { return at_clip + ", dataset '" + dataset + "'"; };
    auto require = [&](const char* dataset) {
        if (!archive.has_dataset(clip, dataset))
            throw ArchiveError(at_clip + ": dataset '" + dataset + "' missing: export needs a clip imported from BVH");
    };
    auto expect_shape = [&](const char* dataset, const std::vector<std::size_t>& got,
                            const std::vector<std::size_t>& want, const std::string& why) {
        if (got == want) return;
        auto str = [](const std::vector<std::size_t>& s) {
            std::string o = "[";
            for (std::size_t i = 0; i < s.size(); ++i) o += (i ? ", " : "") + std::to_string(s[i]);
            return o + "]";
        };
        throw ArchiveError(at(dataset) + ": expected shape " + str(want) + " (" + why + "), found " + str(got));
    };
    auto check_finite = [&](const char* dataset, const std::vector<double>& v) {
        for (std::size_t i = 0; i < v.size(); ++i)
            if (!std::isfinite(v[i]))
                throw ArchiveError(at(dataset) + ": non-finite value at index " + std::to_string(i));
    };
    const std::size_t joints = info.joints, frames = info.frames;
    const std::string joints_why = std::to_string(joints) + " joints, as rotations";

    for (const char* d : {"joint_names", "parents", "offsets", "channels"}) require(d);
    const std::vector<std::string> names = archive.read_strings(clip, "joint_names");
    if (names.size() != joints)
        throw ArchiveError(at("joint_names") + ": expected " + std::to_string(joints) + " names (" + joints_why +
                           "), found " + std::to_string(names.size()));
    std::vector<std::size_t> shape;
    const std::vector<std::int32_t> parents = archive.read_dataset<std::int32_t>(clip, "parents", &shape);
    expect_shape("parents", shape, {joints}, joints_why);
    const std::vector<double> offsets = archive.read_dataset<double>(clip, "offsets", &shape);
    expect_shape("offsets", shape, {joints, 3}, joints_why);
    check_finite("offsets", offsets);
    const std::vector<std::string> channel_lists = archive.read_strings(clip, "channels");
    if (channel_lists.size() != joints)
        throw ArchiveError(at("channels") + ": expected " + std::to_string(joints) + " channel lists (" + joints_why +
                           "), found " + std::to_string(channel_lists.size()));

    if (first > frames || count > frames - first)
        throw ArchiveError(at("rotations") + ": frames " + std::to_string(first) + " to " + std::to_string(first + count) +
                           " asked for, the clip has " + std::to_string(frames));
    BvhMotion m;
    m.frames = count;
    m.frame_time = 1.0 / info.frame_rate;
    m.joints.resize(joints);
    bool any_position = false;
    for (std::size_t j = 0; j < joints; ++j) {
        BvhJoint& b = m.joints[j];
        b.name = names[j];
        b.parent = parents[j];
        b.offset = {offsets[j * 3], offsets[j * 3 + 1], offsets[j * 3 + 2]};
        std::istringstream words(channel_lists[j]);
        std::string word;
        while (words >> word) {
            const auto c = parse_channel_name(word);
            if (!c)
                throw ArchiveError(at("channels") + ": joint " + in_quotes(b.name) + " (index " + std::to_string(j) +
                                   "): unknown channel " + in_quotes(word) +
                                   " (expected Xposition|Yposition|Zposition|Xrotation|Yrotation|Zrotation)");
            if (std::find(b.channels.begin(), b.channels.end(), *c) != b.channels.end())
                throw ArchiveError(at("channels") + ": joint " + in_quotes(b.name) + " (index " + std::to_string(j) +
                                   "): channel " + in_quotes(word) + " twice");
            b.channels.push_back(*c);
            any_position = any_position || is_position_channel(*c);
        }
    }

    const bool has_es_joints = archive.has_dataset(clip, "end_site_joints");
    const bool has_es_offsets = archive.has_dataset(clip, "end_site_offsets");
    if (has_es_joints != has_es_offsets)
        throw ArchiveError(at_clip + ": dataset '" + (has_es_joints ? "end_site_offsets" : "end_site_joints") +
                           "' missing (end_site_joints and end_site_offsets go together)");
    if (has_es_joints) {
        const std::vector<std::int32_t> es = archive.read_dataset<std::int32_t>(clip, "end_site_joints", &shape);
        if (shape.size() != 1)
            expect_shape("end_site_joints", shape, {es.size()}, "one joint index per End Site");
        const std::vector<double> eo = archive.read_dataset<double>(clip, "end_site_offsets", &shape);
        expect_shape("end_site_offsets", shape, {es.size(), 3}, "one offset per entry of end_site_joints");
        check_finite("end_site_offsets", eo);
        for (std::size_t e = 0; e < es.size(); ++e) {
            if (es[e] < 0 || static_cast<std::size_t>(es[e]) >= joints)
                throw ArchiveError(at("end_site_joints") + ": entry " + std::to_string(e) + " is " +
                                   std::to_string(es[e]) + ", expected a joint index 0.." + std::to_string(joints - 1));
            BvhJoint& b = m.joints[static_cast<std::size_t>(es[e])];
            if (b.end_site)
                throw ArchiveError(at("end_site_joints") + ": joint " + in_quotes(b.name) + " (index " +
                                   std::to_string(es[e]) + ") has a second End Site");
            b.end_site = std::array<double, 3>{eo[e * 3], eo[e * 3 + 1], eo[e * 3 + 2]};
        }
    }

    if (auto p = hierarchy_problem(m.joints)) throw ArchiveError(at("parents") + ": " + *p);
    for (std::size_t j = 0; j < joints; ++j)
        if (auto p = joint_name_problem(m.joints[j].name))
            throw ArchiveError(at("joint_names") + ": index " + std::to_string(j) + ": " + *p);
    if (auto p = duplicate_name_problem(m.joints)) throw ArchiveError(at("joint_names") + ": " + *p);

    std::vector<double> translations;
    if (any_position) {
        require("translations");
        archive.read_rows<double>(clip, "translations", 0, 0, &shape);
        expect_shape("translations", shape, {frames, joints, 3}, "frames and joints as rotations");
        translations = archive.read_rows<double>(clip, "translations", first, count);
        check_finite("translations", translations);
    }
    QuatArray<double> rotations = archive.rotation_frames<double>(clip, first, count);
    archive.check_rotations(clip, rotations, nullptr, first);
    set_motion_values(m, rotations.data, translations, angles);
    return m;
}

}  // namespace qlift::io
