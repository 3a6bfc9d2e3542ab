// `cleftplate design`: scan (+ landmarks, or the network's) → registered template → plate → checks → outputs.
#include "anatomy/phantom.h"
#include "anatomy/template.h"
#include "app/commands.h"
#include "app/report.h"
#include "landmarks/engine.h"
#include "mesh/clean.h"
#include "mesh/error.h"
#include "mesh/io.h"
#include "mesh/spatial.h"
#include "mesh/units.h"
#include "plate/plate.h"
#include "pipeline/design.h"
#include "registration/register.h"

#include <tbb/parallel_invoke.h>

#include <nlohmann/json.hpp>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <future>
#include <memory>
#include <optional>
#include <sstream>

#ifndef CLEFTPLATE_VERSION
#define CLEFTPLATE_VERSION "0.0.0"
#endif

namespace cleftplate::app {

namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

/// The diagnosis the landmark file at `path` states, if it does.
std::optional<CleftDiagnosis> stated_diagnosis_of(const std::string& path) {
  std::ifstream file(path);
  std::stringstream text;
  text << file.rdbuf();
  return stated_diagnosis(nlohmann::json::parse(text.str(), nullptr, false));
}

}  // namespace

void add_design_options(CLI::App* cmd, DesignArguments& args) {
  cmd->add_option("--type", args.type, "cleft type: auto, uclp, bclp, cp, prs")->check(CLI::IsMember({"auto", "uclp", "bclp", "cp", "prs"}));
  cmd->add_option("--side", args.side, "uclp side: auto, left, right")->check(CLI::IsMember({"auto", "left", "right"}));
  cmd->add_option("--buccal-extension", args.buccal_extension, "extend the buccal border by Δd mm")->check(CLI::Range(0.0, 5.0));
  cmd->add_flag("--include-premaxilla", args.include_premaxilla, "bclp: the plate covers the premaxilla");
  cmd->add_option("--thickness", args.thickness, "plate thickness, mm")->check(CLI::Range(1.5, 3.0));
  cmd->add_flag("--follow-hollows", args.follow_hollows,
                "the tissue side follows hollows tighter than the thickness (pits, grooves); by default they are blocked out");
  cmd->add_flag("--nasal-stent", args.nasal_stent, "add a nasal stent beside the cleft (uclp, bclp)");
  cmd->add_option("--stent-side", args.stent_side, "bclp: the nasal stent's side: left, right, or cleft (both)")
      ->check(CLI::IsMember({"cleft", "left", "right"}));
  cmd->add_option("--stent-length", args.stent_length, "nasal stent: length to the bulb's centre, mm");
  cmd->add_option("--stent-elevation", args.stent_elevation, "nasal stent: rise above the occlusal plane, degrees");
  cmd->add_option("--stent-diameter", args.stent_diameter, "nasal stent: tube diameter, mm (2.5-6)");
  cmd->add_option("--stent-bulb", args.stent_bulb, "nasal stent: bulb diameter, mm");
  cmd->add_flag("--no-angle-filter", args.no_angle_filter, "switch off NICP's angular constraint");
  cmd->add_option("--angle-threshold", args.angle_threshold, "NICP angular constraint threshold")->check(CLI::Range(0.0, 1.0));
  add_units_option(cmd, args.units, "scan");
  cmd->add_option("--network", args.network, "landmark network weights (default: the shipped ones)");
}

