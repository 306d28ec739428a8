#include "cli/common.hpp"

#include <unistd.h>

#include <memory>
#include <set>

#include <tbb/info.h>
#include <tbb/parallel_pipeline.h>
#include <tbb/task_arena.h>

namespace qlift::cli {

std::string where(const fs::path& file, const std::string& clip) {
    return file.string() + ": clip '" + clip + "'";
}

std::vector<std::string> selected_clips(const io::ArchiveReader& in, const Selection& sel) {
    const std::vector<std::string> all = in.clips();
    if (sel.clips.empty()) {
        if (all.empty()) throw UserError(in.path().string() + ": the archive holds no clips");
        return all;
    }
    const std::set<std::string> have(all.begin(), all.end());
    for (const auto& c : sel.clips)
        if (!have.count(c)) {
            std::string names;
            for (const auto& a : all) {
                if (!names.empty()) names += ", ";
                names += a;
            }
            throw UserError(in.path().string() + ": no clip '" + c + "' (clips: " + (names.empty() ? "none" : names) + ")");
        }
    return sel.clips;
}

Exec resolve(const ExecOptions& o) {
    Exec e;
    e.threads = o.threads;
    if (o.arch.empty()) {
        try {
            e.arch = default_arch();
        } catch (const std::invalid_argument& err) {
            throw UserError(err.what());
        }
        return e;
    }
    e.arch = parse_arch(o.arch);
    if (!e.arch) throw UserError("unknown --arch '" + o.arch + "' (expected scalar, sse4.2, avx2 or avx512)");
    if (!arch_supported(*e.arch))
        throw UserError("--arch " + o.arch + ": this CPU does not support it (best: " + std::string(arch_name(best_arch())) + ")");
    return e;
}

int thread_count(int requested) {
    return requested > 0 ? requested : tbb::info::default_concurrency();
}

void check_room(const fs::path& out, const std::vector<fs::path>& inputs, double factor) {
    std::error_code ec;
    double needed = 0;
    for (const auto& in : inputs) {
        const auto size = fs::file_size(in, ec);
        if (!ec) needed += double(size);
    }
    needed *= factor;
    const fs::path dir = out.has_parent_path() ? out.parent_path() : fs::path(".");
    const fs::space_info room = fs::space(dir, ec);
    if (ec || double(room.available) >= needed) return;
    auto gb = [](double b) {
        char buf[32];
        if (b >= 1e9) std::snprintf(buf, sizeof buf, "%.2f GB", b / 1e9);
        else std::snprintf(buf, sizeof buf, "%.1f MB", b / 1e6);
        return std::string(buf);
    };
    throw UserError(out.string() + ": its folder has " + gb(double(room.available)) + " free, and this output needs about " +
                    gb(needed) + " (an estimate from the input's size); free some space or write it elsewhere");
}

Scheme scheme_or_throw(const std::string& name) {
    if (auto s = parse_scheme(name)) return *s;
    throw UserError("unknown scheme '" + name + "' (expected haar or linear)");
}

std::string degrees(double radians) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.4g deg", radians * 180 / 3.14159265358979323846);
    return buf;
}

Progress::Progress(std::size_t total, std::string unit)
    : total_(total), unit_(std::move(unit)), tty_(::isatty(STDERR_FILENO) == 1) {}

void Progress::draw() {
    constexpr int width = 30;
    const int filled = total_ ? int(width * done_ / total_) : width;
    std::fprintf(stderr, "\r[%-*s] %zu/%zu %s", width, std::string(std::size_t(filled), '#').c_str(), done_, total_,
                 unit_.c_str());
    std::fflush(stderr);
    drawn_ = true;
}

void Progress::step(const std::string& line) {
    ++done_;
    if (tty_) draw();
    else if (total_ <= 20) std::fprintf(stderr, "[%zu/%zu] %s\n", done_, total_, line.c_str());
}

void Progress::note(const std::string& line) {
    if (drawn_) std::fprintf(stderr, "\r\033[K");
    std::fprintf(stderr, "%s\n", line.c_str());
    if (drawn_) draw();
}

void Progress::finish() {
    if (drawn_) std::fprintf(stderr, "\r\033[K");
    drawn_ = false;
}

void run_in_order(std::size_t count, int threads, const std::function<ClipTask(std::size_t i)>& read) {
    if (threads <= 1) {
        for (std::size_t i = 0; i < count; ++i) {
            ClipTask t = read(i);
            t.compute();
            t.write();
        }
        return;
    }
    // The tasks are owned here, not by the pipeline's tokens (indices): when one task throws,
    // oneTBB cancels the pipeline without destroying the tokens in flight, and tasks owned by
    // them leaked (LeakSanitizer saw it in a nested pipeline of frame blocks).
    std::vector<std::unique_ptr<ClipTask>> tasks(count);
    std::size_t next = 0;
    tbb::task_arena arena(threads);
    arena.execute([&] {
        tbb::parallel_pipeline(
            std::size_t(threads) + 1,
            tbb::make_filter<void, std::size_t>(tbb::filter_mode::serial_in_order,
                                                [&](tbb::flow_control& fc) -> std::size_t {
                                                    if (next == count) {
                                                        fc.stop();
                                                        return 0;
                                                    }
                                                    tasks[next] = std::make_unique<ClipTask>(read(next));
                                                    return next++;
                                                }) &
                tbb::make_filter<std::size_t, std::size_t>(tbb::filter_mode::parallel,
                                                           [&](std::size_t i) {
                                                               tasks[i]->compute();
                                                               return i;
                                                           }) &
                tbb::make_filter<std::size_t, void>(tbb::filter_mode::serial_in_order, [&](std::size_t i) {
                    tasks[i]->write();
                    tasks[i].reset();
                }));
    });
}

void run_clips(const std::vector<std::string>& clips, int threads,
               const std::function<ClipTask(const std::string& clip)>& read) {
    run_in_order(clips.size(), threads, [&](std::size_t i) { return read(clips[i]); });
}

}  // namespace qlift::cli
