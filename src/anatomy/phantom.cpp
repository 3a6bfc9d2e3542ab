#include "anatomy/phantom.h"

#include "anatomy/ramps.h"
#include "anatomy/random.h"
#include "anatomy/sculpted.h"
#include "mesh/clean.h"
#include "mesh/error.h"
#include "mesh/geometry.h"
#include "mesh/spatial.h"
#include "mesh/topology.h"

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include <tbb/parallel_for.h>

#include <cmath>
#include <limits>
#include <fstream>
#include <sstream>

namespace cleftplate {

namespace {

constexpr int kOutlineSamples = 1440;

/// A smooth random function of the arch parameter, for borders that vary along the arch.
struct ArchNoise {
  std::array<double, 4> amplitude{}, phase{};
  ArchNoise(Random& r, double scale) {
    for (int k = 0; k < 4; ++k) {
      amplitude[k] = r.uniform(-scale, scale) / (k + 1);
      phase[k] = r.uniform(0, 2 * M_PI);
    }
  }
  double operator()(double s) const {
    double v = 0;
    for (int k = 0; k < 4; ++k) v += amplitude[k] * std::sin(2 * M_PI * (k + 1) * s + phase[k]);
    return v;
  }
};

/// Monotone warp of [-1, 1] onto itself (ends fixed), for a non-uniform triangle density.
struct Warp {
  double a1 = 0, a2 = 0;
  double operator()(double u) const {
    return u + a1 / M_PI * std::sin(M_PI * (u + 1)) + a2 / (2 * M_PI) * std::sin(2 * M_PI * (u + 1));
  }
};

/// The outline as a radius per angle around the model's outline centre.
struct Outline {
  Eigen::Vector2d centre;
  std::vector<double> radius;  // kOutlineSamples values over [0, 2π)
  double at(double angle) const {
    double t = angle / (2 * M_PI) * kOutlineSamples;
    t -= std::floor(t / kOutlineSamples) * kOutlineSamples;
    const int i = static_cast<int>(t) % kOutlineSamples, j = (i + 1) % kOutlineSamples;
    const double f = t - std::floor(t);
    return (1 - f) * radius[i] + f * radius[j];
  }
};

Outline make_outline(const JawModel& model, const std::function<double(double)>& beyond_fold,
                     const std::function<double(double)>& ragged, double blur_degrees) {
  Outline outline;
  outline.centre = model.outline_centre();
  outline.radius.resize(kOutlineSamples);
  for (int i = 0; i < kOutlineSamples; ++i) {
    const double angle = 2 * M_PI * i / kOutlineSamples;
    outline.radius[i] = model.outline_radius(angle, beyond_fold) + ragged(angle);
  }
  // Where a cleft opens through the lip the two segments end at different distances: blur the
  // outline so that the grid mapped onto it does not fold across the step.
  const double sigma = blur_degrees * kOutlineSamples / 360.0;
  const int half = static_cast<int>(std::ceil(3 * sigma));
  std::vector<double> weights(2 * half + 1);
  for (int k = -half; k <= half; ++k) weights[k + half] = std::exp(-0.5 * std::pow(k / sigma, 2));
  const std::vector<double> raw = outline.radius;
  for (int i = 0; i < kOutlineSamples; ++i) {
    double sum = 0, total = 0;
    for (int k = -half; k <= half; ++k) {
      sum += weights[k + half] * raw[(i + k + kOutlineSamples) % kOutlineSamples];
      total += weights[k + half];
    }
    outline.radius[i] = std::max(sum / total, 3.0);
  }
  return outline;
}

struct Grid {
  bool valid = false;  // no folded triangle
  Mesh mesh;
  std::vector<int> boundary;  // the outline's vertices, counter-clockwise seen from above
};

/// Where the outline turns sharply (a cleft opening through the lip), a grid cell can fold over:
/// smooth the interior vertices around any triangle that faces the wrong way until none does.
bool untangle(Mesh& mesh, int n) {
  const auto neighbours = vertex_neighbours(mesh);
  auto on_boundary = [n](int v) {
    const int i = v % (n + 1), j = v / (n + 1);
    return i == 0 || j == 0 || i == n || j == n;
  };
  for (int pass = 0; pass < 200; ++pass) {
    std::vector<char> move(mesh.num_vertices(), 0);
    bool folded = false;
    for (int t = 0; t < mesh.num_triangles(); ++t) {
      const Eigen::Vector2d a = mesh.vertices.row(mesh.triangles(t, 0)).head<2>();
      const Eigen::Vector2d b = mesh.vertices.row(mesh.triangles(t, 1)).head<2>();
      const Eigen::Vector2d c = mesh.vertices.row(mesh.triangles(t, 2)).head<2>();
      // Triangles face −z: clockwise seen from above, negative signed area.
      if ((b - a).x() * (c - a).y() - (b - a).y() * (c - a).x() < 1e-9) continue;
      folded = true;
      for (int k = 0; k < 3; ++k) {
        move[mesh.triangles(t, k)] = 1;
        for (int w : neighbours[mesh.triangles(t, k)]) move[w] = 1;
      }
    }
    if (!folded) return true;
    for (int v = 0; v < mesh.num_vertices(); ++v) {
      if (!move[v] || on_boundary(v)) continue;
      Eigen::Vector2d centroid = Eigen::Vector2d::Zero();
      for (int w : neighbours[v]) centroid += mesh.vertices.row(w).head<2>().transpose();
      mesh.vertices.row(v).head<2>() = centroid.transpose() / static_cast<double>(neighbours[v].size());
    }
  }
  return false;
}

/// A structured n×n grid on the square, mapped onto the disk (elliptical grid mapping) and
/// then radially onto the outline. Triangles face −z (towards the tongue).
Grid make_grid(const Outline& outline, int n, const Warp& warp_u, const Warp& warp_v, double jitter, Random& r) {
  Grid grid;
  auto index = [n](int i, int j) { return j * (n + 1) + i; };
  grid.mesh.vertices.resize((n + 1) * (n + 1), 3);
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) {
      double u = -1 + 2.0 * i / n, v = -1 + 2.0 * j / n;
      if (i > 0 && i < n && j > 0 && j < n && jitter > 0) {
        u += r.uniform(-jitter, jitter) * 2.0 / n;
        v += r.uniform(-jitter, jitter) * 2.0 / n;
      }
      u = warp_u(u);
      v = warp_v(v);
      const Eigen::Vector2d disk(u * std::sqrt(1 - v * v / 2), v * std::sqrt(1 - u * u / 2));
      const double angle = std::atan2(disk.y(), disk.x());
      const Eigen::Vector2d xy = outline.centre + outline.at(angle) * disk;
      grid.mesh.vertices.row(index(i, j)) << xy.x(), xy.y(), 0;
    }
  grid.mesh.triangles.resize(2 * n * n, 3);
  int t = 0;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const int a = index(i, j), b = index(i + 1, j), c = index(i, j + 1), d = index(i + 1, j + 1);
      // Seen from below (−z), counter-clockwise; the diagonal alternates.
      if ((i + j) % 2 == 0) {
        grid.mesh.triangles.row(t++) << a, d, b;
        grid.mesh.triangles.row(t++) << a, c, d;
      } else {
        grid.mesh.triangles.row(t++) << a, c, b;
        grid.mesh.triangles.row(t++) << b, c, d;
      }
    }
  grid.valid = untangle(grid.mesh, n);
  for (int i = 0; i < n; ++i) grid.boundary.push_back(index(i, 0));
  for (int j = 0; j < n; ++j) grid.boundary.push_back(index(n, j));
  for (int i = n; i > 0; --i) grid.boundary.push_back(index(i, n));
  for (int j = n; j > 0; --j) grid.boundary.push_back(index(0, j));
  return grid;
}

