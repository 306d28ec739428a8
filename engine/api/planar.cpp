// PlanarDecomposition (engine/api/qlift.hpp): a decomposition left in the engine's planes. The
// round trip through it (engine/interleaved/fused.hpp): decompose = the forward with the transpose
// in (unit check, renormalization) fused into its wavefront; reconstruct = the inverse with the
// copy of the planes (renormalized as the copy goes) and the transpose out fused into it.

#include <atomic>
#include <memory>
#include <string>

#include "engine/api/detail/errors.hpp"
#include "engine/api/detail/unit_check.hpp"
#include "engine/transform/planes.hpp"
#include "engine/api/qlift.hpp"
#include "engine/interleaved/transpose.hpp"
#include "engine/interleaved/fused.hpp"
#include "engine/transform/transform.hpp"

namespace qlift {

template <class T>
struct PlanarDecomposition<T>::Memory {
    QuatPlanes<T> planes;
    std::atomic<bool> edited{false};
};

namespace {

// Band b of planes p as a view [b.count, p.lanes(), 4] (joint stride 1, component stride one plane).
template <class T>
QuatView<T> band_view(QuatPlanes<T>& p, Band b) noexcept {
    return {p.plane(0) + b.first * p.stride(), b.count, p.lanes(), std::ptrdiff_t(b.step * p.stride()), 1,
            std::ptrdiff_t(p.frames() * p.stride())};
}

void check_shape(std::size_t frames, std::size_t joints, const char* what) {
    if (frames == 0 || joints == 0)
        throw InputError(std::string(what) + " has shape [" + std::to_string(frames) + ", " + std::to_string(joints) +
                         ", 4]; expected at least one frame and one joint");
}

}  // namespace

template <class T>
DecompositionSpan<T> PlanarDecomposition<T>::span() {
    DecompositionSpan<T> s;
    if (!memory_) return s;
    memory_->edited.store(true);
    QuatPlanes<T>& p = memory_->planes;
    s.coarse = band_view(p, coarse_band(frames, levels));
    for (int j = 1; j <= levels; ++j) s.details.push_back(band_view(p, detail_band(frames, j)));
    return s;
}

template <class T>
DecompositionView<T> PlanarDecomposition<T>::view() const {
    DecompositionView<T> v{scheme, levels, frames, joints, {}, {}};
    if (!memory_) return v;
    QuatPlanes<T>& p = memory_->planes;
    v.coarse = band_view(p, coarse_band(frames, levels));
    for (int j = 1; j <= levels; ++j) v.details.push_back(band_view(p, detail_band(frames, j)));
    return v;
}

template <class T>
bool PlanarDecomposition<T>::edited() const noexcept {
    return memory_ && memory_->edited.load();
}

namespace {

// decompose_planar() into m's planes as they are (`reuse`: nothing else holds them, and they
// have q's shape) or into new ones.
template <class T>
PlanarDecomposition<T> decompose_into_memory(QuatView<const T> q, const DecomposeOptions& o,
                                             std::shared_ptr<typename PlanarDecomposition<T>::Memory> m, bool reuse) {
    return api::translated([&] {
        check_shape(q.frames, q.joints, "the rotations array");
        check_levels(q.frames, o.levels);
        // The transpose, renormalization and first look at the norms fused into the forward. The
        // frames before `first` pass; from there the exact check throws or counts.
        std::size_t first = 0;
        if (reuse) forward_of_view(q, o.scheme, o.levels, o.exec, first, m->planes);
        else m->planes = forward_of_view(q, o.scheme, o.levels, o.exec, first);
        if (first < q.frames) check_unit_from(q, o.renormalize, "", first);
        m->edited.store(false);  // reused: no band view is left to write them
        return PlanarDecomposition<T>(o.scheme, o.levels, q.frames, q.joints, std::move(m));
    });
}

}  // namespace

template <class T>
PlanarDecomposition<T> decompose_planar(QuatView<const T> q, const DecomposeOptions& o) {
    return decompose_into_memory(q, o, std::make_shared<typename PlanarDecomposition<T>::Memory>(), false);
}

template <class T>
void decompose_planar_into(QuatView<const T> q, const DecomposeOptions& o, PlanarDecomposition<T>& into) {
    std::shared_ptr<typename PlanarDecomposition<T>::Memory> m = into.memory();
    into = PlanarDecomposition<T>();  // empty on an exception
    const bool reuse = m && m.use_count() == 1 && m->planes.frames() == q.frames && m->planes.lanes() == q.joints;
    if (!reuse) m = std::make_shared<typename PlanarDecomposition<T>::Memory>();
    into = decompose_into_memory(q, o, std::move(m), reuse);
}

template <class T>
void reconstruct(const PlanarDecomposition<T>& d, QuatView<T> out, const ReconstructOptions& o) {
    if (d.edited() || !d.memory()) {  // coefficients may have been written: every check
        reconstruct(d.view(), out, o);
        return;
    }
    api::translated([&] {
        if (out.frames != d.frames || out.joints != d.joints)
            throw InputError("the output has shape [" + std::to_string(out.frames) + ", " + std::to_string(out.joints) +
                             ", 4]; expected [" + std::to_string(d.frames) + ", " + std::to_string(d.joints) + ", 4]");
        // As decompose_planar() left them: a valid decomposition, checked when it was made.
        // Copied (renormalized as unit_copy() does it) into the inverse's planes as it first
        // reads them, and transposed out as its rows become final.
        inverse_of_planes(d.memory()->planes, d.scheme, d.levels, out, o.exec);
    });
}

template <class T>
void reconstruct_in_buffer(const PlanarDecomposition<T>& d, T* buffer, const ReconstructOptions& o) {
    if (o.exec.threads != 1 || d.edited() || !d.memory()) {
        reconstruct(d, QuatView<T>::contiguous(buffer, d.frames, d.joints), o);
        return;
    }
    api::translated([&] { inverse_of_planes_in_buffer(d.memory()->planes, d.scheme, d.levels, buffer, o.exec); });
}

#define QLIFT_INSTANTIATE(T)                                                                          \
    template class PlanarDecomposition<T>;                                                            \
    template PlanarDecomposition<T> decompose_planar<T>(QuatView<const T>, const DecomposeOptions&);  \
    template void decompose_planar_into<T>(QuatView<const T>, const DecomposeOptions&, PlanarDecomposition<T>&); \
    template void reconstruct<T>(const PlanarDecomposition<T>&, QuatView<T>, const ReconstructOptions&); \
    template void reconstruct_in_buffer<T>(const PlanarDecomposition<T>&, T*, const ReconstructOptions&);
QLIFT_INSTANTIATE(float)
QLIFT_INSTANTIATE(double)
#undef QLIFT_INSTANTIATE

}  // namespace qlift