namespace {

/// The state a later design of the same scan may reuse: the diagnosis, the landmarks and the
/// registered template in mm (JSON numbers round-trip doubles exactly), and the report's record of
/// the network's verdict.
nlohmann::json design_state(const DesignResult& r, const nlohmann::json& report) {
  nlohmann::json landmarks = nlohmann::json::object();
  for (const auto& [name, p] : r.landmarks) landmarks[name] = point_json(p);
  nlohmann::json registered = nlohmann::json::array();
  for (int v = 0; v < r.registered.num_vertices(); ++v) registered.push_back(point_json(r.registered.vertex(v)));
  return {{"type", type_name(r.diagnosis.type)},
          {"side", side_name(r.diagnosis.side)},
          {"diagnosis_source", r.diagnosis_source},
          {"landmarks_mm", landmarks},
          {"landmark_sources", r.landmark_sources},
          {"registered_mm", registered},
          {"cleft", report["cleft"]},
          {"landmark_presence", report.value("landmark_presence", nlohmann::json::object())}};
}

EarlierDesign earlier_design(const nlohmann::json& state) {
  EarlierDesign e;
  e.diagnosis = make_diagnosis(parse_type(state.at("type").get<std::string>()),
                               state.at("side") == "none" ? Side::None : parse_side(state.at("side").get<std::string>()));
  e.diagnosis_source = state.at("diagnosis_source").get<std::string>();
  for (const auto& [name, p] : state.at("landmarks_mm").items())
    e.landmarks[name] = {p[0].get<double>(), p[1].get<double>(), p[2].get<double>()};
  e.landmark_sources = state.at("landmark_sources").get<std::map<std::string, std::string>>();
  const auto& registered = state.at("registered_mm");
  e.registered.resize(static_cast<Eigen::Index>(registered.size()), 3);
  for (size_t v = 0; v < registered.size(); ++v)
    for (int k = 0; k < 3; ++k) e.registered(static_cast<Eigen::Index>(v), k) = registered[v][k].get<double>();
  return e;
}

}  // namespace

