// The Python module `qlift`: engine/api/qlift.hpp over numpy arrays. Arrays are [frames, joints, 4]
// or [frames, 4], float32 or float64, w x y z, any strides (read in place: the only copy is the
// engine's SoA transpose); results keep the input's dtype and rank. The GIL is released while
// the engine computes. InputError -> ValueError, FileError -> OSError, OutOfMemory -> MemoryError.

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <algorithm>
#include <cstdint>
#include <initializer_list>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "engine/api/qlift.hpp"
#include "python/archive_jobs.hpp"
#include "python/arrays.hpp"
#include "python/decomposition.hpp"

namespace py = pybind11;
using namespace pybind11::literals;
using namespace qlift_python;

namespace {

// The denoising method and its settings from Python's keywords, with the command's rules:
// "automatic" (the default) with zero= given is the paper's method, with mode/rule/tau/shifts
// given it is threshold; an option of the other method is refused, as the command refuses it.
// The fields of a DenoiseOptions (scheme, levels, renormalize and exec are the caller's), whose
// validate() the caller runs.
qlift::DenoiseOptions denoise_args(const std::string& method, const std::optional<int>& zero, const std::optional<std::string>& mode,
                         const std::optional<std::string>& rule, const std::optional<double>& tau,
                         const std::optional<int>& shifts, const std::optional<std::string>& faults) {
    qlift::DenoiseOptions d;
    if (faults) {
        const auto f = qlift::parse_fault_mode(*faults);
        if (!f) throw qlift::InputError("faults: " + *faults + " not in {off,detect,repair}");
        d.faults = *f;
    }
    const bool threshold_given = mode || rule || tau || shifts;
    if (method == "zero" || (method == "automatic" && zero)) d.method = qlift::DenoiseMethod::zero;
    else if (method == "threshold" || (method == "automatic" && threshold_given)) d.method = qlift::DenoiseMethod::threshold;
    else if (method != "automatic")
        throw qlift::InputError("method: '" + method + "' not in {automatic,threshold,zero}");
    if (d.method == qlift::DenoiseMethod::zero) {
        if (mode) throw qlift::InputError("mode and zero: give one of them");
        for (const auto& [given, name] : {std::pair{bool(rule), "rule"}, std::pair{bool(tau), "tau"}, std::pair{bool(shifts), "shifts"}})
            if (given) throw qlift::InputError(std::string(name) + ": not with method zero (it applies to thresholds)");
        if (zero) d.zero = *zero;
        if (d.faults && *d.faults != qlift::FaultMode::off)
            throw qlift::InputError("faults: not with method zero (it applies to thresholds)");
        return d;
    }
    if (zero) throw qlift::InputError("zero: not with method " + method + " (it applies to method zero)");
    if (mode) {
        const auto m = qlift::parse_threshold_mode(*mode);
        if (!m) throw qlift::InputError("mode: " + *mode + " not in {hard,soft}");
        d.mode = *m;
    }
    if (rule && tau) throw qlift::InputError("tau and rule: give one of them");
    if (rule) {
        const auto r = qlift::parse_threshold_rule(*rule);
        if (!r) throw qlift::InputError("rule: " + *rule + " not in {universal,sure,bayes}");
        d.rule = *r;
    }
    if (tau) {
        d.rule = qlift::ThresholdRule::fixed;
        d.tau = *tau;
    }
    if (shifts) d.shifts = *shifts;
    return d;
}

template <class T>
py::array denoise_t(const QuatArg& a, const qlift::DenoiseOptions& o, qlift::DenoiseReport* report) {
    const qlift::QuatView<const T> v = view_of<T>(a);
    py::array_t<T> out = new_like<T>(v.frames, v.joints, a.rank2);
    T* buffer = out.mutable_data();
    {
        py::gil_scoped_release nogil;
        qlift::denoise_in_buffer(v, buffer, o, report);
    }
    return out;
}

py::object denoise(const py::handle& q, const std::string& method, const std::string& scheme,
                   const std::optional<int>& levels, const std::optional<int>& zero,
                   const std::optional<std::string>& mode, const std::optional<std::string>& rule,
                   const std::optional<double>& tau, const std::optional<int>& shifts, bool renormalize, int threads,
                   const std::optional<std::string>& arch, bool return_report, const std::optional<std::string>& faults) {
    const QuatArg a = quat_arg(q, "q");
    qlift::DenoiseOptions o = denoise_args(method, zero, mode, rule, tau, shifts, faults);
    o.scheme = scheme_arg(scheme);
    o.levels = levels.value_or(0);
    if (levels && *levels == 0) throw qlift::InputError("levels: 0 is out of range; expected 1 to 64");
    o.renormalize = renormalize;
    o.exec = exec_arg(threads, arch);
    o.validate();
    qlift::DenoiseReport r;
    py::array out = a.dtype == DType::f32 ? denoise_t<float>(a, o, &r) : denoise_t<double>(a, o, &r);
    if (!return_report) return out;
    py::array_t<double> noise(py::ssize_t(r.noise.size()));
    std::copy(r.noise.begin(), r.noise.end(), noise.mutable_data());
    py::list found;
    std::size_t samples = 0;
    double largest = 0;
    for (const qlift::FaultRepair& f : r.faults) {
        found.append(py::dict("joint"_a = f.joint, "first"_a = f.first, "last"_a = f.last, "angle"_a = f.angle));
        samples += f.last - f.first + 1;
        largest = std::max(largest, f.angle);
    }
    return py::make_tuple(out, py::dict("scheme"_a = std::string(qlift::scheme_name(r.scheme)), "levels"_a = r.levels,
                                        "noise"_a = noise, "mean_noise"_a = r.mean_noise, "faults"_a = found,
                                        "fault_samples"_a = samples, "max_fault"_a = largest));
}

// ---- editing --------------------------------------------------------------------------------

// gains: {level: gain} (levels 1 = the finest); joints: joint indices (None: every joint).
py::object edit(const py::handle& q, const std::map<int, double>& gains, const std::string& scheme,
                const std::optional<int>& levels, const std::optional<std::vector<std::size_t>>& joints, bool renormalize,
                int threads, const std::optional<std::string>& arch, bool return_report, double coarse_gain) {
    const QuatArg a = quat_arg(q, "q");
    qlift::EditOptions o;
    o.coarse_gain = coarse_gain;
    for (const auto& [level, g] : gains) {
        if (level < 1 || level > 64)
            throw qlift::InputError("gains: level " + std::to_string(level) + " is out of range; expected 1 to 64 (1 is the finest)");
        if (o.gains.size() < std::size_t(level)) o.gains.resize(std::size_t(level), 1.0);
        o.gains[std::size_t(level - 1)] = g;
    }
    o.scheme = scheme_arg(scheme);
    if (levels && *levels == 0) throw qlift::InputError("levels: 0 is out of range; expected 1 to 64");
    o.levels = levels.value_or(0);
    if (joints) o.joints = *joints;
    o.renormalize = renormalize;
    o.exec = exec_arg(threads, arch);
    o.validate();
    qlift::EditReport r;
    auto run = [&]<class T>() -> py::array {
        qlift::QuatArray<T> out;
        {
            py::gil_scoped_release nogil;
            out = qlift::edit(view_of<T>(a), o, &r);
        }
        return to_numpy(std::move(out), a.rank2);
    };
    py::array out = a.dtype == DType::f32 ? run.template operator()<float>() : run.template operator()<double>();
    if (!return_report) return out;
    return py::make_tuple(out, py::dict("scheme"_a = std::string(qlift::scheme_name(r.scheme)), "levels"_a = r.levels,
                                        "clamped"_a = r.clamped));
}

// ---- resampling and features --------------------------------------------------------------

qlift::Interp interp_arg(const std::string& s) {
    const auto m = qlift::parse_interp(s);
    if (!m) throw qlift::InputError("method: " + s + " not in {slerp,squad,bezier}");
    return *m;
}

py::array resample(const py::handle& q, double rate_in, double rate_out, const std::string& method, int threads,
                   const std::optional<std::string>& arch) {
    const QuatArg a = quat_arg(q, "q");
    const qlift::Interp m = interp_arg(method);
    const qlift::Exec e = exec_arg(threads, arch);
    auto run = [&]<class T>() -> py::array {
        qlift::QuatArray<T> r;
        {
            py::gil_scoped_release nogil;
            r = qlift::resample(view_of<T>(a), rate_in, rate_out, m, e);
        }
        return to_numpy(std::move(r), a.rank2);
    };
    return a.dtype == DType::f32 ? run.template operator()<float>() : run.template operator()<double>();
}

py::tuple features(const py::handle& q, double rate, const std::optional<std::vector<std::string>>& joint_names,
                   const std::optional<std::vector<int>>& parents, const std::string& scheme, int levels,
                   double feature_rate, const std::string& method, const std::string& frame, bool all_statistics,
                   const std::optional<double>& window, const std::optional<double>& hop, int threads,
                   const std::optional<std::string>& arch) {
    const QuatArg a = quat_arg(q, "q");
    qlift::FeaturesOptions o;
    o.scheme = scheme_arg(scheme);
    o.levels = levels;
    o.rate = feature_rate;
    o.method = interp_arg(method);
    if (frame == "local") o.frame = qlift::JointFrame::local;
    else if (frame == "root") o.frame = qlift::JointFrame::root;
    else if (frame == "both") o.frame = qlift::JointFrame::both;
    else throw qlift::InputError("frame: " + frame + " not in {local,root,both}");
    o.all_statistics = all_statistics;
    if (window && !(*window > 0)) throw qlift::InputError("the window must be > 0 seconds");
    if (hop && !(*hop > 0)) throw qlift::InputError("the hop must be > 0 seconds");
    o.window = window.value_or(0);
    o.hop = hop.value_or(0);
    o.exec = exec_arg(threads, arch);
    const std::vector<std::string> names = joint_names.value_or(std::vector<std::string>{});
    const std::vector<int> pars = parents.value_or(std::vector<int>{});
    qlift::FeatureTable t;
    {
        py::gil_scoped_release nogil;
        t = a.dtype == DType::f32 ? qlift::features(view_of<float>(a), rate, names, pars, o)
                                  : qlift::features(view_of<double>(a), rate, names, pars, o);
    }
    const py::ssize_t rows = py::ssize_t(t.rows), cols = py::ssize_t(t.columns.size());
    py::array_t<float> values = owned(std::move(t.values), {rows, cols});
    std::vector<std::int64_t> se;
    for (std::size_t r = 0; r < t.rows; ++r) se.push_back(t.start_frame[r]), se.push_back(t.end_frame[r]);
    py::list columns;
    for (const auto& c : t.columns) columns.append(c);
    return py::make_tuple(values, columns, owned(std::move(se), {rows, 2}));
}

// ---- interpolation ------------------------------------------------------------------------

// Broadcasts quaternion arrays [..., 4] and a parameter array [...] against each other
// (numpy's rules), in float32 when every quaternion array is float32, else float64.
struct Broadcast {
    std::vector<py::array> quats;
    py::array t;
    py::tuple shape;  // of the result
    bool f32;
};

Broadcast broadcast(const std::vector<std::pair<py::object, const char*>>& quats, const py::object& t) {
    py::module_ np = py::module_::import("numpy");
    bool f32 = true;
    std::vector<py::array> qs;
    for (const auto& [obj, name] : quats) {
        py::array a = np.attr("asarray")(obj);
        if (a.ndim() < 1 || a.shape(a.ndim() - 1) != 4)
            throw qlift::InputError(std::string(name) + " has shape " + shape_text(a) + "; expected [..., 4] (w, x, y, z)");
        if (!a.dtype().is(py::dtype::of<float>())) f32 = false;
        qs.push_back(a);
    }
    const py::dtype dt = f32 ? py::dtype::of<float>() : py::dtype::of<double>();
    py::list lead;
    for (auto& a : qs) lead.append(py::tuple(a.attr("shape"))[py::slice(0, a.ndim() - 1, 1)]);
    py::array ta = np.attr("asarray")(t, dt);
    lead.append(ta.attr("shape"));
    py::tuple shape;
    try {
        shape = np.attr("broadcast_shapes")(*lead);
    } catch (py::error_already_set& e) {
        throw qlift::InputError("the arguments' shapes do not broadcast together: " + std::string(py::str(lead)));
    }
    Broadcast b{{}, {}, shape, f32};
    py::tuple qshape = shape + py::make_tuple(4);
    for (auto& a : qs)
        b.quats.push_back(np.attr("ascontiguousarray")(np.attr("broadcast_to")(np.attr("asarray")(a, dt), qshape)));
    b.t = np.attr("ascontiguousarray")(np.attr("broadcast_to")(ta, shape));
    return b;
}

template <class T, class F>
py::array interpolate(const Broadcast& b, F f) {
    std::vector<py::ssize_t> shape;
    for (auto s : b.shape) shape.push_back(s.cast<py::ssize_t>());
    shape.push_back(4);
    py::array_t<T> out(shape);
    const std::size_t n = std::size_t(b.t.size());
    std::vector<const T*> q;
    for (const auto& a : b.quats) q.push_back(static_cast<const T*>(a.data()));
    const T* t = static_cast<const T*>(b.t.data());
    T* o = out.mutable_data();
    {
        py::gil_scoped_release nogil;
        f(n, q, t, o);
    }
    return out;
}

py::array slerp(const py::object& a, const py::object& b, const py::object& t) {
    const Broadcast br = broadcast({{a, "a"}, {b, "b"}}, t);
    auto run = [](auto n, const auto& q, auto t, auto o) { qlift::slerp(n, q[0], q[1], t, o); };
    return br.f32 ? interpolate<float>(br, run) : interpolate<double>(br, run);
}

template <bool Squad>
py::array four_point(const py::object& q0, const py::object& q1, const py::object& s0, const py::object& s1,
                     const py::object& t) {
    const Broadcast br = broadcast({{q0, "q0"}, {q1, "q1"}, {s0, "s0"}, {s1, "s1"}}, t);
    auto run = [](auto n, const auto& q, auto t, auto o) {
        if constexpr (Squad) qlift::squad(n, q[0], q[1], q[2], q[3], t, o);
        else qlift::bezier(n, q[0], q[1], q[2], q[3], t, o);
    };
    return br.f32 ? interpolate<float>(br, run) : interpolate<double>(br, run);
}

py::array squad_controls(const py::object& keys) {
    py::module_ np = py::module_::import("numpy");
    py::array k = np.attr("asarray")(keys);
    if (k.ndim() != 2 || k.shape(1) != 4) throw qlift::InputError("keys has shape " + shape_text(k) + "; expected [n, 4]");
    auto run = [&]<class T>() -> py::array {
        py::array_t<T, py::array::c_style | py::array::forcecast> c(k);
        py::array_t<T> out({k.shape(0), py::ssize_t(4)});
        qlift::squad_controls(std::size_t(k.shape(0)), c.data(), out.mutable_data());
        return out;
    };
    return k.dtype().is(py::dtype::of<float>()) ? run.template operator()<float>() : run.template operator()<double>();
}

// ---- files --------------------------------------------------------------------------------

py::dict read_bvh(const std::filesystem::path& path) {
    qlift::BvhClip c;
    {
        py::gil_scoped_release nogil;
        c = qlift::read_bvh(path);
    }
    const auto f = py::ssize_t(c.frames), j = py::ssize_t(c.joints);
    return py::dict("rotations"_a = owned(std::move(c.rotations), {f, j, 4}),
                    "translations"_a = owned(std::move(c.translations), {f, j, 3}),
                    "offsets"_a = owned(std::move(c.offsets), {j, 3}),
                    "parents"_a = owned(std::vector<int>(c.parents), {j}), "joint_names"_a = c.joint_names,
                    "channels"_a = c.channels, "frame_rate"_a = c.frame_rate, "frames"_a = c.frames, "joints"_a = c.joints);
}

// ---- the clip codec ----------------------------------------------------------------------------

py::bytes compress(const py::array& rotations, const py::object& parents, const py::object& offsets,
                   const py::object& translations, const py::object& channels, double precision, double shell, double unit,
                   double max_angle, int threads, std::size_t block_frames) {
    qlift::check_threads(threads);
    const bool f32 = rotations.dtype().is(py::dtype::of<float>());
    if (!f32 && !rotations.dtype().is(py::dtype::of<double>()))
        throw qlift::InputError("rotations: expected float32 or float64 quaternions, got dtype " + std::string(py::str(rotations.dtype())));
    if (rotations.ndim() != 3 || rotations.shape(2) != 4)
        throw qlift::InputError("rotations: expected [frames, joints, 4], got " + shape_text(rotations));
    using Doubles = py::array_t<double, py::array::c_style | py::array::forcecast>;
    Doubles r = Doubles::ensure(rotations);
    qlift::ClipToCompress c;
    c.frames = std::size_t(rotations.shape(0));
    c.joints = std::size_t(rotations.shape(1));
    c.float64 = !f32;
    c.rotations = r.data();
    Doubles t, o;
    py::array_t<int, py::array::c_style | py::array::forcecast> pa;
    auto expect = [&](const py::array& a, const char* name, std::vector<py::ssize_t> shape) {
        bool ok = a.ndim() == py::ssize_t(shape.size());
        for (std::size_t i = 0; ok && i < shape.size(); ++i) ok = a.shape(py::ssize_t(i)) == shape[i];
        if (!ok) throw qlift::InputError(std::string(name) + ": expected the shape of " + shape_text(rotations) + "'s clip, got " + shape_text(a));
    };
    const auto F = py::ssize_t(c.frames), J = py::ssize_t(c.joints);
    if (!translations.is_none()) {
        t = Doubles::ensure(translations);
        if (!t) throw qlift::InputError("translations: expected a numeric array");
        expect(t, "translations", {F, J, 3});
        c.translations = t.data();
    }
    if (!offsets.is_none()) {
        o = Doubles::ensure(offsets);
        if (!o) throw qlift::InputError("offsets: expected a numeric array");
        expect(o, "offsets", {J, 3});
        c.offsets = o.data();
    }
    if (!parents.is_none()) {
        pa = py::array_t<int, py::array::c_style | py::array::forcecast>::ensure(parents);
        if (!pa) throw qlift::InputError("parents: expected an integer array");
        expect(pa, "parents", {J});
        c.parents = pa.data();
    }
    if (!channels.is_none()) c.channels = channels.cast<std::vector<std::vector<std::string>>>();
    std::vector<std::uint8_t> bytes;
    {
        py::gil_scoped_release nogil;
        bytes = qlift::compress_clip(c, {precision, shell, unit, max_angle}, threads, nullptr, block_frames);
    }
    return py::bytes(reinterpret_cast<const char*>(bytes.data()), bytes.size());
}

py::dict decompress(const py::bytes& stream) {
    const std::string_view v = stream;
    qlift::DecompressedClip d;
    {
        py::gil_scoped_release nogil;
        d = qlift::decompress_clip({reinterpret_cast<const std::uint8_t*>(v.data()), v.size()});
    }
    const auto f = py::ssize_t(d.frames), j = py::ssize_t(d.joints);
    py::object rot;
    if (d.float64) rot = owned(std::move(d.rotations), {f, j, 4});
    else rot = owned(std::vector<float>(d.rotations.begin(), d.rotations.end()), {f, j, 4});
    return py::dict("rotations"_a = rot, "translations"_a = owned(std::move(d.translations), {f, j, 3}), "frames"_a = d.frames,
                    "joints"_a = d.joints, "precision"_a = d.bound.precision_cm, "shell"_a = d.bound.shell_cm,
                    "unit"_a = d.bound.unit_cm, "max_angle"_a = d.bound.max_angle_deg);
}

py::dict info_dict(const qlift::ClipInfo& i) {
    py::dict d("name"_a = i.name, "frames"_a = i.frames, "joints"_a = i.joints,
               "precision"_a = i.precision == qlift::Precision::f32 ? "float32" : "float64", "frame_rate"_a = i.frame_rate);
    if (i.has_decomposition)
        d["decomposition"] = py::dict("scheme"_a = std::string(qlift::scheme_name(i.scheme)), "levels"_a = i.levels);
    else d["decomposition"] = py::none();
    if (i.compressed) {
        const qlift::ClipBound& b = i.bound;
        d["compressed"] = py::dict("stored_bytes"_a = i.stored_bytes,
                                   "bound"_a = b.max_angle_deg > 0 ? "angle" : "shell",
                                   "precision_cm"_a = b.precision_cm, "shell_cm"_a = b.shell_cm, "unit_cm"_a = b.unit_cm,
                                   "max_angle_deg"_a = b.max_angle_deg);
    } else {
        d["compressed"] = py::none();
    }
    return d;
}

struct PyArchive {
    std::optional<qlift::Archive> reader;
    std::optional<qlift::ArchiveOutput> writer;
    std::filesystem::path path;