/// Closes the anatomy into a laboratory cast: vertical walls up to a flat base (+z) and the base
/// itself, fanned from the outline centre.
void add_cast_base(Mesh& mesh, const std::vector<int>& boundary, const Eigen::Vector2d& centre, double top) {
  // Rows about 3 mm apart: the walls cost few triangles beside the anatomy.
  const int rows = std::max(2, static_cast<int>(std::ceil((top - mesh.vertices.col(2).minCoeff()) / 3.0)));
  const int k = static_cast<int>(boundary.size());
  std::vector<Eigen::Vector3d> vertices;
  std::vector<Eigen::Vector3i> triangles;
  for (int i = 0; i < mesh.num_vertices(); ++i) vertices.push_back(mesh.vertex(i));
  for (int t = 0; t < mesh.num_triangles(); ++t) triangles.push_back(mesh.triangles.row(t).transpose());
  std::vector<std::vector<int>> ring(rows + 1);
  ring[0] = boundary;
  for (int row = 1; row <= rows; ++row)
    for (int i = 0; i < k; ++i) {
      const Eigen::Vector3d base = mesh.vertex(boundary[i]);
      ring[row].push_back(static_cast<int>(vertices.size()));
      vertices.push_back({base.x(), base.y(), base.z() + (top - base.z()) * row / rows});
    }
  // The boundary runs counter-clockwise seen from +z; the walls face outward.
  for (int row = 0; row < rows; ++row)
    for (int i = 0; i < k; ++i) {
      const int a = ring[row][i], b = ring[row][(i + 1) % k], c = ring[row + 1][i], d = ring[row + 1][(i + 1) % k];
      triangles.push_back({a, b, d});
      triangles.push_back({a, d, c});
    }
  const int hub = static_cast<int>(vertices.size());
  vertices.push_back({centre.x(), centre.y(), top});
  for (int i = 0; i < k; ++i) triangles.push_back({ring[rows][i], ring[rows][(i + 1) % k], hub});
  mesh.vertices.resize(static_cast<Eigen::Index>(vertices.size()), 3);
  for (size_t i = 0; i < vertices.size(); ++i) mesh.vertices.row(i) = vertices[i].transpose();
  mesh.triangles.resize(static_cast<Eigen::Index>(triangles.size()), 3);
  for (size_t i = 0; i < triangles.size(); ++i) mesh.triangles.row(i) = triangles[i].transpose();
}

