#pragma once
// Running the qlift executable from a test: a fixture with a folder of its own, and a runner that
// captures the exit status, stdout and stderr of a command line.

#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>

#include "tests/temp_dir.hpp"

namespace qlift::testing {

struct CliResult {
    int status;  ///< the exit status; -1 when the process was killed by a signal
    std::string out, err;
};

/// Runs the shell command line `command` with its stdout and stderr captured in files of `dir`
/// (removed afterwards).
inline CliResult run_captured(const std::string& command, const std::filesystem::path& dir) {
    const std::filesystem::path out = dir / ".stdout", err = dir / ".stderr";
    const std::string cmd = command + " >'" + out.string() + "' 2>'" + err.string() + "'";
    const int rc = std::system(cmd.c_str());
    CliResult r{WIFEXITED(rc) ? WEXITSTATUS(rc) : -1, slurp(out), slurp(err)};
    std::filesystem::remove(out);
    std::filesystem::remove(err);
    return r;
}

/// A test with a fresh folder named after its suite and test, removed after it; qlift(args) runs
/// the executable under test (QLIFT_CLI_PATH) with `args`.
class CliFixture : public ::testing::Test {
protected:
    void SetUp() override {
        const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
        dir_ = std::filesystem::temp_directory_path() /
               ("qlift_" + std::string(info->test_suite_name()) + "_" + std::to_string(::getpid()) + "_" + info->name());
        std::filesystem::remove_all(dir_);
        std::filesystem::create_directories(dir_);
    }
    void TearDown() override { std::filesystem::remove_all(dir_); }

    std::filesystem::path path(const std::string& name) const { return dir_ / name; }
    CliResult qlift(const std::string& args) const { return run_captured(std::string(QLIFT_CLI_PATH) + " " + args, dir_); }

    std::filesystem::path dir_;
};

}  // namespace qlift::testing
