#include "app/commands.h"

#include "mesh/io.h"
#include "mesh/units.h"
#include "plate/printability.h"

#include <nlohmann/json.hpp>

#include <cstdio>
#include <iostream>
#include <memory>

namespace cleftplate::app {

namespace {
struct CheckArguments {
  std::string mesh;
  bool json = false;
  std::string units = "auto";
  double min_thickness = 0;
};

const char* yes_no(bool value) { return value ? "yes" : "NO"; }

void print_text(const std::string& path, const PrintabilityReport& r) {
  std::printf("%s: %s\n", path.c_str(), r.printable ? "printable" : "NOT printable");
  std::printf("  triangles %d, vertices %d, components %d\n", r.triangles, r.vertices, r.components);
  std::printf("  closed                 %s (%d boundary edges)\n", yes_no(r.closed), r.boundary_edges);
  std::printf("  edge-manifold          %s (%d edges on more than two triangles)\n", yes_no(r.edge_manifold),
              r.nonmanifold_edges);
  std::printf("  vertex-manifold        %s (%d vertices)\n", yes_no(r.vertex_manifold), r.nonmanifold_vertices);
  std::printf("  consistently oriented  %s (%d edges)\n", yes_no(r.consistently_oriented), r.inconsistent_edges);
  std::printf("  self-intersections     %d pairs\n", r.self_intersections);
  if (r.holes_through >= 0) std::printf("  holes through it       %d\n", r.holes_through);
  else std::printf("  holes through it       not counted (needs a closed, manifold mesh)\n");
  std::printf("  degenerate triangles   %d\n", r.degenerate_triangles);
  std::printf("  bounds a volume        %s\n", yes_no(r.bounds_volume));
  std::printf("  outward oriented       %s\n", yes_no(r.outward_oriented));
  std::printf("  volume                 %.3f mm3\n", r.volume_mm3);
  std::printf("  area                   %.3f mm2\n", r.area_mm2);
  std::printf("  bounding box           [%.3f, %.3f, %.3f] .. [%.3f, %.3f, %.3f] mm\n", r.bounds.min.x(), r.bounds.min.y(),
              r.bounds.min.z(), r.bounds.max.x(), r.bounds.max.y(), r.bounds.max.z());
  if (r.thickness_mm.measured)
    std::printf("  thickness              min %.3f, p5 %.3f, median %.3f, max %.3f mm (%d rays)\n", r.thickness_mm.min,
                r.thickness_mm.p5, r.thickness_mm.median, r.thickness_mm.max, r.thickness_mm.samples);
  else
    std::printf("  thickness              not measured (needs a closed, oriented mesh)\n");
  for (const auto& p : r.problems) std::printf("  problem: %s\n", p.c_str());
}
}  // namespace

Command add_check_command(CLI::App& app) {
  auto args = std::make_shared<CheckArguments>();
  CLI::App* check = app.add_subcommand("check", "Printability report of any mesh: closed, manifold, oriented, "
                                                "self-intersections, volume, thickness.");
  check->add_option("MESH", args->mesh, "mesh file (.stl, .ply, .obj, .off)")->required();
  check->add_flag("--json", args->json, "print the report as JSON");
  add_units_option(check, args->units, "file");
  check->add_option("--min-thickness", args->min_thickness, "thinnest acceptable wall in mm (p5 of the area); 0 = none")
      ->check(CLI::NonNegativeNumber);
  check->footer("Exit status: 0 printable, 3 not printable, 1 unreadable input, 2 usage error.");
  return [args]() {
    Mesh mesh = read_mesh(args->mesh);
    to_millimetres(mesh, parse_units(args->units), args->mesh);
    PrintabilityOptions options;
    options.min_thickness_mm = args->min_thickness;
    const PrintabilityReport report = check_printability(mesh, options);
    if (args->json) {
      nlohmann::json j = to_json(report);
      j["path"] = args->mesh;
      std::cout << j.dump(2) << "\n";
    } else {
      print_text(args->mesh, report);
    }
    return report.printable ? kSuccess : kNotPrintable;
  };
}

}  // namespace cleftplate::app
