// Compressed clips (io/compressed_clip.hpp): the stream's dataset opened and checked against its
// header, byte ranges read, frames decoded, and the dataset written with its attributes.

#include "io/compressed_clip.hpp"

#include "io/hdf5_attr.hpp"
#include "io/hdf5_dataset.hpp"

#include <algorithm>
#include <cmath>
#include <string_view>

namespace qlift::io::detail {

namespace {

const char* bound_name(codec::Bound::Kind k) { return k == codec::Bound::Kind::shell ? "shell" : "angle"; }

/// The stream's dataset: 1-D uint8 of at least codec::prefix_bytes bytes; its length.
std::size_t stream_length(hid_t ds, const Where& w) {
    Handle type = check_id(H5Dget_type(ds), w, "H5Dget_type");
    if (H5Tget_class(type.get()) != H5T_INTEGER || H5Tget_size(type.get()) != 1 || H5Tget_sign(type.get()) != H5T_SGN_NONE)
        fail(w, "expected uint8 bytes (a qlift stream), found " + type_str(type.get()));
    Handle space = check_id(H5Dget_space(ds), w, "H5Dget_space");
    const auto dims = extent(space.get(), w);
    if (!dims || dims->size() != 1) fail(w, "expected a 1-D dataset of bytes, found " + extent_str(dims));
    const std::size_t n = std::size_t((*dims)[0]);
    if (n < codec::prefix_bytes)
        fail(w, "expected a qlift stream of at least " + num(codec::prefix_bytes) + " bytes, found " + num(n));
    check_declared_size(ds, double(n), w);
    return n;
}

std::vector<std::uint8_t> read_bytes(hid_t ds, const Where& w, std::size_t begin, std::size_t end) {
    std::vector<std::uint8_t> out(end - begin);
    if (out.empty()) return out;
    Handle file_space = check_id(H5Dget_space(ds), w, "H5Dget_space");
    Handle mem_space = select_rows(file_space.get(), {hsize_t(stream_length(ds, w))}, begin, end - begin, w);
    check(H5Dread(ds, H5T_NATIVE_UINT8, mem_space.get(), file_space.get(), H5P_DEFAULT, out.data()), w, "H5Dread");
    return out;
}

// The attributes h5py users read, each checked against the stream's header.
void check_attributes(hid_t ds, const Where& w, const codec::StreamInfo& s, CompressedInfo& info) {
    auto mismatch = [&](const char* name, const std::string& found, const std::string& header) {
        fail(w, std::string("attribute '") + name + "' is " + found + ", but the stream's header says " + header);
    };
    auto required = [&](const char* name) {
        if (!attr_exists(ds, name, w)) fail(w, std::string("attribute '") + name + "' missing");
    };
    required("codec");
    const std::string codec_name = read_string_attr_required(ds, "codec", w);
    if (codec_name != kCodecName)
        fail(w, "attribute 'codec' is \"" + codec_name + "\", expected \"" + kCodecName + "\"");
    auto integer = [&](const char* name, std::int64_t header) {
        required(name);
        std::string text;
        const std::int64_t v = read_int_attr(ds, name, w, &text);
        if (v != header) mismatch(name, text, num(header));
    };
    auto real = [&](const char* name, double header) {
        required(name);
        const double v = read_real_attr(ds, name, w);
        if (!(v == header)) mismatch(name, num(v), num(header));
    };
    auto text = [&](const char* name, const std::string& header) {
        required(name);
        const std::string v = read_string_attr_required(ds, name, w);
        if (v != header) mismatch(name, "\"" + v + "\"", "\"" + header + "\"");
    };
    integer("codec_version", std::int64_t(codec::stream_version));
    text("bound", bound_name(s.bound.kind));
    real("precision_cm", s.bound.precision_cm);
    real("shell_cm", s.bound.shell_cm);
    real("unit_cm", s.bound.unit_cm);
    real("max_angle_deg", s.bound.max_angle_deg);
    integer("frames", std::int64_t(s.frames));
    integer("joints", std::int64_t(s.joints));
    text("dtype", s.float64 ? "float64" : "float32");
    required("translations");
    const std::int64_t t = read_int_attr(ds, "translations", w);
    if (t != 0 && t != 1) fail(w, "attribute 'translations': expected 0 or 1, found " + num(t));
    info.translations = t == 1;
}

}  // namespace

CompressedClip open_compressed(hid_t clip_group, const Where& clip) {
    const Where w = clip.in(kCompressedName);
    Handle ds = open_dataset(clip_group, kCompressedName, w);
    const std::size_t n = stream_length(ds.get(), w);
    CompressedClip out;
    try {
        const std::vector<std::uint8_t> prefix = read_bytes(ds.get(), w, 0, codec::prefix_bytes);
        const std::size_t header = codec::header_size(prefix);
        if (header > n) fail(w, "the stream's header is " + num(header) + " bytes long, the dataset holds " + num(n));
        const std::vector<std::uint8_t> bytes = read_bytes(ds.get(), w, 0, header);
        out.reader = std::make_shared<const codec::StreamReader>(bytes);
    } catch (const codec::CodecError& e) {
        fail(w, e.what());
    }
    const codec::StreamInfo& s = out.reader->info();
    if (s.stream_bytes != n)
        fail(w, "the stream's header says " + num(s.stream_bytes) + " bytes, the dataset holds " + num(n));
    out.info.stored_bytes = n;
    out.info.bound = s.bound;
    out.info.precision = s.float64 ? Precision::f64 : Precision::f32;
    check_attributes(ds.get(), w, s, out.info);
    // The stream stands for these: a clip holding them as well is ambiguous, and refused.
    for (const char* name : {"rotations", "wavelet", "translations"})
        if ((std::string_view(name) != "translations" || out.info.translations) && link_exists(clip_group, name, clip))
            fail(w, std::string("the clip also holds '") + name +
                        "', which the stream stands for (a compressed clip has no rotations, wavelet group or coded "
                        "translations of its own)");
    return out;
}

std::vector<std::uint8_t> read_stream_bytes(hid_t clip_group, const Where& clip, std::size_t begin, std::size_t end) {
    const Where w = clip.in(kCompressedName);
    Handle ds = open_dataset(clip_group, kCompressedName, w);
    const std::size_t n = stream_length(ds.get(), w);
    if (begin > end || end > n)
        fail(w, "bytes " + num(begin) + " to " + num(end) + " asked for, the stream has " + num(n));
    return read_bytes(ds.get(), w, begin, end);
}

template <class T>
QuatArray<T> decode_stream_frames(const std::string& file, const std::string& clip, const codec::StreamReader& s,
                                  std::span<const std::uint8_t> bytes, std::size_t begin, std::size_t first,
                                  std::size_t count, std::vector<double>* translations) {
    const codec::StreamInfo& i = s.info();
    const Where w{file, clip, kCompressedName, "dataset"};
    if (first > i.frames || count > i.frames - first)
        fail(w, "frames " + num(first) + " to " + num(first + count) + " asked for, the clip has " + num(i.frames));
    QuatArray<T> q;
    q.frames = count, q.joints = i.joints;
    q.data.resize(count * i.joints * 4);
    if (translations) translations->assign(count * i.joints * 3, 0.0);
    if (count == 0) return q;
    double* t = translations ? translations->data() : nullptr;
    try {
        // The codec decodes in the stream's own precision and converts (StreamReader::decode): the
        // values of the decompressed twin read as T.
        s.decode<T>(bytes, begin, first, count, q.data.data(), t);
    } catch (const codec::CodecError& e) {
        fail(w, e.what());
    }
    return q;
}

template QuatArray<float> decode_stream_frames<float>(const std::string&, const std::string&, const codec::StreamReader&,
                                                      std::span<const std::uint8_t>, std::size_t, std::size_t,
                                                      std::size_t, std::vector<double>*);
template QuatArray<double> decode_stream_frames<double>(const std::string&, const std::string&,
                                                        const codec::StreamReader&, std::span<const std::uint8_t>,
                                                        std::size_t, std::size_t, std::size_t, std::vector<double>*);

void write_compressed(hid_t clip_group, const Where& clip, std::span<const std::uint8_t> stream, bool translations) {
    const Where w = clip.in(kCompressedName);
    codec::StreamInfo s;
    try {
        s = codec::StreamReader(stream).info();
    } catch (const codec::CodecError& e) {
        fail(w, std::string("not a stream this build reads (internal error): ") + e.what());
    }
    if (s.stream_bytes != stream.size())
        fail(w, "the stream's header says " + num(s.stream_bytes) + " bytes, " + num(stream.size()) +
                    " given (internal error)");
    if (link_exists(clip_group, kCompressedName, w)) fail(w, "already exists");
    // Chunked with no compressing filter (the stream is entropy coded already), only HDF5's
    // Fletcher-32 checksum (so that every chunk a frame range reads is checked, before the codec's
    // own checksum of the whole stream): a frame range reads the chunks of its bytes only. Chunks
    // of at most kStreamChunkBytes, split evenly: an edge chunk is stored full size, so even
    // chunks waste fewer bytes than there are chunks.
    const hsize_t n = stream.size(), chunks = (n + kStreamChunkBytes - 1) / kStreamChunkBytes,
                  chunk = (n + chunks - 1) / chunks;
    Handle space = check_id(H5Screate_simple(1, &n, nullptr), w, "H5Screate_simple");
    Handle dcpl = check_id(H5Pcreate(H5P_DATASET_CREATE), w, "H5Pcreate(dataset create)");
    check(H5Pset_chunk(dcpl.get(), 1, &chunk), w, "H5Pset_chunk");
    check(H5Pset_fletcher32(dcpl.get()), w, "H5Pset_fletcher32");
    Handle ds = check_id(H5Dcreate2(clip_group, kCompressedName, H5T_STD_U8LE, space.get(), H5P_DEFAULT, dcpl.get(),
                                    H5P_DEFAULT),
                         w, "H5Dcreate2");
    try {
        check(H5Dwrite(ds.get(), H5T_NATIVE_UINT8, H5S_ALL, H5S_ALL, H5P_DEFAULT, stream.data()), w, "H5Dwrite");
        write_string_attr(ds.get(), "codec", kCodecName, w);
        write_scalar_attr<std::int32_t>(ds.get(), "codec_version", H5T_STD_I32LE, H5T_NATIVE_INT32,
                                        std::int32_t(codec::stream_version), w);
        write_string_attr(ds.get(), "bound", bound_name(s.bound.kind), w);
        for (const auto& [name, v] : {std::pair{"precision_cm", s.bound.precision_cm}, {"shell_cm", s.bound.shell_cm},
                                      {"unit_cm", s.bound.unit_cm}, {"max_angle_deg", s.bound.max_angle_deg}})
            write_scalar_attr<double>(ds.get(), name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, v, w);
        write_scalar_attr<std::int64_t>(ds.get(), "frames", H5T_STD_I64LE, H5T_NATIVE_INT64, std::int64_t(s.frames), w);
        write_scalar_attr<std::int32_t>(ds.get(), "joints", H5T_STD_I32LE, H5T_NATIVE_INT32, std::int32_t(s.joints), w);
        write_string_attr(ds.get(), "dtype", s.float64 ? "float64" : "float32", w);
        write_scalar_attr<std::int32_t>(ds.get(), "translations", H5T_STD_I32LE, H5T_NATIVE_INT32,
                                        std::int32_t(translations), w);
    } catch (...) {
        ds.reset();
        H5Ldelete(clip_group, kCompressedName, H5P_DEFAULT);
        throw;
    }
}

}  // namespace qlift::io::detail
