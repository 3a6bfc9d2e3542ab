#include "anatomy/template.h"

#include "anatomy/jaw_model.h"
#include "anatomy/phantom.h"
#include "mesh/error.h"
#include "mesh/io.h"
#include "mesh/fairing.h"
#include "mesh/remesh.h"
#include "mesh/spatial.h"
#include "mesh/topology.h"

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#ifndef CLEFTPLATE_ASSET_DIR
#define CLEFTPLATE_ASSET_DIR "assets"
#endif

namespace cleftplate {

namespace {

constexpr int kTemplateGrid = 68;          // 2·68² = 9248 triangles
constexpr double kTemplateBeyondFold = 1.0;  // template ends 1 mm beyond the fold: an outside strip
constexpr int kRelaxations = 40;
constexpr double kBclpCleftStiffness = 10.0;  // thesis §3.3.1: stiff regions beside the premaxilla
constexpr double kOutsideStiffness = 4.0;     // beyond the fold: follow, never fold
// The plate's buccal border lies this far (horizontally) short of the vestibular fold: the buccal
// extension Δd (0–2 mm) moves it towards the fold, which it reaches at Δd = 2 mm. Beyond the fold
// the cheek wall is an undercut that no plate can be inserted past.
constexpr double kBorderShortOfFold = 2.0;

/// Heights of the template over its xy positions: the healthy tissue of each segment, with the
/// cleft bridged by a biharmonic membrane as a healthy jaw would have it.
std::vector<char> lift_template(const JawModel& model, Mesh& mesh) {
  std::vector<char> in_cleft(mesh.num_vertices(), 0);
  for (int i = 0; i < mesh.num_vertices(); ++i) {
    const Eigen::Vector2d xy = mesh.vertices.row(i).head<2>().transpose();
    mesh.vertices(i, 2) = model.sample_uncarved(xy).height;
    in_cleft[i] = model.sample(xy).cleft_weight > 0.0;
  }
  // The membrane's operator is that of the flat xy grid: a thin plate over the oral plane.
  Mesh flat = mesh;
  flat.vertices.col(2).setZero();
  mesh.vertices.col(2) = biharmonic_fill(flat, mesh.vertices.col(2), in_cleft);
  return in_cleft;
}

std::vector<int> ordered_by(const std::vector<int>& ids, const std::vector<double>& key) {
  std::vector<int> sorted = ids;
  std::sort(sorted.begin(), sorted.end(), [&](int a, int b) { return key[a] < key[b]; });
  return sorted;
}

}  // namespace

Region Template::region(int vertex) const {
  return static_cast<Region>(static_cast<int>(mesh.property("region")->values[vertex]));
}

Template build_template(CleftType type, double edge_length) {
  Template t;
  t.diagnosis = make_diagnosis(type, type == CleftType::Uclp ? Side::Left : Side::None);
  // Drawn in the jaw model's mirrored frame, like the phantoms, and mirrored into the canonical one
  // at the end (the names keep their sides).
  const JawModel model(mean_jaw(t.diagnosis), JawFrame::Mirrored);

  // The structured grid of the phantoms (without their irregularities), on the template's outline.
  const Eigen::Vector2d centre = model.outline_centre();
  const int n = kTemplateGrid;
  std::vector<double> radius(1440);
  for (size_t k = 0; k < radius.size(); ++k)
    radius[k] = model.outline_radius(2 * M_PI * k / radius.size(), [](double) { return kTemplateBeyondFold; });
  auto outline_at = [&](double angle) {
    double u = angle / (2 * M_PI) * radius.size();
    u -= std::floor(u / radius.size()) * radius.size();
    const size_t i = static_cast<size_t>(u) % radius.size(), j = (i + 1) % radius.size();
    const double f = u - std::floor(u);
    return (1 - f) * radius[i] + f * radius[j];
  };
  Mesh& mesh = t.mesh;
  auto index = [n](int i, int j) { return j * (n + 1) + i; };
  mesh.vertices.resize((n + 1) * (n + 1), 3);
  std::vector<char> on_boundary(mesh.num_vertices(), 0);
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) {
      const double u = -1 + 2.0 * i / n, v = -1 + 2.0 * j / n;
      const Eigen::Vector2d disk(u * std::sqrt(1 - v * v / 2), v * std::sqrt(1 - u * u / 2));
      const Eigen::Vector2d xy = centre + outline_at(std::atan2(disk.y(), disk.x())) * disk;
      mesh.vertices.row(index(i, j)) << xy.x(), xy.y(), 0;
      on_boundary[index(i, j)] = i == 0 || j == 0 || i == n || j == n;
    }
  mesh.triangles.resize(2 * n * n, 3);
  int f = 0;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const int a = index(i, j), b = index(i + 1, j), c = index(i, j + 1), d = index(i + 1, j + 1);
      if ((i + j) % 2 == 0) {
        mesh.triangles.row(f++) << a, d, b;
        mesh.triangles.row(f++) << a, c, d;
      } else {
        mesh.triangles.row(f++) << a, c, b;
        mesh.triangles.row(f++) << b, c, d;
      }
    }

  // Tangential relaxation towards equal 3D edge lengths: each interior vertex moves (in xy) to
  // the centroid of its neighbours in 3D; heights are then taken from the model again.
  lift_template(model, mesh);
  const auto neighbours = vertex_neighbours(mesh);
  for (int iteration = 0; iteration < kRelaxations; ++iteration) {
    Vertices moved = mesh.vertices;
    for (int v = 0; v < mesh.num_vertices(); ++v) {
      if (on_boundary[v]) continue;
      Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
      for (int w : neighbours[v]) centroid += mesh.vertex(w);
      centroid /= static_cast<double>(neighbours[v].size());
      moved.row(v).head<2>() = 0.5 * (mesh.vertices.row(v).head<2>() + centroid.head<2>().transpose());
    }
    mesh.vertices = moved;
    lift_template(model, mesh);
  }

  // Isotropic remeshing removes the grid's distorted corners (near the canines, where a sliver
  // folds under registration); heights then come from the model again.
  mesh = isotropic_remesh(mesh, edge_length, 6);
  lift_template(model, mesh);
  delaunay_flips(mesh);
  const auto adjacent = vertex_neighbours(mesh);

  // Regions, stiffness, landmarks, plate sets, handles.
  const double premaxilla_back = model.premaxilla_back();
  std::vector<double> region(mesh.num_vertices()), stiffness(mesh.num_vertices(), 1.0), arch(mesh.num_vertices());
  std::vector<char> beside_premaxilla(mesh.num_vertices(), 0), short_of_border(mesh.num_vertices(), 0);
  const double border = model.parameters().fold_distance - kBorderShortOfFold;
  for (int v = 0; v < mesh.num_vertices(); ++v) {
    const JawSample s = model.sample(mesh.vertices.row(v).head<2>().transpose());
    region[v] = static_cast<int>(s.region);
    short_of_border[v] = s.buccal_distance <= border;
    arch[v] = s.arch_parameter;
    if (s.region == Region::Outside) stiffness[v] = kOutsideStiffness;
    if (type == CleftType::Bclp && s.cleft_weight > 0 && mesh.vertices(v, 1) > premaxilla_back - 1.0) {
      beside_premaxilla[v] = 1;
      stiffness[v] = kBclpCleftStiffness;
    }
  }
  mesh.set_property("region", PropertyType::UInt8, region);
  mesh.set_property("stiffness", PropertyType::Float32, stiffness);

  const PointIndex vertices(mesh.vertices);
  for (const auto& [name, l] : model.landmarks()) t.landmark_vertices[name] = vertices.nearest(l, 1).front().index;

  // Without the premaxilla, the plate also leaves out the clefts beside it, all but the ring next
  // to the lateral segments: it bridges the first of the cleft, so that its edge stands off the
  // crest's end instead of on it.
  std::vector<char> edge_of_lateral(mesh.num_vertices(), 0);
  for (int v = 0; v < mesh.num_vertices(); ++v) {
    if (!beside_premaxilla[v]) continue;
    for (int w : adjacent[v]) {
      const Region r = static_cast<Region>(static_cast<int>(region[w]));
      if (!beside_premaxilla[w] && r != Region::Premaxilla && r != Region::Cleft && r != Region::Outside) edge_of_lateral[v] = 1;
    }
  }
  auto plate_region = [&](int v, bool with_premaxilla) {
    const Region r = static_cast<Region>(static_cast<int>(region[v]));
    if (r == Region::Premaxilla) return with_premaxilla;
    if (r == Region::Outside || !short_of_border[v]) return false;
    return with_premaxilla || !beside_premaxilla[v] || edge_of_lateral[v];
  };
  for (int tri = 0; tri < mesh.num_triangles(); ++tri) {
    bool plain = true, with = true;
    for (int k = 0; k < 3; ++k) {
      plain &= plate_region(mesh.triangles(tri, k), false);
      with &= plate_region(mesh.triangles(tri, k), true);
    }
    if (plain) t.plate_faces.push_back(tri);
    if (with) t.plate_faces_with_premaxilla.push_back(tri);
  }
  if (type != CleftType::Bclp) t.plate_faces_with_premaxilla = t.plate_faces;

  // Buccal handles: buccal vertices of the plate with a neighbour beyond its border.
  std::vector<int> handles;
  for (int v = 0; v < mesh.num_vertices(); ++v) {
    if (static_cast<Region>(static_cast<int>(region[v])) != Region::Buccal || !short_of_border[v]) continue;
    for (int w : adjacent[v])
      if (!short_of_border[w]) {
        handles.push_back(v);
        break;
      }
  }
  t.buccal_handles = ordered_by(handles, arch);
  mirror_x(t.mesh);
  return t;
}

