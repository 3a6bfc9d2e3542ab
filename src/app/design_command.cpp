// `cleftplate design`: scan + landmarks → registered template → plate → checks → outputs.
#include "anatomy/phantom.h"
#include "anatomy/template.h"
#include "app/commands.h"
#include "app/render.h"
#include "mesh/clean.h"
#include "mesh/error.h"
#include "mesh/io.h"
#include "mesh/units.h"
#include "plate/plate.h"
#include "registration/register.h"

#include <nlohmann/json.hpp>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>

#ifndef CLEFTPLATE_VERSION
#define CLEFTPLATE_VERSION "0.0.0"
#endif

namespace cleftplate::app {

namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

/// The diagnosis from the options, else from a truth file's "cleft", else from the landmark names.
CleftDiagnosis resolve_diagnosis(const std::string& type, const std::string& side, const std::string& landmark_path,
                                 const Landmarks& landmarks, std::string* source) {
  *source = "given";
  if (type != "auto") {
    const CleftType t = parse_type(type);
    return make_diagnosis(t, t == CleftType::Uclp ? parse_side(side == "auto" ? "none" : side) : Side::None);
  }
  std::ifstream file(landmark_path);
  std::stringstream text;
  text << file.rdbuf();
  const nlohmann::json j = nlohmann::json::parse(text.str(), nullptr, false);
  if (j.is_object() && j.contains("cleft") && j["cleft"].contains("type")) {
    *source = "landmark file";
    const CleftType t = parse_type(j["cleft"]["type"].get<std::string>());
    const auto& s = j["cleft"]["side"];
    return make_diagnosis(t, t == CleftType::Uclp && s.is_string() ? parse_side(s.get<std::string>()) : Side::None);
  }
  *source = "landmark names";
  const bool left = landmarks.count(landmark::kCleftLeftMedial) > 0, right = landmarks.count(landmark::kCleftRightMedial) > 0;
  if (left && right) return {CleftType::Bclp, Side::None};
  if (left) return {CleftType::Uclp, Side::Left};
  if (right) return {CleftType::Uclp, Side::Right};
  throw InputError("the cleft type cannot be told from the landmarks (cp or prs?): pass --type");
}

std::string base64(const std::string& bytes) {
  static const char* table = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const unsigned v = (unsigned char)bytes[i] << 16 | (unsigned char)bytes[i + 1] << 8 | (unsigned char)bytes[i + 2];
    for (int s = 18; s >= 0; s -= 6) out += table[(v >> s) & 63];
  }
  if (i < bytes.size()) {
    unsigned v = (unsigned char)bytes[i] << 16;
    if (i + 1 < bytes.size()) v |= (unsigned char)bytes[i + 1] << 8;
    out += table[(v >> 18) & 63];
    out += table[(v >> 12) & 63];
    out += i + 1 < bytes.size() ? table[(v >> 6) & 63] : '=';
    out += '=';
  }
  return out;
}

/// A first, self-contained report: still pictures of the plate on the scan and the numbers.
std::string report_html(const nlohmann::json& report, const Mesh& scan, const Mesh& plate) {
  std::string html = "<!doctype html><html><head><meta charset=\"utf-8\"><title>cleftplate report</title>"
                     "<style>body{font-family:sans-serif;margin:2em}img{width:45%;margin:1%}"
                     ".ok{color:#070}.bad{color:#b00}pre{background:#f4f4f4;padding:1em}</style></head><body>";
  html += "<h1>cleftplate plate design</h1>";
  const bool printable = report["plate"]["printable"].get<bool>();
  html += std::string("<p class=\"") + (printable ? "ok\">Printable" : "bad\">NOT printable") + "</p>";
  for (View view : {View::Below, View::Side}) {
    RenderOptions options;
    options.view = view;
    options.width = options.height = 700;
    const Image image = render_overlay({&scan, &plate}, {{215, 195, 180}, {90, 140, 220}}, options);
    html += "<img alt=\"plate on scan\" src=\"data:image/png;base64," + base64(encode_png(image)) + "\">";
  }
  html += "<pre>" + report.dump(2) + "</pre></body></html>\n";
  return html;
}

}  // namespace

