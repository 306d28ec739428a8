#pragma once
// The bridge between archive arrays (interleaved, io/) and the engine's planes: decomposition,
// reconstruction and denoising of a clip, or of one frame block of it (engine/transform/frame_blocks.hpp), in
// the clip's own precision. A block's functions take the block's window and return only the
// block's share of the result, so that no window-sized copy is made beyond the planes.

#include <cstddef>
#include <vector>

#include "engine/transform/frame_blocks.hpp"
#include "engine/denoise/denoise.hpp"
#include "engine/parallel/exec.hpp"
#include "engine/transform/transform.hpp"
#include "base/scheme.hpp"
#include "io/archive.hpp"

namespace qlift::jobs {

/// The block's rows of every band of the decomposition of a clip of `frames` frames, from the
/// block's window ([b.begin, b.end) of the clip); meta describes the whole clip.
template <class T>
io::WaveletArrays<T> decompose_block(const io::QuatArray<T>& window, const FrameBlock& b, std::size_t frames,
                                     Scheme scheme, int levels, const Exec& exec);
/// Frames [b.first, b.last) of the reconstruction, from the window's rows of every band (as
/// window_coarse_rows and window_detail_rows give them; w.meta.frames = b.end - b.begin).
/// Contract: the shapes are consistent (ArchiveReader checks them).
template <class T>
io::QuatArray<T> reconstruct_block(const io::WaveletArrays<T>& w, const FrameBlock& b, const Exec& exec);
/// Frames [b.first, b.last) of the denoised clip, from the block's window.
template <class T>
io::QuatArray<T> denoise_block(const io::QuatArray<T>& window, const FrameBlock& b, Scheme scheme, int levels, int zero,
                               const Exec& exec);

/// Frames [b.first, b.last) of the edited clip (engine/transform/transform.hpp, edit), from the block's
/// window of a clip of `frames` frames; lanes marked in `kept` are the window's values bit for bit
/// (their gains are all 1: the round trip is exact as a rotation, not to the bit). `clamped` gets
/// the details clamped at 180 degrees in the block's own rows of every band (each detail of the
/// clip is counted by exactly one block). `coarse`, if given, also scales the coarse samples
/// (engine/transform/coarse_gain.hpp), their reference the clip's mean (add_to_mean over every block).
template <class T>
io::QuatArray<T> edit_block(const io::QuatArray<T>& window, const FrameBlock& b, std::size_t frames, Scheme scheme,
                            int levels, const LevelGains<T>& gains, const std::vector<bool>& kept, const Exec& exec,
                            std::size_t& clamped, const CoarseGains* coarse = nullptr);
/// Adds the block's own frames [b.first, b.last) of its window, as edit_block makes them unit, to
/// the clip's mean orientation (blocks in order: bitwise the mean of the whole clip's frames).
template <class T>
void add_to_mean(MeanOrientation<T>& mean, const io::QuatArray<T>& window, const FrameBlock& b, const Exec& exec);

/// The whole clip denoised by thresholds (engine/denoise/denoise.hpp); `noise` receives the estimated noise
/// per axis, mean over the joints (radians).
template <class T>
io::QuatArray<T> threshold_denoise_clip(const io::QuatArray<T>& clip, Scheme scheme, int levels,
                                        const ThresholdOptions& options, const Exec& exec, double& noise,
                                        std::vector<FaultRepair>* faults = nullptr);

/// A clip longer than one block denoised by thresholds (engine/denoise/denoise.hpp, ThresholdStream):
/// passes 1 and 2 see every block's window (input frames [b.begin, b.end)), pass 3 gives frames
/// [b.first, b.last) of the denoised clip, bitwise what threshold_denoise_clip() gives.
template <class T>
void threshold_noise_pass(ThresholdStream<T>& stream, const io::QuatArray<T>& window, const FrameBlock& b,
                          const Exec& exec);
template <class T>
void threshold_details_pass(ThresholdStream<T>& stream, const io::QuatArray<T>& window, const FrameBlock& b,
                            const Exec& exec);
template <class T>
io::QuatArray<T> threshold_denoise_block(const ThresholdStream<T>& stream, const io::QuatArray<T>& window,
                                         const FrameBlock& b, const Exec& exec,
                                         std::vector<FaultRepair>* faults = nullptr);

/// Rotation angle between corresponding quaternions of a, from row `a_first` on, and b (b's
/// shape), in radians, each to about 1e-7 relative, by exec's architecture (only exec.arch is read).
struct Change {
    double mean = 0, max = 0;
};
template <class T>
Change rotation_change(const io::QuatArray<T>& a, const io::QuatArray<T>& b, std::size_t a_first = 0,
                       const Exec& exec = {});

}  // namespace qlift::jobs
