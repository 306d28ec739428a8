// Tests of the HDF5 archive layer (io/archive.hpp). Expected values are built here; what the
// archive code writes is checked with raw HDF5 C calls wherever the layout is the point.

#include "tests/fixtures/raw_hdf5.hpp"
#include "tests/fixtures/temp_dir.hpp"
#include "io/archive.hpp"
#include "io/hdf5_handle.hpp"

#include <gtest/gtest.h>
#include <hdf5.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <limits>
#include <random>
#include <string>
#include <vector>

namespace fs = std::filesystem;
using namespace qlift::io;
using qlift::io::h5::Handle;

namespace {

// ---- fixtures and helpers ----------------------------------------------------------------

using qlift::testing::entries;
using qlift::testing::slurp;
struct TempDir : qlift::testing::TempDir {
    TempDir() : qlift::testing::TempDir("archive") {}
};

void write_text(const fs::path& p, const std::string& text) {
    std::ofstream out(p, std::ios::binary);
    out << text;
}

/// Deterministic unit quaternions (computed in double, rounded to T).
template <class T>
QuatArray<T> unit_quats(std::size_t frames, std::size_t joints, unsigned seed) {
    QuatArray<T> q;
    q.frames = frames;
    q.joints = joints;
    q.data.resize(frames * joints * 4);
    std::mt19937 rng(seed);
    std::normal_distribution<double> nd;
    for (std::size_t i = 0; i < frames * joints; ++i) {
        double v[4];
        double n = 0;
        do {
            n = 0;
            for (double& x : v) {
                x = nd(rng);
                n += x * x;
            }
        } while (n < 1e-6);
        n = std::sqrt(n);
        for (int c = 0; c < 4; ++c) q.data[4 * i + c] = static_cast<T>(v[c] / n);
    }
    return q;
}

/// Distinct unit quaternions (start + 0.1 i, normalized per quaternion in double): the reader
/// accepts only unit wavelet coefficients.
template <class T>
QuatArray<T> filled(std::size_t rows, std::size_t joints, double start) {
    QuatArray<T> q;
    q.frames = rows;
    q.joints = joints;
    q.data.resize(rows * joints * 4);
    for (std::size_t i = 0; i < q.data.size(); i += 4) {
        double v[4], n2 = 0;
        for (std::size_t c = 0; c < 4; ++c) {
            v[c] = start + 0.1 * static_cast<double>(i + c);
            n2 += v[c] * v[c];
        }
        for (std::size_t c = 0; c < 4; ++c) q.data[i + c] = static_cast<T>(v[c] / std::sqrt(n2));
    }
    return q;
}

template <class T>
bool bit_equal(const std::vector<T>& a, const std::vector<T>& b) {
    return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0;
}

/// Runs fn, expects an ArchiveError whose one-line message contains every phrase.
std::string expect_error(const std::function<void()>& fn, const std::vector<std::string>& phrases) {
    try {
        fn();
    } catch (const ArchiveError& e) {
        const std::string msg = e.what();
        EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
        for (const auto& p : phrases) EXPECT_NE(msg.find(p), std::string::npos) << "missing '" << p << "' in: " << msg;
        return msg;
    } catch (const std::exception& e) {
        ADD_FAILURE() << "expected ArchiveError, got another exception: " << e.what();
        return {};
    }
    ADD_FAILURE() << "expected ArchiveError, nothing was thrown";
    return {};
}

// ---- raw HDF5 helpers (independent of the code under test) -------------------------------

Handle raw_open(const fs::path& p, unsigned flags = H5F_ACC_RDONLY) {
    Handle f(H5Fopen(p.c_str(), flags, H5P_DEFAULT));
    EXPECT_TRUE(f.valid()) << p;
    return f;
}

Handle raw_obj(hid_t loc, const std::string& name) {
    Handle h(H5Oopen(loc, name.c_str(), H5P_DEFAULT));
    EXPECT_TRUE(h.valid()) << name;
    return h;
}

bool raw_exists(hid_t loc, const std::string& path) {
    // Walks the path one link at a time (H5Lexists needs existing intermediates).
    std::string prefix;
    std::size_t pos = 0;
    while (true) {
        const std::size_t slash = path.find('/', pos);
        prefix = path.substr(0, slash);
        if (H5Lexists(loc, prefix.c_str(), H5P_DEFAULT) <= 0) return false;
        if (slash == std::string::npos) return true;
        pos = slash + 1;
    }
}

std::string raw_string_attr(hid_t obj, const char* name, bool* vlen_utf8 = nullptr) {
    Handle a(H5Aopen(obj, name, H5P_DEFAULT));
    EXPECT_TRUE(a.valid()) << name;
    Handle t(H5Aget_type(a.get()));
    EXPECT_EQ(H5Tget_class(t.get()), H5T_STRING);
    const bool var = H5Tis_variable_str(t.get()) > 0;
    if (vlen_utf8) *vlen_utf8 = var && H5Tget_cset(t.get()) == H5T_CSET_UTF8;
    if (var) {
        Handle mem(H5Tcopy(H5T_C_S1));
        H5Tset_size(mem.get(), H5T_VARIABLE);
        H5Tset_cset(mem.get(), H5Tget_cset(t.get()));
        char* p = nullptr;
        EXPECT_GE(H5Aread(a.get(), mem.get(), &p), 0);
        std::string s = p ? p : "";
        H5free_memory(p);
        return s;
    }
    std::string s(H5Tget_size(t.get()), '\0');
    EXPECT_GE(H5Aread(a.get(), t.get(), s.data()), 0);
    return s.substr(0, s.find('\0'));
}

template <class V>
V raw_num_attr(hid_t obj, const char* name, hid_t mem) {
    Handle a(H5Aopen(obj, name, H5P_DEFAULT));
    EXPECT_TRUE(a.valid()) << name;
    V v{};
    EXPECT_GE(H5Aread(a.get(), mem, &v), 0);
    return v;
}

Handle raw_attr_type(hid_t obj, const char* name) {
    Handle a(H5Aopen(obj, name, H5P_DEFAULT));
    EXPECT_TRUE(a.valid()) << name;
    return Handle(H5Aget_type(a.get()));
}

Handle raw_dataset_type(hid_t loc, const std::string& name) {
    Handle d(H5Dopen2(loc, name.c_str(), H5P_DEFAULT));
    EXPECT_TRUE(d.valid()) << name;
    return Handle(H5Dget_type(d.get()));
}

std::vector<hsize_t> raw_dims(hid_t loc, const std::string& name) {
    Handle d(H5Dopen2(loc, name.c_str(), H5P_DEFAULT));
    Handle s(H5Dget_space(d.get()));
    std::vector<hsize_t> dims(static_cast<std::size_t>(std::max(0, H5Sget_simple_extent_ndims(s.get()))));
    H5Sget_simple_extent_dims(s.get(), dims.data(), nullptr);
    return dims;
}

template <class V>
std::vector<V> raw_read(hid_t loc, const std::string& name, hid_t mem) {
    Handle d(H5Dopen2(loc, name.c_str(), H5P_DEFAULT));
    EXPECT_TRUE(d.valid()) << name;
    Handle s(H5Dget_space(d.get()));
    std::vector<V> v(static_cast<std::size_t>(H5Sget_simple_extent_npoints(s.get())));
    if (!v.empty()) {
        EXPECT_GE(H5Dread(d.get(), mem, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()), 0);
    }
    return v;
}

// Strings as qlift stores them: fixed-length UTF-8, NUL-padded (docs/archive-format.md#checksums).
std::vector<std::string> raw_read_strings(hid_t loc, const std::string& name, bool* fixed_utf8) {
    Handle d(H5Dopen2(loc, name.c_str(), H5P_DEFAULT));
    Handle t(H5Dget_type(d.get()));
    *fixed_utf8 = H5Tis_variable_str(t.get()) == 0 && H5Tget_cset(t.get()) == H5T_CSET_UTF8 &&
                  H5Tget_strpad(t.get()) == H5T_STR_NULLPAD;
    Handle s(H5Dget_space(d.get()));
    const auto n = static_cast<std::size_t>(H5Sget_simple_extent_npoints(s.get()));
    if (*fixed_utf8) {
        const std::size_t size = H5Tget_size(t.get());
        std::string buf(n * size, '\0');
        std::vector<std::string> out;
        if (n > 0 && H5Dread(d.get(), t.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, buf.data()) >= 0)
            for (std::size_t i = 0; i < n; ++i) out.push_back(buf.substr(i * size, size).c_str());
        return out;
    }
    Handle mem(H5Tcopy(H5T_C_S1));
    H5Tset_size(mem.get(), H5T_VARIABLE);
    H5Tset_cset(mem.get(), H5T_CSET_UTF8);
    std::vector<char*> ptrs(n, nullptr);
    std::vector<std::string> out;
    if (n > 0 && H5Dread(d.get(), mem.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, ptrs.data()) >= 0) {
        for (char* p : ptrs) out.emplace_back(p ? p : "");
        H5Dvlen_reclaim(mem.get(), s.get(), H5P_DEFAULT, ptrs.data());
    }
    return out;
}

using qlift::testing::write_attr;
using qlift::testing::write_string_attr;

/// A committed archive with one float32 clip "walk" (frames x joints) at 30 Hz.
QuatArray<float> write_simple(const fs::path& p, std::size_t frames = 6, std::size_t joints = 3,
                              bool overwrite = false) {
    auto q = unit_quats<float>(frames, joints, 11);
    ArchiveWriter w(p, overwrite);
    w.create_clip("walk", 30.0);
    w.write_rotations("walk", q, Precision::f32);
    w.commit();
    return q;
}

/// A clip "walk" whose rotations are written with write_dataset (any shape / type).
template <class V>
void write_raw_rotations(const fs::path& p, const std::vector<std::size_t>& shape, std::vector<V> values) {
    ArchiveWriter w(p, false);
    w.create_clip("walk", 30.0);
    w.write_dataset<V>("walk", "rotations", values.data(), shape);
    w.commit();
}

// ---- round trips -------------------------------------------------------------------------

struct TwoClips {
    QuatArray<float> walk = unit_quats<float>(7, 3, 1);
    QuatArray<double> run = unit_quats<double>(300, 60, 2);  // 72000 values: chunked + compressed
    std::vector<std::string> names{"Hips", "Hüfte", "", "日本語", "a longer joint name with spaces"};
    std::vector<std::int32_t> parents{-1, 0, 1};
    std::vector<std::int64_t> big{std::numeric_limits<std::int64_t>::min(), 0, std::numeric_limits<std::int64_t>::max(),
                                  42, -7, 1LL << 40};
    std::vector<double> extra{0.5, -1.25, 1e-300, 3.0, 4.0, 5.0};
    std::vector<float> extra_f{1.5f, -2.5f};

