// The cleanup registry and the fault guard's stall watchdog (io/interrupt.hpp) against slots
// reused by other threads. The watchdog's scenarios run in a forked child, since the guard ends
// its process with _exit(1).

#include <fcntl.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <vector>
#include <string>
#include <thread>

#include <gtest/gtest.h>

#include "io/interrupt.hpp"
#include "tests/fixtures/temp_dir.hpp"

namespace {

double thread_cpu_seconds() {
    timespec t{};
    ::clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
    return double(t.tv_sec) + double(t.tv_nsec) * 1e-9;
}

struct Child {
    int status;
    std::string err;
};

// Runs f in a child process with its stderr captured; the child exits 0 when f returns.
template <class F>
Child in_child(F f) {
    int fds[2];
    if (::pipe(fds) != 0) return {-1, "pipe failed"};
    const pid_t pid = ::fork();
    if (pid == 0) {
        ::dup2(fds[1], STDERR_FILENO);
        ::close(fds[0]);
        f();
        ::_exit(0);
    }
    ::close(fds[1]);
    std::string err;
    char buf[512];
    for (ssize_t n; (n = ::read(fds[0], buf, sizeof buf)) > 0;) err.append(buf, std::size_t(n));
    ::close(fds[0]);
    int status = 0;
    ::waitpid(pid, &status, 0);
    return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, err};
}

// Two threads take turns at a StallGuard, so that one slot is the busy thread's, then the fresh
// thread's, then the busy one's again. Every guarded call is short, so the watchdog must never
// fire. The busy thread has already used a second of CPU time and the fresh one none: a watchdog
// that read one thread's clock and the other's start time from the reused slot saw a stall of
// about a second, over the 0.3 s limit, and ended a healthy run. The watchdog looks without
// pause here, to meet the race often.
TEST(FaultGuard, ReusedStallSlotsNeverPairOneThreadsClockWithAnothersStart) {
    const Child c = in_child([] {
        qlift::io::install_fault_guard(0.3, /*poll_seconds=*/0);
        std::atomic<int> turn{-1};
        std::atomic<bool> stop{false};
        auto take_turns = [&](int me, double burn_first) {
            for (volatile double x = 0; thread_cpu_seconds() < burn_first;) x = x + 1;
            if (me == 0) turn = 0;
            while (turn.load() < 0) std::this_thread::sleep_for(std::chrono::milliseconds(1));  // no CPU time
            while (!stop.load(std::memory_order_relaxed)) {
                if (turn.load() != me) {
                    std::this_thread::yield();
                    continue;
                }
                {
                    qlift::io::StallGuard g("in the test");  // a short call: about 5 us
                    const auto end = std::chrono::steady_clock::now() + std::chrono::microseconds(5);
                    while (std::chrono::steady_clock::now() < end) {
                    }
                }
                turn = 1 - me;
            }
        };
        std::thread busy(take_turns, 0, 1.0), fresh(take_turns, 1, 0.0);
        std::this_thread::sleep_for(std::chrono::seconds(4));
        stop = true;
        busy.join();
        fresh.join();
    });
    EXPECT_EQ(c.status, 0) << c.err;
    EXPECT_EQ(c.err, "");
}

// The watchdog still ends a call that really spins.
TEST(FaultGuard, AStallIsStillEnded) {
    const Child c = in_child([] {
        qlift::io::install_fault_guard(0.3);
        qlift::io::StallGuard g("in a spinning test call");
        const double start = thread_cpu_seconds();
        for (volatile double x = 0; thread_cpu_seconds() - start < 5;) x = x + 1;
    });
    EXPECT_EQ(c.status, 1);
    EXPECT_NE(c.err.find("HDF5 spent over 0.3 s of CPU time in a spinning test call"), std::string::npos) << c.err;
}

// One slot, reused by a long and a short temporary in turn while another thread runs the signal
// handlers' cleanup without pause. A cleanup that read the path while the slot changed owner
// unlinked a mix of the two: a path starting with one's bytes and ending with the other's (or
// cut at the other's terminator). Every such mix exists here as a decoy file, and none may go.
TEST(Cleanup, AReusedSlotIsNeverReadAsAMixOfTwoPaths) {
    qlift::testing::TempDir dir("cleanup");
    const std::size_t long_n = 120, short_n = 60;
    const auto a = dir.path() / std::string(long_n, 'a');
    const auto b = dir.path() / std::string(short_n, 'b');
    std::vector<std::filesystem::path> decoys;
    for (std::size_t k = 1; k < short_n; ++k)  // a's bytes, then b's up to b's end
        decoys.push_back(dir.path() / (std::string(k, 'a') + std::string(short_n - k, 'b')));
    for (std::size_t k = 1; k < long_n; ++k)  // b's bytes, then a's up to a's end
        decoys.push_back(dir.path() / (std::string(k, 'b') + std::string(long_n - k, 'a')));
    for (std::size_t k = 1; k < long_n; ++k)  // cut short anywhere
        if (k != short_n) decoys.push_back(dir.path() / std::string(k, 'a'));
    for (std::size_t k = 1; k < short_n; ++k) decoys.push_back(dir.path() / std::string(k, 'b'));
    for (const auto& d : decoys) std::ofstream(d) << "decoy";

    std::atomic<bool> stop{false};
    std::thread owners([&] {
        while (!stop.load(std::memory_order_relaxed))
            for (const auto* p : {&a, &b}) {
                qlift::io::register_temporary(*p);
                qlift::io::unregister_temporary(*p);
            }
    });
    const auto end = std::chrono::steady_clock::now() + std::chrono::milliseconds(1500);
    long cleanups = 0;
    while (std::chrono::steady_clock::now() < end) {
        qlift::io::remove_live_temporaries();
        ++cleanups;
    }
    stop = true;
    owners.join();

    std::size_t gone = 0;
    for (const auto& d : decoys) gone += !std::filesystem::exists(d);
    EXPECT_EQ(gone, 0u) << "of " << decoys.size() << " decoys, after " << cleanups << " cleanups";
    EXPECT_GT(cleanups, 1000);  // the race was really run
}

}  // namespace
