// libFuzzer target: bytes -> a description of an archive -> that archive, built with HDF5 in
// memory (the core driver) -> qlift::io::ArchiveReader::from_image, walked as archive_walk.hpp
// says. fuzz_archive mutates the bytes of HDF5 files, and most of its inputs end inside HDF5's
// own parser; here every input is a well-formed HDF5 file, and the input chooses what the schema
// checks see: root attributes, clips and their names, frame rates, the rotations' dtype, shape,
// layout (contiguous, compact, chunked of any chunk length, shuffled and deflated, resizable),
// values (unit, off unit, NaN, zero), translations, joint names and parents, wavelet groups
// (scheme, levels, frames and each part's rows, consistent or not) and compressed clips (a stream
// the codec wrote, its attributes, a byte of either changed). Each choice takes a few bytes, so
// that mutations move between neighbouring schemas.
//
// The contract is archive_walk.hpp's, and the only expected rejection is ArchiveError. After
// every input no HDF5 identifier may still be open.

#include "tests/fuzz/archive_walk.hpp"
#include "io/codec/clip_codec.hpp"

#include <fuzzer/FuzzedDataProvider.h>
#include <hdf5.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

using qlift::io::ArchiveError;
using qlift::io::ArchiveReader;
using namespace qlift::fuzz;

