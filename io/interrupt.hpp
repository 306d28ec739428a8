#pragma once
// Temporary files that must not outlive an interrupted run. A path registered here is
// unlinked if the process receives SIGINT, SIGTERM or SIGHUP before it is unregistered;
// the signal then takes its default action (the process ends with that signal).

#include <filesystem>

namespace qlift::io {

/// Installs the signal handlers on first use. Silently does nothing for paths beyond the
/// registry's capacity (64 live temporaries) or length (4095 bytes).
void register_temporary(const std::filesystem::path& p) noexcept;
void unregister_temporary(const std::filesystem::path& p) noexcept;

}  // namespace qlift::io
