#pragma once
// The read -> compute -> write pipeline every job runs: reads and writes in order on one thread
// at a time, computes in parallel, a few tasks in flight.

#include <cstddef>
#include <functional>
#include <string>
#include <vector>

namespace qlift::jobs {

/// One clip's (or one frame block's) work: compute() may run on any thread, concurrently with
/// other tasks' compute(); write() runs on one thread at a time, in order (HDF5 is built
/// thread-safe on Debian, but only by one global lock: calls gain nothing from more threads).
struct Task {
    std::function<void()> compute;
    std::function<void()> write;
};
/// Runs read(i) for i = 0 .. count-1 in order on one thread, the tasks' compute() in parallel on
/// up to `threads` threads, their write() in order: memory stays bounded to a few tasks in flight.
void run_in_order(std::size_t count, int threads, const std::function<Task(std::size_t i)>& read);
/// run_in_order over clips.
void run_clips(const std::vector<std::string>& clips, int threads, const std::function<Task(const std::string& clip)>& read);

}  // namespace qlift::jobs