nlohmann::json design_one(const DesignArguments& args, const std::string& scan_path, const std::string& landmark_path,
                          const std::string& output, const std::function<void(const std::string&)>& progress,
                          bool with_view, const std::string& earlier_state, const PreparedScan* prepared) {
  const auto start = Clock::now();
  std::optional<NasalStentRequest> stent;
  if (args.nasal_stent) {
    stent.emplace();
    stent->shape.length = args.stent_length;
    stent->shape.elevation = args.stent_elevation;
    stent->shape.tube_diameter = args.stent_diameter;
    stent->shape.bulb_diameter = args.stent_bulb;
    if (args.stent_side != "cleft") stent->side = parse_side(args.stent_side);
    check_nasal_stent_options(stent->shape);  // before the scan is read
  }

  // Without landmarks the network will be needed: its module loads while the scan is read.
  if (landmark_path.empty() && earlier_state.empty() &&
      !runs_without_module(args.network.empty() ? default_network_path() : args.network))
    preload_network_module();
  auto stage = Clock::now();
  // A prepared scan serves every landmark file but CleftMeter's, which is read against the raw scan.
  if (is_cleftmeter_file(landmark_path)) prepared = nullptr;
  std::optional<ScanInput> own_input;
  if (!prepared) own_input = load_scan(scan_path, args.units, landmark_path);
  const ScanInput& input = prepared ? prepared->input : *own_input;
  const Mesh& scan = input.scan;
  const double to_mm = input.millimetres_per_unit;
  const Landmarks given_landmarks =
      prepared && !landmark_path.empty() ? read_landmarks_in_mm(landmark_path, to_mm) : input.landmarks;
  // The views' copy of the scan needs nothing else, and its part of the view data nothing more:
  // made on the side while the design runs.
  struct Displayed {
    Mesh mesh;
    std::string view;
  };
  std::shared_future<Displayed> display =
      std::async(prepared ? std::launch::deferred : std::launch::async, [&scan, to_mm, prepared] {
        Displayed d;
        if (prepared) {
          d.mesh = prepared->display;
        } else {
          d.mesh = display_copy(scan);
          d.mesh.vertices /= to_mm;
        }
        d.view = display_view_json(d.mesh);
        return d;
      }).share();
  const double load_s = seconds_since(stage);
  char line[512];
  std::snprintf(line, sizeof line, "[0/4] loaded %s: %d triangles in %.2f s", scan_path.c_str(), input.triangles, load_s);
  if (progress) progress(line);

  DesignOptions options;
  if (args.type != "auto") options.type = parse_type(args.type);
  if (args.side != "auto") options.side = parse_side(args.side);
  if (!landmark_path.empty()) {
    options.landmarks = given_landmarks;
    options.landmark_diagnosis = stated_diagnosis_of(landmark_path);
  }
  options.network_path = args.network;
  if (prepared) {
    options.scan_index = prepared->index;
    options.plate_memo = prepared->plate_memo;
  }
  options.registration.buccal_extension = args.buccal_extension;
  options.registration.nicp.angle_filter = !args.no_angle_filter;
  options.registration.nicp.angle_threshold = args.angle_threshold;
  options.plate.thickness = args.thickness;
  options.plate.include_premaxilla = args.include_premaxilla;
  options.plate.block_out = !args.follow_hollows;
  options.nasal_stent = stent;
  options.progress = progress;
  // The pictures' scan, drawn while the registration runs (on the core it leaves).
  std::future<ScanPictures> scan_drawn;
  // Their frame leaves room for the plate: its thickness and the buccal extension beyond the scan.
  const double picture_margin = (args.thickness + std::abs(args.buccal_extension) + 1.0) / to_mm;
  options.on_frame = [&](const Eigen::Matrix3d& rotation) {
    scan_drawn = std::async(std::launch::async,
                            [display, rotation, picture_margin] { return scan_pictures(display.get().mesh, rotation, picture_margin); });
  };
  nlohmann::json earlier = nullptr;
  if (!earlier_state.empty()) {
    earlier = nlohmann::json::parse(read_file(earlier_state));  // written by an earlier design_one: a failure here is internal
    options.earlier = earlier_design(earlier);
  }
  const DesignResult result = design_plate(scan, options);
  const CleftDiagnosis diagnosis = result.diagnosis;
  const Plate& plate = result.plate;
  const PlateFit& fit = result.fit;

  nlohmann::json report;
  report["version"] = CLEFTPLATE_VERSION;
  report["input"] = {{"path", scan_path}, {"vertices", input.vertices}, {"triangles", input.triangles}, {"units", args.units}};
  report["cleft"] = {{"type", type_name(diagnosis.type)},
                     {"side", diagnosis.side == Side::None ? nlohmann::json(nullptr) : nlohmann::json(side_name(diagnosis.side))},
                     {"confidence", result.prediction ? nlohmann::json(result.prediction->confidence) : nlohmann::json(nullptr)},
                     {"source", result.diagnosis_source}};
  if (result.prediction) {
    const LandmarkPrediction& p = *result.prediction;
    report["cleft"]["predicted"] = class_name(class_of_diagnosis(p.diagnosis));
    report["cleft"]["predicted_from"] = p.diagnosis_source();
    report["cleft"]["network_confidence"] = p.network_confidence;
    report["cleft"]["cross_check"] = ridge_json(p.ridge, to_mm);
    if (p.palatal_cleft.measured || !p.palatal_cleft.summary.empty()) report["cleft"]["palatal_cleft"] = palatal_cleft_json(p.palatal_cleft);
    for (int c = 0; c < kDiagnosisClasses; ++c) report["cleft"]["probabilities"][class_name(c)] = p.class_probabilities[c];
    for (const auto& [name, presence] : p.presence) report["landmark_presence"][name] = presence;
  } else if (!earlier.is_null()) {
    // The network's verdict as the earlier design recorded it.
    report["cleft"] = earlier["cleft"];
    if (!earlier["landmark_presence"].empty()) report["landmark_presence"] = earlier["landmark_presence"];
    report["reused"] = "the landmarks and the registration of an earlier design of this scan (only the plate's parameters changed)";
  }
  nlohmann::json points = nlohmann::json::object();
  for (const auto& [name, p] : result.landmarks) points[name] = {p.x() / to_mm, p.y() / to_mm, p.z() / to_mm};
  report["landmarks"] = points;
  report["landmark_sources"] = result.landmark_sources;
  report["landmarks_replaced_by_checks"] = result.replaced_landmarks;
  if (!args.landmark_review.is_null()) report["landmark_review"] = args.landmark_review;
  report["parameters"] = {{"buccal_extension_mm", args.buccal_extension}, {"thickness_mm", args.thickness},
                          {"include_premaxilla", args.include_premaxilla}, {"block_out_hollows", !args.follow_hollows},
                          {"nasal_stent", args.nasal_stent},
                          {"angle_filter", !args.no_angle_filter}, {"angle_threshold", args.angle_threshold},
                          {"units", args.units}, {"neighbourhood", options.registration.neighbourhood}};
  if (args.nasal_stent) {
    nlohmann::json sides = nlohmann::json::array();
    for (Side side : result.nasal_stents) sides.push_back(side_name(side));
    report["parameters"]["nasal_stent_parameters"] = {
        {"side", args.stent_side},          {"length_mm", args.stent_length},     {"elevation_deg", args.stent_elevation},
        {"tube_diameter_mm", args.stent_diameter}, {"bulb_diameter_mm", args.stent_bulb}};
    report["nasal_stent"] = {{"sides", sides}, {"volume_mm3", result.stent_volume_mm3}};
  }
  nlohmann::json checks = to_json(plate.checks);
  report["plate"] = {{"path", "plate.stl"},
                     {"printable", plate.checks.printable},
                     {"closed", plate.checks.closed},
                     {"manifold", plate.checks.edge_manifold && plate.checks.vertex_manifold},
                     {"self_intersections", plate.checks.self_intersections},
                     {"volume_mm3", plate.checks.volume_mm3},
                     {"area_mm2", plate.checks.area_mm2},
                     {"thickness_mm", checks["thickness_mm"]},
                     {"fit_mm", {{"median", fit.median}, {"p95", fit.p95}, {"max_penetration", fit.max_penetration},
                                 {"vertices_over_gaps", fit.over_gaps}}},
                     {"problems", plate.checks.problems}};
  report["plate"]["construction"] = plate.from_volume ? "volume" : "shell";
  report["plate"]["cut_away_mm2"] = plate.cut_away_mm2;
  report["plate"]["blocked_out"] = {{"area_mm2", plate.blocked_out_mm2}, {"max_mm", plate.block_out_max_mm}};
  report["plate"]["thickness_within_10_percent"] = result.thickness_within;
  report["plate"]["stand_off_mm"] = {{"max", result.stand_off.max_mm}, {"area_over_1mm_mm2", result.stand_off.area_over_1mm_mm2}};
  report["plate"]["bridge"] = {{"area_mm2", result.stand_off.bridge_mm2}, {"widened_mm2", result.stand_off.bridge_widened_mm2}};
  nlohmann::json outlines = nlohmann::json::array();
  for (const PlateHole& hole : result.hole_outlines)
    outlines.push_back({{"centre", {hole.centre.x() / to_mm, hole.centre.y() / to_mm, hole.centre.z() / to_mm}},
                        {"width_mm", hole.width_mm}});
  report["plate"]["holes_through"] = {{"count", result.holes_through >= 0 ? nlohmann::json(result.holes_through) : nlohmann::json(nullptr)},
                                      {"outlines", outlines}};
  if (plate.from_volume) {
    report["plate"]["volume_because"] = plate.volume_because;
    report["plate"]["folds_beside_the_bridge_spanned"] = plate.spanned_beside_bridge;
    report["plate"]["folds_beside_holes_spanned"] = plate.spanned_beside_holes;
    if (plate.direct_self_intersections > 0) report["plate"]["shell_self_intersections"] = plate.direct_self_intersections;
    else report["plate"]["shell_thickness_within_10_percent"] = plate.shell_thickness_within;
  }
  if (result.registration_quality) report["registration"] = registration_json(*result.registration_quality);
  const DesignTimings& tm = result.timings;
  report["timings_s"] = {{"load", load_s}, {"landmarks", tm.landmarks}, {"registration", tm.registration}, {"plate", tm.plate},
                         {"checks", tm.checks}, {"total", seconds_since(start)}};
  // Within the stages: where the time of the landmarks and of the registration went.
  nlohmann::json split = {{"scan_index", tm.scan_index}};
  if (result.prediction) {
    const StageTimings& network = result.prediction->timings;
    split["network"] = {{"operators", network.operators}, {"stage1", network.stage1}, {"stage2", network.stage2}, {"local", network.local}};
  }
  if (tm.nicp)
    split["nicp"] = {{"setup", tm.nicp->setup}, {"correspondences", tm.nicp->correspondences}, {"assembly", tm.nicp->assembly},
                     {"factorization", tm.nicp->factorization}, {"solve", tm.nicp->solve}, {"guard", tm.nicp->guard},
                     {"solves", tm.nicp_solves}, {"factorizations", tm.nicp_factorizations}};
  report["timings_within_s"] = split;
  report["warnings"] = result.warnings;

  Mesh solid = plate.solid;
  solid.vertices /= to_mm;
  Mesh scan_out = scan;
  scan_out.vertices /= to_mm;
  std::filesystem::create_directories(output);
  write_mesh(solid, output + "/plate.stl");
  write_file_atomically(output + "/report.json", report.dump(2) + "\n");
  write_file_atomically(output + "/design-state.json", design_state(result, report).dump() + "\n");
  Mesh intaglio = plate.intaglio;
  intaglio.vertices /= to_mm;
  ReportMeshes meshes;
  meshes.scan = &scan_out;
  meshes.plate = &solid;
  meshes.intaglio = &intaglio;
  for (const auto& [name, p] : result.landmarks) meshes.landmarks[name] = p / to_mm;
  meshes.scan_to_canonical = result.scan_to_canonical.rotation;
  const Displayed& displayed = display.get();
  meshes.scan_display = &displayed.mesh;
  meshes.scan_view = &displayed.view;
  meshes.picture_margin = picture_margin;
  const SurfaceLocator& locator = result.scan_index->locator();
  meshes.distance_to_scan = [&](const Eigen::Vector3d& p) { return locator.closest(p * to_mm).distance / to_mm; };
  // The view data and the page's pictures at once: each takes about as long.
  std::string view, pictures;
  const std::optional<ScanPictures> drawn = scan_drawn.valid() ? std::optional<ScanPictures>(scan_drawn.get()) : std::nullopt;
  tbb::parallel_invoke([&] { view = view_json(report, meshes); },
                       [&] { pictures = report_pictures(meshes, drawn ? &*drawn : nullptr); });
  if (with_view) write_file_atomically(output + "/view.json", view);
  write_file_atomically(output + "/report.html", report_html(report, view, pictures));
  return report;
}

