// qlift.Decomposition, qlift.decompose and qlift.reconstruct over engine/api/qlift.hpp's planar
// decompositions (python/decomposition.hpp).

#include "python/decomposition.hpp"

#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <cstdint>
#include <initializer_list>
#include <memory>
#include <type_traits>
#include <utility>

namespace qlift_python {

using namespace pybind11::literals;

namespace {

template <class T>
py::object memory_owner(const qlift::PlanarDecomposition<T>& p) {
    using M = std::shared_ptr<typename qlift::PlanarDecomposition<T>::Memory>;
    auto* keep = new M(p.memory());
    return py::capsule(keep, [](void* x) { delete static_cast<M*>(x); });
}

template <class T>
py::array band_array(const qlift::QuatView<T>& v, bool rank2, const py::object& owner) {
    const auto b = [](std::ptrdiff_t e) { return py::ssize_t(e * std::ptrdiff_t(sizeof(T))); };
    if (rank2)
        return py::array_t<T>({py::ssize_t(v.frames), py::ssize_t(4)}, {b(v.frame_stride), b(v.component_stride)}, v.data,
                              owner);
    return py::array_t<T>({py::ssize_t(v.frames), py::ssize_t(v.joints), py::ssize_t(4)},
                          {b(v.frame_stride), b(v.joint_stride), b(v.component_stride)}, v.data, owner);
}

template <class T>
void build_views(PyDecomposition& d, qlift::PlanarDecomposition<T>& p) {
    const qlift::DecompositionSpan<T> s = p.span();  // from now on reconstruct checks the coefficients
    const py::object owner = memory_owner(p);
    d.view_coarse = band_array(s.coarse, d.rank2, owner);
    py::list details;
    for (const auto& v : s.details) {
        d.view_details.push_back(band_array(v, d.rank2, owner));
        details.append(d.view_details.back());
    }
    d.coarse_ = d.view_coarse;
    d.details_ = details;
}

}  // namespace

const py::object& PyDecomposition::coarse() {
    if (planar() && !view_coarse) {
        if (planar_f) build_views(*this, *planar_f);
        else build_views(*this, *planar_d);
    }
    return coarse_;
}

const py::object& PyDecomposition::details() {
    coarse();
    return details_;
}

namespace {

// Whether reconstruct may read the planes: nothing replaced or changed since decompose().
template <class T>
bool planes_current(const PyDecomposition& d, const qlift::PlanarDecomposition<T>& p) {
    if (std::string(qlift::scheme_name(p.scheme)) != d.scheme || p.levels != d.levels || p.frames != d.frames) return false;
    if (!d.view_coarse) return true;  // never handed out
    if (!d.coarse_.is(d.view_coarse) || !py::isinstance<py::list>(d.details_)) return false;
    const py::list l = d.details_;
    if (l.size() != d.view_details.size()) return false;
    for (std::size_t j = 0; j < d.view_details.size(); ++j)
        if (l[j].ptr() != d.view_details[j].ptr()) return false;
    return true;
}

}  // namespace

template <class T>
PyDecomposition to_python(qlift::Decomposition<T>&& d, bool rank2) {
    PyDecomposition p;
    p.coarse_ = to_numpy(std::move(d.coarse), rank2);
    py::list details;
    for (auto& a : d.details) details.append(to_numpy(std::move(a), rank2));
    p.details_ = details;
    p.scheme = std::string(qlift::scheme_name(d.scheme));
    p.levels = d.levels;
    p.frames = d.frames;
    return p;
}

template PyDecomposition to_python<float>(qlift::Decomposition<float>&&, bool);
template PyDecomposition to_python<double>(qlift::Decomposition<double>&&, bool);

DecArgs dec_args(PyDecomposition& d) {
    DecArgs r{quat_arg(d.coarse(), "coarse"), {}};
    std::size_t j = 1;
    if (!py::isinstance<py::list>(d.details()) && !py::isinstance<py::tuple>(d.details()))
        throw qlift::InputError("details: expected a list of arrays (finest first)");
    for (const py::handle h : d.details()) {
        const std::string name = "detail_" + std::to_string(j++);
        QuatArg a = quat_arg(h, name.c_str());
        if (a.dtype != r.coarse.dtype)
            throw qlift::InputError(name + ": dtype " + std::string(py::str(a.array.dtype())) + " differs from coarse's " +
                                    std::string(py::str(r.coarse.array.dtype())));
        if (a.rank2 != r.coarse.rank2)
            throw qlift::InputError(name + " has shape " + shape_text(a.array) + "; coarse has shape " +
                                    shape_text(r.coarse.array) + " (every band has the same rank)");
        r.details.push_back(std::move(a));
    }
    return r;
}

template <class T>
qlift::DecompositionView<T> dec_view(const PyDecomposition& d, const DecArgs& a) {
    qlift::DecompositionView<T> v;
    v.scheme = scheme_arg(d.scheme);
    v.levels = d.levels;
    v.frames = d.frames;
    v.coarse = view_of<T>(a.coarse);
    v.joints = v.coarse.joints;
    for (const auto& x : a.details) v.details.push_back(view_of<T>(x));
    return v;
}

template qlift::DecompositionView<float> dec_view<float>(const PyDecomposition&, const DecArgs&);
template qlift::DecompositionView<double> dec_view<double>(const PyDecomposition&, const DecArgs&);

namespace {

// ---- transforms ---------------------------------------------------------------------------

template <class T>
PyDecomposition decompose_t(const QuatArg& a, const qlift::DecomposeOptions& o) {
    const qlift::QuatView<const T> v = view_of<T>(a);
    PyDecomposition d;
    d.coarse_ = py::none();
    d.details_ = py::none();
    d.scheme = std::string(qlift::scheme_name(o.scheme));
    d.levels = o.levels;
    d.frames = v.frames;
    d.rank2 = a.rank2;
    {
        py::gil_scoped_release nogil;
        auto p = qlift::decompose_planar(v, o);
        if constexpr (std::is_same_v<T, float>) d.planar_f = std::move(p);
        else d.planar_d = std::move(p);
    }
    return d;
}

// decompose(q, out=d): d's planes reused when they have q's dtype and shape and no band view of
// them is alive (decompose_planar_into); d is then the decomposition of q, as a new one would be.
template <class T>
void decompose_into(const QuatArg& a, const qlift::DecomposeOptions& o, PyDecomposition& d) {
    const qlift::QuatView<const T> v = view_of<T>(a);
    std::optional<qlift::PlanarDecomposition<T>>& mine = [&]() -> auto& {
        if constexpr (std::is_same_v<T, float>) return d.planar_f;
        else return d.planar_d;
    }();
    qlift::PlanarDecomposition<T> p = mine ? std::move(*mine) : qlift::PlanarDecomposition<T>();
    // The object becomes an empty decomposition first (its views, if any, dropped: they keep the
    // old coefficients), so that an exception leaves nothing half made.
    d.planar_f.reset(), d.planar_d.reset();
    d.view_coarse = py::object(), d.view_details.clear();
    d.coarse_ = py::none(), d.details_ = py::none();
    d.scheme = std::string(qlift::scheme_name(o.scheme));
    d.levels = 0, d.frames = 0;
    {
        py::gil_scoped_release nogil;
        qlift::decompose_planar_into(v, o, p);
    }
    d.levels = o.levels, d.frames = v.frames, d.rank2 = a.rank2;
    mine = std::move(p);
}

py::object decompose(const py::handle& q, const std::string& scheme, int levels, bool renormalize, int threads,
                     const std::optional<std::string>& arch, const py::object& out) {
    const QuatArg a = quat_arg(q, "q");
    const qlift::DecomposeOptions o{scheme_arg(scheme), levels, renormalize, exec_arg(threads, arch)};
    if (out.is_none()) return py::cast(a.dtype == DType::f32 ? decompose_t<float>(a, o) : decompose_t<double>(a, o));
    if (!py::isinstance<PyDecomposition>(out)) throw qlift::InputError("out: expected a qlift.Decomposition");
    PyDecomposition& d = out.cast<PyDecomposition&>();
    if (a.dtype == DType::f32) decompose_into<float>(a, o, d);
    else decompose_into<double>(a, o, d);
    return out;
}

// ---- out= ---------------------------------------------------------------------------------

/// The first and one-past-last byte an array or a view addresses (as integers).
std::pair<std::uintptr_t, std::uintptr_t> byte_extent(const char* data, std::initializer_list<std::pair<std::size_t, std::ptrdiff_t>> dims,
                                                      std::size_t item) {
    std::ptrdiff_t lo = 0, hi = 0;
    for (const auto& [n, stride] : dims) {
        if (n == 0) return {0, 0};
        const std::ptrdiff_t span = std::ptrdiff_t(n - 1) * stride;
        (span < 0 ? lo : hi) += span;
    }
    const auto base = reinterpret_cast<std::uintptr_t>(data);
    return {base + std::uintptr_t(lo), base + std::uintptr_t(hi) + item};
}
std::pair<std::uintptr_t, std::uintptr_t> array_extent(const py::array& a) {
    if (a.ndim() == 3)
        return byte_extent(static_cast<const char*>(a.data()),
                           {{std::size_t(a.shape(0)), a.strides(0)}, {std::size_t(a.shape(1)), a.strides(1)}, {4, a.strides(2)}},
                           std::size_t(a.itemsize()));
    return byte_extent(static_cast<const char*>(a.data()), {{std::size_t(a.shape(0)), a.strides(0)}, {4, a.strides(1)}},
                       std::size_t(a.itemsize()));
}
template <class T>
std::pair<std::uintptr_t, std::uintptr_t> view_extent(const qlift::QuatView<T>& v) {
    const auto b = [](std::ptrdiff_t e) { return e * std::ptrdiff_t(sizeof(T)); };
    return byte_extent(reinterpret_cast<const char*>(v.data),
                       {{v.frames, b(v.frame_stride)}, {v.joints, b(v.joint_stride)}, {4, b(v.component_stride)}}, sizeof(T));
}
bool apart(std::pair<std::uintptr_t, std::uintptr_t> a, std::pair<std::uintptr_t, std::uintptr_t> b) {
    return a.first == a.second || b.first == b.second || a.second <= b.first || b.second <= a.first;
}

/// reconstruct()'s out=: a writable numpy array of the result's dtype and shape (any strides),
/// not overlapping the coefficients it is computed from (`bands`).
template <class T>
py::array_t<T> out_arg(const py::object& obj, std::size_t frames, std::size_t joints, bool rank2,
                       const std::vector<std::pair<std::uintptr_t, std::uintptr_t>>& bands) {
    if (!py::isinstance<py::array>(obj)) throw qlift::InputError("out: expected a numpy array");
    py::array a = py::reinterpret_borrow<py::array>(obj);
    const py::dtype want = py::dtype::of<T>();
    if (!a.dtype().is(want))
        throw qlift::InputError("out: dtype " + std::string(py::str(a.dtype())) + " differs from the decomposition's " +
                                std::string(py::str(py::handle(want))));
    const bool shape_ok = rank2 ? a.ndim() == 2 && std::size_t(a.shape(0)) == frames && a.shape(1) == 4
                                : a.ndim() == 3 && std::size_t(a.shape(0)) == frames && std::size_t(a.shape(1)) == joints &&
                                      a.shape(2) == 4;
    if (!shape_ok)
        throw qlift::InputError("out has shape " + shape_text(a) + "; expected " +
                                (rank2 ? "(" + std::to_string(frames) + ", 4)"
                                       : "(" + std::to_string(frames) + ", " + std::to_string(joints) + ", 4)"));
    if (!a.writeable()) throw qlift::InputError("out: the array is read-only");
    for (py::ssize_t i = 0; i < a.ndim(); ++i)
        if (a.strides(i) % a.itemsize() != 0) throw qlift::InputError("out: strides that are not whole elements");
    const auto e = array_extent(a);
    for (const auto& b : bands)
        if (!apart(e, b)) throw qlift::InputError("out: overlaps the decomposition's coefficients");
    return py::array_t<T>(a);
}

/// Whether `a` is a result array made by new_like() for this shape (its own object, C-contiguous),
/// with the room for the engine's planes behind it.
template <class T>
bool has_room(const py::array_t<T>& a) {
    const py::object base = a.base();
    return base && PyCapsule_IsValid(base.ptr(), result_capsule) &&
           PyCapsule_GetPointer(base.ptr(), result_capsule) == a.data() && (a.flags() & py::array::c_style);
}

template <class T>
std::vector<std::pair<std::uintptr_t, std::uintptr_t>> extents(const qlift::DecompositionView<T>& v) {
    std::vector<std::pair<std::uintptr_t, std::uintptr_t>> r{view_extent(v.coarse)};
    for (const auto& b : v.details) r.push_back(view_extent(b));
    return r;
}

template <class T>
py::array reconstruct_planar(const PyDecomposition& d, const qlift::PlanarDecomposition<T>& p,
                             const qlift::ReconstructOptions& o, const py::object& out_obj) {
    if (out_obj.is_none()) {
        py::array_t<T> out = new_like<T>(p.frames, p.joints, d.rank2);
        T* buffer = out.mutable_data();
        {
            py::gil_scoped_release nogil;
            qlift::reconstruct_in_buffer(p, buffer, o);
        }
        return out;
    }
    py::array_t<T> out = out_arg<T>(out_obj, p.frames, p.joints, d.rank2, extents(p.view()));
    if (has_room(out)) {
        T* buffer = out.mutable_data();
        py::gil_scoped_release nogil;
        qlift::reconstruct_in_buffer(p, buffer, o);
    } else {
        const qlift::QuatView<T> ov = mutable_view(out, d.rank2);
        py::gil_scoped_release nogil;
        qlift::reconstruct(p, ov, o);
    }
    return out;
}

template <class T>
py::array reconstruct_t(const PyDecomposition& d, const DecArgs& a, const qlift::ReconstructOptions& o,
                        const py::object& out_obj) {
    const qlift::DecompositionView<T> v = dec_view<T>(d, a);
    qlift::check_decomposition(v);  // the shapes before the result's allocation, whose size is frames'
    py::array_t<T> out = out_obj.is_none() ? new_like<T>(v.frames, v.joints, a.coarse.rank2)
                                           : out_arg<T>(out_obj, v.frames, v.joints, a.coarse.rank2, extents(v));
    const qlift::QuatView<T> ov = mutable_view(out, a.coarse.rank2);
    {
        py::gil_scoped_release nogil;
        qlift::reconstruct(v, ov, o);
    }
    return out;
}

py::array reconstruct(PyDecomposition& d, bool renormalize, int threads, const std::optional<std::string>& arch,
                      const py::object& out) {
    const qlift::ReconstructOptions o{renormalize, exec_arg(threads, arch)};
    if (d.planar_f && planes_current(d, *d.planar_f)) return reconstruct_planar(d, *d.planar_f, o, out);
    if (d.planar_d && planes_current(d, *d.planar_d)) return reconstruct_planar(d, *d.planar_d, o, out);
    const DecArgs a = dec_args(d);
    return a.coarse.dtype == DType::f32 ? reconstruct_t<float>(d, a, o, out) : reconstruct_t<double>(d, a, o, out);
}

}  // namespace

void add_decomposition(py::module_& m) {
    py::class_<PyDecomposition>(m, "Decomposition",
                                "A multi-level decomposition: `coarse` [n_L, joints, 4], `details` (finest first: "
                                "details[0] is level 1), `scheme`, `levels`, `frames` (the signal's length).")
        .def(py::init([](py::array coarse, py::list details, std::string scheme, int levels, std::size_t frames) {
                 scheme_arg(scheme);
                 PyDecomposition d;
                 d.coarse_ = std::move(coarse);
                 d.details_ = std::move(details);
                 d.scheme = std::move(scheme);
                 d.levels = levels;
                 d.frames = frames;
                 return d;
             }),
             "coarse"_a, "details"_a, "scheme"_a, "levels"_a, "frames"_a,
             "Builds a decomposition from arrays (e.g. edited coefficients); checked by reconstruct().")
        .def_property(
            "coarse", [](PyDecomposition& d) { return d.coarse(); },
            [](PyDecomposition& d, py::object a) {
                d.coarse();  // the views of the planes exist first, so that a replacement is told from them
                d.coarse_ = std::move(a);
            },
            "The coarse signal after `levels` levels. From decompose(): a view into the engine's memory, built on\n"
            "first access, the same object every time; writes to it are what reconstruct() reads.")
        .def_property(
            "details", [](PyDecomposition& d) { return d.details(); },
            [](PyDecomposition& d, py::object l) {
                d.coarse();
                d.details_ = std::move(l);
            },
            "Detail arrays, finest first (details[0] is level 1). From decompose(): views as `coarse` is.")
        .def_readwrite("scheme", &PyDecomposition::scheme, "'haar' or 'linear'.")
        .def_readwrite("levels", &PyDecomposition::levels, "Number of levels.")
        .def_readwrite("frames", &PyDecomposition::frames, "Length of the decomposed signal.")
        .def("__repr__", [](PyDecomposition& d) {
            if (d.planar() && !d.view_coarse) {  // not building the views (reconstruct would then check)
                const std::size_t rows = qlift::level_length(d.frames, d.levels);
                const std::size_t joints = d.planar_f ? d.planar_f->joints : d.planar_d->joints;
                return "<qlift.Decomposition " + d.scheme + ", " + std::to_string(d.levels) + " levels of " +
                       std::to_string(d.frames) + " frames, coarse (" + std::to_string(rows) +
                       (d.rank2 ? "" : ", " + std::to_string(joints)) + ", 4)>";
            }
            const py::object c = d.coarse();
            return "<qlift.Decomposition " + d.scheme + ", " + std::to_string(d.levels) + " levels of " +
                   std::to_string(d.frames) + " frames, coarse " +
                   (py::isinstance<py::array>(c) ? shape_text(py::array(c)) : std::string(py::repr(c))) + ">";
        });

    m.def("decompose", &decompose, "q"_a, "scheme"_a = "linear", "levels"_a = 4, "renormalize"_a = false,
          "threads"_a = 0, "arch"_a = py::none(), "out"_a = py::none(),
          "Decomposes each joint's rotation signal into `levels` levels of the paper's Haar or linear lifting scheme.\n\n"
          "q: [frames, joints, 4] or [frames, 4] unit quaternions (w, x, y, z), float32 or float64.\n"
          "renormalize: accept quaternions whose norm is off 1 by more than 0.001 (they are renormalized).\n"
          "threads: worker threads (0: all cores; results are bitwise the same for any count).\n"
          "arch: 'scalar', and 'sse4.2', 'avx2', 'avx512' on x86-64 or 'neon' on aarch64 (default: the best this CPU has).\n"
          "out: a Decomposition to reuse (clips of one shape in a loop): it becomes q's decomposition, in its own memory\n"
          "  when that has q's dtype and shape and no view of its bands is alive, else in new memory; returned\n"
          "  (left empty if this raises).\n"
          "Returns a Decomposition. Raises ValueError for a bad shape, dtype, non-unit quaternion or too many levels.");
    m.def("reconstruct", &reconstruct, "dec"_a, "renormalize"_a = false, "threads"_a = 0, "arch"_a = py::none(),
          "out"_a = py::none(),
          "Rebuilds the rotations from a Decomposition (the exact inverse of decompose, to rounding).\n"
          "renormalize: accept coefficients off unit norm.\n"
          "out: an array to write the result into and return (the dtype of the bands, shape [frames, joints, 4] or\n"
          "  [frames, 4] as the input was, any strides, not overlapping the bands); fastest when it is an array an\n"
          "  earlier reconstruct() returned. Raises ValueError for inconsistent shapes or coefficients, or a bad out.");
}

}  // namespace qlift_python
