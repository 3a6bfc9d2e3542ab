#include "support/cases.h"

#include "anatomy/jaw_model.h"
#include "mesh/spatial.h"
#include "mesh/topology.h"

#include <algorithm>
#include <array>
#include <limits>
#include <stdexcept>
#include <string>

namespace cleftplate::testing {

Mesh arch_alone(const Phantom& phantom) {
  const auto* region = phantom.scan.property("region");
  std::vector<int> arch;
  for (int t = 0; t < phantom.scan.num_triangles(); ++t) {
    bool kept = true;
    for (int k = 0; k < 3; ++k) {
      const auto r = static_cast<Region>(static_cast<int>(region->values[phantom.scan.triangles(t, k)]));
      kept &= r == Region::Ridge || r == Region::Buccal;
    }
    if (kept) arch.push_back(t);
  }
  return submesh_by_triangles(phantom.scan, arch);
}

RegisteredPhantom register_phantom(const PhantomOptions& options, const RegistrationOptions& registration) {
  RegisteredPhantom c;
  c.phantom = make_phantom(options);
  c.t = load_template(default_template_directory(), options.diagnosis);
  c.registration = register_template(c.t, c.phantom.scan, c.phantom.landmarks, registration);
  return c;
}

Landmarks moved_landmark(const Phantom& phantom, const std::string& name, const std::string& towards, double mm) {
  Landmarks moved = phantom.landmarks;
  const SurfaceLocator scan(phantom.scan);
  const Eigen::Vector3d direction = (moved.at(towards) - moved.at(name)).normalized();
  moved[name] = scan.closest(moved.at(name) + mm * direction).point;
  return moved;
}

PhantomOptions posed_phantom(PhantomFamily family, const CleftDiagnosis& diagnosis, std::uint64_t seed, bool cast_base) {
  PhantomOptions options;
  options.family = family;
  options.diagnosis = diagnosis;
  options.seed = seed;
  options.cast_base = cast_base;
  options.random_pose = true;
  options.triangles = 30000;
  return options;
}

PhantomOptions noisy_cast(const CleftDiagnosis& diagnosis, std::uint64_t seed, int triangles) {
  PhantomOptions options;
  options.diagnosis = diagnosis;
  options.seed = seed;
  options.cast_base = true;
  options.random_pose = true;
  options.noise = 0.05;
  options.triangles = triangles;
  return options;
}

double buccal_reach(const Phantom& phantom, const Template& t, const Mesh& registered) {
  const JawModel model(phantom.jaw);
  double sum = 0;
  for (int v : t.buccal_handles) sum += crest_distance(phantom, model, registered.vertex(v));
  return sum / static_cast<double>(t.buccal_handles.size());
}

namespace {

/// Whether scan points lie beneath a plate's intaglio: closest point within 2 mm and off the outline.
class Beneath {
public:
  explicit Beneath(const Mesh& intaglio) : intaglio_(intaglio), locator_(intaglio) {
    const EdgeTopology topology = edge_topology(intaglio);
    for (int e = 0; e < static_cast<int>(topology.edges.size()); ++e)
      if (topology.is_boundary(e)) outline_.push_back({topology.edges[e][0], topology.edges[e][1]});
  }

