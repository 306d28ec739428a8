#pragma once
// qlift's public C++ API: the one header a program includes (installed with the headers it
// includes; link qlift::qlift from find_package(qlift)). It gathers the API's topics:
//   engine/api/transforms.hpp  arrays and transforms (decompose, reconstruct, denoise, resample, features)
//   engine/api/planar.hpp      decompositions in the engine's layout and result buffers, for bindings
//   engine/api/archives.hpp    BVH files and qlift archives
//   engine/api/clip_codec.hpp  one clip as a compressed stream within an error bound
//   engine/api/jobs.hpp        the dataset-scale jobs the qlift command runs, with progress and cancellation
// No SIMD, threading or HDF5 type appears in any of them, and the library has no process-wide side
// effect: it installs no signal handler and reads no environment variable (the qlift executable
// does both, cli/main.cpp). Errors are base/errors.hpp's.

#include "engine/api/archives.hpp"
#include "engine/api/clip_codec.hpp"
#include "engine/api/jobs.hpp"
#include "engine/api/planar.hpp"
#include "engine/api/transforms.hpp"
