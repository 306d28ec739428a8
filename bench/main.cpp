// qlift_bench: the Google Benchmark suite (roundtrip.cpp, kernels.cpp) and, after the runs, a
// table of every qlift round trip against its two peers:
//
//   roundtrip/linear/float/1000x8192/threads:1  57.3x eigen  0.45 of memcpy roofline (rt / 2 memcpy = 2.2)
//
// "x eigen" is peer_eigen's time over qlift's for the same scheme and shape (the Eigen peer is
// float and single-threaded whatever the case); "of memcpy roofline" is the time of two
// single-threaded memcpy passes over the case's own SoA bytes (memcpy/<shape> for float,
// memcpy/<shape>/double for double) over the round trip's time. All from real time; with
// --benchmark_repetitions the median is used.
//
// Any Google Benchmark flag works (--benchmark_filter, --benchmark_out, ...). The table goes to
// stdout after the console report, or to stderr when --benchmark_format is json or csv.
// qlift's own flag: --qlift_iterations=N runs every kernel/ and roundtrip/ case exactly N
// iterations (bench/pinned.hpp; what bench/instructions counts under valgrind).

#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <iostream>
#include <map>
#include <string>
#include <vector>

#include <tbb/info.h>

#include "bench/median.hpp"
#include "bench/pinned.hpp"
#include "engine/parallel/exec.hpp"

namespace qlift::bench {
void register_roundtrip_cases();  // roundtrip.cpp
void register_kernel_cases();     // kernels.cpp
}  // namespace qlift::bench

int& qlift::bench::pinned_iterations() noexcept {
    static int n = 0;
    return n;
}

namespace {

using qlift::bench::median;

double seconds_per_unit(benchmark::TimeUnit u) {
    switch (u) {
    case benchmark::kNanosecond: return 1e-9;
    case benchmark::kMicrosecond: return 1e-6;
    case benchmark::kMillisecond: return 1e-3;
    case benchmark::kSecond: return 1;
    }
    return 1;
}

// The paired_threads/ cases' ratio counters (bench/roundtrip.cpp) the summary reads.
constexpr const char* paired_ratios[] = {"speedup", "host_ceiling", "of_ceiling"};

struct Measured {
    std::vector<double> real;       // seconds per iteration, one per repetition
    std::vector<double> items;      // items_per_second as reported
    std::map<std::string, std::vector<double>> counters;  // the paired_threads/ cases' ratios
    double median_real = -1;        // the "median" aggregate, when repetitions ran
    double median_items = -1;
    std::map<std::string, double> median_counters;
    std::string error;