Command add_design_command(CLI::App& app) {
  struct Arguments : DesignArguments {
    std::string scan, output = "cleftplate-design", landmarks;
  };
  auto args = std::make_shared<Arguments>();
  CLI::App* cmd = app.add_subcommand("design", "Design a plate for a scan: plate.stl, report.json, report.html.");
  cmd->add_option("SCAN", args->scan, "scan file")->required();
  cmd->add_option("-o,--output", args->output, "output folder");
  cmd->add_option("--landmarks", args->landmarks,
                  "landmarks in the scan's coordinates: JSON, or CleftMeter points (.txt); those the file lacks "
                  "come from the network; default: all the network's");
  add_design_options(cmd, *args);
  return [args]() {
    const nlohmann::json report = design_one(*args, args->scan, args->landmarks, args->output,
                                             [](const std::string& line) { std::fprintf(stderr, "%s\n", line.c_str()); });
    for (const auto& w : report["warnings"]) std::fprintf(stderr, "warning: %s\n", w.get<std::string>().c_str());
    const bool printable = report["plate"]["printable"].get<bool>();
    std::printf("%s/plate.stl: %s; report in %s/report.html\n", args->output.c_str(), printable ? "printable" : "NOT printable",
                args->output.c_str());
    return printable ? kSuccess : kNotPrintable;
  };
}

}  // namespace cleftplate::app