  bool operator()(const Eigen::Vector3d& p) const {
    const SurfacePoint hit = locator_.closest(p);
    if (hit.distance > 2.0) return false;
    for (const auto& [a, b] : outline_) {
      const Eigen::Vector3d u = intaglio_.vertex(a), v = intaglio_.vertex(b);
      const double t = std::clamp((hit.point - u).dot(v - u) / (v - u).squaredNorm(), 0.0, 1.0);
      if ((hit.point - (u + t * (v - u))).norm() < 1e-3) return false;
    }
    return true;
  }

private:
  const Mesh& intaglio_;
  SurfaceLocator locator_;
  std::vector<std::array<int, 2>> outline_;
};

}  // namespace

double crest_coverage(const Phantom& phantom, const Mesh& intaglio, bool with_premaxilla) {
  if (static_cast<int>(phantom.crest_arc.size()) != phantom.scan.num_vertices())
    throw std::logic_error("crest_coverage: the phantom's crest measures do not match its scan");
  const Beneath beneath(intaglio);
  const auto* region = phantom.scan.property("region");
  // The sculpted family's crest ends at the crest-end landmarks: between a cleft's two, the crest
  // falls into the notch (the carving a quarter of its depth and more) or is the bridge. (The
  // height field's crest measures leave its cleft walls out themselves.)
  std::vector<std::pair<double, double>> clefts;
  if (phantom.family == PhantomFamily::Sculpted) {
    const SurfaceLocator scan(phantom.scan);
    const auto arc_at = [&](const char* name) {
      const SurfacePoint q = scan.closest(phantom.landmarks.at(name));
      int best = phantom.scan.triangles(q.triangle, 0);
      for (int k = 1; k < 3; ++k) {
        const int v = phantom.scan.triangles(q.triangle, k);
        if ((phantom.scan.vertex(v) - q.point).norm() < (phantom.scan.vertex(best) - q.point).norm()) best = v;
      }
      return phantom.crest_arc[best];
    };
    for (const auto& [medial, lateral] : {std::pair{landmark::kCleftLeftMedial, landmark::kCleftLeftLateral},
                                          std::pair{landmark::kCleftRightMedial, landmark::kCleftRightLateral}})
      if (phantom.landmarks.count(medial) && phantom.landmarks.count(lateral))
        clefts.push_back(std::minmax(arc_at(medial), arc_at(lateral)));
  }
  constexpr int kBins = 200;
  std::vector<int> points(kBins, 0), covered(kBins, 0);
  for (int v = 0; v < phantom.scan.num_vertices(); ++v) {
    const Region r = static_cast<Region>(static_cast<int>(region->values[v]));
    if (r != Region::Ridge && !(r == Region::Premaxilla && with_premaxilla)) continue;
    const double arch = phantom.crest_arc[v], offset = phantom.crest_offset[v];
    if (!(std::abs(offset) <= 0.3) || arch <= 0 || arch >= 1) continue;  // NaN: a height field's cleft wall
    if (std::any_of(clefts.begin(), clefts.end(), [&](const auto& c) { return arch > c.first && arch < c.second; })) continue;
    const int bin = std::min(kBins - 1, static_cast<int>(arch * kBins));
    ++points[bin];
    covered[bin] += beneath(phantom.scan.vertex(v));
  }
  int crest = 0, under = 0;
  for (int b = 0; b < kBins; ++b) {
    if (!points[b]) continue;
    ++crest;
    under += 2 * covered[b] > points[b];
  }
  return crest ? static_cast<double>(under) / crest : 0.0;
}

int nearest_vertex(const Mesh& mesh, const Eigen::Vector3d& p) {
  Eigen::Index best = 0;
  (mesh.vertices.rowwise() - p.transpose()).rowwise().squaredNorm().minCoeff(&best);
  return static_cast<int>(best);
}

double region_coverage(const Phantom& phantom, const Mesh& intaglio, Region wanted) {
  const Beneath beneath(intaglio);
  const auto* region = phantom.scan.property("region");
  int points = 0, covered = 0;
  for (int v = 0; v < phantom.scan.num_vertices(); ++v) {
    if (static_cast<Region>(static_cast<int>(region->values[v])) != wanted) continue;
    ++points;
    covered += beneath(phantom.scan.vertex(v));
  }
  return points ? static_cast<double>(covered) / points : 0.0;
}

std::vector<int> buccal_border(const Phantom& phantom, const Template& t, const Mesh& registered, const Mesh& intaglio) {
  const JawModel model(phantom.jaw);
  const auto outline = boundary_vertices(intaglio);
  std::vector<int> border;
  for (int v = 0; v < intaglio.num_vertices(); ++v) {
    if (!outline[v] || crest_distance(phantom, model, intaglio.vertex(v)) <= 1.0) continue;
    for (int h : t.buccal_handles)
      if ((registered.vertex(h) - intaglio.vertex(v)).norm() < 0.5) {
        border.push_back(v);
        break;
      }
  }
  return border;
}

double border_shift(const Mesh& from, const std::vector<int>& vertices, const Mesh& to) {
  if (vertices.empty()) return 0;
  const EdgeTopology topology = edge_topology(to);
  double sum = 0;
  for (int v : vertices) {
    const Eigen::Vector3d p = from.vertex(v);
    double nearest = std::numeric_limits<double>::infinity();
    for (int e = 0; e < topology.num_edges(); ++e) {
      if (!topology.is_boundary(e)) continue;
      const Eigen::Vector3d a = to.vertex(topology.edges[e][0]), b = to.vertex(topology.edges[e][1]);
      const double s = std::clamp((p - a).dot(b - a) / (b - a).squaredNorm(), 0.0, 1.0);
      nearest = std::min(nearest, (p - (a + s * (b - a))).norm());
    }
    sum += nearest;
  }
  return sum / static_cast<double>(vertices.size());
}

namespace {

/// Area-weighted sum of the face normals (length: area) and of the centroids of the faces wholly in
/// `region`, and their total area.
struct RegionFaces {
  Eigen::Vector3d normal = Eigen::Vector3d::Zero(), centroid = Eigen::Vector3d::Zero();
  double area = 0;
};
RegionFaces region_faces(const Mesh& jaw, Region wanted) {
  const auto* region = jaw.property("region");
  if (!region) throw std::invalid_argument("the jaw has no region property");
  RegionFaces out;
  for (int f = 0; f < jaw.num_triangles(); ++f) {
    bool inside = true;
    for (int k = 0; k < 3; ++k)
      inside = inside && static_cast<Region>(static_cast<int>(region->values[jaw.triangles(f, k)])) == wanted;
    if (!inside) continue;
    const Eigen::Vector3d a = jaw.vertex(jaw.triangles(f, 0)), b = jaw.vertex(jaw.triangles(f, 1)),
                          c = jaw.vertex(jaw.triangles(f, 2));
    const Eigen::Vector3d n = 0.5 * (b - a).cross(c - a);
    out.normal += n;
    out.centroid += n.norm() * (a + b + c) / 3;
    out.area += n.norm();
  }
  if (!(out.area > 0)) throw std::invalid_argument(std::string("the jaw has no faces in region ") + region_name(wanted));
  out.centroid /= out.area;
  return out;
}

}  // namespace

PatientAxes patient_axes(const Mesh& jaw, const Landmarks& landmarks) {
  using namespace landmark;
  PatientAxes axes;
  axes.superior = -region_faces(jaw, Region::Palate).normal.normalized();
  axes.origin = 0.5 * (landmarks.at(kTuberosityLeft) + landmarks.at(kTuberosityRight));
  const Eigen::Vector3d forward = landmarks.at(kIncisal) - axes.origin;
  axes.anterior = (forward - forward.dot(axes.superior) * axes.superior).normalized();
  axes.left = axes.superior.cross(axes.anterior);
  return axes;
}

Eigen::Vector3d region_centroid(const Mesh& jaw, Region region) { return region_faces(jaw, region).centroid; }

}  // namespace cleftplate::testing
