#include "engine/jobs/pipeline.hpp"

#include <memory>
#include <utility>

#include <tbb/parallel_pipeline.h>
#include <tbb/task_arena.h>

// oneTBB orders the pipeline's stages (one serial filter call after the other; a token's stages
// one after the other) inside its library; under TSan the order is announced where it is made
// (engine/parallel/thread_order.hpp), so that what TSan reports is what the pipeline does not order.
#include "engine/parallel/thread_order.hpp"

namespace qlift::jobs {
namespace {

// A stage's body, whose copies (oneTBB copies the bodies into the pipeline it builds, inside the
// library) are announced to TSan before any call reads them.
template <class F>
struct Body {
    F f;
    explicit Body(F g) : f(std::move(g)) { QLIFT_ORDER_BEFORE(this); }
    Body(const Body& o) : f(o.f) { QLIFT_ORDER_BEFORE(this); }
    template <class... A>
    auto operator()(A&&... a) const {
        QLIFT_ORDER_AFTER(this);
        return f(std::forward<A>(a)...);
    }
};

}  // namespace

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
    char reading = 0, writing = 0;  // the serial stages' orders, for TSan
    struct Joined {  // what the stages did comes before the return, or the exception
        char* reading;
        char* writing;
        std::vector<std::unique_ptr<Task>>* tasks;
        ~Joined() {
            QLIFT_ORDER_AFTER(reading);
            QLIFT_ORDER_AFTER(writing);
            for (auto& t : *tasks) QLIFT_ORDER_AFTER(&t);
        }
    } joined{&reading, &writing, &tasks};
    struct Computed {  // a token's compute (or a serial stage) comes before what follows, or the caller's cleanup
        const void* token;
        ~Computed() { QLIFT_ORDER_BEFORE(token); }
    };
    tbb::task_arena arena(threads);
    arena.execute([&] {
        const auto stages =
            tbb::make_filter<void, std::size_t>(tbb::filter_mode::serial_in_order,
                                                Body{[&](tbb::flow_control& fc) -> std::size_t {
                                                    QLIFT_ORDER_AFTER(&reading);
                                                    const Computed read_done{&reading};  // a throwing read() too
                                                    if (next == count) {
                                                        fc.stop();
                                                        return 0;
                                                    }
                                                    const std::size_t i = next++;
                                                    tasks[i] = std::make_unique<Task>(read(i));
                                                    QLIFT_ORDER_BEFORE(&tasks[i]);
                                                    return i;
                                                }}) &
                tbb::make_filter<std::size_t, std::size_t>(tbb::filter_mode::parallel,
                                                           Body{[&](std::size_t i) {
                                                               QLIFT_ORDER_AFTER(&tasks[i]);
                                                               const Computed computed{&tasks[i]};
                                                               tasks[i]->compute();
                                                               return i;
                                                           }}) &
                tbb::make_filter<std::size_t, void>(tbb::filter_mode::serial_in_order, Body{[&](std::size_t i) {
                    QLIFT_ORDER_AFTER(&writing);
                    // Announced on the way out, a throwing write() (a strict import's bad file, a
                    // cancelled job) included: the caller's cleanup of the tasks comes after it.
                    const Computed written{&writing};
                    QLIFT_ORDER_AFTER(&tasks[i]);
                    tasks[i]->write();
                    tasks[i].reset();
                }});
        // What the caller did, the stages included, comes before every stage.
        QLIFT_ORDER_BEFORE(&reading);
        QLIFT_ORDER_BEFORE(&writing);
        tbb::parallel_pipeline(std::size_t(threads) + 1, stages);
    });
}

void run_clips(const std::vector<std::string>& clips, int threads, const std::function<Task(const std::string& clip)>& read) {
    run_in_order(clips.size(), threads, [&](std::size_t i) { return read(clips[i]); });
}

}  // namespace qlift::jobs
