// `cleftplate phantom`, `cleftplate templates` and `cleftplate picture`.
#include "anatomy/phantom.h"
#include "anatomy/template.h"
#include "app/commands.h"
#include "app/render.h"
#include "mesh/io.h"
#include "mesh/error.h"

#include <nlohmann/json.hpp>

#include <cstdio>
#include <filesystem>
#include <memory>

namespace cleftplate::app {

Command add_phantom_command(CLI::App& app) {
  struct Arguments {
    std::string type, side = "none", pose = "canonical", output, truth, family = "heightfield";
    std::uint64_t seed = 1;
    bool cast_base = false, sparse_buccal = false, holes = false;
    double noise = 0;
    int triangles = 150000;
  };
  auto args = std::make_shared<Arguments>();
  CLI::App* cmd = app.add_subcommand("phantom", "Synthetic newborn jaw scan with known truth (landmarks, regions, pose).");
  cmd->add_option("--type", args->type, "cleft type: uclp, bclp, cp, prs")->required()->check(CLI::IsMember({"uclp", "bclp", "cp", "prs"}));
  cmd->add_option("--side", args->side, "uclp: left or right")->check(CLI::IsMember({"left", "right", "none"}));
  cmd->add_option("--seed", args->seed, "random seed (same seed, same phantom)");
  cmd->add_option("--family", args->family,
                  "jaw family: heightfield (the anatomy model's height field) or sculpted (an implicit solid: undercuts, "
                  "lobed segments, shallow to deep clefts, low bases, isotropic meshes)")
      ->check(CLI::IsMember({"heightfield", "sculpted"}));
  cmd->add_flag("--cast-base", args->cast_base, "a closed laboratory cast on a trimmed base instead of an intraoral scan");
  cmd->add_flag("--sparse-buccal", args->sparse_buccal, "intraoral: buccal slope cut short over parts of the arch");
  cmd->add_option("--noise", args->noise, "surface noise σ along the normal, mm")->check(CLI::Range(0.0, 1.0));
  cmd->add_flag("--holes", args->holes, "intraoral: missing patches (deep cleft, vestibule)");
  cmd->add_option("--pose", args->pose, "canonical frame or a random rigid pose")->check(CLI::IsMember({"canonical", "random"}));
  cmd->add_option("--triangles", args->triangles, "approximate triangle count")->check(CLI::Range(2000, 2000000));
  cmd->add_option("-o,--output", args->output, "scan file (.stl, .ply with the regions, .obj, .off)")->required();
  cmd->add_option("--truth", args->truth, "truth file: landmarks, cleft, pose, per-vertex regions (JSON)");
  return [args]() {
    PhantomOptions options;
    options.family = parse_family(args->family);
    options.diagnosis = make_diagnosis(parse_type(args->type), parse_side(args->side));
    options.seed = args->seed;
    options.cast_base = args->cast_base;
    options.sparse_buccal = args->sparse_buccal;
    options.noise = args->noise;
    options.holes = args->holes;
    options.random_pose = args->pose == "random";
    options.triangles = args->triangles;
    format_from_path(args->output);  // refuse an unknown extension before any work
    const Phantom phantom = make_phantom(options);
    write_mesh(phantom.scan, args->output);
    if (!args->truth.empty()) write_file_atomically(args->truth, truth_json(phantom, options).dump(1) + "\n");
    std::printf("%s: %s%s%s%s phantom, %d triangles, %d vertices\n", args->output.c_str(), options.family == PhantomFamily::Sculpted ? "sculpted " : "", type_name(options.diagnosis.type),
                options.diagnosis.side == Side::None ? "" : "-", options.diagnosis.side == Side::None ? "" : side_name(options.diagnosis.side),
                phantom.scan.num_triangles(), phantom.scan.num_vertices());
    return kSuccess;
  };
}

Command add_templates_command(CLI::App& app) {
  auto directory = std::make_shared<std::string>(default_template_directory());
  CLI::App* cmd = app.add_subcommand("templates", "Regenerate the registration templates from the anatomy model's mean jaws.");
  cmd->add_option("-o,--output", *directory, "folder for <type>.ply and <type>.json");
  return [directory]() {
    std::filesystem::create_directories(*directory);
    for (CleftType type : {CleftType::Uclp, CleftType::Bclp, CleftType::Cp, CleftType::Prs}) {
      const Template t = build_template(type);
      save_template(t, *directory);
      std::printf("%s/%s.ply: %d vertices, %d triangles, %zu plate faces, %zu buccal handles\n", directory->c_str(),
                  type_name(type), t.mesh.num_vertices(), t.mesh.num_triangles(), t.plate_faces.size(),
                  t.buccal_handles.size());
    }
    return kSuccess;
  };
}

Command add_picture_command(CLI::App& app) {
  struct Arguments {
    std::string mesh, output, view = "below", landmarks;
    int size = 900;
  };
  auto args = std::make_shared<Arguments>();
  CLI::App* cmd = app.add_subcommand("picture", "Render a mesh (coloured by its regions, if it has them) to PNG.");
  cmd->add_option("MESH", args->mesh, "mesh file")->required();
  cmd->add_option("-o,--output", args->output, "PNG file")->required();
  cmd->add_option("--view", args->view, "below (oral view), side (from the left) or front")
      ->check(CLI::IsMember({"below", "side", "front"}));
  cmd->add_option("--landmarks", args->landmarks, "landmark or truth file to mark");
  cmd->add_option("--size", args->size, "width and height in pixels")->check(CLI::Range(64, 4096));
  return [args]() {
    const Mesh mesh = read_mesh(args->mesh);
    RenderOptions options;
    options.view = args->view == "side" ? View::Side : args->view == "front" ? View::Front : View::Below;
    options.width = options.height = args->size;
    if (!args->landmarks.empty())
      for (const auto& [name, p] : read_landmarks(args->landmarks)) options.markers.push_back(p);
    write_png(render(mesh, options), args->output);
    return kSuccess;
  };
}

}  // namespace cleftplate::app