    void write(const fs::path& p) const {
        ArchiveWriter w(p, false);
        w.create_clip("walk", 30.0);  // created first: clips() must still sort
        w.write_rotations("walk", walk, Precision::f32);
        w.write_strings("walk", "joint_names", std::vector<std::string>(names.begin(), names.begin() + 3));
        w.write_dataset("walk", "parents", parents.data(), {3});
        w.write_dataset("walk", "big", big.data(), {2, 3});
        w.write_dataset("walk", "extra", extra.data(), {3, 2});
        w.write_dataset("walk", "extra_f", extra_f.data(), {2});
        w.create_clip("run", 120.0);
        w.write_rotations("run", run, Precision::f64);
        w.write_strings("run", "joint_names", names);
        w.write_strings("run", "no_names", {});
        w.commit();
    }
};

TEST(ArchiveRoundTrip, ClipsInfoAndBitExactRotations) {
    TempDir dir;
    const fs::path p = dir / "two.h5";
    const TwoClips c;
    c.write(p);
    EXPECT_EQ(entries(dir.path()), std::vector<std::string>{"two.h5"});

    ArchiveReader r(p);
    EXPECT_EQ(r.path(), p);
    EXPECT_EQ(r.clips(), (std::vector<std::string>{"run", "walk"}));

    const ClipInfo walk = r.info("walk");
    EXPECT_EQ(walk.name, "walk");
    EXPECT_EQ(walk.frames, 7u);
    EXPECT_EQ(walk.joints, 3u);
    EXPECT_EQ(walk.precision, Precision::f32);
    EXPECT_EQ(walk.frame_rate, 30.0);
    EXPECT_FALSE(walk.wavelet.has_value());

    const ClipInfo run = r.info("run");
    EXPECT_EQ(run.frames, 300u);
    EXPECT_EQ(run.joints, 60u);
    EXPECT_EQ(run.precision, Precision::f64);
    EXPECT_EQ(run.frame_rate, 120.0);

    const auto wf = r.rotations<float>("walk");
    EXPECT_EQ(wf.frames, 7u);
    EXPECT_EQ(wf.joints, 3u);
    EXPECT_TRUE(bit_equal(wf.data, c.walk.data));
    const auto rd = r.rotations<double>("run");
    EXPECT_EQ(rd.frames, 300u);
    EXPECT_EQ(rd.joints, 60u);
    EXPECT_TRUE(bit_equal(rd.data, c.run.data));

    // Converting reads: float -> double is exact, double -> float rounds like a cast.
    const auto wd = r.rotations<double>("walk");
    std::vector<double> widened(c.walk.data.begin(), c.walk.data.end());
    EXPECT_TRUE(bit_equal(wd.data, widened));
    const auto rf = r.rotations<float>("run");
    std::vector<float> narrowed(c.run.data.size());
    std::transform(c.run.data.begin(), c.run.data.end(), narrowed.begin(), [](double v) { return float(v); });
    EXPECT_TRUE(bit_equal(rf.data, narrowed));

    EXPECT_EQ(precision_name(Precision::f32), "float32");
    EXPECT_EQ(precision_name(Precision::f64), "float64");
}

TEST(ArchiveRoundTrip, LayoutReadWithRawHdf5) {
    TempDir dir;
    const fs::path p = dir / "two.h5";
    const TwoClips c;
    c.write(p);

    Handle f = raw_open(p);
    bool vlen_utf8 = false;
    EXPECT_EQ(raw_string_attr(f.get(), "format", &vlen_utf8), "qlift");
    EXPECT_TRUE(vlen_utf8);
    {
        Handle t = raw_attr_type(f.get(), "format_version");
        EXPECT_GT(H5Tequal(t.get(), H5T_STD_I32LE), 0);
        EXPECT_EQ(raw_num_attr<std::int32_t>(f.get(), "format_version", H5T_NATIVE_INT32), 1);
    }
    Handle walk = raw_obj(f.get(), "/clips/walk");
    Handle run = raw_obj(f.get(), "/clips/run");
    EXPECT_EQ(H5Iget_type(walk.get()), H5I_GROUP);
    {
        Handle t = raw_attr_type(walk.get(), "frame_rate");
        EXPECT_GT(H5Tequal(t.get(), H5T_IEEE_F64LE), 0);
        EXPECT_EQ(raw_num_attr<double>(walk.get(), "frame_rate", H5T_NATIVE_DOUBLE), 30.0);
        EXPECT_EQ(raw_num_attr<double>(run.get(), "frame_rate", H5T_NATIVE_DOUBLE), 120.0);
    }

    // rotations: file types and values
    {
        Handle t = raw_dataset_type(walk.get(), "rotations");
        EXPECT_GT(H5Tequal(t.get(), H5T_IEEE_F32LE), 0);
        Handle t2 = raw_dataset_type(run.get(), "rotations");
        EXPECT_GT(H5Tequal(t2.get(), H5T_IEEE_F64LE), 0);
        EXPECT_EQ(raw_dims(walk.get(), "rotations"), (std::vector<hsize_t>{7, 3, 4}));
        EXPECT_EQ(raw_dims(run.get(), "rotations"), (std::vector<hsize_t>{300, 60, 4}));
        EXPECT_TRUE(bit_equal(raw_read<float>(walk.get(), "rotations", H5T_NATIVE_FLOAT), c.walk.data));
        EXPECT_TRUE(bit_equal(raw_read<double>(run.get(), "rotations", H5T_NATIVE_DOUBLE), c.run.data));
    }

    // strings
    bool utf8 = false;
    EXPECT_EQ(raw_read_strings(walk.get(), "joint_names", &utf8),
              std::vector<std::string>(c.names.begin(), c.names.begin() + 3));
    EXPECT_TRUE(utf8);
    EXPECT_EQ(raw_read_strings(run.get(), "joint_names", &utf8), c.names);
    EXPECT_TRUE(utf8);
    EXPECT_EQ(raw_dims(run.get(), "no_names"), (std::vector<hsize_t>{0}));

    // numeric datasets: dtypes, shapes and values
    {
        Handle t = raw_dataset_type(walk.get(), "parents");
        EXPECT_GT(H5Tequal(t.get(), H5T_STD_I32LE), 0);
        EXPECT_EQ(raw_read<std::int32_t>(walk.get(), "parents", H5T_NATIVE_INT32), c.parents);
        Handle t64 = raw_dataset_type(walk.get(), "big");
        EXPECT_GT(H5Tequal(t64.get(), H5T_STD_I64LE), 0);
        EXPECT_EQ(raw_dims(walk.get(), "big"), (std::vector<hsize_t>{2, 3}));
        EXPECT_EQ(raw_read<std::int64_t>(walk.get(), "big", H5T_NATIVE_INT64), c.big);
        Handle td = raw_dataset_type(walk.get(), "extra");
        EXPECT_GT(H5Tequal(td.get(), H5T_IEEE_F64LE), 0);
        EXPECT_TRUE(bit_equal(raw_read<double>(walk.get(), "extra", H5T_NATIVE_DOUBLE), c.extra));
        Handle tf = raw_dataset_type(walk.get(), "extra_f");
        EXPECT_GT(H5Tequal(tf.get(), H5T_IEEE_F32LE), 0);
        EXPECT_TRUE(bit_equal(raw_read<float>(walk.get(), "extra_f", H5T_NATIVE_FLOAT), c.extra_f));
    }
}

TEST(ArchiveRoundTrip, LargeDatasetsAreChunkedAndCompressedSmallOnesAreNot) {
    TempDir dir;
    const fs::path p = dir / "two.h5";
    TwoClips().write(p);
    Handle f = raw_open(p);

    Handle run(H5Dopen2(f.get(), "/clips/run/rotations", H5P_DEFAULT));
    Handle dcpl(H5Dget_create_plist(run.get()));
    ASSERT_EQ(H5Pget_layout(dcpl.get()), H5D_CHUNKED);
    hsize_t chunk[3] = {};
    ASSERT_EQ(H5Pget_chunk(dcpl.get(), 3, chunk), 3);
    // [K, joints, 4]: about 64 Ki values (273 frames) would take 2 chunks of 300 frames, so
    // the 300 frames are split evenly, rounded up to a multiple of 64: 150 -> 192.
    EXPECT_EQ(chunk[1], 60u);
    EXPECT_EQ(chunk[2], 4u);
    EXPECT_EQ(chunk[0], 192u);
    // Rotations are stored uncompressed by default (io/compression.hpp), with only their
    // Fletcher-32 checksum (docs/archive-format.md#checksums); translations-like datasets keep
    // shuffle + deflate 1.
    EXPECT_EQ(H5Pget_nfilters(dcpl.get()), 1);
    bool deflate = false, shuffle = false, fletcher32 = false;
    for (int i = 0; i < H5Pget_nfilters(dcpl.get()); ++i) {
        unsigned flags = 0, cd[4] = {};
        size_t ncd = 4;
        const H5Z_filter_t id = H5Pget_filter2(dcpl.get(), static_cast<unsigned>(i), &flags, &ncd, cd, 0, nullptr, nullptr);
        if (id == H5Z_FILTER_DEFLATE) {
            deflate = true;
            EXPECT_EQ(cd[0], 1u) << "deflate level";
        }
        if (id == H5Z_FILTER_SHUFFLE) shuffle = true;
        if (id == H5Z_FILTER_FLETCHER32) fletcher32 = true;
    }
    EXPECT_FALSE(deflate);
    EXPECT_FALSE(shuffle);
    EXPECT_TRUE(fletcher32);

    // A small dataset is one chunk of its own shape, not split nor compressed, checksummed.
    Handle walk(H5Dopen2(f.get(), "/clips/walk/rotations", H5P_DEFAULT));
    Handle dcpl2(H5Dget_create_plist(walk.get()));
    EXPECT_EQ(H5Pget_layout(dcpl2.get()), H5D_CHUNKED);
    hsize_t chunk2[3] = {};
    ASSERT_EQ(H5Pget_chunk(dcpl2.get(), 3, chunk2), 3);
    EXPECT_EQ(chunk2[0], 7u);
    EXPECT_EQ(chunk2[1], 3u);
    EXPECT_EQ(chunk2[2], 4u);
    ASSERT_EQ(H5Pget_nfilters(dcpl2.get()), 1);
    unsigned flags = 0, cd[4] = {};
    size_t ncd = 4;
    EXPECT_EQ(H5Pget_filter2(dcpl2.get(), 0, &flags, &ncd, cd, 0, nullptr, nullptr), H5Z_FILTER_FLETCHER32);
}

TEST(ArchiveRoundTrip, LongClipChunksCoverJointsAndComponents) {
    TempDir dir;
    const fs::path p = dir / "long.h5";
    const auto q = unit_quats<float>(5000, 20, 5);
    {
        ArchiveWriter w(p, false);
        w.create_clip("long", 60.0);
        w.write_rotations("long", q, Precision::f32);
        w.commit();
    }
    {
        Handle f = raw_open(p);
        Handle d(H5Dopen2(f.get(), "/clips/long/rotations", H5P_DEFAULT));
        Handle dcpl(H5Dget_create_plist(d.get()));
        hsize_t chunk[3] = {};
        ASSERT_EQ(H5Pget_chunk(dcpl.get(), 3, chunk), 3);
        // 819 frames (64 Ki values) would take 7 chunks: 5000 / 7 = 715, rounded up to 768.
        EXPECT_EQ(chunk[0], 768u);
        EXPECT_EQ(chunk[1], 20u);
        EXPECT_EQ(chunk[2], 4u);
    }
    ArchiveReader r(p);
    EXPECT_TRUE(bit_equal(r.rotations<float>("long").data, q.data));
}

// ---- wavelet ------------------------------------------------------------------------------

template <class T>
WaveletArrays<T> wavelet_5_2(std::size_t joints) {
    // frames 5, levels 2: detail_1 floor(5/2) = 2 rows, n1 = 3; detail_2 1 row, coarse 2 rows.
    WaveletArrays<T> w;
    w.meta = WaveletMeta{qlift::Scheme::haar, 2, 5};
    w.details.push_back(filled<T>(2, joints, 0.25));
    w.details.push_back(filled<T>(1, joints, -3.0));
    w.coarse = filled<T>(2, joints, 7.0);
    return w;
}

TEST(ArchiveWavelet, RoundTripFiveFramesTwoLevels) {
    TempDir dir;
    const fs::path p = dir / "w.h5";
    const auto rot64 = unit_quats<double>(5, 2, 3);
    const auto rot32 = unit_quats<float>(5, 2, 4);
    const auto w64 = wavelet_5_2<double>(2);
    const auto w32 = wavelet_5_2<float>(2);
    {
        ArchiveWriter w(p, false);
        w.create_clip("d", 24.0);
        w.write_rotations("d", rot64, Precision::f64);
        w.write_wavelet("d", w64, Precision::f64);
        w.create_clip("f", 24.0);
        w.write_rotations("f", rot32, Precision::f32);
        w.write_wavelet("f", w32, Precision::f32);
        w.commit();
    }
    ArchiveReader r(p);
    const ClipInfo info = r.info("d");
    ASSERT_TRUE(info.wavelet.has_value());
    EXPECT_EQ(info.wavelet->scheme, qlift::Scheme::haar);
    EXPECT_EQ(info.wavelet->levels, 2);
    EXPECT_EQ(info.wavelet->frames, 5u);

    const auto got = r.wavelet<double>("d");
    EXPECT_EQ(got.meta.scheme, qlift::Scheme::haar);
    EXPECT_EQ(got.meta.levels, 2);
    EXPECT_EQ(got.meta.frames, 5u);
    ASSERT_EQ(got.details.size(), 2u);
    EXPECT_EQ(got.details[0].frames, 2u);
    EXPECT_EQ(got.details[1].frames, 1u);
    EXPECT_EQ(got.coarse.frames, 2u);
    EXPECT_EQ(got.coarse.joints, 2u);
    EXPECT_TRUE(bit_equal(got.details[0].data, w64.details[0].data));
    EXPECT_TRUE(bit_equal(got.details[1].data, w64.details[1].data));
    EXPECT_TRUE(bit_equal(got.coarse.data, w64.coarse.data));

    const auto gotf = r.wavelet<float>("f");
    EXPECT_TRUE(bit_equal(gotf.details[0].data, w32.details[0].data));
    EXPECT_TRUE(bit_equal(gotf.details[1].data, w32.details[1].data));
    EXPECT_TRUE(bit_equal(gotf.coarse.data, w32.coarse.data));

    // Raw layout: attribute types, dataset shapes and dtypes.
    Handle f = raw_open(p);
    Handle g = raw_obj(f.get(), "/clips/d/wavelet");
    bool utf8 = false;
    EXPECT_EQ(raw_string_attr(g.get(), "scheme", &utf8), "haar");
    EXPECT_TRUE(utf8);
    Handle tl = raw_attr_type(g.get(), "levels");
    EXPECT_GT(H5Tequal(tl.get(), H5T_STD_I32LE), 0);
    EXPECT_EQ(raw_num_attr<std::int32_t>(g.get(), "levels", H5T_NATIVE_INT32), 2);
    Handle tf = raw_attr_type(g.get(), "frames");
    EXPECT_GT(H5Tequal(tf.get(), H5T_STD_I64LE), 0);
    EXPECT_EQ(raw_num_attr<std::int64_t>(g.get(), "frames", H5T_NATIVE_INT64), 5);
    EXPECT_EQ(raw_dims(g.get(), "detail_1"), (std::vector<hsize_t>{2, 2, 4}));
    EXPECT_EQ(raw_dims(g.get(), "detail_2"), (std::vector<hsize_t>{1, 2, 4}));
    EXPECT_EQ(raw_dims(g.get(), "coarse"), (std::vector<hsize_t>{2, 2, 4}));
    Handle tc = raw_dataset_type(g.get(), "coarse");
    EXPECT_GT(H5Tequal(tc.get(), H5T_IEEE_F64LE), 0);
    Handle g32 = raw_obj(f.get(), "/clips/f/wavelet");
    Handle tc32 = raw_dataset_type(g32.get(), "detail_1");
    EXPECT_GT(H5Tequal(tc32.get(), H5T_IEEE_F32LE), 0);
}

TEST(ArchiveWavelet, ThreeLevelsOfFiveFramesAndReplacement) {
    TempDir dir;
    const fs::path p = dir / "w.h5";
    // n0 = 5: detail_1 2 rows (n1 = 3), detail_2 1 row (n2 = 2), detail_3 1 row (n3 = 1), coarse 1.
    WaveletArrays<double> w3;
    w3.meta = WaveletMeta{qlift::Scheme::linear, 3, 5};
    w3.details = {filled<double>(2, 1, 1), filled<double>(1, 1, 2), filled<double>(1, 1, 3)};
    w3.coarse = filled<double>(1, 1, 4);
    {
        ArchiveWriter w(p, false);
        w.create_clip("c", 10.0);
        w.write_rotations("c", unit_quats<double>(5, 1, 9), Precision::f64);
        w.write_wavelet("c", wavelet_5_2<double>(1), Precision::f64);
        w.write_wavelet("c", w3, Precision::f64);  // replaces the first one
        w.commit();
    }
    ArchiveReader r(p);
    const auto got = r.wavelet<double>("c");
    EXPECT_EQ(got.meta.scheme, qlift::Scheme::linear);
    EXPECT_EQ(got.meta.levels, 3);
    ASSERT_EQ(got.details.size(), 3u);
    for (int i = 0; i < 3; ++i) EXPECT_TRUE(bit_equal(got.details[i].data, w3.details[i].data));
    EXPECT_TRUE(bit_equal(got.coarse.data, w3.coarse.data));
}

TEST(ArchiveWavelet, WriterRejectsInconsistentShapes) {
    TempDir dir;
    const fs::path p = dir / "w.h5";
    ArchiveWriter w(p, false);
    w.create_clip("c", 10.0);
    w.write_rotations("c", unit_quats<double>(5, 2, 9), Precision::f64);

    auto bad = wavelet_5_2<double>(2);
    bad.details[0] = filled<double>(3, 2, 0);  // floor(5/2) = 2 expected
    expect_error([&] { w.write_wavelet("c", bad, Precision::f64); },
                 {p.string(), "clip 'c'", "dataset 'wavelet/detail_1'", "expected 2 rows", "found 3"});
    bad = wavelet_5_2<double>(2);
    bad.coarse = filled<double>(3, 2, 0);
    expect_error([&] { w.write_wavelet("c", bad, Precision::f64); }, {"dataset 'wavelet/coarse'", "expected 2 rows"});
    bad = wavelet_5_2<double>(2);
    bad.details.pop_back();
    expect_error([&] { w.write_wavelet("c", bad, Precision::f64); }, {"wavelet group", "expected 2 detail arrays"});
    bad = wavelet_5_2<double>(2);
    bad.details[1].data.pop_back();
    expect_error([&] { w.write_wavelet("c", bad, Precision::f64); }, {"dataset 'wavelet/detail_2'", "expected 8 values"});
    bad = wavelet_5_2<double>(3);  // rotations have 2 joints
    expect_error([&] { w.write_wavelet("c", bad, Precision::f64); }, {"wavelet group", "joints"});
    expect_error([&] { w.write_wavelet("c", wavelet_5_2<double>(2), Precision::f32); },
                 {"wavelet group", "precision of rotations (float64)"});
    // Nothing half-written was left behind by the failures.
    w.commit();
    ArchiveReader r(p);
    EXPECT_FALSE(r.info("c").wavelet.has_value());
}

/// Writes a valid 5-frame, 2-level wavelet clip "c", then lets `edit` damage it with raw HDF5.
void damaged_wavelet(const fs::path& p, const std::function<void(hid_t wavelet_group)>& edit) {
    {
        ArchiveWriter w(p, false);
        w.create_clip("c", 10.0);
        w.write_rotations("c", unit_quats<float>(5, 2, 9), Precision::f32);
        w.write_wavelet("c", wavelet_5_2<float>(2), Precision::f32);
        w.commit();
    }
    Handle f = raw_open(p, H5F_ACC_RDWR);
    Handle g = raw_obj(f.get(), "/clips/c/wavelet");
    edit(g.get());
}

void raw_replace_dataset(hid_t loc, const char* name, std::vector<hsize_t> dims, hid_t ftype = H5T_IEEE_F32LE) {
    ASSERT_GE(H5Ldelete(loc, name, H5P_DEFAULT), 0);
    Handle s(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr));
    Handle d(H5Dcreate2(loc, name, ftype, s.get(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
    ASSERT_TRUE(d.valid());
}

TEST(ArchiveWavelet, ReaderRejectsInconsistentShapes) {
    TempDir dir;
    struct Case {
        std::function<void(hid_t)> edit;
        std::vector<std::string> phrases;
    };
    const std::vector<Case> cases = {
        {[](hid_t g) { raw_replace_dataset(g, "detail_2", {2, 2, 4}); },
         {"clip 'c'", "dataset 'wavelet/detail_2'", "expected 1 row", "found shape [2, 2, 4]"}},
        {[](hid_t g) { raw_replace_dataset(g, "detail_1", {1, 2, 4}); },
         {"dataset 'wavelet/detail_1'", "expected 2 rows", "floor(5 / 2)"}},
        {[](hid_t g) { raw_replace_dataset(g, "coarse", {3, 2, 4}); }, {"dataset 'wavelet/coarse'", "expected 2 rows"}},
        {[](hid_t g) { raw_replace_dataset(g, "coarse", {2, 3, 4}); }, {"dataset 'wavelet/coarse'", "expected 2 joints"}},
        {[](hid_t g) { raw_replace_dataset(g, "coarse", {2, 2, 3}); },
         {"dataset 'wavelet/coarse'", "expected shape [n, joints, 4]", "found [2, 2, 3]"}},
        {[](hid_t g) { raw_replace_dataset(g, "detail_1", {2, 2, 4}, H5T_STD_I32LE); },
         {"dataset 'wavelet/detail_1'", "expected float32 or float64, found int32"}},
        {[](hid_t g) { raw_replace_dataset(g, "detail_1", {2, 2, 4}, H5T_IEEE_F64LE); },
         {"dataset 'wavelet/detail_1'", "expected float32", "found float64"}},
        {[](hid_t g) { ASSERT_GE(H5Ldelete(g, "detail_2", H5P_DEFAULT), 0); }, {"dataset 'wavelet/detail_2'", "missing"}},
        {[](hid_t g) { ASSERT_GE(H5Adelete(g, "levels"), 0); }, {"wavelet group", "attribute 'levels' missing"}},
        {[](hid_t g) { ASSERT_GE(H5Adelete(g, "scheme"), 0); }, {"wavelet group", "attribute 'scheme' missing"}},
        {[](hid_t g) {
             ASSERT_GE(H5Adelete(g, "levels"), 0);
             write_attr<std::int32_t>(g, "levels", H5T_STD_I32LE, H5T_NATIVE_INT32, {0});
         },
         {"wavelet group", "attribute 'levels' is 0; expected 1 to 3 for 5 frames"}},
        {[](hid_t g) {
             ASSERT_GE(H5Adelete(g, "levels"), 0);
             write_attr<double>(g, "levels", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, {2.0});
         },
         {"wavelet group", "attribute 'levels'", "expected an integer, found float64"}},
        {[](hid_t g) {
             ASSERT_GE(H5Adelete(g, "frames"), 0);
             write_attr<std::int64_t>(g, "frames", H5T_STD_I64LE, H5T_NATIVE_INT64, {6});
         },
         {"wavelet group", "attribute 'frames' is 6; expected 5 (the frames of rotations)"}},
        {[](hid_t g) {
             ASSERT_GE(H5Adelete(g, "scheme"), 0);
             write_attr<std::int32_t>(g, "scheme", H5T_STD_I32LE, H5T_NATIVE_INT32, {1});
         },
         {"wavelet group", "attribute 'scheme'", "expected a string"}},
    };
    int i = 0;
    for (const Case& c : cases) {
        const std::string tag = std::to_string(i++);
        SCOPED_TRACE(std::string("case ").append(tag));
        const fs::path p = dir.path() / std::string("w").append(tag).append(".h5");
        damaged_wavelet(p, c.edit);
        ArchiveReader r(p);
        auto phrases = c.phrases;
        phrases.push_back(p.string() + ": clip 'c', ");
        expect_error([&] { r.info("c"); }, phrases);
        expect_error([&] { r.wavelet<float>("c"); }, phrases);
        EXPECT_NO_THROW(r.rotations<float>("c"));  // the rotations themselves are fine
    }
}

TEST(ArchiveWavelet, NonFiniteCoefficientRejectedAndMissingGroupNamed) {
    TempDir dir;
    const fs::path p = dir / "w.h5";
    auto wv = wavelet_5_2<double>(2);
    wv.details[1].data[5] = std::numeric_limits<double>::quiet_NaN();  // row 0, joint 1, x
    {
        ArchiveWriter w(p, false);
        w.create_clip("c", 10.0);
        w.write_rotations("c", unit_quats<double>(5, 2, 9), Precision::f64);
        w.write_wavelet("c", wv, Precision::f64);
        w.create_clip("plain", 10.0);
        w.write_rotations("plain", unit_quats<double>(5, 2, 9), Precision::f64);
        w.commit();
    }
    ArchiveReader r(p);
    EXPECT_NO_THROW(r.info("c"));
    expect_error([&] { r.wavelet<double>("c"); },
                 {"clip 'c', dataset 'wavelet/detail_2'", "non-finite value at row 0, joint 1"});
    expect_error([&] { r.wavelet<double>("plain"); }, {"clip 'plain', wavelet group", "missing"});
}

// ---- copy_clip -----------------------------------------------------------------------------

/// Source archive: clip "walk" with extra datasets, attributes, a subgroup and a wavelet whose
/// data is large enough to show in the file size.
void write_rich_source(const fs::path& p) {
    const std::size_t frames = 2000, joints = 10;
    {
        ArchiveWriter w(p, false);
        w.create_clip("walk", 30.0);
        w.write_rotations("walk", unit_quats<float>(frames, joints, 21), Precision::f32);
        const std::vector<double> vel{1, 2, 3, 4, 5, 6};
        w.write_dataset("walk", "velocity", vel.data(), {3, 2});
        w.write_strings("walk", "joint_names", {"a", "b", "c", "d", "e", "f", "g", "h", "i", "j"});
        WaveletArrays<float> wv;
        wv.meta = WaveletMeta{qlift::Scheme::haar, 1, frames};
        // Random values: they do not compress away, so the wavelet shows in the file size.
        wv.details.push_back(unit_quats<float>(frames / 2, joints, 22));
        wv.coarse = unit_quats<float>(frames / 2, joints, 23);
        w.write_wavelet("walk", wv, Precision::f32);
        w.create_clip("other", 25.0);
        w.write_rotations("other", unit_quats<float>(3, 1, 2), Precision::f32);
        w.commit();
    }
    // Extras the writer API does not make: attributes of several kinds and a subgroup.
    Handle f = raw_open(p, H5F_ACC_RDWR);
    Handle g = raw_obj(f.get(), "/clips/walk");
    write_string_attr(g.get(), "subject", "Louise — take 3");
    write_attr<std::int32_t>(g.get(), "tags", H5T_STD_I32LE, H5T_NATIVE_INT32, {7, 8, 9}, false);
    write_attr<double>(g.get(), "scale", H5T_IEEE_F64BE, H5T_NATIVE_DOUBLE, {0.01});
    Handle rot = raw_obj(g.get(), "rotations");
    write_string_attr(rot.get(), "units", "quaternion wxyz");
    Handle sub(H5Gcreate2(g.get(), "meta", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
    const std::vector<std::int64_t> ids{10, 20};
    const hsize_t n = 2;
    Handle s(H5Screate_simple(1, &n, nullptr));
    Handle d(H5Dcreate2(sub.get(), "ids", H5T_STD_I64LE, s.get(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
    ASSERT_GE(H5Dwrite(d.get(), H5T_NATIVE_INT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, ids.data()), 0);
    write_string_attr(sub.get(), "note", "nested");
    ASSERT_GE(H5Lcreate_soft("/clips/walk/velocity", g.get(), "velocity_alias", H5P_DEFAULT, H5P_DEFAULT), 0);
}

void expect_rich_extras(const fs::path& p) {
    Handle f = raw_open(p);
    Handle g = raw_obj(f.get(), "/clips/walk");
    EXPECT_EQ(raw_string_attr(g.get(), "subject"), "Louise — take 3");
    EXPECT_EQ(raw_num_attr<double>(g.get(), "frame_rate", H5T_NATIVE_DOUBLE), 30.0);
    {
        Handle a(H5Aopen(g.get(), "tags", H5P_DEFAULT));
        Handle s(H5Aget_space(a.get()));
        EXPECT_EQ(H5Sget_simple_extent_npoints(s.get()), 3);
        Handle t(H5Aget_type(a.get()));
        EXPECT_GT(H5Tequal(t.get(), H5T_STD_I32LE), 0);
        std::int32_t v[3] = {};
        EXPECT_GE(H5Aread(a.get(), H5T_NATIVE_INT32, v), 0);
        EXPECT_EQ(std::vector<std::int32_t>(v, v + 3), (std::vector<std::int32_t>{7, 8, 9}));
    }
    {
        Handle t = raw_attr_type(g.get(), "scale");
        EXPECT_GT(H5Tequal(t.get(), H5T_IEEE_F64BE), 0) << "the attribute's own dtype is kept";
        EXPECT_EQ(raw_num_attr<double>(g.get(), "scale", H5T_NATIVE_DOUBLE), 0.01);
    }
    Handle rot = raw_obj(g.get(), "rotations");
    EXPECT_EQ(raw_string_attr(rot.get(), "units"), "quaternion wxyz");
    EXPECT_EQ(raw_read<double>(g.get(), "velocity", H5T_NATIVE_DOUBLE), (std::vector<double>{1, 2, 3, 4, 5, 6}));
    EXPECT_EQ(raw_dims(g.get(), "velocity"), (std::vector<hsize_t>{3, 2}));
    bool utf8 = false;
    EXPECT_EQ(raw_read_strings(g.get(), "joint_names", &utf8).size(), 10u);
    EXPECT_EQ(raw_read<std::int64_t>(g.get(), "meta/ids", H5T_NATIVE_INT64), (std::vector<std::int64_t>{10, 20}));
    Handle sub = raw_obj(g.get(), "meta");
    EXPECT_EQ(raw_string_attr(sub.get(), "note"), "nested");
    H5L_info_t li{};
    ASSERT_GE(H5Lget_info(g.get(), "velocity_alias", &li, H5P_DEFAULT), 0);
    // Links are followed and their targets copied as data (tests/io/test_archive_links.cpp).
    EXPECT_EQ(li.type, H5L_TYPE_HARD);
    EXPECT_EQ(raw_read<double>(g.get(), "velocity_alias", H5T_NATIVE_DOUBLE), (std::vector<double>{1, 2, 3, 4, 5, 6}));
}

TEST(ArchiveCopy, CarriesEverythingThroughAndDropWaveletDropsOnlyTheGroup) {
    TempDir dir;
    const fs::path src = dir / "src.h5";
    write_rich_source(src);
    const fs::path keep = dir / "keep.h5";
    const fs::path drop = dir / "drop.h5";
    ArchiveReader r(src);
    {
        ArchiveWriter w(keep, false);
        w.copy_clip(r, "walk", false);
        w.commit();
    }
    {
        ArchiveWriter w(drop, false);
        w.copy_clip(r, "walk", true);
        w.copy_clip(r, "other", true);  // no wavelet to drop: fine
        w.commit();
    }
    expect_rich_extras(keep);
    expect_rich_extras(drop);
    {
        Handle f = raw_open(keep);
        EXPECT_TRUE(raw_exists(f.get(), "clips/walk/wavelet/coarse"));
        EXPECT_FALSE(raw_exists(f.get(), "clips/other"));
        Handle fd = raw_open(drop);
        EXPECT_FALSE(raw_exists(fd.get(), "clips/walk/wavelet"));
        EXPECT_TRUE(raw_exists(fd.get(), "clips/other/rotations"));
    }
    ArchiveReader rk(keep), rd(drop);
    EXPECT_EQ(rk.clips(), std::vector<std::string>{"walk"});
    EXPECT_EQ(rd.clips(), (std::vector<std::string>{"other", "walk"}));
    ASSERT_TRUE(rk.info("walk").wavelet.has_value());
    EXPECT_EQ(rk.info("walk").wavelet->frames, 2000u);
    EXPECT_FALSE(rd.info("walk").wavelet.has_value());
    EXPECT_EQ(rd.info("other").frame_rate, 25.0);
    EXPECT_TRUE(bit_equal(rk.rotations<float>("walk").data, r.rotations<float>("walk").data));
    EXPECT_TRUE(bit_equal(rd.rotations<float>("walk").data, r.rotations<float>("walk").data));
    EXPECT_TRUE(bit_equal(rk.wavelet<float>("walk").coarse.data, r.wavelet<float>("walk").coarse.data));
    // The dropped wavelet (2000 x 10 x 4 float32 values, 320 kB before compression) left no
    // unreachable space behind: the copy without it is much smaller.
    EXPECT_LT(fs::file_size(drop) + 200000, fs::file_size(keep)) << fs::file_size(drop) << " vs " << fs::file_size(keep);
}

TEST(ArchiveCopy, ErrorsNameTheClipAndTheFile) {
    TempDir dir;
    const fs::path src = dir / "src.h5";
    write_simple(src);
    ArchiveReader r(src);
    const fs::path out = dir / "out.h5";
    ArchiveWriter w(out, false);
    expect_error([&] { w.copy_clip(r, "nope", false); }, {src.string(), "clip 'nope'", "no such clip", "walk"});
    w.copy_clip(r, "walk", false);
    expect_error([&] { w.copy_clip(r, "walk", true); }, {out.string(), "clip 'walk'", "already exists"});
    expect_error([&] { w.create_clip("walk", 30); }, {out.string(), "clip 'walk'", "already exists"});
    expect_error([&] { w.copy_clip(r, "a/b", false); }, {"clip 'a/b'", "single HDF5 link name"});
}

// ---- overwrite_rotations --------------------------------------------------------------------

TEST(ArchiveOverwrite, KeepsAttributesDtypeAndLayout) {
    TempDir dir;
    const fs::path src = dir / "src.h5";
    write_rich_source(src);  // rotations float32, chunked, attribute "units"
    const fs::path out = dir / "out.h5";
    const auto fresh = unit_quats<double>(2000, 10, 99);
    {
        ArchiveReader r(src);
        ArchiveWriter w(out, false);
        w.copy_clip(r, "walk", true);
        w.overwrite_rotations("walk", fresh);
        expect_error([&] { w.overwrite_rotations("walk", unit_quats<double>(1999, 10, 1)); },
                     {out.string(), "clip 'walk', dataset 'rotations'", "expected shape [1999, 10, 4]",
                      "found [2000, 10, 4]"});
        QuatArray<double> ragged = fresh;
        ragged.data.pop_back();
        expect_error([&] { w.overwrite_rotations("walk", ragged); }, {"dataset 'rotations'", "values"});
        w.create_clip("empty", 30);
        expect_error([&] { w.overwrite_rotations("empty", fresh); }, {"clip 'empty', dataset 'rotations'", "missing"});
        w.commit();
    }
    Handle f = raw_open(out);
    Handle g = raw_obj(f.get(), "/clips/walk");
    Handle rot = raw_obj(g.get(), "rotations");
    EXPECT_EQ(raw_string_attr(rot.get(), "units"), "quaternion wxyz");
    Handle t(H5Dget_type(rot.get()));
    EXPECT_GT(H5Tequal(t.get(), H5T_IEEE_F32LE), 0);
    Handle dcpl(H5Dget_create_plist(rot.get()));
    EXPECT_EQ(H5Pget_layout(dcpl.get()), H5D_CHUNKED);

    std::vector<float> expected(fresh.data.size());
    std::transform(fresh.data.begin(), fresh.data.end(), expected.begin(), [](double v) { return float(v); });
    ArchiveReader r(out);
    EXPECT_TRUE(bit_equal(r.rotations<float>("walk").data, expected));
    EXPECT_EQ(r.info("walk").precision, Precision::f32);
}

// Parts of a clip (frame blocks): row ranges read and written back bit for bit, clip frame
// numbers in messages, ranges beyond the dataset refused.
TEST(ArchiveRows, FramesAndWaveletRowsInPieces) {
    TempDir dir;
    const fs::path p = dir / "rows.h5", out = dir / "out.h5";
    const auto rot = unit_quats<double>(3000, 3, 17);  // chunked: 65536 values per chunk, 5461 frames
    auto piece = [](const QuatArray<double>& a, std::size_t first, std::size_t count) {
        QuatArray<double> q{count, a.joints, {}};
        q.data.assign(a.data.begin() + std::ptrdiff_t(first * a.joints * 4),
                      a.data.begin() + std::ptrdiff_t((first + count) * a.joints * 4));
        return q;
    };
    const WaveletMeta meta{qlift::Scheme::linear, 2, 3000};
    const auto coarse = filled<double>(750, 3, 0.5), d1 = filled<double>(1500, 3, -7), d2 = filled<double>(750, 3, 3);
    {
        ArchiveWriter w(p, false);
        w.create_clip("c", 60);
        w.write_rotations("c", rot, Precision::f64);
        w.create_wavelet("c", meta, 3, Precision::f64);
        // Out of order and in uneven pieces, as blocks sharing chunks write them.
        w.write_wavelet_rows("c", 1, 700, piece(d1, 700, 800));
        w.write_wavelet_rows("c", 1, 0, piece(d1, 0, 700));
        w.write_wavelet_rows("c", 2, 0, d2);
        w.write_wavelet_rows("c", 0, 0, piece(coarse, 0, 1));
        w.write_wavelet_rows("c", 0, 1, piece(coarse, 1, 749));
        expect_error([&] { w.write_wavelet_rows("c", 2, 700, piece(d2, 0, 51)); },
                     {"clip 'c', dataset 'wavelet/detail_2'", "cannot hold rows 700 to 751", "[750, 3, 4]"});
        expect_error([&] { w.write_wavelet_rows("c", 3, 0, piece(d2, 0, 1)); }, {"dataset 'wavelet/detail_3'", "missing"});
        expect_error([&] { w.create_wavelet("c", {qlift::Scheme::linear, 2, 2999}, 3, Precision::f64); },
                     {"wavelet group", "expected frames and joints of rotations [3000, 3, 4]"});
        w.commit();
    }
    ArchiveReader r(p);
    const auto all = r.wavelet<double>("c");
    EXPECT_TRUE(bit_equal(all.coarse.data, coarse.data));
    EXPECT_TRUE(bit_equal(all.details[0].data, d1.data));
    EXPECT_TRUE(bit_equal(all.details[1].data, d2.data));
    EXPECT_TRUE(bit_equal(r.wavelet_rows<double>("c", 1, 123, 456).data, piece(d1, 123, 456).data));
    EXPECT_TRUE(bit_equal(r.rotation_frames<double>("c", 2990, 10).data, piece(rot, 2990, 10).data));
    expect_error([&] { (void)r.rotation_frames<double>("c", 2990, 11); },
                 {"clip 'c', dataset 'rotations'", "rows 2990 to 3001 asked for, but the dataset has 3000"});
    expect_error([&] { (void)r.wavelet_rows<double>("c", 0, 750, 1); }, {"dataset 'wavelet/coarse'", "has 750"});

    // Checks of a piece name clip frames and count only the rows asked for.
    QuatArray<double> odd = piece(rot, 100, 50);
    for (std::size_t row : {10u, 45u})  // frames 110 and 145, joint 0; 145 is outside the rows checked below
        for (std::size_t c = 0; c < 4; ++c) odd.data[4 * 3 * row + c] *= 1.5;
    std::size_t off = 0;
    r.check_rotations("c", odd, &off, 100, 0, 40);
    EXPECT_EQ(off, 1u);
    expect_error([&] { r.check_rotations("c", odd, nullptr, 100, 0, 40); }, {"quaternion at frame 110, joint 0", "norm 1.5"});

    // Overwriting frames in pieces that do not align with the chunks.
    const auto fresh = unit_quats<double>(3000, 3, 18);
    {
        ArchiveWriter w(out, false);
        w.copy_clip(r, "c", true);
        for (std::size_t first : {0u, 1000u, 1001u, 2999u}) {
            const std::size_t next = first == 0 ? 1000 : first == 1000 ? 1001 : first == 1001 ? 2999 : 3000;
            w.overwrite_rotation_frames("c", first, piece(fresh, first, next - first));
        }
        expect_error([&] { w.overwrite_rotation_frames("c", 2999, piece(fresh, 0, 2)); },
                     {"clip 'c', dataset 'rotations'", "cannot hold rows 2999 to 3001"});
        w.commit();
    }
    EXPECT_TRUE(bit_equal(ArchiveReader(out).rotations<double>("c").data, fresh.data));
}

// ---- reader errors --------------------------------------------------------------------------

TEST(ArchiveErrors, MissingFile) {
    TempDir dir;
    const fs::path p = dir / "absent.h5";
    const std::string msg = expect_error([&] { ArchiveReader r(p); }, {"no such file"});
    EXPECT_EQ(msg, p.string() + ": no such file");
}

TEST(ArchiveErrors, NotAnHdf5File) {
    TempDir dir;
    const fs::path p = dir / "text.h5";
    write_text(p, "this is not HDF5\n");
    EXPECT_EQ(expect_error([&] { ArchiveReader r(p); }, {"not an HDF5 file"}), p.string() + ": not an HDF5 file");
    const fs::path empty = dir / "empty.h5";
    write_text(empty, "");
    expect_error([&] { ArchiveReader r(empty); }, {empty.string(), "not an HDF5 file"});
    expect_error([&] { ArchiveReader r(dir.path()); }, {dir.path().string(), "not an HDF5 file"});
}

TEST(ArchiveErrors, Hdf5FileWithoutFormatAttribute) {
    TempDir dir;
    const fs::path p = dir / "plain.h5";
    {
        Handle f(H5Fcreate(p.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT));
        ASSERT_TRUE(f.valid());
        Handle g(H5Gcreate2(f.get(), "clips", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
    }
    EXPECT_EQ(expect_error([&] { ArchiveReader r(p); }, {"not a qlift archive"}),
              p.string() + ": not a qlift archive (root attribute format = \"qlift\" missing)");
}

TEST(ArchiveErrors, WrongFormatAndVersion) {
    TempDir dir;
    auto make = [&](const std::string& name, const std::function<void(hid_t)>& attrs) {
        const fs::path p = dir / name;
        Handle f(H5Fcreate(p.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT));
        attrs(f.get());
        return p;
    };
    const fs::path other = make("other.h5", [](hid_t f) {
        write_string_attr(f, "format", "nexus");
        write_attr<std::int32_t>(f, "format_version", H5T_STD_I32LE, H5T_NATIVE_INT32, {1});
    });
    expect_error([&] { ArchiveReader r(other); }, {other.string(), "not a qlift archive", "\"nexus\""});
    const fs::path numeric = make("numeric.h5", [](hid_t f) {
        write_attr<std::int32_t>(f, "format", H5T_STD_I32LE, H5T_NATIVE_INT32, {1});
    });
    expect_error([&] { ArchiveReader r(numeric); }, {numeric.string(), "not a qlift archive"});
    // 1 and 2 (an archive with compressed clips) are read; a later version is refused, naming it.
    const fs::path v3 = make("v3.h5", [](hid_t f) {
        write_string_attr(f, "format", "qlift");
        write_attr<std::int32_t>(f, "format_version", H5T_STD_I32LE, H5T_NATIVE_INT32, {3});
    });
    expect_error([&] { ArchiveReader r(v3); }, {v3.string(), "unsupported format_version 3", "reads format_versions 1 and 2"});
    const fs::path v2 = make("v2.h5", [](hid_t f) {
        write_string_attr(f, "format", "qlift");
        write_attr<std::int32_t>(f, "format_version", H5T_STD_I32LE, H5T_NATIVE_INT32, {2});
    });
    EXPECT_NO_THROW(ArchiveReader r(v2));
    const fs::path nov = make("nov.h5", [](hid_t f) { write_string_attr(f, "format", "qlift"); });
    expect_error([&] { ArchiveReader r(nov); }, {nov.string(), "format_version missing"});
    // A fixed-length ASCII "qlift" (as h5py writes numpy bytes) is accepted; no /clips = no clips.
    const fs::path fixed = make("fixed.h5", [](hid_t f) {
        Handle t(H5Tcopy(H5T_C_S1));
        H5Tset_size(t.get(), 5);
        H5Tset_strpad(t.get(), H5T_STR_NULLPAD);
        Handle s(H5Screate(H5S_SCALAR));
        Handle a(H5Acreate2(f, "format", t.get(), s.get(), H5P_DEFAULT, H5P_DEFAULT));
        H5Awrite(a.get(), t.get(), "qlift");
        write_attr<std::int64_t>(f, "format_version", H5T_STD_I64LE, H5T_NATIVE_INT64, {1});
    });
    ArchiveReader r(fixed);
    EXPECT_TRUE(r.clips().empty());
    expect_error([&] { r.info("walk"); }, {fixed.string(), "clip 'walk'", "no such clip"});
}

TEST(ArchiveErrors, RotationsShapeAndType) {
    TempDir dir;
    {
        const fs::path p = dir / "rank2.h5";
        write_raw_rotations<float>(p, {5, 8}, std::vector<float>(40, 0.5f));
        ArchiveReader r(p);
        EXPECT_EQ(expect_error([&] { r.info("walk"); }, {}),
                  p.string() + ": clip 'walk', dataset 'rotations': expected shape [frames, joints, 4], found [5, 8]");
        expect_error([&] { r.rotations<float>("walk"); }, {"dataset 'rotations'", "found [5, 8]"});
    }
    {
        const fs::path p = dir / "a.h5";
        write_raw_rotations<float>(p, {100, 18, 3}, std::vector<float>(100 * 18 * 3, 0.5f));
        ArchiveReader r(p);
        EXPECT_EQ(expect_error([&] { r.info("walk"); }, {}),
                  p.string() + ": clip 'walk', dataset 'rotations': expected shape [frames, joints, 4], found [100, 18, 3]");
    }
    {
        const fs::path p = dir / "int.h5";
        write_raw_rotations<std::int32_t>(p, {2, 1, 4}, {1, 0, 0, 0, 1, 0, 0, 0});
        ArchiveReader r(p);
        expect_error([&] { r.info("walk"); },
                     {p.string(), "clip 'walk', dataset 'rotations'", "expected float32 or float64, found int32"});
        expect_error([&] { r.rotations<double>("walk"); }, {"dataset 'rotations'", "found int32"});
    }
    {
        const fs::path p = dir / "zero.h5";
        write_raw_rotations<float>(p, {0, 3, 4}, {});
        ArchiveReader r(p);
        expect_error([&] { r.info("walk"); }, {"clip 'walk', dataset 'rotations'", "at least 1 frame", "[0, 3, 4]"});
    }
    {
        const fs::path p = dir / "none.h5";
        ArchiveWriter w(p, false);
        w.create_clip("walk", 30.0);
        w.commit();
        ArchiveReader r(p);
        expect_error([&] { r.info("walk"); }, {p.string(), "clip 'walk', dataset 'rotations'", "missing"});
    }
}

TEST(ArchiveErrors, FrameRate) {
    TempDir dir;
    const fs::path p = dir / "fr.h5";
    write_simple(p);
    {
        Handle f = raw_open(p, H5F_ACC_RDWR);
        Handle g = raw_obj(f.get(), "/clips/walk");
        ASSERT_GE(H5Adelete(g.get(), "frame_rate"), 0);
    }
    {
        ArchiveReader r(p);
        expect_error([&] { r.info("walk"); }, {p.string(), "clip 'walk'", "frame_rate", "missing"});
        EXPECT_NO_THROW(r.rotations<float>("walk"));
    }
    {  // fallback: an attribute on the rotations dataset
        Handle f = raw_open(p, H5F_ACC_RDWR);
        Handle d = raw_obj(f.get(), "/clips/walk/rotations");
        write_attr<double>(d.get(), "frame_rate", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, {50.0});
    }
    {
        ArchiveReader r(p);
        EXPECT_EQ(r.info("walk").frame_rate, 50.0);
    }
    {  // an invalid value on the group
        Handle f = raw_open(p, H5F_ACC_RDWR);
        Handle g = raw_obj(f.get(), "/clips/walk");
        write_attr<double>(g.get(), "frame_rate", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, {-24.0});
    }
    {
        ArchiveReader r(p);
        expect_error([&] { r.info("walk"); }, {"clip 'walk'", "frame_rate", "finite value > 0", "-24"});
    }
    ArchiveWriter w(dir / "x.h5", false);
    expect_error([&] { w.create_clip("c", std::nan("")); }, {"clip 'c'", "frame_rate"});
    expect_error([&] { w.create_clip("c", 0.0); }, {"clip 'c'", "frame_rate"});
}

TEST(ArchiveErrors, NonFiniteAndNonUnitRotations) {
    TempDir dir;
    {
        auto q = unit_quats<double>(10, 2, 5);
        q.data[(4 * 2 + 0) * 4 + 2] = std::numeric_limits<double>::infinity();  // frame 4, joint 0, y
        const fs::path p = dir / "inf.h5";
        ArchiveWriter w(p, false);
        w.create_clip("walk", 30);
        w.write_rotations("walk", q, Precision::f64);
        w.commit();
        ArchiveReader r(p);
        EXPECT_NO_THROW(r.info("walk"));
        expect_error([&] { r.rotations<double>("walk"); },
                     {p.string() + ": clip 'walk', dataset 'rotations': non-finite value at frame 4, joint 0"});
        expect_error([&] { r.rotations<float>("walk"); }, {"non-finite value at frame 4, joint 0"});
    }
    {
        auto q = unit_quats<float>(20, 5, 6);
        for (int c = 0; c < 4; ++c) q.data[(12 * 5 + 3) * 4 + c] *= 1.25f;  // frame 12, joint 3
        for (int c = 0; c < 4; ++c) q.data[(15 * 5 + 0) * 4 + c] *= 2.0f;   // a later offender
        const fs::path p = dir / "norm.h5";
        ArchiveWriter w(p, false);
        w.create_clip("walk", 30);
        w.write_rotations("walk", q, Precision::f32);
        w.commit();
        ArchiveReader r(p);
        expect_error([&] { r.rotations<float>("walk"); },
                     {p.string() + ": clip 'walk', dataset 'rotations': quaternion at frame 12, joint 3 has norm 1.25 "
                                   "(expected 1 within 0.001; renormalize accepts it)"});
    }
    {   // just inside the tolerance is accepted
        auto q = unit_quats<double>(2, 1, 7);
        for (int c = 0; c < 4; ++c) q.data[c] *= 1.0009;
        const fs::path p = dir / "near.h5";
        ArchiveWriter w(p, false);
        w.create_clip("walk", 30);
        w.write_rotations("walk", q, Precision::f64);
        w.commit();
        ArchiveReader r(p);
        EXPECT_NO_THROW(r.rotations<double>("walk"));
    }
}

TEST(ArchiveReaderTest, DoesNotModifyTheFileAndMoves) {
    TempDir dir;
    const fs::path p = dir / "a.h5";
    const auto q = write_simple(p);
    const std::string before = slurp(p);
    {
        ArchiveReader r(p);
        ArchiveReader moved(std::move(r));
        EXPECT_EQ(moved.clips(), std::vector<std::string>{"walk"});
        EXPECT_TRUE(bit_equal(moved.rotations<float>("walk").data, q.data));
        EXPECT_TRUE(r.path().empty());
        expect_error([&] { (void)r.clips(); }, {"moved from"});
        ArchiveReader other(p);
        other = std::move(moved);
        EXPECT_EQ(other.info("walk").frames, 6u);
    }
    EXPECT_EQ(slurp(p), before);
}

TEST(ArchiveReaderTest, HdfErrorPrintingIsRestored) {
    H5E_auto2_t before_fn = nullptr;
    void* before_data = nullptr;
    ASSERT_GE(H5Eget_auto2(H5E_DEFAULT, &before_fn, &before_data), 0);
    TempDir dir;
    expect_error([&] { ArchiveReader r(dir / "absent.h5"); }, {"no such file"});
    write_text(dir / "t.h5", "x");
    expect_error([&] { ArchiveReader r(dir / "t.h5"); }, {"not an HDF5 file"});
    H5E_auto2_t after_fn = nullptr;
    void* after_data = nullptr;
    ASSERT_GE(H5Eget_auto2(H5E_DEFAULT, &after_fn, &after_data), 0);
    EXPECT_EQ(before_fn, after_fn);
    EXPECT_EQ(before_data, after_data);
}

// ---- writer: temporaries, overwrite, commit -------------------------------------------------

TEST(ArchiveWriterTest, TemporaryBesideDestUntilCommit) {
    TempDir dir;
    const fs::path p = dir / "out.h5";
    ArchiveWriter w(p, false);
    EXPECT_EQ(w.dest(), p);
    const auto during = entries(dir.path());
    ASSERT_EQ(during.size(), 1u);
    EXPECT_EQ(during[0].rfind(".out.h5.tmp-" + std::to_string(::getpid()) + "-", 0), 0u) << during[0];
    w.create_clip("walk", 30);
    w.write_rotations("walk", unit_quats<float>(2, 1, 1), Precision::f32);
    w.commit();
    EXPECT_EQ(entries(dir.path()), std::vector<std::string>{"out.h5"});
    expect_error([&] { w.create_clip("more", 30); }, {p.string(), "already committed"});
    expect_error([&] { w.commit(); }, {p.string(), "already committed"});
    EXPECT_EQ(ArchiveReader(p).clips(), std::vector<std::string>{"walk"});
}

TEST(ArchiveWriterTest, ExistingDestWithoutOverwrite) {
    TempDir dir;
    const fs::path p = dir / "out.h5";
    write_simple(p);
    const std::string before = slurp(p);
    try {
        ArchiveWriter w(p, false);
        ADD_FAILURE() << "an existing archive was opened without overwrite";
    } catch (const qlift::OutputExists& e) {
        EXPECT_EQ(std::string(e.what()), p.string() + ": exists");
        EXPECT_TRUE(e.replaceable);
    }
    EXPECT_EQ(slurp(p), before);
    EXPECT_EQ(entries(dir.path()), std::vector<std::string>{"out.h5"});
    // A file that is not an archive is never replaced: the refusal says so (test_archive_atomic).
    write_text(p, "precious");
    try {
        ArchiveWriter w(p, false);
        ADD_FAILURE() << "a file that is not an archive was opened";
    } catch (const qlift::OutputExists& e) {
        EXPECT_EQ(std::string(e.what()), p.string() + ": exists (is not a qlift archive (not an HDF5 file))");
        EXPECT_FALSE(e.replaceable);
        EXPECT_EQ(e.why, "is not a qlift archive (not an HDF5 file)");
    }
}

TEST(ArchiveWriterTest, DestroyedWithoutCommitLeavesTheFolderAsItWas) {
    TempDir dir;
    const fs::path p = dir / "out.h5";
    {
        ArchiveWriter w(p, false);
        w.create_clip("walk", 30);
        w.write_rotations("walk", unit_quats<double>(100, 4, 1), Precision::f64);
    }
    EXPECT_TRUE(entries(dir.path()).empty());

    // With an existing archive and overwrite: still untouched without commit.
    write_simple(p);
    const std::string before = slurp(p);
    {
        ArchiveWriter w(p, true);
        w.create_clip("walk", 30);
    }
    EXPECT_EQ(entries(dir.path()), std::vector<std::string>{"out.h5"});
    EXPECT_EQ(slurp(p), before);
}

TEST(ArchiveWriterTest, ExceptionBeforeCommitLeavesNoFileAndNoTemporary) {
    TempDir dir;
    const fs::path p = dir / "out.h5";
    auto job = [&] {
        ArchiveWriter w(p, false);
        w.create_clip("walk", 30);
        w.write_rotations("walk", unit_quats<float>(3, 2, 1), Precision::f32);
        QuatArray<float> bad;
        bad.frames = 3;
        bad.joints = 2;
        bad.data.resize(5);                                 // wrong size
        w.write_rotations("walk2", bad, Precision::f32);    // throws (and "walk2" does not exist)
        w.commit();
    };
    EXPECT_THROW(job(), ArchiveError);
    EXPECT_TRUE(entries(dir.path()).empty());
    EXPECT_FALSE(fs::exists(p));

    auto job2 = [&] {
        ArchiveWriter w(p, false);
        w.create_clip("walk", 30);
        throw std::runtime_error("engine failed");
    };
    EXPECT_THROW(job2(), std::runtime_error);
    EXPECT_TRUE(entries(dir.path()).empty());
}

TEST(ArchiveWriterTest, CommitReplacesAnExistingFileWithOverwrite) {
    TempDir dir;
    const fs::path p = dir / "out.h5";
    write_simple(p, 6, 3);
    write_text(dir / "neighbour.txt", "stay");
    const auto q = write_simple(p, 9, 2, /*overwrite=*/true);
    EXPECT_EQ(entries(dir.path()), (std::vector<std::string>{"neighbour.txt", "out.h5"}));
    ArchiveReader r(p);
    EXPECT_EQ(r.info("walk").frames, 9u);
    EXPECT_TRUE(bit_equal(r.rotations<float>("walk").data, q.data));

    // Replacing a file that a reader still has open works too (the reader keeps the old one).
    ArchiveWriter w(p, true);
    w.copy_clip(r, "walk", false);
    w.create_clip("extra", 10);
    w.write_rotations("extra", unit_quats<float>(1, 1, 3), Precision::f32);
    w.commit();
    EXPECT_EQ(r.clips(), std::vector<std::string>{"walk"});
    EXPECT_EQ(ArchiveReader(p).clips(), (std::vector<std::string>{"extra", "walk"}));
}

TEST(ArchiveWriterTest, BadDestinationsAndArguments) {
    TempDir dir;
    expect_error([&] { ArchiveWriter w(dir / "no-such-folder" / "x.h5", false); }, {"x.h5", "does not exist"});
    expect_error([&] { ArchiveWriter w(dir.path(), true); }, {dir.path().string(), "directory"});
    EXPECT_TRUE(entries(dir.path()).empty());

    const fs::path p = dir / "x.h5";
    ArchiveWriter w(p, false);
    const std::vector<float> v{1, 2};
    expect_error([&] { w.write_dataset("nope", "d", v.data(), {2}); },
                 {p.string(), "clip 'nope'", "no such clip in the archive being written"});
    w.create_clip("c", 30);
    w.write_dataset("c", "d", v.data(), {2});
    expect_error([&] { w.write_dataset("c", "d", v.data(), {2}); }, {"clip 'c', dataset 'd'", "already exists"});
    expect_error([&] { w.write_dataset<float>("c", "e", nullptr, {2}); }, {"clip 'c', dataset 'e'", "no data"});
    expect_error([&] { w.write_strings("c", "s", {"ok", std::string("a\0b", 3)}); }, {"dataset 's'", "NUL"});
    expect_error([&] { w.write_strings("c", "s", {"\xff\xfe"}); }, {"dataset 's'", "UTF-8"});
    expect_error([&] { w.create_clip("", 30); }, {"clip name is empty"});
    expect_error([&] { w.write_rotations("c", QuatArray<float>{}, Precision::f32); },
                 {"clip 'c', dataset 'rotations'", "at least 1 frame"});
    w.commit();
    ArchiveReader r(p);
    Handle f = raw_open(p);
    EXPECT_FALSE(raw_exists(f.get(), "clips/c/e"));
    EXPECT_FALSE(raw_exists(f.get(), "clips/c/s"));
}

}  // namespace

namespace {

TEST(ArchiveHandles, NothingStaysOpenAfterUseAndAfterErrors) {
    TempDir dir;
    const fs::path src = dir / "src.h5";
    write_rich_source(src);
    {
        ArchiveReader r(src);
        (void)r.info("walk");
        (void)r.rotations<double>("walk");
        (void)r.wavelet<float>("walk");
        expect_error([&] { r.info("nope"); }, {"no such clip"});
        ArchiveWriter w(dir / "out.h5", false);
        w.copy_clip(r, "walk", true);
        w.copy_clip(r, "other", false);
        expect_error([&] { w.overwrite_rotations("walk", unit_quats<float>(3, 3, 3)); }, {"expected shape"});
        w.commit();
        ArchiveWriter abandoned(dir / "never.h5", false);
        abandoned.create_clip("x", 1);
    }
    EXPECT_EQ(H5Fget_obj_count(H5F_OBJ_ALL, H5F_OBJ_ALL), 0);
    EXPECT_EQ(entries(dir.path()), (std::vector<std::string>{"out.h5", "src.h5"}));
}

}  // namespace
