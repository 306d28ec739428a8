#pragma once
// qlift.Decomposition, qlift.decompose and qlift.reconstruct (python/decomposition.cpp), registered
// by the module; the archive's functions (python/qlift_module.cpp) read and write Decompositions too.

#include <pybind11/pybind11.h>

#include <optional>
#include <string>
#include <vector>

#include "engine/api/qlift.hpp"
#include "python/arrays.hpp"

namespace qlift_python {

// ---- Decomposition ------------------------------------------------------------------------
// decompose() leaves the coefficients in the engine's planes (qlift::PlanarDecomposition): no
// band is transposed out, and reconstruct() reads the planes directly. `coarse` and `details`
// are built on first access as numpy VIEWS into those planes (strided, writable; they keep the
// planes alive), the same objects on every access: writes to them are what reconstruct() reads
// (it then checks every coefficient, as for any arrays). A band replaced by another array
// (d.details[0] = a, d.coarse = a), or a changed scheme, levels or frames, makes reconstruct()
// read the arrays the object holds instead, as for a Decomposition built from arrays.

struct PyDecomposition {
    py::object coarse_;   // None: not built yet (planar)
    py::object details_;  // a list (finest first) or None
    std::string scheme;
    int levels = 0;
    std::size_t frames = 0;
    // Set by decompose(): the planes, and the views handed out from them (to tell them from
    // replacements).
    std::optional<qlift::PlanarDecomposition<float>> planar_f;
    std::optional<qlift::PlanarDecomposition<double>> planar_d;
    bool rank2 = false;
    py::object view_coarse;
    std::vector<py::object> view_details;

    bool planar() const { return planar_f || planar_d; }
    const py::object& coarse();
    const py::object& details();
};

/// The arrays of a Python Decomposition, checked for dtype and rank (shapes: by the library).
struct DecArgs {
    QuatArg coarse;
    std::vector<QuatArg> details;
};

/// d's arrays, checked (the planes' views are built first if d came from decompose()).
DecArgs dec_args(PyDecomposition& d);
/// The library's view of d's arrays a (a = dec_args(d)).
template <class T>
qlift::DecompositionView<T> dec_view(const PyDecomposition& d, const DecArgs& a);
/// A Decomposition holding d's bands as numpy arrays (no copy).
template <class T>
PyDecomposition to_python(qlift::Decomposition<T>&& d, bool rank2);

/// Registers Decomposition, decompose() and reconstruct() in the module.
void add_decomposition(py::module_& m);

}  // namespace qlift_python
