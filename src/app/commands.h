#pragma once
// The subcommands of the `cleftplate` executable (DESIGN.md §3). Each registers its options on
// the CLI11 app and returns the exit code it wants when run.
#include <CLI/CLI.hpp>

#include <functional>

namespace cleftplate::app {

/// Exit codes of DESIGN.md §3.
enum ExitCode : int { kSuccess = 0, kInputError = 1, kUsageError = 2, kNotPrintable = 3 };

/// The body a subcommand runs once its options are parsed.
using Command = std::function<int()>;

Command add_check_command(CLI::App& app);
Command add_phantom_command(CLI::App& app);
Command add_templates_command(CLI::App& app);
Command add_picture_command(CLI::App& app);
Command add_register_command(CLI::App& app);
Command add_design_command(CLI::App& app);

}  // namespace cleftplate::app