Eigen::Matrix4d random_pose(Random& r) {
  Eigen::Quaterniond q(r.normal(), r.normal(), r.normal(), r.normal());
  q.normalize();
  Eigen::Matrix4d pose = Eigen::Matrix4d::Identity();
  pose.topLeftCorner<3, 3>() = q.toRotationMatrix();
  pose.topRightCorner<3, 1>() << r.uniform(-40, 40), r.uniform(-40, 40), r.uniform(-40, 40);
  return pose;
}

Phantom make_left_or_unsided(const PhantomOptions& options) {
  Phantom phantom;
  phantom.diagnosis = options.diagnosis;
  phantom.jaw = sample_jaw(options.diagnosis, options.seed);
  const JawModel model(phantom.jaw, JawFrame::Mirrored);
  const JawParameters& jaw = phantom.jaw;
  // One stream per feature, so that switching a feature on leaves everything else as it was.
  Random streams(options.seed * 0xD1B54A32D192ED03ULL + 17);
  Random r(streams.fork()), spans_random(streams.fork()), holes_random(streams.fork()), noise_random(streams.fork());

  // Where the surface ends: casts show the land beyond the vestibule, intraoral scans stop
  // near the fold, raggedly, and (sparse buccal) well short of it over parts of the arch.
  const ArchNoise border_noise(r, options.cast_base ? 0.6 : 1.2);
  std::vector<std::array<double, 3>> short_spans;  // centre s, half-width in s, how much shorter (mm)
  if (options.sparse_buccal && !options.cast_base) {
    Random& r = spans_random;
    const int spans = r.integer(1, 3);
    for (int k = 0; k < spans; ++k) {
      // Anywhere along the lateral segments, left or right.
      const double s = r.chance(0.5) ? r.uniform(0.05, 0.35) : r.uniform(0.65, 0.95);
      const double deepest_cut = jaw.fold_distance - jaw.ridge_half_width - 1.0;
      short_spans.push_back({s, r.uniform(0.06, 0.16), r.uniform(0.45, 1.0) * deepest_cut});
    }
  }
  const double land = r.uniform(2.0, 4.0);
  const double intraoral_reach = r.uniform(-0.3, 1.2);
  auto beyond_fold = [&](double s) {
    double beyond = options.cast_base ? jaw.cheek_width + land + border_noise(s) : intraoral_reach + border_noise(s);
    for (const auto& [centre, half, cut] : short_spans)
      beyond -= cut * smoothstep(1.5 - std::abs(s - centre) / half * 1.5 + 0.5);
    return beyond;
  };
  std::array<double, 12> ragged_amplitude{}, ragged_phase{};
  for (int k = 0; k < 12; ++k) {
    ragged_amplitude[k] = options.cast_base ? 0.0 : r.uniform(0.0, 0.12) / (1 + 0.3 * k);
    ragged_phase[k] = r.uniform(0, 2 * M_PI);
  }
  auto ragged = [&](double angle) {
    double v = 0;
    for (int k = 0; k < 12; ++k) v += ragged_amplitude[k] * std::sin((9 + 7 * k) * angle + ragged_phase[k]);
    return v;
  };

  // Grid resolution for the requested count (the cast adds walls and base: about 8% more).
  const int n = std::max(20, static_cast<int>(std::lround(std::sqrt(options.triangles / (options.cast_base ? 2.17 : 2.0)))));
  Warp warp_u, warp_v;
  if (!options.cast_base) {
    warp_u = {r.uniform(-0.22, 0.22), r.uniform(-0.1, 0.1)};
    warp_v = {r.uniform(-0.22, 0.22), r.uniform(-0.1, 0.1)};
  }
  // The sharper the outline turns, the more it is blurred, until the grid lies flat.
  const std::uint64_t grid_seed = r.fork();
  Outline outline;
  Grid grid;
  for (double blur : {1.5, 3.0, 6.0, 12.0, 24.0}) {
    outline = make_outline(model, beyond_fold, ragged, blur);
    Random grid_random(grid_seed);
    grid = make_grid(outline, n, warp_u, warp_v, options.cast_base ? 0.0 : 0.3, grid_random);
    if (grid.valid) break;
  }
  Mesh& mesh = grid.mesh;
  std::vector<double> region(mesh.num_vertices());
  std::vector<double> depth(mesh.num_vertices());
  for (int i = 0; i < mesh.num_vertices(); ++i) {
    const JawSample s = model.sample(mesh.vertices.row(i).head<2>().transpose());
    mesh.vertices(i, 2) = s.height;
    region[i] = static_cast<int>(s.region);
    depth[i] = s.cleft_weight;
  }
  const int anatomy_vertices = mesh.num_vertices();

  if (options.cast_base) {
    double rim = -1e9;
    for (int v : grid.boundary) rim = std::max(rim, mesh.vertices(v, 2));
    const double top = std::max(rim + r.uniform(10, 20), mesh.vertices.col(2).maxCoeff() + 3.0);
    add_cast_base(mesh, grid.boundary, outline.centre, top);
    region.resize(mesh.num_vertices(), static_cast<int>(Region::Outside));
    depth.resize(mesh.num_vertices(), 0);
  }
  mesh.set_property("region", PropertyType::UInt8, region);

  if (options.holes && !options.cast_base) {
    // Scanners miss deep, narrow parts of the cleft and the buccal vestibule.
    Random& r = holes_random;
    const int count = r.integer(2, 6);
    std::vector<std::pair<Eigen::Vector2d, double>> holes;
    for (int attempt = 0; attempt < 200 && static_cast<int>(holes.size()) < count; ++attempt) {
      const int v = r.integer(0, anatomy_vertices - 1);
      const bool deep = depth[v] > 0.8, buccal = region[v] == static_cast<int>(Region::Buccal);
      if (!deep && !buccal && !r.chance(0.15)) continue;
      const Eigen::Vector2d centre = mesh.vertices.row(v).head<2>().transpose();
      const double radius = r.uniform(0.8, 2.5);
      bool near_landmark = false;
      for (const auto& [name, l] : model.landmarks())
        near_landmark |= (l.head<2>() - centre).norm() < radius + 3.0;
      if (!near_landmark) holes.emplace_back(centre, radius);
    }
    std::vector<int> kept;
    for (int t = 0; t < mesh.num_triangles(); ++t) {
      const Eigen::Vector2d c = (mesh.vertex(mesh.triangles(t, 0)) + mesh.vertex(mesh.triangles(t, 1)) +
                                 mesh.vertex(mesh.triangles(t, 2))).head<2>() / 3.0;
      bool inside = false;
      for (const auto& [centre, radius] : holes) inside |= (c - centre).norm() < radius;
      if (!inside) kept.push_back(t);
    }
    mesh = submesh_by_triangles(mesh, kept);
    remove_nonmanifold_fans(mesh);
    keep_largest_component(mesh);
  }

  if (options.noise > 0) {
    // An intraoral scan is noisy along its normals. A cast's noise stays a height field (only
    // the anatomy moves, only along z), so that it can never fold into itself or its walls.
    const Vertices normals = vertex_normals(mesh, NormalWeighting::Area);
    const std::vector<char> fixed = [&] {
      std::vector<char> flags(mesh.num_vertices(), 0);
      if (options.cast_base) {
        for (int i = anatomy_vertices; i < mesh.num_vertices(); ++i) flags[i] = 1;
        for (int v : grid.boundary) flags[v] = 1;
      }
      return flags;
    }();
    for (int i = 0; i < mesh.num_vertices(); ++i) {
      const double displacement = noise_random.normal(0, options.noise);
      if (fixed[i]) continue;
      if (options.cast_base) mesh.vertices(i, 2) += displacement;
      else mesh.vertices.row(i) += displacement * normals.row(i);
    }
  }
  order_vertices_by_first_use(mesh);

  // The truth lies on the scan that was made, noise included.
  const SurfaceLocator locator(mesh);
  for (const auto& [name, l] : model.landmarks()) phantom.landmarks[name] = locator.closest(l).point;
  phantom.scan = std::move(mesh);
  return phantom;
}

}  // namespace

