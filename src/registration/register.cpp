#include "registration/register.h"

#include "mesh/error.h"

namespace cleftplate {

RegistrationResult register_template(const Template& t, const Mesh& scan, const Landmarks& scan_landmarks,
                                     const RegistrationOptions& options, const SurfaceLocator* scan_locator) {
  RegistrationResult result;
  Mesh source = t.mesh;

  std::vector<Eigen::Vector3d> from, to;
  std::vector<double> weights;
  std::vector<std::pair<int, Eigen::Vector3d>> pairs;
  for (const auto& [name, vertex] : t.landmark_vertices) {
    const auto it = scan_landmarks.find(name);
    if (it == scan_landmarks.end()) continue;
    from.push_back(source.vertex(vertex));
    to.push_back(it->second);
    weights.push_back(1.0);
    pairs.emplace_back(vertex, it->second);
  }
  if (pairs.size() < 3)
    throw InputError("registration needs at least three of the template's landmarks; the landmark file has " +
                     std::to_string(pairs.size()));
  result.alignment = weighted_procrustes(from, to, weights, options.with_scale);
  // Δd is in the scan's millimetres: the template is extended by Δd / scale, then aligned. The
  // extension leaves the landmark vertices where they are, so the alignment found without it holds.
  if (options.buccal_extension != 0)
    source = extend_buccal(t, {options.buccal_extension / result.alignment.scale, options.neighbourhood}).mesh;
  for (int i = 0; i < source.num_vertices(); ++i)
    source.vertices.row(i) = result.alignment.apply(source.vertex(i)).transpose();

  NicpProblem problem;
  problem.source = &source;
  problem.target = &scan;
  problem.target_locator = scan_locator;
  problem.landmarks = pairs;
  if (const auto* stiffness = source.property("stiffness")) problem.stiffness = stiffness->values;
  problem.no_data.assign(source.num_vertices(), 0);
  // With an extension, the template beyond the plate's buccal border has moved out with the
  // handles: matched to the scan it would pull the extension back, so it follows by stiffness
  // alone.
  for (int v = 0; v < source.num_vertices(); ++v) problem.no_data[v] = t.region(v) == Region::Cleft;
  if (options.buccal_extension != 0) {
    std::vector<char> in_plate(source.num_vertices(), 0);
    for (const auto* faces : {&t.plate_faces, &t.plate_faces_with_premaxilla})
      for (int f : *faces)
        for (int k = 0; k < 3; ++k) in_plate[t.mesh.triangles(f, k)] = 1;
    for (int v = 0; v < source.num_vertices(); ++v)
      if (!in_plate[v] && (t.region(v) == Region::Outside || t.region(v) == Region::Buccal)) problem.no_data[v] = 1;
  }
  result.nicp = nicp(problem, options.nicp);
  result.registered = source;
  result.registered.vertices = result.nicp.vertices;
  return result;
}

}  // namespace cleftplate
