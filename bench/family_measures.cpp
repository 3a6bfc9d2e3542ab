// The measures of ../shared/REAL_CASTS.md on phantom casts of one jaw family, to calibrate a
// family against real newborn casts (their numbers are in that file, not here). Canonical pose:
// the occlusal axis is +z, the tissue faces −z. Prints, for each measure, the median and the range
// over the phantoms.
//
//   family_measures [--family heightfield|sculpted] [--seeds N] [--triangles N] [--noise MM]
//
// uclp left and right and bclp, seeds 1..N each, closed casts (--cast-base).
#include "anatomy/phantom.h"
#include "mesh/geometry.h"
#include "mesh/spatial.h"
#include "mesh/topology.h"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <string>
#include <vector>

namespace {
using namespace cleftplate;

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}
double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(q * (v.size() - 1) + 0.5))];
}

Region region_of(const Mesh& mesh, int v) {
  return static_cast<Region>(static_cast<int>(mesh.property("region")->values[v]));
}

/// Robust σ of each vertex's offset from a quadric fitted to its neighbours within `radius`, and
/// the median |H| of those quadrics, over `samples`.
std::pair<double, double> roughness(const Mesh& mesh, const Vertices& normals, const PointIndex& index,
                                    const std::vector<int>& samples, double radius) {
  std::vector<double> offsets, curvatures;
  for (int v : samples) {
    const Eigen::Vector3d p = mesh.vertex(v), n = normals.row(v).transpose().normalized();
    const Eigen::Vector3d u = n.unitOrthogonal(), w = n.cross(u);
    const auto near = index.within(p, radius);
    if (near.size() < 10) continue;
    Eigen::MatrixXd a(static_cast<Eigen::Index>(near.size()), 6);
    Eigen::VectorXd b(static_cast<Eigen::Index>(near.size()));
    for (size_t k = 0; k < near.size(); ++k) {
      const Eigen::Vector3d d = mesh.vertex(near[k].index) - p;
      const double x = d.dot(u), y = d.dot(w);
      a.row(static_cast<Eigen::Index>(k)) << x * x, x * y, y * y, x, y, 1;
      b(static_cast<Eigen::Index>(k)) = d.dot(n);
    }
    const Eigen::VectorXd c = a.colPivHouseholderQr().solve(b);
    offsets.push_back(std::abs(c(5)));
    curvatures.push_back(std::abs(c(0) + c(2)));
  }
  return {1.4826 * median(offsets), median(curvatures)};
}

/// Surface z seen from below (+z ray from under the jaw) at (x, y), or nullopt; `hits` counts
/// the tissue crossings of the whole ray.
std::optional<double> lowest_z(const SurfaceLocator& locator, const Mesh& mesh, double x, double y, int* hits = nullptr) {
  std::optional<double> first;
  Eigen::Vector3d origin(x, y, -60);
  int skip = -1, count = 0;
  for (int k = 0; k < 12; ++k) {
    const auto hit = locator.first_hit(origin, Eigen::Vector3d::UnitZ(), skip, 1e-6);
    if (!hit) break;
    const int v = mesh.triangles(hit->triangle, 0);
    if (region_of(mesh, v) != Region::Outside) {
      ++count;
      if (!first) first = hit->point.z();
    }
    origin = hit->point;
    skip = hit->triangle;
  }
  if (hits) *hits = count;
  return first;
}

}  // namespace