double crest_distance(const Phantom& phantom, const JawModel& model, const Eigen::Vector3d& scan_point) {
  const Eigen::Matrix4d inverse = phantom.pose.inverse();
  const Eigen::Vector3d canonical = inverse.topLeftCorner<3, 3>() * scan_point + inverse.topRightCorner<3, 1>();
  return model.sample(canonical.head<2>()).buccal_distance;
}

void mirror_x(Mesh& mesh) {
  mesh.vertices.col(0) *= -1;
  mesh.triangles.col(1).swap(mesh.triangles.col(2));
}

const char* family_name(PhantomFamily family) {
  return family == PhantomFamily::Sculpted ? "sculpted" : "heightfield";
}

PhantomFamily parse_family(const std::string& text) {
  if (text == "heightfield") return PhantomFamily::Heightfield;
  if (text == "sculpted") return PhantomFamily::Sculpted;
  throw InputError("unknown jaw family '" + text + "' (heightfield or sculpted)");
}

namespace {

/// The family's phantom in the canonical frame.
Phantom make_canonical_phantom(const PhantomOptions& options) {
  if (options.family == PhantomFamily::Sculpted) return make_sculpted_phantom(options);
  // Drawn in the jaw model's mirrored frame (JawFrame::Mirrored), then mirrored into the canonical
  // one. uclp right is the mirror image of uclp left: drawn as uclp left, its mirror image is the
  // drawing itself, with the sides' names swapped.
  const bool right = options.diagnosis.type == CleftType::Uclp && options.diagnosis.side == Side::Right;
  PhantomOptions drawn = options;
  if (right) drawn.diagnosis.side = Side::Left;
  Phantom phantom = make_left_or_unsided(drawn);
  Landmarks canonical;
  if (right) {
    for (const auto& [name, l] : phantom.landmarks) canonical[mirrored_landmark_name(name)] = l;
  } else {
    mirror_x(phantom.scan);
    for (const auto& [name, l] : phantom.landmarks) canonical[name] = {-l.x(), l.y(), l.z()};
  }
  phantom.landmarks = canonical;
  phantom.diagnosis = options.diagnosis;
  phantom.jaw.diagnosis = options.diagnosis;
  // Where each vertex lies against the crest, from the model at its place in the canonical frame
  // (a height field: its x and y); none on the walls of a cleft, beyond the crest's ends.
  const JawModel model(phantom.jaw);
  const int n = phantom.scan.num_vertices();
  phantom.crest_arc.resize(n);
  phantom.crest_offset.resize(n);
  tbb::parallel_for(0, n, [&](int v) {
    const JawSample sample = model.sample(phantom.scan.vertex(v).head<2>());
    phantom.crest_arc[v] = sample.arch_parameter;
    phantom.crest_offset[v] = sample.cleft_weight < 0.01 ? sample.buccal_distance : std::numeric_limits<double>::quiet_NaN();
  });
  return phantom;
}

}  // namespace

