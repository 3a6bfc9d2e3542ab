#pragma once
// The subcommands of the `cleftplate` executable (DESIGN.md §3). Each registers its options on
// the CLI11 app and returns the exit code it wants when run.
#include "anatomy/cleft.h"
#include "mesh/mesh.h"

#include <CLI/CLI.hpp>

#include <functional>

namespace cleftplate::app {

/// Exit codes of DESIGN.md §3.
enum ExitCode : int { kSuccess = 0, kInputError = 1, kUsageError = 2, kNotPrintable = 3 };

/// A scan read for processing: in millimetres, cleaned, with its landmarks in millimetres too.
struct ScanInput {
  Mesh scan;
  Landmarks landmarks;
  double millimetres_per_unit = 1;  // to convert outputs back to the scan's own units
  int vertices = 0, triangles = 0;  // as read
};
ScanInput load_scan(const std::string& scan_path, const std::string& units, const std::string& landmark_path);

/// The body a subcommand runs once its options are parsed.
using Command = std::function<int()>;

Command add_check_command(CLI::App& app);
Command add_phantom_command(CLI::App& app);
Command add_templates_command(CLI::App& app);
Command add_picture_command(CLI::App& app);
Command add_register_command(CLI::App& app);
Command add_design_command(CLI::App& app);

}  // namespace cleftplate::app
