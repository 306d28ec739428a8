#include "engine/jobs/pipeline.hpp"

#include <memory>

#include <tbb/parallel_pipeline.h>
#include <tbb/task_arena.h>

namespace qlift::jobs {

void run_in_order(std::size_t count, int threads, const std::function<Task(std::size_t i)>& read) {
    if (threads <= 1) {
        for (std::size_t i = 0; i < count; ++i) {
            Task t = read(i);
            t.compute();
            t.write();
        }
        return;
    }
    // The tasks are owned here, not by the pipeline's tokens (indices): when one task throws,
    // oneTBB cancels the pipeline without destroying the tokens in flight, and tasks owned by
    // them leaked (LeakSanitizer saw it in a nested pipeline of frame blocks).
    std::vector<std::unique_ptr<Task>> tasks(count);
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
                                                    tasks[next] = std::make_unique<Task>(read(next));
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

void run_clips(const std::vector<std::string>& clips, int threads, const std::function<Task(const std::string& clip)>& read) {
    run_in_order(clips.size(), threads, [&](std::size_t i) { return read(clips[i]); });
}

}  // namespace qlift::jobs