Phantom make_phantom(const PhantomOptions& options) {
  if (options.triangles < 2000 || options.triangles > 2000000)
    throw InputError("--triangles must lie between 2000 and 2000000 (asked for " + std::to_string(options.triangles) + ")");
  if (!(options.noise >= 0 && options.noise <= 1.0))
    throw InputError("--noise must lie between 0 and 1 mm");
  Phantom phantom = make_canonical_phantom(options);
  if (options.random_pose) {
    Random r(options.seed * 0xA24BAED4963EE407ULL + 99);
    phantom.pose = random_pose(r);
    transform(phantom.scan, phantom.pose);
    for (auto& [name, l] : phantom.landmarks)
      l = phantom.pose.topLeftCorner<3, 3>() * l + phantom.pose.topRightCorner<3, 1>();
  }
  return phantom;
}

void random_warp(Phantom& phantom, std::uint64_t seed, double strength) {
  Random r(seed * 0xE7037ED1A0B428DBULL + 3);
  const Eigen::Vector3d centre = phantom.scan.vertices.colwise().mean().transpose();
  Eigen::Quaterniond q(r.normal(), r.normal(), r.normal(), r.normal());
  q.normalize();
  const Eigen::Matrix3d axes = q.toRotationMatrix();
  const Eigen::Vector3d scale(1 + strength * r.uniform(-0.12, 0.12), 1 + strength * r.uniform(-0.12, 0.12),
                              1 + strength * r.uniform(-0.12, 0.12));
  const Eigen::Matrix3d linear = axes * scale.asDiagonal() * axes.transpose();
  struct Wave {
    Eigen::Vector3d direction, wave;  // displacement direction; wave vector (rad/mm)
    double amplitude, phase;
  };
  std::vector<Wave> waves;
  for (int k = 0; k < 3; ++k) {
    Eigen::Vector3d direction(r.normal(), r.normal(), r.normal()), wave(r.normal(), r.normal(), r.normal());
    const double length = r.uniform(25, 60);
    // Each wave's gradient stays below 0.15, the three with the scale below 0.6: no fold.
    const double amplitude = strength * std::min(2.0, 0.15 * length / (2 * M_PI)) * r.uniform(0.3, 1.0);
    waves.push_back({direction.normalized(), wave.normalized() * (2 * M_PI / length), amplitude, r.uniform(0, 2 * M_PI)});
  }
  const auto map = [&](const Eigen::Vector3d& p) {
    const Eigen::Vector3d x = p - centre;
    Eigen::Vector3d out = centre + linear * x;
    for (const Wave& w : waves) out += w.amplitude * std::sin(w.wave.dot(x) + w.phase) * w.direction;
    return out;
  };
  for (int v = 0; v < phantom.scan.num_vertices(); ++v) phantom.scan.vertices.row(v) = map(phantom.scan.vertex(v)).transpose();
  for (auto& [name, l] : phantom.landmarks) l = map(l);
}