Template mirror_template(const Template& left) {
  Template right = left;
  right.diagnosis.side = Side::Right;
  mirror_x(right.mesh);
  right.landmark_vertices.clear();
  for (const auto& [name, v] : left.landmark_vertices) right.landmark_vertices[mirrored_landmark_name(name)] = v;
  // Along the arch the handles now run the other way round.
  std::reverse(right.buccal_handles.begin(), right.buccal_handles.end());
  return right;
}

void save_template(const Template& t, const std::string& directory) {
  const std::string stem = directory + "/" + type_name(t.diagnosis.type);
  write_mesh(t.mesh, stem + ".ply");
  nlohmann::json j;
  j["type"] = type_name(t.diagnosis.type);
  j["side"] = t.diagnosis.type == CleftType::Uclp ? "left" : "none";
  j["landmark_vertices"] = t.landmark_vertices;
  j["plate_faces"] = t.plate_faces;
  j["plate_faces_with_premaxilla"] = t.plate_faces_with_premaxilla;
  j["buccal_handles"] = t.buccal_handles;
  nlohmann::json regions = nlohmann::json::array();
  for (int k = 0; k < kRegionCount; ++k) regions.push_back(region_name(static_cast<Region>(k)));
  j["region_names"] = regions;
  write_file_atomically(stem + ".json", j.dump(1) + "\n");
}