int main(int argc, char** argv) {
  PhantomFamily family = PhantomFamily::Heightfield;
  int seeds = 5, triangles = 0;
  double noise = 0;
  for (int i = 1; i < argc; ++i) {
    if (i + 1 < argc && !std::strcmp(argv[i], "--family")) family = parse_family(argv[++i]);
    else if (i + 1 < argc && !std::strcmp(argv[i], "--seeds")) seeds = std::atoi(argv[++i]);
    else if (i + 1 < argc && !std::strcmp(argv[i], "--triangles")) triangles = std::atoi(argv[++i]);
    else if (i + 1 < argc && !std::strcmp(argv[i], "--noise")) noise = std::atof(argv[++i]);
    else {
      std::fprintf(stderr, "usage: family_measures [--family heightfield|sculpted] [--seeds N] [--triangles N] [--noise MM]\n");
      return 2;
    }
  }
  if (triangles == 0) triangles = family == PhantomFamily::Sculpted ? 65000 : 150000;
  std::map<std::string, std::vector<double>> m;
  const std::vector<CleftDiagnosis> diagnoses = {{CleftType::Uclp, Side::Left}, {CleftType::Uclp, Side::Right},
                                                 {CleftType::Bclp, Side::None}};
  for (const CleftDiagnosis& diagnosis : diagnoses)
    for (int seed = 1; seed <= seeds; ++seed) {
      PhantomOptions options;
      options.family = family;
      options.diagnosis = diagnosis;
      options.seed = static_cast<std::uint64_t>(seed);
      options.cast_base = true;
      options.noise = noise;
      options.triangles = triangles;
      const Phantom phantom = make_phantom(options);
      const Mesh& mesh = phantom.scan;
      const Landmarks& l = phantom.landmarks;
      m["triangles (thousands)"].push_back(mesh.num_triangles() / 1000.0);
      // Mesh quality.
      std::vector<char> tissue_vertex(mesh.num_vertices());
      for (int v = 0; v < mesh.num_vertices(); ++v) tissue_vertex[v] = region_of(mesh, v) != Region::Outside;
      const EdgeTopology topology = edge_topology(mesh);
      std::vector<double> tissue_edges, all_edges;
      std::vector<int> valence(mesh.num_vertices(), 0);
      for (const auto& e : topology.edges) {
        const double length = (mesh.vertex(e[0]) - mesh.vertex(e[1])).norm();
        all_edges.push_back(length);
        if (tissue_vertex[e[0]] && tissue_vertex[e[1]]) tissue_edges.push_back(length);
        ++valence[e[0]], ++valence[e[1]];
      }
      m["median edge, tissue (mm)"].push_back(median(tissue_edges));
      m["median edge, whole (mm)"].push_back(median(all_edges));
      m["p95 edge, whole (mm)"].push_back(percentile(all_edges, 0.95));
      int six = 0, counted = 0;
      for (int v = 0; v < mesh.num_vertices(); ++v)
        if (tissue_vertex[v]) ++counted, six += valence[v] == 6;
      m["tissue vertices of valence 6 (%)"].push_back(100.0 * six / std::max(1, counted));
      const Eigen::VectorXd areas = triangle_areas(mesh);
      const Vertices tnormals = triangle_normals(mesh);
      std::vector<double> smallest;
      double tissue_area = 0, away = 0, steep = 0, top_area = 0;
      const double top = mesh.vertices.col(2).maxCoeff();
      for (int t = 0; t < mesh.num_triangles(); ++t) {
        bool tissue = true;
        for (int k = 0; k < 3; ++k) tissue &= tissue_vertex[mesh.triangles(t, k)] != 0;
        const Eigen::Vector3d nt = tnormals.row(t).transpose();
        if (!tissue) {
          if (nt.z() > 0.9 && mesh.vertex(mesh.triangles(t, 0)).z() > top - 0.5) top_area += areas(t);
          continue;
        }
        tissue_area += areas(t);
        if (nt.z() > 0) away += areas(t);
        if (std::acos(std::min(1.0, std::abs(nt.z()))) > 60 * M_PI / 180) steep += areas(t);
        double angle = M_PI;
        for (int k = 0; k < 3; ++k) {
          const Eigen::Vector3d a = mesh.vertex(mesh.triangles(t, k)), b = mesh.vertex(mesh.triangles(t, (k + 1) % 3)),
                                c = mesh.vertex(mesh.triangles(t, (k + 2) % 3));
          angle = std::min(angle, std::acos(std::clamp((b - a).normalized().dot((c - a).normalized()), -1.0, 1.0)));
        }
        smallest.push_back(angle * 180 / M_PI);
      }
      m["smallest angle p5, tissue (deg)"].push_back(percentile(smallest, 0.05));
      m["tissue area (mm2)"].push_back(tissue_area);
      m["tissue facing away along the occlusal axis (%)"].push_back(100 * away / tissue_area);
      m["tissue steeper than 60 deg (%)"].push_back(100 * steep / tissue_area);
      m["base footprint (top, mm2)"].push_back(top_area);
      m["cast height (mm)"].push_back(top - mesh.vertices.col(2).minCoeff());
      // Rays along the occlusal axis.
      const SurfaceLocator locator(mesh);
      int rays = 0, multiple = 0;
      const Eigen::Vector3d lo = mesh.vertices.colwise().minCoeff().transpose(), hi = mesh.vertices.colwise().maxCoeff().transpose();
      for (double x = lo.x(); x < hi.x(); x += 0.5)
        for (double y = lo.y(); y < hi.y(); y += 0.5) {
          int hits = 0;
          if (!lowest_z(locator, mesh, x, y, &hits)) continue;
          ++rays;
          multiple += hits > 1;
        }
      m["rays hitting the tissue more than once (%)"].push_back(100.0 * multiple / std::max(1, rays));
      // Arch and vault.
      const ArchMeasures arch = arch_measures(l);
      m["intertuberosity (mm)"].push_back(arch.intertuberosity);
      m["intercanine (mm)"].push_back(arch.intercanine);
      m["arch depth (mm)"].push_back(arch.depth);
      double crest = 0;
      for (const char* name : {landmark::kTuberosityLeft, landmark::kTuberosityRight, landmark::kCanineLeft,
                               landmark::kCanineRight, landmark::kIncisal})
        crest += l.at(name).z() / 5;
      double deepest = -1e9;
      for (int v = 0; v < mesh.num_vertices(); ++v)
        if (region_of(mesh, v) == Region::Palate) deepest = std::max(deepest, mesh.vertices(v, 2));
      m["vault depth below the crest level (palate, mm)"].push_back(deepest - crest);
      // Alveolar gaps: the highest point along the crest between a cleft's landmarks, against them.
      for (const auto& [medial, lateral] : {std::pair{landmark::kCleftLeftMedial, landmark::kCleftLeftLateral},
                                            std::pair{landmark::kCleftRightMedial, landmark::kCleftRightLateral}}) {
        if (!l.count(medial)) continue;
        const Eigen::Vector3d a = l.at(medial), b = l.at(lateral);
        double highest = -1e9;
        for (int k = 0; k <= 40; ++k) {
          const Eigen::Vector3d q = a + (b - a) * (k / 40.0);
          if (const auto z = lowest_z(locator, mesh, q.x(), q.y())) highest = std::max(highest, *z);
        }
        m["alveolar gap depth below the crest (mm)"].push_back(highest - 0.5 * (a.z() + b.z()));
        m["alveolar gap position from the midline (mm)"].push_back(std::abs(0.5 * (a.x() + b.x())));
        m["alveolar gap width, landmark to landmark (mm)"].push_back((a - b).norm());
      }
      // Roughness and curvature on 1,500 tissue vertices.
      std::vector<int> samples;
      for (int v = 0, step = std::max(1, counted / 1500); v < mesh.num_vertices(); ++v)
        if (tissue_vertex[v] && v % step == 0) samples.push_back(v);
      const Vertices normals = vertex_normals(mesh, NormalWeighting::Area);
      const PointIndex index(mesh.vertices);
      for (double radius : {0.5, 1.0, 2.0, 3.0}) {
        const auto [sigma, curvature] = roughness(mesh, normals, index, samples, radius);
        char label[96];
        std::snprintf(label, sizeof label, "roughness: robust sigma of the quadric offset at %.1f mm (mm)", radius);
        m[label].push_back(sigma);
        if (radius == 1.0) m["median |H| at 1 mm (1/mm)"].push_back(curvature);
      }
      std::fprintf(stderr, "%s %s seed %d done\n", family_name(family), type_name(diagnosis.type), seed);
    }
  std::printf("| measure (%s family, %d triangles asked, casts, noise %.2f mm) | median | min | max |\n|---|---|---|---|\n",
              family_name(family), triangles, noise);
  for (const auto& [name, values] : m) {
    const auto [lo, hi] = std::minmax_element(values.begin(), values.end());
    std::printf("| %s | %.3g | %.3g | %.3g |\n", name.c_str(), median(values), *lo, *hi);
  }
  return 0;
}
