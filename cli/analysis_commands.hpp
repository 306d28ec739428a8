#pragma once
// qlift resample and qlift features (cli/resample.cpp, cli/features.cpp): each registers its
// subcommand and options and returns what runs it, so cli/main.cpp needs one line per command.

#include <functional>
#include <string>

#include <CLI/CLI.hpp>

namespace qlift::cli {

struct RegisteredCommand {
    CLI::App* cmd = nullptr;
    std::function<void()> run;  ///< throws as the other commands do (UserError, ArchiveError, ...)
};

RegisteredCommand add_resample_command(CLI::App& app);
RegisteredCommand add_features_command(CLI::App& app);

/// A frame rate in Hz: a finite number > 0 (at most 1e6); refused with what was given.
CLI::Validator positive_hz();
/// A duration in seconds: a finite number > 0.
CLI::Validator positive_seconds();

}  // namespace qlift::cli
