#pragma once
// Between the API's strided views and the engine's planes (engine/planes.hpp), in parallel over
// frames. Internal to the library.

#include "engine/exec.hpp"
#include "engine/planes.hpp"
#include "engine/transform.hpp"
#include "engine/qlift.hpp"

namespace qlift::api {

/// The planes of q (a copy: the SoA transpose).
template <class T>
QuatPlanes<T> planes_of(QuatView<const T> q, const Exec& exec);
/// Every row of p into out (same frames and lanes).
template <class T>
void write_planes(const QuatPlanes<T>& p, QuatView<T> out, const Exec& exec);
/// The rows of a band as an array.
template <class T>
QuatArray<T> band_of(const QuatPlanes<T>& p, Band b, const Exec& exec);
/// The rows of a band from v (b.count rows, p.lanes() joints).
template <class T>
void scatter_band(QuatPlanes<T>& p, Band b, QuatView<const T> v, const Exec& exec);

}  // namespace qlift::api
