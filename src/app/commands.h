#pragma once
// The subcommands of the `cleftplate` executable (DESIGN.md §3). Each registers its options on
// the CLI11 app and returns the exit code it wants when run.
#include "anatomy/cleft.h"
#include "landmarks/landmarker.h"
#include "registration/register.h"
#include "mesh/mesh.h"

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <functional>
#include <memory>

namespace cleftplate {
class ScanIndex;
class PlateMemo;
}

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
/// Whether a landmark file is CleftMeter's point list (.txt, any case), which is read against the
/// raw scan, rather than JSON.
bool is_cleftmeter_file(const std::string& landmark_path);
/// A JSON landmark file's points, in mm (`millimetres_per_unit`: the scan's units).
Landmarks read_landmarks_in_mm(const std::string& landmark_path, double millimetres_per_unit);

/// A scan read, cleaned and indexed once, for several designs of it (the server's): what a design
/// needs of the scan alone.
struct PreparedScan {
  ScanInput input;                         // without landmarks
  std::shared_ptr<const ScanIndex> index;  // of input.scan
  Mesh display;                            // display_copy of the scan, in the scan's units
  // What the last plate designed from this scan leaves for the next (a change of thickness).
  std::shared_ptr<PlateMemo> plate_memo;
};
std::shared_ptr<const PreparedScan> prepare_scan(const std::string& scan_path, const std::string& units);

/// [x, y, z] as JSON.
nlohmann::json point_json(const Eigen::Vector3d& p);

/// The network's landmarks of a scan for a person to review (`cleftplate landmarks`, the GUI):
/// in the scan's units (`millimetres_per_unit`).
nlohmann::json prediction_json(const LandmarkPrediction& prediction, double millimetres_per_unit);
/// The geometric cross-check of the crest (cross_check.h) as JSON, points in the scan's units.
nlohmann::json ridge_json(const RidgeCheck& ridge, double millimetres_per_unit);
/// The palatal cleft's planform (LandmarkPrediction::palatal_cleft) for the landmark file and report.json.
nlohmann::json palatal_cleft_json(const PalatalCleftShape& shape);
/// The registration's quality report (register.h) as JSON, in millimetres.
nlohmann::json registration_json(const RegistrationQuality& quality);

/// The options `design` and `batch` share.
struct DesignArguments {
  std::string type = "auto", side = "auto", units = "auto", network;
  double buccal_extension = 0, thickness = 2.0, angle_threshold = 0.95;
  bool include_premaxilla = false, nasal_stent = false, no_angle_filter = false;
  bool follow_hollows = false;  // the tissue side follows hollows tighter than the thickness (PlateOptions::block_out off)
  std::string stent_side = "cleft";  // bclp: left, right or both (cleft); uclp: the cleft's side
  double stent_length = 12.0, stent_elevation = 55.0, stent_diameter = 3.0, stent_bulb = 6.0;
  nlohmann::json landmark_review;  // the GUI's record of who placed each landmark; copied into the report
};
void add_design_options(CLI::App* cmd, DesignArguments& args);
/// `--units`, one of unit_names(), of the command's scan or mesh (`what`).
void add_units_option(CLI::App* cmd, std::string& units, const char* what);
/// Designs one plate and writes OUTPUT/plate.stl, report.json, report.html (and view.json, the 3D
/// view's data, `with_view`); returns the report. `landmark_path` "" = the network's landmarks.
/// Throws InputError for unusable input.
/// It also writes OUTPUT/design-state.json: what a later design of the same scan that changes only
/// the plate's parameters reuses (`earlier_state`: the path of such a file; "" = none).
nlohmann::json design_one(const DesignArguments& args, const std::string& scan_path, const std::string& landmark_path,
                          const std::string& output, const std::function<void(const std::string&)>& progress,
                          bool with_view = false, const std::string& earlier_state = "",
                          const PreparedScan* prepared = nullptr);

/// A pseudonym made safe for a file name: letters, digits, '-' and '_', at most 60 characters.
std::string safe_file_stem(const std::string& text);

/// The body a subcommand runs once its options are parsed.
using Command = std::function<int()>;

Command add_check_command(CLI::App& app);
Command add_phantom_command(CLI::App& app);
Command add_templates_command(CLI::App& app);
Command add_picture_command(CLI::App& app);
Command add_register_command(CLI::App& app);
Command add_design_command(CLI::App& app);
Command add_landmarks_command(CLI::App& app);
Command add_train_command(CLI::App& app);
Command add_convert_network_command(CLI::App& app);
Command add_export_network_command(CLI::App& app);
Command add_export_annotations_command(CLI::App& app);
Command add_batch_command(CLI::App& app);
Command add_serve_command(CLI::App& app);

}  // namespace cleftplate::app