    qlift::Archive& r() {
        if (!reader) throw qlift::InputError(path.string() + ": opened for writing (mode 'w'), not reading");
        return *reader;
    }
    qlift::ArchiveOutput& w() {
        if (!writer) throw qlift::InputError(path.string() + ": opened for reading (mode 'r'), or already committed");
        return *writer;
    }
};

PyArchive open_archive(const std::filesystem::path& path, const std::string& mode, bool overwrite) {
    PyArchive a;
    a.path = path;
    if (mode == "r") a.reader.emplace(path);
    else if (mode == "w") a.writer.emplace(path, overwrite);
    else throw qlift::InputError("mode: unknown mode '" + mode + "' (expected 'r' or 'w')");
    return a;
}

py::array archive_rotations(PyArchive& a, const std::string& clip) {
    qlift::Archive& r = a.r();
    if (r.info(clip).precision == qlift::Precision::f32) {
        qlift::QuatArray<float> q;
        {
            py::gil_scoped_release nogil;
            q = r.rotations<float>(clip);
        }
        return to_numpy(std::move(q), false);
    }
    qlift::QuatArray<double> q;
    {
        py::gil_scoped_release nogil;
        q = r.rotations<double>(clip);
    }
    return to_numpy(std::move(q), false);
}

PyDecomposition archive_decomposition(PyArchive& a, const std::string& clip) {
    qlift::Archive& r = a.r();
    if (r.info(clip).precision == qlift::Precision::f32) return to_python(r.decomposition<float>(clip), false);
    return to_python(r.decomposition<double>(clip), false);
}

py::array archive_dataset(PyArchive& a, const std::string& clip, const std::string& name) {
    std::vector<std::size_t> shape;
    std::vector<double> v = a.r().dataset(clip, name, &shape);
    std::vector<py::ssize_t> s(shape.begin(), shape.end());
    return owned(std::move(v), s);
}

qlift::Precision precision_arg(const std::optional<std::string>& p, DType dt) {
    if (!p) return dt == DType::f32 ? qlift::Precision::f32 : qlift::Precision::f64;
    if (*p == "float32" || *p == "float") return qlift::Precision::f32;
    if (*p == "float64" || *p == "double") return qlift::Precision::f64;
    throw qlift::InputError("precision: unknown precision '" + *p + "' (expected float32 or float64)");
}

void archive_add_clip(PyArchive& a, const std::string& clip, const py::handle& rotations, double frame_rate,
                      const std::optional<std::string>& precision, const std::vector<std::string>& joint_names,
                      const std::vector<int>& parents) {
    const QuatArg q = quat_arg(rotations, "rotations");
    qlift::ArchiveOutput& w = a.w();
    const qlift::Precision p = precision_arg(precision, q.dtype);
    py::gil_scoped_release nogil;
    if (q.dtype == DType::f32) w.add_clip<float>(clip, view_of<float>(q), frame_rate, p, joint_names, parents);
    else w.add_clip<double>(clip, view_of<double>(q), frame_rate, p, joint_names, parents);
}

void archive_add_decomposition(PyArchive& a, const std::string& clip, PyDecomposition& d,
                               const std::optional<std::string>& precision) {
    const DecArgs args = dec_args(d);
    qlift::ArchiveOutput& w = a.w();
    const qlift::Precision p = precision_arg(precision, args.coarse.dtype);
    if (args.coarse.dtype == DType::f32) w.add_decomposition<float>(clip, dec_view<float>(d, args), p);
    else w.add_decomposition<double>(clip, dec_view<double>(d, args), p);
}

py::dict archive_job(qlift::ArchiveOperation op, const std::filesystem::path& in, const std::filesystem::path& out,
                     const std::string& scheme, int levels, const qlift::DenoiseOptions& d, const std::string& compression,
                     bool overwrite, bool renormalize, const std::vector<std::string>& clips, std::size_t block_frames,
                     int threads, const std::optional<std::string>& arch, bool rotations_only = false) {
    qlift::ArchiveJob j;
    j.rotations_only = rotations_only;
    j.op = op;
    j.in = in;
    j.out = out;
    j.options = d;  // the method and its fields (denoise_args)
    if (op != qlift::ArchiveOperation::reconstruct) j.options.scheme = scheme_arg(scheme);
    j.options.levels = levels;
    j.options.renormalize = renormalize;
    j.options.exec = exec_arg(threads, arch);
    if (op == qlift::ArchiveOperation::denoise) j.options.validate();
    j.compression = compression_arg(compression);
    j.overwrite = overwrite;
    j.clips = clips;
    j.block_frames = block_frames;
    qlift::ArchiveJobResult r;
    {
        py::gil_scoped_release nogil;
        r = qlift::run_archive_job(j);
    }
    return py::dict("clips"_a = r.clips, "off_unit"_a = r.off_unit, "mean_change"_a = r.mean_change,
                    "max_change"_a = r.max_change, "noise"_a = r.noise, "fault_samples"_a = r.fault_samples,
                    "max_fault"_a = r.max_fault, "position_noise"_a = r.position_noise);
}

}  // namespace