nlohmann::json landmarks_json(const Landmarks& landmarks) {
  nlohmann::json points = nlohmann::json::object();
  for (const auto& [name, l] : landmarks) points[name] = {l.x(), l.y(), l.z()};
  return {{"landmarks", points}};
}

nlohmann::json truth_json(const Phantom& phantom, const PhantomOptions& options) {
  nlohmann::json j = landmarks_json(phantom.landmarks);
  j["cleft"] = {{"type", type_name(phantom.diagnosis.type)},
                {"side", phantom.diagnosis.type == CleftType::Uclp ? nlohmann::json(side_name(phantom.diagnosis.side))
                                                                   : nlohmann::json(nullptr)}};
  nlohmann::json pose = nlohmann::json::array();
  for (int r = 0; r < 4; ++r) pose.push_back({phantom.pose(r, 0), phantom.pose(r, 1), phantom.pose(r, 2), phantom.pose(r, 3)});
  j["pose"] = pose;
  j["generator"] = {{"family", family_name(phantom.family)}, {"seed", options.seed},           {"cast_base", options.cast_base},
                    {"sparse_buccal", options.sparse_buccal}, {"noise_mm", options.noise},
                    {"holes", options.holes},         {"random_pose", options.random_pose},
                    {"triangles", phantom.scan.num_triangles()}, {"vertices", phantom.scan.num_vertices()}};
  nlohmann::json names = nlohmann::json::array();
  for (int k = 0; k < kRegionCount; ++k) names.push_back(region_name(static_cast<Region>(k)));
  std::vector<int> per_vertex;
  if (const auto* region = phantom.scan.property("region"))
    for (double v : region->values) per_vertex.push_back(static_cast<int>(v));
  j["regions"] = {{"names", names}, {"per_vertex", per_vertex}};
  return j;
}