Command add_design_command(CLI::App& app) {
  struct Arguments {
    std::string scan, output = "cleftplate-design", type = "auto", side = "auto", landmarks, units = "auto";
    double buccal_extension = 0, thickness = 2.0, angle_threshold = 0.95;
    bool include_premaxilla = false, nasal_stent = false, no_angle_filter = false;
  };
  auto args = std::make_shared<Arguments>();
  CLI::App* cmd = app.add_subcommand("design", "Design a plate for a scan: plate.stl, report.json, report.html.");
  cmd->add_option("SCAN", args->scan, "scan file")->required();
  cmd->add_option("-o,--output", args->output, "output folder");
  cmd->add_option("--type", args->type, "cleft type: auto, uclp, bclp, cp, prs")->check(CLI::IsMember({"auto", "uclp", "bclp", "cp", "prs"}));
  cmd->add_option("--side", args->side, "uclp side: auto, left, right")->check(CLI::IsMember({"auto", "left", "right"}));
  cmd->add_option("--landmarks", args->landmarks, "landmark file (JSON) in the scan's coordinates");
  cmd->add_option("--buccal-extension", args->buccal_extension, "extend the buccal border by Δd mm")->check(CLI::Range(0.0, 5.0));
  cmd->add_flag("--include-premaxilla", args->include_premaxilla, "bclp: the plate covers the premaxilla");
  cmd->add_option("--thickness", args->thickness, "plate thickness, mm")->check(CLI::Range(1.5, 3.0));
  cmd->add_flag("--nasal-stent", args->nasal_stent, "add a nasal stent");
  cmd->add_flag("--no-angle-filter", args->no_angle_filter, "switch off NICP's angular constraint");
  cmd->add_option("--angle-threshold", args->angle_threshold, "NICP angular constraint threshold")->check(CLI::Range(0.0, 1.0));
  cmd->add_option("--units", args->units, "units of the scan: auto, mm, m, um")->check(CLI::IsMember({"auto", "mm", "m", "um"}));
  return [args]() {
    const auto start = Clock::now();
    if (args->landmarks.empty())
      throw InputError("automatic landmark detection is not available yet: pass --landmarks FILE.json");
    if (args->nasal_stent) throw InputError("the nasal stent is not available yet: leave out --nasal-stent");

    auto stage = Clock::now();
    const ScanInput input = load_scan(args->scan, args->units, args->landmarks);
    const Mesh& scan = input.scan;
    const Landmarks& landmarks = input.landmarks;
    const int input_vertices = input.vertices, input_triangles = input.triangles;
    const double to_mm = input.millimetres_per_unit;
    std::string cleft_source;
    const CleftDiagnosis diagnosis = resolve_diagnosis(args->type, args->side, args->landmarks, landmarks, &cleft_source);
    if (args->include_premaxilla && diagnosis.type != CleftType::Bclp)
      throw InputError("--include-premaxilla is for bilateral clefts (bclp) only");
    const double load_s = seconds_since(stage);
    std::fprintf(stderr, "[1/3] loaded %s: %d triangles, %s%s%s\n", args->scan.c_str(), input_triangles, type_name(diagnosis.type),
                 diagnosis.side == Side::None ? "" : " ", diagnosis.side == Side::None ? "" : side_name(diagnosis.side));

    stage = Clock::now();
    const Template t = load_template(default_template_directory(), diagnosis);
    RegistrationOptions registration;
    registration.buccal_extension = args->buccal_extension;
    registration.nicp.angle_filter = !args->no_angle_filter;
    registration.nicp.angle_threshold = args->angle_threshold;
    const RegistrationResult registered = register_template(t, scan, landmarks, registration);
    const double registration_s = seconds_since(stage);
    std::fprintf(stderr, "[2/3] registered the template (%d solves, %.2f s)\n", registered.nicp.iterations, registration_s);

    stage = Clock::now();
    PlateOptions plate_options;
    plate_options.thickness = args->thickness;
    plate_options.include_premaxilla = args->include_premaxilla;
    Plate plate = make_plate(t, registered.registered, scan, plate_options);
    const double plate_s = seconds_since(stage);
    std::vector<int> ridge;
    if (const auto* region = plate.intaglio.property("region"))
      for (int v = 0; v < plate.intaglio.num_vertices(); ++v)
        if (static_cast<Region>(static_cast<int>(region->values[v])) == Region::Ridge) ridge.push_back(v);
    const PlateFit fit = measure_fit(plate.intaglio, ridge, scan);
    std::fprintf(stderr, "[3/3] plate %s (%.2f s)\n", plate.checks.printable ? "printable" : "NOT printable", plate_s);

    nlohmann::json report;
    report["version"] = CLEFTPLATE_VERSION;
    report["input"] = {{"path", args->scan}, {"vertices", input_vertices}, {"triangles", input_triangles}, {"units", args->units}};
    report["cleft"] = {{"type", type_name(diagnosis.type)},
                       {"side", diagnosis.side == Side::None ? nlohmann::json(nullptr) : nlohmann::json(side_name(diagnosis.side))},
                       {"confidence", nullptr},
                       {"source", "given"},
                       {"from", cleft_source}};
    nlohmann::json points = nlohmann::json::object();
    for (const auto& [name, p] : landmarks) points[name] = {p.x() / to_mm, p.y() / to_mm, p.z() / to_mm};
    report["landmarks"] = points;
    report["parameters"] = {{"buccal_extension_mm", args->buccal_extension}, {"thickness_mm", args->thickness},
                            {"include_premaxilla", args->include_premaxilla}, {"nasal_stent", false},
                            {"angle_filter", !args->no_angle_filter}, {"angle_threshold", args->angle_threshold},
                            {"units", args->units}, {"neighbourhood", registration.neighbourhood}};
    nlohmann::json checks = to_json(plate.checks);
    report["plate"] = {{"path", "plate.stl"},
                       {"printable", plate.checks.printable},
                       {"closed", plate.checks.closed},
                       {"manifold", plate.checks.edge_manifold && plate.checks.vertex_manifold},
                       {"self_intersections", plate.checks.self_intersections},
                       {"volume_mm3", plate.checks.volume_mm3},
                       {"area_mm2", plate.checks.area_mm2},
                       {"thickness_mm", checks["thickness_mm"]},
                       {"fit_mm", {{"median", fit.median}, {"p95", fit.p95}, {"max_penetration", fit.max_penetration}}},
                       {"problems", plate.checks.problems}};
    report["timings_s"] = {{"load", load_s}, {"landmarks", 0.0}, {"registration", registration_s}, {"plate", plate_s},
                           {"checks", 0.0}, {"total", seconds_since(start)}};
    report["warnings"] = nlohmann::json::array();
    if (!plate.checks.printable) report["warnings"].push_back("the plate failed the printability checks: see plate.problems");

    Mesh solid = plate.solid;
    solid.vertices /= to_mm;
    Mesh scan_out = scan;
    scan_out.vertices /= to_mm;
    std::filesystem::create_directories(args->output);
    write_mesh(solid, args->output + "/plate.stl");
    write_file_atomically(args->output + "/report.json", report.dump(2) + "\n");
    write_file_atomically(args->output + "/report.html", report_html(report, scan_out, solid));
    std::printf("%s/plate.stl: %s; report in %s/report.html\n", args->output.c_str(),
                plate.checks.printable ? "printable" : "NOT printable", args->output.c_str());
    return plate.checks.printable ? kSuccess : kNotPrintable;
  };
}

}  // namespace cleftplate::app
