#include "anatomy/phantom.h"
#include "app/commands.h"
#include "app/report.h"
#include "landmarks/cleftmeter.h"
#include "mesh/clean.h"
#include "mesh/io.h"
#include "mesh/units.h"
#include "plate/plate.h"

#include <algorithm>
#include <cctype>
#include <filesystem>

#include <tbb/parallel_invoke.h>

namespace cleftplate::app {

bool is_cleftmeter_file(const std::string& landmark_path) {
  std::string extension = std::filesystem::path(landmark_path).extension().string();
  std::transform(extension.begin(), extension.end(), extension.begin(), [](unsigned char c) { return std::tolower(c); });
  return extension == ".txt";
}

Landmarks read_landmarks_in_mm(const std::string& landmark_path, double millimetres_per_unit) {
  Landmarks landmarks = read_landmarks(landmark_path);
  for (auto& [name, p] : landmarks) p *= millimetres_per_unit;
  return landmarks;
}

void add_units_option(CLI::App* cmd, std::string& units, const char* what) {
  cmd->add_option("--units", units,
                  std::string("units of the ") + what +
                      ": auto (mm, refusing sizes that only make sense in other units), mm, m, um, cm, in")
      ->check(CLI::IsMember(unit_names()));
}

ScanInput load_scan(const std::string& scan_path, const std::string& units_name, const std::string& landmark_path) {
  ScanInput input;
  input.scan = read_mesh(scan_path);
  input.vertices = input.scan.num_vertices();
  input.triangles = input.scan.num_triangles();
  const Units units = parse_units(units_name);
  // A CleftMeter point file's sides come from the scan, both in the file's own units.
  const bool cleftmeter = is_cleftmeter_file(landmark_path);
  if (!landmark_path.empty() && cleftmeter) input.landmarks = read_cleftmeter(landmark_path, input.scan).landmarks;
  scan_to_millimetres(input.scan, units, scan_path);
  clean(input.scan);
  input.millimetres_per_unit = millimetres_per_unit(units);
  if (!landmark_path.empty() && cleftmeter)
    for (auto& [name, p] : input.landmarks) p *= input.millimetres_per_unit;
  else if (!landmark_path.empty())
    input.landmarks = read_landmarks_in_mm(landmark_path, input.millimetres_per_unit);
  return input;
}

std::shared_ptr<const PreparedScan> prepare_scan(const std::string& scan_path, const std::string& units) {
  auto prepared = std::make_shared<PreparedScan>();
  prepared->plate_memo = std::make_shared<PlateMemo>();
  prepared->input = load_scan(scan_path, units, "");
  const Mesh& scan = prepared->input.scan;
  tbb::parallel_invoke([&] { prepared->index = std::make_shared<const ScanIndex>(scan); },
                       [&] {
                         prepared->display = display_copy(scan);
                         prepared->display.vertices /= prepared->input.millimetres_per_unit;
                       });
  return prepared;
}

}  // namespace cleftplate::app