Landmarks read_landmarks(const std::string& path) {
  std::ifstream file(path);
  if (!file) throw InputError(path + ": cannot open the landmark file");
  std::stringstream text;
  text << file.rdbuf();
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text.str());
  } catch (const nlohmann::json::exception& e) {
    throw InputError(path + ": not valid JSON (" + std::string(e.what()) + ")");
  }
  if (!j.is_object() || !j.contains("landmarks") || !j["landmarks"].is_object())
    throw InputError(path + ": a landmark file needs an object \"landmarks\": {name: [x, y, z]}");
  Landmarks landmarks;
  const auto& known = all_landmark_names();
  for (const auto& [name, value] : j["landmarks"].items()) {
    if (std::find(known.begin(), known.end(), name) == known.end())
      throw InputError(path + ": unknown landmark '" + name + "'");
    if (!value.is_array() || value.size() != 3 || !value[0].is_number() || !value[1].is_number() || !value[2].is_number())
      throw InputError(path + ": landmark '" + name + "' must be [x, y, z]");
    const Eigen::Vector3d p(value[0].get<double>(), value[1].get<double>(), value[2].get<double>());
    if (!p.allFinite()) throw InputError(path + ": landmark '" + name + "' is not finite");
    landmarks[name] = p;
  }
  return landmarks;
}

std::optional<CleftDiagnosis> stated_diagnosis(const nlohmann::json& file) {
  if (!file.is_object() || !file.contains("cleft") || !file["cleft"].is_object() || !file["cleft"].contains("type") ||
      !file["cleft"]["type"].is_string())
    return std::nullopt;
  const CleftType type = parse_type(file["cleft"]["type"].get<std::string>());
  const auto& side = file["cleft"]["side"];
  return make_diagnosis(type, type == CleftType::Uclp && side.is_string() ? parse_side(side.get<std::string>()) : Side::None);
}

}  // namespace cleftplate
