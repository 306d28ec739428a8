// qlift.import_bvh and qlift.export_bvh: the public API's BVH jobs (engine/api/jobs.hpp) from
// Python, with a progress callback and Ctrl-C. The job runs on its own thread, the GIL released;
// the calling thread looks for signals every 50 ms and, on one (KeyboardInterrupt) or on an
// exception from the callback, raises the job's CancelFlag: the job stops after the file in
// progress, leaves nothing, and the Python exception is raised.

#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <chrono>
#include <exception>
#include <future>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "engine/api/qlift.hpp"
#include "python/archive_jobs.hpp"
#include "python/arrays.hpp"

namespace py = pybind11;
using namespace pybind11::literals;

namespace {

// Calls `progress(dict)` per clip (with the GIL), collects skipped files' messages.
class Observer : public qlift::JobObserver {
public:
    Observer(py::object progress, qlift::CancelFlag& cancel) : progress_(std::move(progress)), cancel_(cancel) {}
    void clip_done(const qlift::JobClip& c) override {
        if (progress_.is_none() || cancel_.requested()) return;
        py::gil_scoped_acquire gil;
        try {
            progress_(py::dict("clip"_a = c.clip, "file"_a = c.file.string(), "skipped"_a = c.skipped,
                               "frames"_a = c.frames, "joints"_a = c.joints, "frame_rate"_a = c.frame_rate));
        } catch (py::error_already_set&) {
            fail(std::current_exception());
        }
    }
    using qlift::JobObserver::skipped;  // the Phrase overload calls this one with the API's names
    void skipped(const std::filesystem::path&, const std::string& message) override {
        const std::lock_guard<std::mutex> lock(mutex_);
        skipped_.push_back(message);
    }
    /// A Python exception to raise instead of the job's result; cancels the job.
    void fail(std::exception_ptr e) {
        {
            const std::lock_guard<std::mutex> lock(mutex_);
            if (!error_) error_ = e;
        }
        cancel_.request();
    }
    std::exception_ptr error() {
        const std::lock_guard<std::mutex> lock(mutex_);
        return error_;
    }
    std::vector<std::string> skipped_files() {
        const std::lock_guard<std::mutex> lock(mutex_);
        return skipped_;
    }

private:
    py::object progress_;
    qlift::CancelFlag& cancel_;
    std::mutex mutex_;
    std::exception_ptr error_;
    std::vector<std::string> skipped_;
};

// Runs job(control) on a thread; the caller (holding the GIL) waits with the GIL released and
// checks for signals between waits. Returns the job's result or raises its (or Python's) error.
template <class F>
auto run_interruptible(const py::object& progress, F&& job) {
    qlift::CancelFlag cancel;
    Observer observer(progress, cancel);
    qlift::JobControl control;
    control.observer = &observer;
    control.cancel = &cancel;
    using R = decltype(job(control));
    std::packaged_task<R()> task([&] { return job(control); });
    std::future<R> done = task.get_future();
    std::thread worker(std::move(task));
    for (;;) {
        std::future_status s;
        {
            py::gil_scoped_release nogil;
            s = done.wait_for(std::chrono::milliseconds(50));
        }
        if (s == std::future_status::ready) break;
        if (!cancel.requested() && PyErr_CheckSignals() != 0) {  // KeyboardInterrupt, or a handler's exception
            try {
                throw py::error_already_set();
            } catch (py::error_already_set&) {
                observer.fail(std::current_exception());
            }
        }
    }
    worker.join();
    if (std::exception_ptr e = observer.error()) std::rethrow_exception(e);
    return std::make_pair(done.get(), observer.skipped_files());  // the job's own exception, if any
}

}  // namespace

void add_archive_jobs(py::module_& m) {
    m.def(
        "import_bvh",
        [](const std::vector<std::filesystem::path>& inputs, const std::filesystem::path& output,
           const std::string& precision, const std::string& compression, bool overwrite, bool strict,
           std::uint64_t max_bvh_bytes, int threads, const py::object& progress) {
            qlift::ImportJob j;
            j.inputs = inputs;
            j.out = output;
            if (precision != "float" && precision != "double")
                throw qlift::InputError("precision: " + precision + " not in {float,double}");
            j.precision = precision == "float" ? qlift::Precision::f32 : qlift::Precision::f64;
            j.compression = qlift_python::compression_arg(compression).value_or(qlift::Compression::none());
            j.overwrite = overwrite;
            j.strict = strict;
            j.max_bvh_bytes = max_bvh_bytes;
            qlift::check_threads(threads);
            j.threads = threads;
            auto [r, skipped] = run_interruptible(progress, [&](const qlift::JobControl& c) { return qlift::import_bvh(j, c); });
            return py::dict("clips"_a = r.clips, "skipped"_a = r.skipped, "frames"_a = r.frames,
                            "max_joints"_a = r.max_joints, "skipped_files"_a = skipped);
        },
        "inputs"_a, "output"_a, "precision"_a = "float", "compression"_a = "", "overwrite"_a = false, "strict"_a = false,
        "max_bvh_bytes"_a = std::uint64_t(1) << 30, "threads"_a = 0, "progress"_a = py::none(),
        "`qlift import` in one call: BVH files, and folders searched for *.bvh, into a new archive (one clip per\n"
        "file). A file that cannot be read is skipped (its one-line message in the summary's skipped_files) unless\n"
        "strict. progress: called with a dict per file (clip, file, skipped, frames, joints, frame_rate). Ctrl-C (or\n"
        "an exception from progress) stops the job after the file in progress, leaving nothing. Returns a summary dict.");
    m.def(
        "export_bvh",
        [](const std::filesystem::path& input, const std::filesystem::path& output_dir, const std::vector<std::string>& clips,
           bool overwrite, std::size_t block_frames, int threads, const py::object& progress) {
            qlift::ExportJob j;
            j.in = input;
            j.out_dir = output_dir;
            j.clips = clips;
            j.overwrite = overwrite;
            j.block_frames = block_frames;
            qlift::check_threads(threads);
            j.threads = threads;
            auto [r, skipped] = run_interruptible(progress, [&](const qlift::JobControl& c) { return qlift::export_bvh(j, c); });
            return py::dict("clips"_a = r.clips);
        },
        "input"_a, "output_dir"_a, "clips"_a = std::vector<std::string>{}, "overwrite"_a = false, "block_frames"_a = 0,
        "threads"_a = 0, "progress"_a = py::none(),
        "`qlift export` in one call: each selected clip as <output_dir>/<clip>.bvh with its original hierarchy; the\n"
        "whole set appears or nothing does. progress and Ctrl-C as import_bvh. Returns a summary dict.");
}