    double time() const { return median_real >= 0 ? median_real : median(real); }
    double items_per_second() const { return median_items >= 0 ? median_items : median(items); }
    // A paired_threads/ ratio (speedup, host_ceiling, of_ceiling): the median aggregate's, else the
    // median over the repetitions; -1 if the case has none.
    double ratio(const std::string& name) const {
        if (const auto m = median_counters.find(name); m != median_counters.end()) return m->second;
        const auto c = counters.find(name);
        return c == counters.end() || c->second.empty() ? -1 : median(c->second);
    }
    bool ok() const { return error.empty() && time() > 0; }
};

// Forwards everything to the display reporter the flags ask for and keeps the times.
class Collector : public benchmark::BenchmarkReporter {
public:
    explicit Collector(benchmark::BenchmarkReporter* inner) : inner_(inner) {}
    bool ReportContext(const Context& c) override { return inner_->ReportContext(c); }
    void ReportRuns(const std::vector<Run>& runs) override {
        inner_->ReportRuns(runs);
        for (const Run& r : runs) {
            Measured& m = results_[r.run_name.function_name];
            if (r.error_occurred) {
                m.error = r.error_message;
                continue;
            }
            auto counter = [&](const char* name) {
                const auto c = r.counters.find(name);
                return c == r.counters.end() ? -1 : double(c->second);
            };
            const double items = counter("items_per_second");
            if (r.run_type == Run::RT_Iteration) {
                m.real.push_back(r.GetAdjustedRealTime() * seconds_per_unit(r.time_unit));
                m.items.push_back(items);
                for (const char* name : paired_ratios)
                    if (const double v = counter(name); v >= 0) m.counters[name].push_back(v);
            } else if (r.aggregate_name == "median") {
                m.median_real = r.GetAdjustedRealTime() * seconds_per_unit(r.time_unit);
                m.median_items = items;
                for (const char* name : paired_ratios)
                    if (const double v = counter(name); v >= 0) m.median_counters[name] = v;
            }
        }
    }
    void Finalize() override { inner_->Finalize(); }
    const std::map<std::string, Measured>& results() const { return results_; }

private:
    benchmark::BenchmarkReporter* inner_;
    std::map<std::string, Measured> results_;
};

std::vector<std::string> split(const std::string& s, char sep) {
    std::vector<std::string> out;
    std::size_t b = 0;
    for (std::size_t e; (e = s.find(sep, b)) != std::string::npos; b = e + 1) out.push_back(s.substr(b, e - b));
    out.push_back(s.substr(b));
    return out;
}

std::string si(double v, const char* unit) {
    char buf[64];
    const char* prefix[] = {"", "k", "M", "G", "T"};
    int p = 0;
    while (v >= 1000 && p < 4) v /= 1000, ++p;
    std::snprintf(buf, sizeof buf, "%.3g %s%s", v, prefix[p], unit);
    return buf;
}

void print_summary(const std::map<std::string, Measured>& results, std::ostream& out) {
    std::vector<std::string> cases;
    std::size_t width = 0;
    for (const auto& [name, m] : results)
        if (name.rfind("roundtrip/", 0) == 0) cases.push_back(name), width = std::max(width, name.size());
    if (cases.empty()) return;
    auto find = [&](const std::string& name) -> const Measured* {
        const auto it = results.find(name);
        return it == results.end() ? nullptr : &it->second;
    };
    char line[512];
    out << "\nqlift round trips vs peers: real time per round trip, items/s as reported (CPU time unless "
           "threaded), ratios from real time.\nEigen peer: float, 1 thread. memcpy: 1 thread, 2 passes over the "
           "case's SoA bytes. Target: rt / 2 memcpy <= 2.5.\n";
    std::snprintf(line, sizeof line, "%-*s  %12s  %14s  %13s  %s\n", int(width), "case", "real time", "items/s",
                  "vs eigen", "vs memcpy");
    out << line;
    for (const std::string& name : cases) {
        // roundtrip/<scheme>/<type>/<shape>/threads:<n>
        const std::vector<std::string> f = split(name, '/');
        const Measured& m = results.at(name);
        if (f.size() != 5) continue;
        std::snprintf(line, sizeof line, "%-*s", int(width), name.c_str());
        std::string row = line;
        if (!m.ok()) {
            out << row << "  FAILED: " << m.error << "\n";
            continue;
        }
        std::snprintf(line, sizeof line, "  %9.2f ms  %14s", m.time() * 1e3, si(m.items_per_second(), "items/s").c_str());
        row += line;
        const Measured* eigen = find("peer_eigen/" + f[1] + "/" + f[3]);
        if (eigen && eigen->ok()) std::snprintf(line, sizeof line, "  %7.1fx eigen", eigen->time() / m.time());
        else std::snprintf(line, sizeof line, "  %7s  eigen", "-");
        row += line;
        const Measured* copy = find("memcpy/" + f[3] + (f[2] == "double" ? "/double" : ""));
        if (copy && copy->ok()) {
            const double rt_over = m.time() / copy->time();
            std::snprintf(line, sizeof line, "  %5.2f of memcpy roofline (rt / 2 memcpy = %.2f)%s", 1 / rt_over, rt_over,
                          rt_over <= 2.5 ? "" : "  > 2.5");
        } else {
            std::snprintf(line, sizeof line, "  %5s of memcpy roofline (no memcpy/%s run)", "-", f[3].c_str());
        }
        row += line;
        const Measured* inplace = find("inplace/" + f[3] + (f[2] == "double" ? "/double" : ""));
        if (inplace && inplace->ok()) {
            std::snprintf(line, sizeof line, "  %5.2f of in-place streaming", inplace->time() / m.time());
            row += line;
        }
        if (f[4] != "threads:1") {  // the target: all cores >= 1.8x one thread; the streaming passes' own scaling
            const Measured* one = find("roundtrip/" + f[1] + "/" + f[2] + "/" + f[3] + "/threads:1");
            if (one && one->ok()) {
                std::snprintf(line, sizeof line, "  %4.2fx threads:1%s", one->time() / m.time(),
                              one->time() / m.time() >= 1.8 ? "" : " < 1.8");
                row += line;
            }
            const Measured* paired = find("paired_threads/" + f[1] + "/" + f[2] + "/" + f[3] + "/" + f[4]);
            if (paired && paired->ok() && paired->ratio("speedup") > 0) {
                const double s = paired->ratio("speedup");
                std::snprintf(line, sizeof line, "  (in adjacent pairs %4.2fx%s", s, s >= 1.8 ? "" : " < 1.8");
                row += line;
                if (paired->ratio("host_ceiling") > 0) {
                    std::snprintf(line, sizeof line, "; host ceiling %4.2fx, %3.0f%% of it", paired->ratio("host_ceiling"),
                                  100 * paired->ratio("of_ceiling"));
                    row += line;
                }
                row += ")";
            }
            const Measured* ceiling = find("inplace_threads/" + f[3] + (f[2] == "double" ? "/double/" : "/") + f[4]);
            if (ceiling && ceiling->ok() && inplace && inplace->ok()) {
                std::snprintf(line, sizeof line, "  (in-place streaming itself %4.2fx)", inplace->time() / ceiling->time());
                row += line;
            }
        }
        out << row << "\n";
    }
    bool peers = false;
    for (const auto& [name, m] : results) {
        if (name.rfind("peer_eigen/", 0) != 0 && name.rfind("memcpy/", 0) != 0 && name.rfind("inplace/", 0) != 0 &&
            name.rfind("inplace_threads/", 0) != 0)
            continue;
        if (!peers) out << "peers:\n", peers = true;
        std::snprintf(line, sizeof line, "%-*s", int(width), name.c_str());
        if (!m.ok()) {
            out << line << "  FAILED: " << m.error << "\n";
            continue;
        }
        out << line;
        std::snprintf(line, sizeof line, "  %9.2f ms  %14s", m.time() * 1e3, si(m.items_per_second(), "items/s").c_str());
        out << line << "\n";
    }
    out.flush();
}

}  // namespace