namespace {

/// Closes an HDF5 identifier of any kind at the end of its scope.
struct Id {
    hid_t id = -1;
    Id(hid_t i) : id(i) {}  // NOLINT: implicit on purpose (H5*create results)
    ~Id() {
        if (id >= 0) H5Idec_ref(id);
    }
    Id(const Id&) = delete;
    Id& operator=(const Id&) = delete;
    operator hid_t() const { return id; }  // NOLINT
};

void string_attr(hid_t loc, const char* name, const std::string& value) {
    Id t = H5Tcopy(H5T_C_S1);
    H5Tset_size(t, value.empty() ? 1 : value.size());
    H5Tset_cset(t, H5T_CSET_UTF8);
    Id s = H5Screate(H5S_SCALAR);
    Id a = H5Acreate2(loc, name, t, s, H5P_DEFAULT, H5P_DEFAULT);
    if (a >= 0) H5Awrite(a, t, value.c_str());
}

template <class T>
void num_attr(hid_t loc, const char* name, hid_t file_type, hid_t mem_type, T value) {
    Id s = H5Screate(H5S_SCALAR);
    Id a = H5Acreate2(loc, name, file_type, s, H5P_DEFAULT, H5P_DEFAULT);
    if (a >= 0) H5Awrite(a, mem_type, &value);
}

/// A double the schema checks care about: ordinary, zero, negative, huge, tiny, NaN, infinite,
/// or any bits.
double odd_double(FuzzedDataProvider& in, double usual) {
    switch (in.ConsumeIntegralInRange<int>(0, 9)) {
        case 0: return 0.0;
        case 1: return -usual;
        case 2: return std::numeric_limits<double>::quiet_NaN();
        case 3: return std::numeric_limits<double>::infinity();
        case 4: return 1e300;
        case 5: return 1e-300;
        case 6: return in.ConsumeFloatingPoint<double>();
        default: return usual;
    }
}

/// Unit quaternions (w, x, y, z) from the input: angles of up to pi about axes it picks, then
/// optionally spoiled (scaled off unit, a NaN, a zero quaternion) at an index it picks.
std::vector<double> quaternions(FuzzedDataProvider& in, std::size_t count) {
    std::vector<double> v(count * 4);
    const double step = in.ConsumeFloatingPointInRange<double>(0.0, 0.5);
    const double ax = in.ConsumeFloatingPointInRange<double>(-1, 1), ay = in.ConsumeFloatingPointInRange<double>(-1, 1);
    for (std::size_t i = 0; i < count; ++i) {
        const double angle = std::fmod(step * double(i), 3.14159265358979);
        double x = ax, y = ay, z = 1.0 - 0.5 * (std::abs(ax) + std::abs(ay));
        const double n = std::sqrt(x * x + y * y + z * z);
        x /= n, y /= n, z /= n;
        const double s = std::sin(angle / 2);
        v[4 * i] = std::cos(angle / 2), v[4 * i + 1] = s * x, v[4 * i + 2] = s * y, v[4 * i + 3] = s * z;
    }
    if (count > 0 && in.ConsumeBool()) {
        const std::size_t at = in.ConsumeIntegralInRange<std::size_t>(0, count - 1);
        switch (in.ConsumeIntegralInRange<int>(0, 3)) {
            case 0: for (int c = 0; c < 4; ++c) v[4 * at + c] *= 1.01; break;
            case 1: v[4 * at + 1] = std::numeric_limits<double>::quiet_NaN(); break;
            case 2: for (int c = 0; c < 4; ++c) v[4 * at + c] = 0; break;
            default: v[4 * at] = -v[4 * at]; break;  // still a unit quaternion
        }
    }
    return v;
}

/// A dataset of `dims` holding `values` (converted to `file_type`), in a layout the input picks.
void dataset(FuzzedDataProvider& in, hid_t loc, const char* name, hid_t file_type, std::vector<hsize_t> dims,
             const std::vector<double>& values) {
    std::size_t n = 1;
    for (hsize_t d : dims) n *= std::size_t(d);
    std::vector<hsize_t> maxdims = dims;
    Id dcpl = H5Pcreate(H5P_DATASET_CREATE);
    const int layout = in.ConsumeIntegralInRange<int>(0, 4);
    if (layout >= 2 && !dims.empty()) {  // chunked: any chunk length along the first dimension
        std::vector<hsize_t> chunk = dims;
        for (hsize_t& c : chunk) c = std::max<hsize_t>(c, 1);
        chunk[0] = in.ConsumeIntegralInRange<hsize_t>(1, std::max<hsize_t>(chunk[0] * 2, 1));
        H5Pset_chunk(dcpl, int(dims.size()), chunk.data());
        if (layout >= 3) {
            H5Pset_shuffle(dcpl);
            H5Pset_deflate(dcpl, in.ConsumeIntegralInRange<unsigned>(0, 9));
        }
        if (in.ConsumeBool()) maxdims[0] = H5S_UNLIMITED;
    } else if (layout == 1 && n * H5Tget_size(file_type) < 32000) {
        H5Pset_layout(dcpl, H5D_COMPACT);
    }
    Id space = dims.empty() ? H5Screate(H5S_SCALAR) : H5Screate_simple(int(dims.size()), dims.data(), maxdims.data());
    Id d = H5Dcreate2(loc, name, file_type, space, H5P_DEFAULT, dcpl, H5P_DEFAULT);
    if (d < 0 || values.size() != n) return;
    // The conversion buffer sized to the values: HDF5's default is 1 MiB, allocated and zeroed
    // for every write that converts, and that memset (with its page faults) was about half of an
    // input's time.
    Id dxpl = H5Pcreate(H5P_DATASET_XFER);
    H5Pset_buffer(dxpl, std::max<std::size_t>(n, 2) * sizeof(double), nullptr, nullptr);
    H5Dwrite(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, dxpl, values.data());
}

hid_t float_type(FuzzedDataProvider& in) {
    switch (in.ConsumeIntegralInRange<int>(0, 7)) {
        case 0: return H5T_STD_I32LE;
        case 1: return H5T_IEEE_F32BE;
        case 2: return H5T_IEEE_F64LE;
        case 3: return H5T_IEEE_F64BE;
        default: return H5T_IEEE_F32LE;
    }
}

/// The shape of a [rows, joints, 4] dataset, sometimes wrong.
std::vector<hsize_t> quat_shape(FuzzedDataProvider& in, std::size_t rows, std::size_t joints) {
    switch (in.ConsumeIntegralInRange<int>(0, 15)) {
        case 0: return {rows, joints, 3};
        case 1: return {rows, joints};
        case 2: return {rows, joints, 4, 1};
        case 3: return {rows + 1, joints, 4};
        default: return {rows, joints, 4};
    }
}

void strings(hid_t loc, const char* name, const std::vector<std::string>& v) {
    std::vector<const char*> p;
    for (const auto& s : v) p.push_back(s.c_str());
    Id t = H5Tcopy(H5T_C_S1);
    H5Tset_size(t, H5T_VARIABLE);
    H5Tset_cset(t, H5T_CSET_UTF8);
    const hsize_t dims[1] = {v.size()};
    Id s = H5Screate_simple(1, dims, nullptr);
    Id d = H5Dcreate2(loc, name, t, s, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    Id dxpl = H5Pcreate(H5P_DATASET_XFER);  // a conversion buffer of the data's size (see dataset())
    H5Pset_buffer(dxpl, std::max<std::size_t>(v.size(), 1) * 16, nullptr, nullptr);
    if (d >= 0 && !p.empty()) H5Dwrite(d, t, H5S_ALL, H5S_ALL, dxpl, p.data());
}

void wavelet_group(FuzzedDataProvider& in, hid_t clip, std::size_t frames, std::size_t joints) {
    Id g = H5Gcreate2(clip, "wavelet", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    const char* schemes[] = {"haar", "linear", "db4", ""};
    string_attr(g, "scheme", schemes[in.ConsumeIntegralInRange<int>(0, in.ConsumeBool() ? 1 : 3)]);
    const int max = int(qlift::max_levels(frames));
    const int levels = in.ConsumeBool() ? in.ConsumeIntegralInRange<int>(1, std::max(max, 1)) : in.ConsumeIntegralInRange<int>(-1, 20);
    num_attr<std::int32_t>(g, "levels", H5T_STD_I32LE, H5T_NATIVE_INT32, levels);
    const std::int64_t f = in.ConsumeBool() ? std::int64_t(frames) : in.ConsumeIntegralInRange<std::int64_t>(-2, 1000);
    num_attr<std::int64_t>(g, "frames", H5T_STD_I64LE, H5T_NATIVE_INT64, f);
    const hid_t type = float_type(in);
    for (int part = 0; part <= std::clamp(levels, 0, 20); ++part) {
        std::size_t rows = 1;
        if (levels >= 1 && levels <= max)
            rows = part == 0 ? qlift::level_length(frames, levels) : qlift::detail_length(frames, part);
        if (in.ConsumeIntegralInRange<int>(0, 15) == 0) rows += 1;
        const std::string name = part == 0 ? "coarse" : "detail_" + std::to_string(part);
        dataset(in, g, name.c_str(), type, quat_shape(in, rows, joints), quaternions(in, rows * joints));
    }
}

/// A compressed clip: the codec's stream of `q` with the attributes the archive format lists
/// (archive-format.md, "Compressed clips"), a byte of the stream or an attribute changed if the
/// input says so.
void compressed(FuzzedDataProvider& in, hid_t clip, std::size_t frames, std::size_t joints, std::vector<double> q, bool f64) {
    for (std::size_t i = 0; i < q.size(); i += 4) {  // the codec takes unit quaternions only
        double n = 0;
        for (int c = 0; c < 4; ++c) n += q[i + c] * q[i + c];
        n = std::sqrt(n);
        if (!(n > 0.5 && std::isfinite(n))) q[i] = 1, q[i + 1] = q[i + 2] = q[i + 3] = 0, n = 1;
        for (int c = 0; c < 4; ++c) q[i + c] /= n;
    }
    qlift::io::codec::ClipInput c;
    c.frames = frames;
    c.joints = joints;
    c.float64 = f64;
    c.rotations = q.data();
    qlift::io::codec::Bound b;
    b.kind = qlift::io::codec::Bound::Kind::angle;
    b.max_angle_deg = in.ConsumeFloatingPointInRange<double>(0.01, 5);
    b.precision_cm = 0.1;
    std::vector<std::uint8_t> stream;
    try {
        stream = qlift::io::codec::encode(c, b, nullptr);
    } catch (const std::exception&) {
        return;
    }
    if (!stream.empty() && in.ConsumeIntegralInRange<int>(0, 3) == 0)
        stream[in.ConsumeIntegralInRange<std::size_t>(0, stream.size() - 1)] ^= in.ConsumeIntegralInRange<std::uint8_t>(1, 255);
    const hsize_t dims[1] = {stream.size()};
    Id s = H5Screate_simple(1, dims, nullptr);
    Id d = H5Dcreate2(clip, "compressed", H5T_STD_U8LE, s, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    if (d < 0) return;
    H5Dwrite(d, H5T_NATIVE_UINT8, H5S_ALL, H5S_ALL, H5P_DEFAULT, stream.data());
    const int spoil = in.ConsumeIntegralInRange<int>(0, 24);  // 0..11: one attribute changed or left out
    auto keep = [&](int k) { return spoil != k; };
    if (keep(0)) string_attr(d, "codec", spoil == 12 ? "other" : "qlift-lifting");
    if (keep(1)) num_attr<std::int32_t>(d, "codec_version", H5T_STD_I32LE, H5T_NATIVE_INT32, spoil == 13 ? 2 : 1);
    if (keep(2)) string_attr(d, "bound", spoil == 14 ? "shell" : "angle");
    if (keep(3)) num_attr<double>(d, "precision_cm", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, spoil == 15 ? 0.2 : 0.1);
    if (keep(4)) num_attr<double>(d, "shell_cm", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 3.0);
    if (keep(5)) num_attr<double>(d, "unit_cm", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 1.0);
    if (keep(6)) num_attr<double>(d, "max_angle_deg", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, spoil == 16 ? 1e9 : b.max_angle_deg);
    if (keep(7)) num_attr<std::int64_t>(d, "frames", H5T_STD_I64LE, H5T_NATIVE_INT64, std::int64_t(frames) + (spoil == 17));
    if (keep(8)) num_attr<std::int32_t>(d, "joints", H5T_STD_I32LE, H5T_NATIVE_INT32, std::int32_t(joints) - (spoil == 18));
    if (keep(9)) string_attr(d, "dtype", (spoil == 19) != f64 ? "float64" : "float32");
    if (keep(10)) num_attr<std::int32_t>(d, "translations", H5T_STD_I32LE, H5T_NATIVE_INT32, spoil == 20 ? 2 : 0);
}

void clip(FuzzedDataProvider& in, hid_t clips, const std::string& name) {
    Id g = H5Gcreate2(clips, name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    if (g < 0) return;
    switch (in.ConsumeIntegralInRange<int>(0, 12)) {
        case 0: break;  // no frame_rate
        case 1: string_attr(g, "frame_rate", "120"); break;
        case 2: num_attr<std::int32_t>(g, "frame_rate", H5T_STD_I32LE, H5T_NATIVE_INT32, 30); break;
        default: num_attr<double>(g, "frame_rate", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, odd_double(in, 120.0)); break;
    }
    const std::size_t frames = in.ConsumeIntegralInRange<std::size_t>(in.ConsumeIntegralInRange<int>(0, 31) == 0 ? 0 : 1, 300);
    const std::size_t joints = in.ConsumeIntegralInRange<std::size_t>(1, 6);
    const std::vector<double> q = quaternions(in, frames * joints);
    // A compressed clip is kept small: encoding (a closed loop) is the dearest step of an input.
    const bool as_stream = frames > 0 && frames <= 48 && joints <= 3 && in.ConsumeIntegralInRange<int>(0, 3) == 0;
    const hid_t type = float_type(in);
    if (as_stream) {
        compressed(in, g, frames, joints, q, type == H5T_IEEE_F64LE || type == H5T_IEEE_F64BE);
        if (in.ConsumeIntegralInRange<int>(0, 7) == 0) dataset(in, g, "rotations", type, {frames, joints, 4}, q);
    } else if (in.ConsumeIntegralInRange<int>(0, 31) != 0) {
        dataset(in, g, "rotations", type, quat_shape(in, frames, joints), q);
    }
    if (in.ConsumeBool()) {
        std::vector<double> t(frames * joints * 3);
        for (std::size_t i = 0; i < t.size(); ++i) t[i] = 0.25 * double(i % 17);
        if (!t.empty() && in.ConsumeIntegralInRange<int>(0, 7) == 0) t[0] = std::numeric_limits<double>::infinity();
        dataset(in, g, "translations", H5T_IEEE_F64LE, {frames, joints + (in.ConsumeIntegralInRange<int>(0, 15) == 0), 3}, t);
    }
    if (in.ConsumeBool()) {
        std::vector<std::string> names;
        const std::size_t n = joints + std::size_t(in.ConsumeIntegralInRange<int>(-1, 1) * (in.ConsumeIntegralInRange<int>(0, 7) == 0));
        for (std::size_t j = 0; j < n; ++j) names.push_back(in.ConsumeBool() ? "j" + std::to_string(j) : in.ConsumeRandomLengthString(12));
        strings(g, "joint_names", names);
    }
    if (in.ConsumeBool()) {
        std::vector<double> p(joints);
        for (std::size_t j = 0; j < joints; ++j) p[j] = double(in.ConsumeIntegralInRange<int>(-2, int(joints)));
        dataset(in, g, "parents", H5T_STD_I32LE, {joints}, p);
    }
    if (!as_stream && frames >= 2 && in.ConsumeIntegralInRange<int>(0, 2) == 0) wavelet_group(in, g, frames, joints);
}

/// The archive the input describes, as the bytes of an HDF5 file.
std::vector<std::uint8_t> build(FuzzedDataProvider& in) {
    Id fapl = H5Pcreate(H5P_FILE_ACCESS);
    H5Pset_fapl_core(fapl, 1 << 16, false);
    Id f = H5Fcreate("schema.h5", H5F_ACC_TRUNC, H5P_DEFAULT, fapl);
    if (f < 0) return {};
    switch (in.ConsumeIntegralInRange<int>(0, 15)) {
        case 0: break;
        case 1: string_attr(f, "format", "other"); break;
        default: string_attr(f, "format", "qlift");
    }
    num_attr<std::int32_t>(f, "format_version", H5T_STD_I32LE, H5T_NATIVE_INT32, in.ConsumeIntegralInRange<int>(0, 7) == 0 ? 3 : 1);
    {
        Id clips = in.ConsumeIntegralInRange<int>(0, 31) == 0 ? Id(H5Dcreate2(f, "clips", H5T_STD_I32LE, Id(H5Screate(H5S_SCALAR)), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT))
                                                           : Id(H5Gcreate2(f, "clips", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
        if (clips >= 0 && H5Iget_type(clips) == H5I_GROUP) {
            const int count = in.ConsumeIntegralInRange<int>(1, 3);
            const char* names[] = {"a", "b", "walk 01", "x\ny", "long_name_of_a_clip_that_goes_on"};
            for (int i = 0; i < count; ++i) clip(in, clips, names[in.ConsumeIntegralInRange<int>(0, 4)] + std::string(i ? "_" + std::to_string(i) : ""));
        }
    }
    H5Fflush(f, H5F_SCOPE_GLOBAL);
    const ssize_t size = H5Fget_file_image(f, nullptr, 0);
    if (size <= 0) return {};
    std::vector<std::uint8_t> image(static_cast<std::size_t>(size));
    if (H5Fget_file_image(f, image.data(), image.size()) != size) return {};
    return image;
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
    H5open();
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);  // building may fail on purpose (a bad shape): quietly
    return 0;
}

// As fuzz_archive: Debian's libhdf5 leaks small blocks of its own; qlift's identifiers are checked.
extern "C" const char* __lsan_default_suppressions() { return "leak:libhdf5\n"; }

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    FuzzedDataProvider in(data, size);
    const std::vector<std::uint8_t> image = build(in);
    if (H5Fget_obj_count(H5F_OBJ_ALL, H5F_OBJ_ALL) != 0) violated("fuzz_schema's builder left HDF5 objects open");
    if (image.empty()) return -1;
    try {
        walk(ArchiveReader::from_image(image.data(), image.size(), "schema.h5"));
    } catch (const ArchiveError&) {
    }
    if (const ssize_t open = H5Fget_obj_count(H5F_OBJ_ALL, H5F_OBJ_ALL); open != 0)
        violated("HDF5 objects left open after the reader was destroyed: " + std::to_string(open));
    return 0;
}