PYBIND11_MODULE(qlift, m) {
    m.doc() =
        "qlift: multi-resolution analysis of motion-capture rotations with the quaternion lifting scheme.\n\n"
        "Arrays are numpy arrays of unit quaternions (w, x, y, z), [frames, joints, 4] or [frames, 4], float32 or\n"
        "float64, any strides; results keep the dtype and rank. Bad input raises ValueError, file problems OSError,\n"
        "with one-line messages that name options by their keywords. The GIL is released while the engine computes.";
    m.attr("__version__") = qlift::version;

    py::register_exception_translator([](std::exception_ptr p) {
        try {
            if (p) std::rethrow_exception(p);
        } catch (const qlift::InputError& e) {
            // OptionError and hints: the API's option names are the keywords (shifts, strict).
            PyErr_SetString(PyExc_ValueError, e.what());
        } catch (const qlift::OutputExists& e) {
            // The library's structured "exists", phrased with the keyword that replaces it.
            const std::string path = e.path.string();
            const std::string line =
                !e.replaceable ? path + ": exists and " + e.why + ": never replaced, even with overwrite"
                               : path + ": " + (e.why.empty() ? std::string("exists") : e.why) + " (overwrite replaces it)";
            PyErr_SetString(PyExc_OSError, line.c_str());
        } catch (const qlift::FileError& e) {
            PyErr_SetString(PyExc_OSError, e.what());
        } catch (const qlift::OutOfMemory& e) {
            PyErr_SetString(PyExc_MemoryError, e.what());
        }
    });

    add_decomposition(m);
    m.def("denoise", &denoise, "q"_a, "method"_a = "automatic", "scheme"_a = "linear", "levels"_a = py::none(),
          "zero"_a = py::none(), "mode"_a = py::none(), "rule"_a = py::none(), "tau"_a = py::none(),
          "shifts"_a = py::none(), "renormalize"_a = false, "threads"_a = 0, "arch"_a = py::none(),
          "return_report"_a = false, "faults"_a = py::none(),
          "Denoises as `qlift denoise` does; bitwise the command's result for the same input, options and architecture.\n"
          "method: 'automatic' (the default, `qlift denoise IN OUT`: soft thresholds by SURE, 1 shift (4 at the ends), linear scheme,\n"
          "  levels min(5, what the signal allows)); 'threshold' (each detail's rotation angle shrunk: mode 'hard' or\n"
          "  'soft' (default), rule 'universal', 'sure' (default) or 'bayes', or tau: a fixed threshold in RADIANS\n"
          "  (the command's tau is degrees); shifts: cycle spinning over 1 to 2**levels shifts, default 1, and 4 at the ends but with tau); 'zero' (the\n"
          "  paper's, section VI: the details of the finest `zero` levels (default 2) reset to the identity; needs levels).\n"
          "  Like the CLI, giving zero= selects 'zero', giving mode/rule/tau/shifts selects 'threshold'.\n"
          "faults: 'off', 'detect' or 'repair' (capture faults found from the estimated noise before the thresholds and,\n"
          "  with repair, replaced by a smooth curve through their neighbours); None: 'repair' for 'automatic', 'off' else.\n"
          "levels: None = the default for thresholds. Returns an array of q's shape and dtype; with return_report=True\n"
          "a tuple (array, report) where report is a dict: scheme, levels (those used), noise (the estimated noise per\n"
          "joint, radians per axis; empty for 'zero'), mean_noise (what `qlift denoise` prints as estimated noise),\n"
          "faults (a list of dicts joint, first, last (frames, inclusive), angle (the largest repair, radians)),\n"
          "fault_samples (their samples) and max_fault (radians).\n"
          "Raises ValueError with the CLI's message for a bad option, shape, dtype, non-unit quaternion or too many levels.");
    m.def("edit", &edit, "q"_a, "gains"_a = std::map<int, double>{}, "scheme"_a = "linear", "levels"_a = py::none(),
          "joints"_a = py::none(), "renormalize"_a = false, "threads"_a = 0, "arch"_a = py::none(),
          "return_report"_a = false, "coarse_gain"_a = 1.0,
          "Multi-resolution editing as `qlift edit` does it; bitwise the command's result for the same input, options\n"
          "and architecture. gains: {level: gain}, level 1 the finest: every detail of that level has its rotation angle\n"
          "scaled about its own axis by the gain (> 1 enhances, < 1 calms, 0 resets the level as denoise(method='zero')\n"
          "does; an angle scaled past 180 degrees is clamped there and counted). Levels not given keep gain 1.\n"
          "levels: None = the coarsest level given a gain. joints: the joint indices the gains apply to (None: every\n"
          "joint); a joint whose gains are all 1 comes back bit for bit. coarse_gain: the coarse signal's motion at\n"
          "`levels` (each coarse sample's rotation away from the joint's mean orientation over the clip) scaled about\n"
          "its own axis (1: unchanged, 0: the coarse signal held at the mean pose; clamped at 180 degrees and\n"
          "counted as the details are). Returns an array of q's shape and dtype; with\n"
          "return_report=True a tuple (array, {scheme, levels, clamped}).\n"
          "Raises ValueError with the CLI's message for a bad gain, level, joint, shape, dtype or non-unit quaternion.");
    m.def("resample", &resample, "q"_a, "rate_in"_a, "rate_out"_a, "method"_a = "squad", "threads"_a = 0,
          "arch"_a = py::none(),
          "The signal q (frames at rate_in Hz) at rate_out Hz with the paper's curves: method 'slerp', 'squad' (the\n"
          "default) or 'bezier'; floor((frames - 1) rate_out / rate_in) + 1 frames, bitwise what `qlift resample` writes\n"
          "for the rotations. Returns an array of q's rank and dtype. Raises ValueError for a rate that is not > 0.");
    m.def("features", &features, "q"_a, "rate"_a, "joint_names"_a = py::none(), "parents"_a = py::none(),
          "scheme"_a = "haar", "levels"_a = 3, "feature_rate"_a = 30.0, "method"_a = "squad", "frame"_a = "both",
          "all_statistics"_a = false, "window"_a = py::none(), "hop"_a = py::none(), "threads"_a = 0,
          "arch"_a = py::none(),
          "Recognition features of one clip (q at `rate` Hz), as `qlift features` computes them (README \"Features\"):\n"
          "resampled to feature_rate Hz, decomposed (scheme, levels), statistics per joint and level. frame: 'local',\n"
          "'root' or 'both' (the default; root and both need parents, -1 for a root); joint_names name the columns\n"
          "(default joint<i>); all_statistics: every statistic instead of the default set; window, hop: seconds, one row\n"
          "per window. Returns (values [rows, columns] float32, column names, frames [rows, 2] int64: the input frames\n"
          "[start, end) of each row) — bitwise the command's rows.");
    m.def("slerp", &slerp, "a"_a, "b"_a, "t"_a,
          "Spherical linear interpolation along the shortest arc, element by element: a, b [..., 4], t [...],\n"
          "broadcast together (numpy rules). float32 if a and b are, else float64.");
    m.def("squad", &four_point<true>, "q0"_a, "q1"_a, "s0"_a, "s1"_a, "t"_a,
          "Shoemake's squad(q0, q1, s0, s1, t) = slerp(slerp(q0, q1, t), slerp(s0, s1, t), 2t(1-t)), broadcast.");
    m.def("bezier", &four_point<false>, "q0"_a, "q1"_a, "s0"_a, "s1"_a, "t"_a,
          "The Bezier curve through control points q0, s0, s1, q1 (De Casteljau with slerp), broadcast.");
    m.def("squad_controls", &squad_controls, "keys"_a,
          "squad's control points s_i of keys [n, 4] (the ends are the keys themselves).");
    m.def("release_memory", &qlift::release_cached_memory,
          "Returns the large buffers qlift keeps for reuse (at most six, each about one signal's size, 512 MiB in all,\n"
          "kept so that repeated calls cause no page faults) to the system; the number of bytes released.");
    m.def("cached_memory", &qlift::cached_memory,
          "The bytes of the large buffers qlift keeps for reuse now (at most cached_memory_limit).");
    m.attr("cached_memory_limit") = qlift::kept_memory_limit;
    m.def("set_memory_limit", &qlift::set_cached_memory_limit, "bytes"_a,
          "Sets the most memory the kept buffers may hold (default cached_memory_limit = 512 MiB; a round trip of a\n"
          "signal of B bytes uses about 3 B of them), releasing those beyond it; returns the old limit.");
    m.def("read_bvh", &read_bvh, "path"_a,
          "Reads a BVH file into a dict: rotations [frames, joints, 4] (local, w x y z), translations [frames, joints, 3],\n"
          "offsets [joints, 3], parents [joints] (-1 for a root), joint_names, channels, frame_rate (Hz), frames, joints.\n"
          "Raises OSError naming the file and line for a malformed file.");

    m.def("compress", &compress, "rotations"_a, py::kw_only(), "parents"_a = py::none(), "offsets"_a = py::none(),
          "translations"_a = py::none(), "channels"_a = py::none(), "precision"_a = 0.01, "shell"_a = 3.0, "unit"_a = 1.0,
          "max_angle"_a = 0.0, "threads"_a = 0, "block_frames"_a = 0,
          "Compresses one clip, fields as qlift.read_bvh returns them, into bytes (the stream qlift compress stores).\n"
          "Every joint and frame decodes within the bound: precision (cm) of the object-space displacement of three\n"
          "vertices at shell (cm) along each joint's axes, through the hierarchy (parents, offsets, translations;\n"
          "a joint's position channels replace its offset's components); unit: cm per offset unit. max_angle > 0\n"
          "bounds each local rotation's angle (degrees) instead, translations within precision. The bytes do not\n"
          "depend on threads. block_frames: frames per independently decoded block (a power of two, 2..4096;\n"
          "0: 256). Raises ValueError for bad input.");
    m.def("decompress", &decompress, "stream"_a,
          "Decodes qlift.compress's bytes: a dict with rotations [frames, joints, 4] (the dtype compressed),\n"
          "translations [frames, joints, 3] (float64), frames, joints and the bound (precision, shell, unit,\n"
          "max_angle). Raises ValueError for a corrupt, truncated or unknown stream.");

    py::class_<PyArchive>(m, "Archive", "A qlift archive (HDF5), opened by qlift.open().")
        .def("clips", [](PyArchive& a) { return a.r().clips(); }, "Clip names, sorted.")
        .def("info", [](PyArchive& a, const std::string& c) { return info_dict(a.r().info(c)); }, "clip"_a,
             "frames, joints, precision, frame_rate, decomposition (scheme, levels, or None) and compressed (the\n"
             "stream's stored_bytes and bound, or None) of a clip.")
        .def("rotations", &archive_rotations, "clip"_a, "The clip's rotations [frames, joints, 4] in the stored precision.")
        .def("decomposition", &archive_decomposition, "clip"_a, "The clip's stored decomposition (its wavelet group).")
        .def("has_dataset", [](PyArchive& a, const std::string& c, const std::string& n) { return a.r().has_dataset(c, n); },
             "clip"_a, "name"_a, "Whether the clip has this dataset.")
        .def("dataset", &archive_dataset, "clip"_a, "name"_a, "A numeric dataset of the clip, as float64.")
        .def("strings", [](PyArchive& a, const std::string& c, const std::string& n) { return a.r().strings(c, n); },
             "clip"_a, "name"_a, "A string dataset of the clip (joint_names, channels).")
        .def("add_clip", &archive_add_clip, "clip"_a, "rotations"_a, "frame_rate"_a, "precision"_a = py::none(),
             "joint_names"_a = std::vector<std::string>{}, "parents"_a = std::vector<int>{},
             "Writes a new clip (mode 'w'); precision 'float32' or 'float64' (default: the array's). joint_names as\n"
             "import takes them (not empty, no control character, UTF-8, each once) and parents each -1 or an earlier\n"
             "joint's index, else ValueError naming the joint.")
        .def("add_decomposition", &archive_add_decomposition, "clip"_a, "dec"_a, "precision"_a = py::none(),
             "Writes a clip's decomposition as its wavelet group (mode 'w').")
        .def("copy_clip", [](PyArchive& a, PyArchive& from, const std::string& c) { a.w().copy_clip(from.r(), c); },
             "source"_a, "clip"_a, "Copies a clip of another (read) archive as is (mode 'w').")
        .def("commit", [](PyArchive& a) {
            a.w().commit();
            a.writer.reset();
        }, "Makes the written archive appear at its path (mode 'w'); without it nothing is left.")
        .def("close", [](PyArchive& a) {
            a.reader.reset();
            a.writer.reset();  // uncommitted: removes the temporary
        }, "Closes the archive; an uncommitted written archive is discarded.")
        .def("__enter__", [](py::object self) { return self; })
        .def("__exit__", [](PyArchive& a, py::object type, py::object, py::object) {
            if (type.is_none() && a.writer) {
                a.writer->commit();
            }
            a.reader.reset();
            a.writer.reset();
            return false;
        })
        .def_property_readonly("path", [](const PyArchive& a) { return a.path; });

    m.def("open", &open_archive, "path"_a, "mode"_a = "r", "overwrite"_a = false,
          "Opens a qlift archive: mode 'r' reads (OSError if missing or not a qlift archive), mode 'w' writes a new one\n"
          "atomically (it appears on commit(), or on leaving a `with` block without an exception). h5py reads every\n"
          "archive as is too.");

    auto job = [&](const char* name, qlift::ArchiveOperation op, const char* doc) {
        m.def(name,
              [op](const std::filesystem::path& in, const std::filesystem::path& out, const std::string& scheme, int levels,
                   const std::string& compression, bool overwrite, bool renormalize, const std::vector<std::string>& clips,
                   std::size_t block_frames, int threads, const std::optional<std::string>& arch) {
                  return archive_job(op, in, out, scheme, levels, qlift::DenoiseOptions{}, compression, overwrite, renormalize,
                                     clips, block_frames, threads, arch);
              },
              "input"_a, "output"_a, "scheme"_a = "linear", "levels"_a = 4, "compression"_a = "", "overwrite"_a = false,
              "renormalize"_a = false, "clips"_a = std::vector<std::string>{}, "block_frames"_a = 0, "threads"_a = 0,
              "arch"_a = py::none(), doc);
    };
    job("decompose_archive", qlift::ArchiveOperation::decompose,
        "`qlift decompose` in one call: writes each selected clip's decomposition into a new archive.\n"
        "compression: as the command's ('none', 'deflate', 'deflate:N'; '' keeps the input's layout).\n"
        "Returns a summary dict.");
    job("reconstruct_archive", qlift::ArchiveOperation::reconstruct,
        "`qlift reconstruct` in one call (scheme and levels are the stored ones; `scheme`, `levels` are ignored).\n"
        "Returns a summary dict.");
    m.def("denoise_archive",
          [](const std::filesystem::path& in, const std::filesystem::path& out, const std::string& method,
             const std::string& scheme, const std::optional<int>& levels, const std::optional<int>& zero,
             const std::optional<std::string>& mode, const std::optional<std::string>& rule,
             const std::optional<double>& tau, const std::optional<int>& shifts, const std::string& compression,
             bool overwrite, bool renormalize, const std::vector<std::string>& clips, std::size_t block_frames,
             int threads, const std::optional<std::string>& arch, const std::optional<std::string>& faults,
             bool rotations_only) {
              const qlift::DenoiseOptions d = denoise_args(method, zero, mode, rule, tau, shifts, faults);
              if (levels && *levels == 0) throw qlift::InputError("levels: 0 is out of range; expected 1 to 64");
              return archive_job(qlift::ArchiveOperation::denoise, in, out, scheme, levels.value_or(0), d, compression,
                                 overwrite, renormalize, clips, block_frames, threads, arch, rotations_only);
          },
          "input"_a, "output"_a, "method"_a = "automatic", "scheme"_a = "linear", "levels"_a = py::none(),
          "zero"_a = py::none(), "mode"_a = py::none(), "rule"_a = py::none(), "tau"_a = py::none(),
          "shifts"_a = py::none(), "compression"_a = "", "overwrite"_a = false, "renormalize"_a = false,
          "clips"_a = std::vector<std::string>{}, "block_frames"_a = 0, "threads"_a = 0, "arch"_a = py::none(),
          "faults"_a = py::none(), "rotations_only"_a = false,
          "`qlift denoise` in one call, with denoise()'s methods and options (tau in radians); compression as\n"
          "the command's. The threshold methods also denoise each joint's position channels (translations)\n"
          "unless rotations_only=True. Returns a summary dict (clips, off_unit, mean_change,\n"
          "max_change in radians, noise: the estimated noise per axis in radians, mean over the joints of every\n"
          "clip; 0 for method zero; fault_samples and max_fault: the faults found, as denoise()'s faults=;\n"
          "position_noise: the position channels' estimated noise per axis in the archive's units, 0: none).");

    m.def("compress_archive",
          [](const std::filesystem::path& in, const std::filesystem::path& out, double precision, double shell,
             const py::object& unit, const std::optional<double>& max_angle, bool overwrite,
             const std::vector<std::string>& clips, std::size_t block_frames, int threads) {
              qlift::CompressJob j;
              j.in = in;
              j.out = out;
              if (max_angle && !(*max_angle > 0)) throw qlift::InputError("max_angle: " + std::to_string(*max_angle) + " is not a number of degrees > 0");
              j.bound.precision_cm = precision;
              j.bound.shell_cm = shell;
              j.bound.max_angle_deg = max_angle.value_or(0);
              if (py::isinstance<py::str>(unit)) {
                  const std::string u = unit.cast<std::string>();
                  const std::optional<double> cm = qlift::unit_cm(u);
                  if (!cm) throw qlift::InputError("unit: unknown unit '" + u + "' (expected cm, mm, m, in or a number of cm)");
                  j.bound.unit_cm = *cm;
              } else {
                  j.bound.unit_cm = unit.cast<double>();
              }
              j.overwrite = overwrite;
              j.clips = clips;
              j.block_frames = block_frames;
              qlift::check_threads(threads);
              j.threads = threads;
              qlift::CompressJobResult r;
              {
                  py::gil_scoped_release nogil;
                  r = qlift::compress_archive(j);
              }
              return py::dict("clips"_a = r.clips, "frames"_a = r.frames, "stored_bytes"_a = r.stored_bytes,
                              "float32_bytes"_a = r.float32_bytes, "input_bytes"_a = r.input_bytes,
                              "max_error_cm"_a = r.max_error_cm, "max_angle_deg"_a = r.max_angle_deg);
          },
          "input"_a, "output"_a, "precision"_a, "shell"_a = 3.0, "unit"_a = py::str("cm"), "max_angle"_a = py::none(),
          "overwrite"_a = false, "clips"_a = std::vector<std::string>{}, "block_frames"_a = 0, "threads"_a = 0,
          "`qlift compress` in one call: each clip's rotations and translations as one compressed stream within the\n"
          "bound on every joint and frame (precision and shell in cm; unit: 'cm', 'mm', 'm', 'in' or cm per unit of\n"
          "the clips' offsets; max_angle: a local-rotation bound in degrees instead of the shell bound). The same\n"
          "bytes as the command for any threads. Returns a summary dict (clips, frames, stored_bytes, float32_bytes,\n"
          "input_bytes, max_error_cm, max_angle_deg: the largest errors the encoder measured).");
    m.def("decompress_archive",
          [](const std::filesystem::path& in, const std::filesystem::path& out, const std::string& compression,
             bool overwrite, const std::vector<std::string>& clips, std::size_t block_frames, int threads) {
              qlift::DecompressJob j;
              j.block_frames = block_frames;
              j.in = in;
              j.out = out;
              j.compression = compression_arg(compression);
              j.overwrite = overwrite;
              j.clips = clips;
              qlift::check_threads(threads);
              j.threads = threads;
              qlift::DecompressJobResult r;
              {
                  py::gil_scoped_release nogil;
                  r = qlift::decompress_archive(j);
              }
              return py::dict("clips"_a = r.clips, "decoded"_a = r.decoded);
          },
          "input"_a, "output"_a, "compression"_a = "", "overwrite"_a = false, "clips"_a = std::vector<std::string>{},
          "block_frames"_a = 0, "threads"_a = 0,
          "`qlift decompress` in one call: each compressed clip as an ordinary one (rotations in the stream's dtype,\n"
          "translations float64, bit for bit what Archive.rotations / dataset read); other clips copied. Returns a\n"
          "summary dict (clips, decoded).");

    add_archive_jobs(m);  // import_bvh, export_bvh (python/archive_jobs.cpp)
}
