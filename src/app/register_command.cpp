// `cleftplate register`: the registered template as an inspection output.
#include "anatomy/phantom.h"
#include "anatomy/template.h"
#include "app/commands.h"
#include "mesh/clean.h"
#include "mesh/error.h"
#include "mesh/io.h"
#include "mesh/units.h"
#include "registration/register.h"

#include <nlohmann/json.hpp>

#include <cstdio>
#include <memory>

namespace cleftplate::app {

nlohmann::json registration_json(const RegistrationQuality& q) {
  nlohmann::json set_aside = nlohmann::json::array();
  for (size_t k = 0; k < q.landmarks.set_aside.size(); ++k)
    set_aside.push_back({{"landmark", q.landmarks.set_aside[k]}, {"reason", q.landmarks.reasons[k]}});
  return {{"folds", q.deformation.folds},
          {"flipped_triangles", q.deformation.flipped},
          {"max_stretch", q.deformation.max_stretch},
          {"overstretched_edges", q.deformation.overstretched},
          {"backoffs", q.backoffs},
          {"guarded_vertices", q.guarded_vertices},
          {"region_coverage", q.region_coverage},
          {"landmark_residuals_mm", q.landmarks.residual},
          {"landmarks_set_aside", set_aside},
          {"warnings", q.warnings}};
}

Command add_register_command(CLI::App& app) {
  struct Arguments {
    std::string scan, landmarks, type, side = "none", output, units = "auto";
    double buccal_extension = 0, angle_threshold = 0.95;
    bool no_angle_filter = false;
  };
  auto args = std::make_shared<Arguments>();
  CLI::App* cmd = app.add_subcommand("register", "Register the template of a cleft type to a scan (inspection output).");
  cmd->add_option("SCAN", args->scan, "scan file")->required();
  cmd->add_option("--landmarks", args->landmarks, "landmark file (JSON) in the scan's coordinates")->required();
  cmd->add_option("--type", args->type, "cleft type: uclp, bclp, cp, prs")->required()->check(CLI::IsMember({"uclp", "bclp", "cp", "prs"}));
  cmd->add_option("--side", args->side, "uclp: left or right")->check(CLI::IsMember({"left", "right", "none"}));
  cmd->add_option("--buccal-extension", args->buccal_extension, "extend the buccal border by this many mm first (ARAP)")
      ->check(CLI::Range(0.0, 5.0));
  cmd->add_flag("--no-angle-filter", args->no_angle_filter, "switch off the angular constraint of NICP");
  cmd->add_option("--angle-threshold", args->angle_threshold, "angular constraint: |cos| below this is rejected")
      ->check(CLI::Range(0.0, 1.0));
  add_units_option(cmd, args->units, "scan");
  cmd->add_option("-o,--output", args->output, "registered template (.ply keeps the region labels)")->required();
  return [args]() {
    format_from_path(args->output);
    const CleftDiagnosis diagnosis = make_diagnosis(parse_type(args->type), parse_side(args->side));
    const ScanInput input = load_scan(args->scan, args->units, args->landmarks);
    const Template t = load_template(default_template_directory(), diagnosis);
    RegistrationOptions options;
    options.buccal_extension = args->buccal_extension;
    options.nicp.angle_filter = !args->no_angle_filter;
    options.nicp.angle_threshold = args->angle_threshold;
    const RegistrationResult result = register_template(t, input.scan, input.landmarks, options);
    Mesh out = result.registered;
    out.vertices /= input.millimetres_per_unit;
    write_mesh(out, args->output);
    const auto& tm = result.nicp.timings;
    std::printf("%s: registered %s template, %d vertices, %d solves (correspondences %.2f s, assembly %.2f s, "
                "factorization %.2f s, solve %.2f s)\n",
                args->output.c_str(), type_name(diagnosis.type), out.num_vertices(), result.nicp.iterations,
                tm.correspondences, tm.assembly, tm.factorization, tm.solve);
    for (const auto& warning : result.quality.warnings) std::fprintf(stderr, "warning: registration: %s\n", warning.c_str());
    return kSuccess;
  };
}

}  // namespace cleftplate::app
