#pragma once
// Options that several commands take, with validators whose messages say what was given and what
// is expected (a usage error: status 64, cli/main.cpp).

#include <string>

#include <CLI/CLI.hpp>

#include "cli/common.hpp"

namespace qlift::cli {

/// A whole number from lo to hi (hi < 0: no upper bound), refused with a message that says what
/// was given and what is expected ("0 is out of range; expected 1 to 64"); CLI11 names the option.
CLI::Validator whole_number(long long lo, long long hi);

/// A finite number of degrees >= 0 (--tau), refused with what was given ("'nan' is not a number").
CLI::Validator degrees_at_least_zero();

/// --compression none|deflate[:LEVEL] (io/compression.hpp), refused with what it accepts.
void add_compression_option(CLI::App* cmd, std::string& value, const char* what);

/// --threads N, and --arch NAME when `arch`.
void add_exec_options(CLI::App* cmd, ExecOptions& o, bool arch);

}  // namespace qlift::cli