int main(int argc, char** argv) {
    bool console = true;
    int kept = 1;
    for (int i = 1; i < argc; ++i) {
        if (std::strncmp(argv[i], "--qlift_iterations=", 19) == 0) {
            char* end = nullptr;
            const long n = std::strtol(argv[i] + 19, &end, 10);
            if (end == argv[i] + 19 || *end != 0 || n < 1 || n > 1000000) {
                std::cerr << "qlift_bench: --qlift_iterations: '" << (argv[i] + 19)
                          << "' is not a whole number from 1 to 1000000\n";
                return 1;
            }
            qlift::bench::pinned_iterations() = int(n);
            continue;  // not a Google Benchmark flag: kept from benchmark::Initialize
        }
        if (std::strncmp(argv[i], "--benchmark_format=", 19) == 0) console = std::strcmp(argv[i] + 19, "console") == 0;
        argv[kept++] = argv[i];
    }
    argc = kept;
    benchmark::Initialize(&argc, argv);
    if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
    try {
        benchmark::AddCustomContext("arch", std::string(qlift::arch_name(qlift::arch_from_environment().value_or(qlift::default_arch()))));
    } catch (const std::exception& e) {  // a bad $QLIFT_ARCH
        std::cerr << "qlift_bench: " << e.what() << "\n";
        return 1;
    }
    benchmark::AddCustomContext("best_arch", std::string(qlift::arch_name(qlift::best_arch())));
    benchmark::AddCustomContext("threads_all", std::to_string(tbb::info::default_concurrency()));
    benchmark::AddCustomContext("levels", "6");
    qlift::bench::register_roundtrip_cases();
    qlift::bench::register_kernel_cases();
    Collector collector(benchmark::CreateDefaultDisplayReporter());
    benchmark::RunSpecifiedBenchmarks(&collector);
    print_summary(collector.results(), console ? std::cout : std::cerr);
    benchmark::Shutdown();
    bool failed = false;
    for (const auto& [name, m] : collector.results()) failed |= !m.error.empty();
    return failed ? 1 : 0;
}
