#pragma once
// Private to qlift_io: a compressed clip (/clips/<name>/compressed, docs/archive-format.md) — its
// stream's header read once and checked against the dataset's attributes, byte ranges of its
// stream read with one H5Dread each, and frames decoded from them (io/codec/clip_codec.hpp) as the
// values a reader of the clip's rotations and translations sees.

#include "io/archive.hpp"
#include "io/codec/clip_codec.hpp"
#include "io/hdf5_checked.hpp"

#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

namespace qlift::io::detail {

/// The name of the dataset holding a compressed clip's stream, and its `codec` attribute.
inline constexpr const char* kCompressedName = "compressed";
inline constexpr const char* kCodecName = "qlift-lifting";
/// Most bytes per chunk of the stream's dataset (split evenly): a frame range reads only the
/// chunks of its bytes.
inline constexpr std::size_t kStreamChunkBytes = std::size_t(1) << 20;

/// A compressed clip as the reader opened it: the parsed header and what the attributes say.
struct CompressedClip {
    std::shared_ptr<const codec::StreamReader> reader;
    CompressedInfo info;
};

/// Opens /clips/<clip>/compressed of `clip_group` (which must exist): a 1-D uint8 dataset whose
/// header parses (StreamReader) and whose attributes agree with it, in a clip that holds no
/// rotations, wavelet group or (when the stream codes them) translations of its own. Throws
/// ArchiveError naming the file, the clip, the dataset and, for a mismatch, the attribute.
CompressedClip open_compressed(hid_t clip_group, const Where& clip);
/// Bytes [begin, end) of the clip's stream (one H5Dread of a hyperslab). Throws ArchiveError.
std::vector<std::uint8_t> read_stream_bytes(hid_t clip_group, const Where& clip, std::size_t begin, std::size_t end);

/// Frames [first, first + count) decoded from `bytes` (the stream's bytes from offset `begin`,
/// covering StreamReader::bytes_for of the range): the rotations as the stream's precision holds
/// them, converted to T (StreamReader::decode: a float32 stream read as double is what its
/// decompressed float32 dataset read as double is), and, given `translations`, the translations [count, joints, 3]. No HDF5 call.
/// A CodecError becomes ArchiveError "<file>: clip '<clip>', dataset 'compressed': <what>".
template <class T>
QuatArray<T> decode_stream_frames(const std::string& file, const std::string& clip, const codec::StreamReader& s,
                                  std::span<const std::uint8_t> bytes, std::size_t begin, std::size_t first,
                                  std::size_t count, std::vector<double>* translations = nullptr);

/// What a writer stores of a stream: the dataset `compressed` in `clip_group` with its
/// attributes, from the stream's own header (translations: whether it stands for the clip's
/// translations dataset).
void write_compressed(hid_t clip_group, const Where& clip, std::span<const std::uint8_t> stream, bool translations);

}  // namespace qlift::io::detail
