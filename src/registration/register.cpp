#include "registration/register.h"

#include "mesh/error.h"
#include "mesh/topology.h"

#include <algorithm>
#include <cstdio>

namespace cleftplate {

namespace {
/// Which of two landmarks on one point gives way: the one of lower standing.
int standing(const std::string& name) {
  if (name == landmark::kIncisal) return 0;
  if (name.rfind("tuberosity", 0) == 0) return 1;
  if (name.rfind("canine", 0) == 0) return 2;
  return 3;  // the cleft's points: they place the bridge
}

std::string one_decimal(double value) {
  char text[32];
  std::snprintf(text, sizeof text, "%.1f", value);
  return text;
}
std::string mm(double value) { return one_decimal(value) + " mm"; }
}  // namespace

LandmarkAgreement landmark_agreement(const Template& t, const Landmarks& scan_landmarks, bool with_scale) {
  LandmarkAgreement agreement;
  std::vector<std::string> names;
  for (const auto& [name, vertex] : t.landmark_vertices)
    if (scan_landmarks.count(name)) names.push_back(name);
  if (names.size() < 3) return agreement;
  std::map<std::string, bool> kept;
  for (const auto& name : names) kept[name] = true;
  // The alignment of the template to the kept landmarks, but for `left_out` ("" for none).
  auto fit_without = [&](const std::string& left_out) {
    std::vector<Eigen::Vector3d> from, to;
    for (const auto& name : names)
      if (kept[name] && name != left_out) {
        from.push_back(t.mesh.vertex(t.landmark_vertices.at(name)));
        to.push_back(scan_landmarks.at(name));
      }
    return weighted_procrustes(from, to, std::vector<double>(from.size(), 1.0), with_scale);
  };
  auto set_aside = [&](const std::string& name, const std::string& reason) {
    kept[name] = false;
    agreement.set_aside.push_back(name);
    agreement.reasons.push_back(reason);
  };
  // Two landmarks on one point where the template has them apart.
  const double scale = fit_without("").scale;
  for (size_t a = 0; a < names.size(); ++a)
    for (size_t b = a + 1; b < names.size(); ++b) {
      if (!kept[names[a]] || !kept[names[b]]) continue;
      const double apart = scale * (t.mesh.vertex(t.landmark_vertices.at(names[a])) - t.mesh.vertex(t.landmark_vertices.at(names[b]))).norm();
      const double given = (scan_landmarks.at(names[a]) - scan_landmarks.at(names[b])).norm();
      if (apart <= 1.0 || given >= 0.25 * apart) continue;
      const bool first_goes = standing(names[a]) < standing(names[b]);
      const std::string& goes = first_goes ? names[a] : names[b];
      const std::string& stays = first_goes ? names[b] : names[a];
      set_aside(goes, goes + " lies on " + stays + " (" + mm(given) + " apart, " + mm(apart) + " on the template)");
    }
  // Each landmark against where the template, aligned to the others alone, puts it; the one
  // that stands out most is set aside, while four remain.
  auto residual = [&](const SimilarityTransform& alignment, const std::string& name) {
    return (alignment.apply(t.mesh.vertex(t.landmark_vertices.at(name))) - scan_landmarks.at(name)).norm();
  };
  for (;;) {
    int count = 0;
    for (const auto& name : names) count += kept[name];
    if (count < 4) break;
    std::string worst;
    double worst_excess = 0, worst_limit = 0;
    agreement.doubtful.clear();
    for (const auto& name : names) {
      const SimilarityTransform alignment = fit_without(name);
      agreement.residual[name] = residual(alignment, name);
      if (!kept[name]) continue;
      std::vector<double> others;
      for (const auto& other : names)
        if (kept[other] && other != name) others.push_back(residual(alignment, other));
      std::sort(others.begin(), others.end());
      const double median = others[others.size() / 2];
      agreement.typical[name] = median;
      if (agreement.residual[name] > std::max(kDoubtFloor, kOutlierRatio * median)) agreement.doubtful.push_back(name);
      const double limit = std::max(kOutlierFloor, kOutlierRatio * median);
      if (agreement.residual[name] > limit && agreement.residual[name] / limit > worst_excess) {
        worst = name;
        worst_excess = agreement.residual[name] / limit;
        worst_limit = limit;
      }
    }
    if (worst.empty() || count < 5) break;
    set_aside(worst, worst + " lies " + mm(agreement.residual[worst]) + " from where the other landmarks put it (limit " +
                         mm(worst_limit) + ")");
  }
  return agreement;
}

RegistrationResult register_template(const Template& t, const Mesh& scan, const Landmarks& given_landmarks,
                                     const RegistrationOptions& options, const SurfaceLocator* scan_locator) {
  RegistrationResult result;
  Mesh source = t.mesh;

  result.quality.landmarks = landmark_agreement(t, given_landmarks, options.with_scale);
  Landmarks scan_landmarks = given_landmarks;
  for (const auto& name : result.quality.landmarks.set_aside) scan_landmarks.erase(name);
  for (const auto& reason : result.quality.landmarks.reasons) result.quality.review.push_back("landmark set aside: " + reason);
  for (const auto& name : result.quality.landmarks.doubtful)
    result.quality.review.push_back("landmark " + name + " lies " + mm(result.quality.landmarks.residual.at(name)) +
                                    " from where the other landmarks put it: check it (used as given)");
  result.quality.warnings = result.quality.review;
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
    throw InputError("registration needs at least three of the template's landmarks that agree with each other; " +
                     std::to_string(pairs.size()) + " do" +
                     (result.quality.warnings.empty() ? std::string() : " (" + result.quality.warnings.front() + ")"));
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
  // A pull on one vertex raises a cone there, however stiff the template: each landmark moves
  // the template around it as a patch, the landmark's own vertex fully and its neighbours less
  // with distance, all by the landmark's displacement. A patch reaches kPatch (template
  // millimetres), or half way to the next landmark, so that no two patches pull one vertex.
  constexpr double kPatch = 2.0;
  const auto neighbours = vertex_neighbours(source);
  for (const auto& [vertex, point] : pairs) {
    const Eigen::Vector3d centre = t.mesh.vertex(vertex);
    double reach = kPatch;
    for (const auto& [other, other_point] : pairs)
      if (other != vertex) reach = std::min(reach, 0.5 * (t.mesh.vertex(other) - centre).norm());
    const Eigen::Vector3d shift = point - source.vertex(vertex);
    std::vector<int> patch = {vertex};
    std::vector<char> seen(source.num_vertices(), 0);
    seen[vertex] = 1;
    for (size_t k = 0; k < patch.size(); ++k)
      for (int w : neighbours[patch[k]])
        if (!seen[w] && (t.mesh.vertex(w) - centre).norm() < reach) {
          seen[w] = 1;
          patch.push_back(w);
        }
    for (int w : patch) {
      const double falloff = 1 - (t.mesh.vertex(w) - centre).norm() / reach;
      problem.landmarks.emplace_back(w, source.vertex(w) + shift);
      problem.landmark_weights.push_back(falloff * falloff);
    }
  }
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
  // What the plate is made of is what the guard watches: folds beyond it cost nothing.
  // The cleft's part has no data: it follows its neighbours, and the bridge is faired over it
  // in any case.
  problem.guarded_faces.assign(source.num_triangles(), 0);
  for (const auto* faces : {&t.plate_faces, &t.plate_faces_with_premaxilla})
    for (int f : *faces) {
      bool cleft = true;
      for (int c = 0; c < 3; ++c) cleft = cleft && t.region(t.mesh.triangles(f, c)) == Region::Cleft;
      problem.guarded_faces[f] = !cleft;
    }
  result.nicp = nicp(problem, options.nicp);
  result.registered = source;
  result.registered.vertices = result.nicp.vertices;

  RegistrationQuality& q = result.quality;
  q.deformation = result.nicp.quality;
  q.backoffs = result.nicp.backoffs;
  q.guarded_vertices = result.nicp.guarded_vertices;
  std::map<Region, std::pair<int, int>> matched;  // region → matched, counted (the cleft has no data)
  for (int v = 0; v < source.num_vertices(); ++v) {
    if (t.region(v) == Region::Cleft || t.region(v) == Region::Outside) continue;
    auto& [hit, all] = matched[t.region(v)];
    hit += result.nicp.matched[v];
    ++all;
  }
  for (const auto& [region, counts] : matched)
    q.region_coverage[region_name(region)] = static_cast<double>(counts.first) / counts.second;
  if (q.deformation.folds > 0)
    q.warnings.push_back("the registered template folds over " + std::to_string(q.deformation.folds) + " triangles");
  if (q.deformation.overstretched > 0)
    q.warnings.push_back(std::to_string(q.deformation.overstretched) + " template edges stretched or shrunk beyond " +
                         one_decimal(options.nicp.max_stretch) + " times their length");
  for (const auto& [name, share] : q.region_coverage)
    if ((name == std::string("ridge") || name == std::string("palate")) && share < 0.6)
      q.warnings.push_back("only " + std::to_string(static_cast<int>(std::lround(100 * share))) + "% of the template's " + name +
                           " found the scan");
  return result;
}

}  // namespace cleftplate