Template load_template(const std::string& directory, const CleftDiagnosis& diagnosis) {
  const std::string stem = directory + "/" + type_name(diagnosis.type);
  Template t;
  t.diagnosis = diagnosis;
  t.mesh = read_mesh(stem + ".ply");
  std::ifstream file(stem + ".json");
  if (!file) throw InputError(stem + ".json: template description missing");
  std::stringstream text;
  text << file.rdbuf();
  try {
    const nlohmann::json j = nlohmann::json::parse(text.str());
    t.landmark_vertices = j.at("landmark_vertices").get<std::map<std::string, int>>();
    t.plate_faces = j.at("plate_faces").get<std::vector<int>>();
    t.plate_faces_with_premaxilla = j.at("plate_faces_with_premaxilla").get<std::vector<int>>();
    t.buccal_handles = j.at("buccal_handles").get<std::vector<int>>();
  } catch (const nlohmann::json::exception& e) {
    throw InputError(stem + ".json: not a template description (" + std::string(e.what()) + ")");
  }
  if (!t.mesh.property("region") || !t.mesh.property("stiffness"))
    throw InputError(stem + ".ply: the template lacks its region or stiffness property");
  auto check_ids = [&](const std::vector<int>& ids, int limit, const char* what) {
    for (int id : ids)
      if (id < 0 || id >= limit) throw InputError(stem + ".json: " + what + " index out of range");
  };
  check_ids(t.plate_faces, t.mesh.num_triangles(), "plate face");
  check_ids(t.plate_faces_with_premaxilla, t.mesh.num_triangles(), "plate face");
  check_ids(t.buccal_handles, t.mesh.num_vertices(), "handle");
  for (const auto& [name, v] : t.landmark_vertices) check_ids({v}, t.mesh.num_vertices(), "landmark vertex");
  if (diagnosis.type == CleftType::Uclp && diagnosis.side == Side::Right) {
    Template left = t;
    left.diagnosis.side = Side::Left;
    return mirror_template(left);
  }
  return t;
}

std::string default_template_directory() {
  if (const char* assets = std::getenv("CLEFTPLATE_ASSETS")) return std::string(assets) + "/templates";
  return std::string(CLEFTPLATE_ASSET_DIR) + "/templates";
}

}  // namespace cleftplate
