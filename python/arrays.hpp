#pragma once
// The module's numpy arrays in and out: the checks and views of quaternion arguments (dtype, shape,
// strides; the CLI's one-line messages as qlift::InputError, which the module turns into
// ValueError), the keyword arguments every entry point shares, and results that own their memory.

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <cstddef>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "engine/api/qlift.hpp"

namespace qlift_python {

namespace py = pybind11;

// ---- arguments ----------------------------------------------------------------------------

inline qlift::Scheme scheme_arg(const std::string& s) {
    if (auto v = qlift::parse_scheme(s)) return *v;
    throw qlift::InputError("scheme: unknown scheme '" + s + "' (expected haar or linear)");
}

/// compression='': unset (as the input's rotations are stored; import: unfiltered).
inline std::optional<qlift::Compression> compression_arg(const std::string& s) {
    if (s.empty()) return std::nullopt;
    if (auto c = qlift::Compression::parse(s)) return c;
    throw qlift::InputError("compression: '" + s + "' is not " + qlift::compression_choices);
}

inline qlift::Exec exec_arg(int threads, const std::optional<std::string>& arch) {
    qlift::check_threads(threads);
    qlift::Exec e;
    e.threads = threads;
    if (arch) e.arch = qlift::resolve_arch(*arch);  // the one resolution and message ("unknown arch 'neon' ...")
    return e;
}

enum class DType { f32, f64 };

inline std::string shape_text(const py::array& a) {
    std::string s = "(";
    for (py::ssize_t i = 0; i < a.ndim(); ++i) s += (i ? ", " : "") + std::to_string(a.shape(i));
    return s + (a.ndim() == 1 ? ",)" : ")");
}

/// q as a numpy array of quaternions: float32/float64, [frames, joints, 4] or [frames, 4].
struct QuatArg {
    py::array array;
    DType dtype;
    bool rank2;  // [frames, 4]
};

inline QuatArg quat_arg(const py::handle& obj, const char* name) {
    py::array a = py::array::ensure(obj);
    if (!a) throw qlift::InputError(std::string(name) + ": expected a numpy array of quaternions");
    DType dt;
    if (a.dtype().is(py::dtype::of<float>())) dt = DType::f32;
    else if (a.dtype().is(py::dtype::of<double>())) dt = DType::f64;
    else
        throw qlift::InputError(std::string(name) + ": dtype " + std::string(py::str(a.dtype())) +
                                " is not supported; expected float32 or float64");
    if ((a.ndim() != 3 && a.ndim() != 2) || a.shape(a.ndim() - 1) != 4)
        throw qlift::InputError(std::string(name) + " has shape " + shape_text(a) +
                                "; expected [frames, joints, 4] or [frames, 4] (w, x, y, z)");
    // Strides that are not whole elements (a view into a structured array): copy.
    for (py::ssize_t i = 0; i < a.ndim(); ++i)
        if (a.strides(i) % a.itemsize() != 0) {
            a = py::array::ensure(a, py::array::c_style | py::array::forcecast);
            break;
        }
    return {a, dt, a.ndim() == 2};
}

template <class T>
qlift::QuatView<const T> view_of(const QuatArg& q) {
    const py::array& a = q.array;
    const auto e = [&](py::ssize_t i) { return std::ptrdiff_t(a.strides(i) / py::ssize_t(sizeof(T))); };
    const T* data = static_cast<const T*>(a.data());
    if (q.rank2) return {data, std::size_t(a.shape(0)), 1, e(0), 4, e(1)};
    return {data, std::size_t(a.shape(0)), std::size_t(a.shape(1)), e(0), e(1), e(2)};
}

template <class T>
qlift::QuatView<T> mutable_view(py::array_t<T>& a, bool rank2) {
    const auto e = [&](py::ssize_t i) { return std::ptrdiff_t(a.strides(i) / py::ssize_t(sizeof(T))); };
    T* data = a.mutable_data();
    if (rank2) return {data, std::size_t(a.shape(0)), 1, e(0), 4, e(1)};
    return {data, std::size_t(a.shape(0)), std::size_t(a.shape(1)), e(0), e(1), e(2)};
}

// ---- results ------------------------------------------------------------------------------

/// A new C-contiguous numpy array that owns `a`'s vector (no copy).
template <class T>
py::array_t<T> to_numpy(qlift::QuatArray<T>&& a, bool rank2) {
    auto* v = new std::vector<T>(std::move(a.data));
    py::capsule owner(v, [](void* p) { delete static_cast<std::vector<T>*>(p); });
    if (rank2) return py::array_t<T>({py::ssize_t(a.frames), py::ssize_t(4)}, v->data(), owner);
    return py::array_t<T>({py::ssize_t(a.frames), py::ssize_t(a.joints), py::ssize_t(4)}, v->data(), owner);
}

/// A new C-contiguous result array, in the library's huge-page-advised memory, with the room
/// behind it that reconstruct_in_buffer() and denoise_in_buffer() use for the engine's planes.
/// Its base is a capsule named result_capsule (so that out= can tell such an array: has_room()).
inline constexpr const char* result_capsule = "qlift.result";
template <class T>
py::array_t<T> new_like(std::size_t frames, std::size_t joints, bool rank2) {
    const std::size_t n = std::max(frames * joints * 4, qlift::result_buffer_elements<T>(frames, joints));
    void* p = qlift::allocate_array_memory(n * sizeof(T));
    py::capsule owner;
    try {
        owner = py::capsule(p, result_capsule, [](PyObject* c) { qlift::free_array_memory(PyCapsule_GetPointer(c, result_capsule)); });
    } catch (...) {
        qlift::free_array_memory(p);
        throw;
    }
    T* data = static_cast<T*>(p);
    if (rank2) return py::array_t<T>({py::ssize_t(frames), py::ssize_t(4)}, data, owner);
    return py::array_t<T>({py::ssize_t(frames), py::ssize_t(joints), py::ssize_t(4)}, data, owner);
}

/// A new C-contiguous numpy array of `shape` that owns `v` (no copy).
template <class T>
py::array_t<T> owned(std::vector<T>&& v, std::vector<py::ssize_t> shape) {
    auto* p = new std::vector<T>(std::move(v));
    py::capsule owner(p, [](void* x) { delete static_cast<std::vector<T>*>(x); });
    return py::array_t<T>(shape, p->data(), owner);
}

}  // namespace qlift_python
