// Registration and plate on anatomy unlike the templates': phantoms of the sculpted family and
// randomly warped phantoms of the heightfield family, every diagnosis, casts and intraoral scans
// (some with sparse buccal data and holes), random poses, registered with their truth landmarks.
// One CSV row per scan, then a table per family, type and style.
//
//   robustness_sweep [--seeds N] [--first S] [--triangles T] [--family F] [--csv FILE] [--dump DIR] [--only SEED]
//                    [--follow-hollows 1]
//
// --dump writes each scan (a sculpted one with its crest measures, Phantom::crest_arc and
// crest_offset), registered template, plate and its tissue side there (canonical frame), named by
// seed;
// --only SEED runs that scan alone; --follow-hollows 1 makes the plates without blocking out hollows.
//
// Columns:
// - printable (the plate's own checks), and whether the shell was made as a volume (`volume`):
//   because it intersected itself, or because it kept the thickness over too little of its tissue
//   side (`volume_for_thickness`); `spanned`: a volume whose folds beside the bridge were spanned
//   rather than left out, for fewer holes through it;
// - self-intersecting pairs of the plate as written (and where: tissue side, oral side, rim);
// - folds: plate triangles the registration turned more than 90° from the aligned template;
//   stretch: the largest edge length ratio of the registered template;
// - thickness_within: the share of the tissue side's area whose ray straight into the plate
//   (as `check` casts them) meets the other side within 2 mm ± 10%;
// - thickness_attainable: the same share for the plate whose oral side lies exactly 2 mm from
//   its tissue side everywhere (the points at that distance from the intaglio, not a mesh): where
//   the tissue side is concave more tightly than the thickness (a groove, a dimple, a fold of the
//   vault), that plate too is thicker along the ray. Any plate on this tissue side whose oral side
//   is nowhere nearer than 2 mm to it is at least as thick along every ray;
// - ridge_median: the ridge intaglio's median distance to the scan (measure_fit);
// - penetration_p99: over the plate's vertices within 0.5 mm of the scan (off its edges), the
//   99th percentile of how deep they lie inside the tissue;
// - spike: the farthest tissue-side vertex from the scan, off the outline and off the
//   template's cleft region, where the scan has surface; spike_off_bridge: the same off the
//   plate's own bridge (the cleft region and where the plate's repairs widened it), and
//   bridge_widened_mm2: the area of that widening;
// - crest_coverage: the share of the ridge's scan points beneath the intaglio (the whole ridge
//   region, both slopes); crest_line_coverage: the share of the crest line itself, tuberosity to
//   tuberosity, that the plate covers (testing::crest_coverage: 200 bins along the arch; the
//   premaxilla's left out, as the plate leaves it);
// - landmark_residual, set_aside: the landmark agreement check (register.h); cut_away_mm2;
// - holes: how many holes go through the plate (the genus of its closed surface, 1 − χ/2 for one
//   piece); a plate made as a volume has one wherever it left out a part wider than its thickness.
#include "anatomy/template.h"
#include "mesh/geometry.h"
#include "mesh/intersections.h"
#include "mesh/io.h"
#include "mesh/spatial.h"
#include "mesh/topology.h"
#include "plate/plate.h"
#include "registration/register.h"
#include "support/cases.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <numeric>
#include <string>

using namespace cleftplate;

namespace {

struct Style {
  const char* name;
  bool cast, sparse, holes;
};
constexpr Style kStyles[] = {{"cast", true, false, false}, {"intraoral", false, false, false}, {"intraoral-sparse-holes", false, true, true}};

struct Row {
  std::string family, type, style;
  int seed = 0;
  bool printable = false;
  int pairs = 0, pairs_tissue = 0, pairs_oral = 0, pairs_rim = 0;
  int folds = 0;
  double stretch = 0;
  double thickness_within = 0;
  double thickness_attainable = 0;
  double ridge_median = 0, penetration_p99 = 0, spike = 0, spike_off_bridge = 0, bridge_widened = 0, coverage = 0, crest_line = 0;
  double seconds = 0;
  double landmark_residual = 0;
  std::string set_aside;
  bool volume = false, volume_for_thickness = false, spanned = false, spanned_holes = false;
  double cut_away = 0;
  int holes = 0;
  std::vector<PlateHole> outlines;  // holes_through: where the tissue side has an inner outline
};

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size())))];
}

Row run(PhantomFamily family, const CleftDiagnosis& diagnosis, const Style& style, int seed, int triangles, const std::string& dump,
        const PlateOptions& plate_options) {
  Row row;
  row.family = family == PhantomFamily::Sculpted ? "sculpted" : "heightfield-warped";
  row.type = testing::diagnosis_label(diagnosis);
  row.style = style.name;
  row.seed = seed;
  const auto start = std::chrono::steady_clock::now();
  PhantomOptions options = testing::noisy_cast(diagnosis, static_cast<std::uint64_t>(seed), triangles);
  options.family = family;
  options.cast_base = style.cast;
  options.sparse_buccal = style.sparse;
  options.holes = style.holes;
  Phantom phantom = make_phantom(options);
  if (family == PhantomFamily::Heightfield) random_warp(phantom, static_cast<std::uint64_t>(seed) * 7919 + 13, 1.0);
  const Template t = load_template(default_template_directory(), diagnosis);
  const ScanIndex index(phantom.scan);
  const RegistrationResult registration = register_template(t, phantom.scan, phantom.landmarks, {}, &index.locator());
  const Plate plate = make_plate(t, registration.registered, phantom.scan, plate_options, &index);
  row.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  row.printable = plate.checks.printable;
  row.volume = plate.from_volume;
  row.volume_for_thickness = plate.from_volume && plate.direct_self_intersections == 0;
  row.spanned = plate.spanned_beside_bridge;
  row.spanned_holes = plate.spanned_beside_holes;
  row.cut_away = plate.cut_away_mm2;
  for (const auto& [name, r] : registration.quality.landmarks.residual) row.landmark_residual = std::max(row.landmark_residual, r);
  for (const auto& name : registration.quality.landmarks.set_aside) row.set_aside += (row.set_aside.empty() ? "" : " ") + name;
  if (!dump.empty()) {
    // In the canonical frame, for pictures.
    const Eigen::Matrix4d back = phantom.pose.inverse();
    auto canonical = [&](Mesh m) {
      for (int i = 0; i < m.num_vertices(); ++i)
        m.vertices.row(i) = (back.topLeftCorner<3, 3>() * m.vertex(i) + back.topRightCorner<3, 1>()).transpose();
      return m;
    };
    const std::string stem = dump + "/" + std::to_string(seed);
    Mesh scan = canonical(phantom.scan);
    if (!phantom.crest_arc.empty()) {  // the sculpted family's: where each point lies against the crest
      scan.set_property("crest_arc", PropertyType::Float32, phantom.crest_arc);
      scan.set_property("crest_offset", PropertyType::Float32, phantom.crest_offset);
    }
    write_mesh(scan, stem + "-scan.ply");
    write_mesh(canonical(registration.registered), stem + "-registered.ply");
    write_mesh(canonical(plate.solid), stem + "-plate.stl");
    write_mesh(canonical(plate.intaglio), stem + "-intaglio.ply");
  }

  // The registration's folds and stretch over the plate's faces, against the aligned template.
  {
    Mesh aligned = t.mesh;
    for (int i = 0; i < aligned.num_vertices(); ++i) aligned.vertices.row(i) = registration.alignment.apply(t.mesh.vertex(i)).transpose();
    const Vertices before = triangle_normals(aligned), after = triangle_normals(registration.registered);
    for (int f : t.plate_faces) row.folds += before.row(f).dot(after.row(f)) < 0;
    const EdgeTopology edges = edge_topology(t.mesh);
    std::vector<double> ratio;
    for (const auto& [a, b] : edges.edges)
      ratio.push_back((registration.registered.vertex(a) - registration.registered.vertex(b)).norm() /
                      std::max(1e-9, (aligned.vertex(a) - aligned.vertex(b)).norm()));
    row.stretch = *std::max_element(ratio.begin(), ratio.end());
  }

  // Where the shell intersects itself: its first n vertices are the tissue side, the next n the
  // oral side, the rest the rim.
  const int n = plate.intaglio.num_vertices();
  const SelfIntersections found = find_self_intersections(plate.solid);
  row.pairs = static_cast<int>(found.pairs.size());
  for (const auto& [a, b] : found.pairs) {
    int tissue = 0, oral = 0, rim = 0;
    for (int f : {a, b})
      for (int c = 0; c < 3; ++c) {
        const int v = plate.solid.triangles(f, c);
        (v < n ? tissue : v < 2 * n ? oral : rim)++;
      }
    if (rim) ++row.pairs_rim;
    else if (tissue >= oral) ++row.pairs_tissue;
    else ++row.pairs_oral;
  }

  // Thickness along rays from the tissue side's triangles straight into the plate (as `check`
  // casts them), against 2 mm ± 10%. The intaglio faces the oral side: into the plate.
  {
    row.thickness_within = thickness_within(plate, 2.0);
    const Vertices normals = triangle_normals(plate.intaglio);
    const Eigen::VectorXd areas = triangle_areas(plate.intaglio);
    const double total = areas.sum();

    // The plate 2 mm from its tissue side everywhere: along each ray, the first point that far
    // from the intaglio (the distance grows by at most the step, so each step is the shortfall).
    const SurfaceLocator on_intaglio(plate.intaglio);
    std::vector<double> attained(plate.intaglio.num_triangles(), 0.0);
    tbb::parallel_for(0, plate.intaglio.num_triangles(), [&](int f) {
      const Eigen::Vector3d c = (plate.intaglio.vertex(plate.intaglio.triangles(f, 0)) + plate.intaglio.vertex(plate.intaglio.triangles(f, 1)) +
                                 plate.intaglio.vertex(plate.intaglio.triangles(f, 2))) / 3.0;
      const Eigen::Vector3d n = normals.row(f).transpose();
      double s = 0;
      for (int step = 0; step < 400 && s <= 2.2; ++step) {
        const double d = on_intaglio.closest(c + s * n).distance;
        if (d >= 2.0 - 1e-6) break;
        s += std::max(2.0 - d, 1e-3);
      }
      if (std::abs(s - 2.0) <= 0.2) attained[f] = areas[f];
    });
    row.thickness_attainable = total > 0 ? std::accumulate(attained.begin(), attained.end(), 0.0) / total : 0;
  }

  // Fit, depth, spikes.
  const auto* region = plate.intaglio.property("region");
  auto region_of = [&](int v) { return static_cast<Region>(static_cast<int>(region->values[v])); };
  row.ridge_median = measure_fit(plate.intaglio, region_vertices(plate.intaglio, Region::Ridge), phantom.scan, &index).median;
  const PlateStandOff stand_off = measure_stand_off(plate.intaglio, phantom.scan, &index);
  row.spike_off_bridge = stand_off.max_mm;
  row.bridge_widened = stand_off.bridge_widened_mm2;
  const auto outline = boundary_vertices(plate.intaglio);
  const auto scan_edge = boundary_vertices(phantom.scan);
  for (int v = 0; v < n; ++v) {
    const SurfacePoint hit = index.locator().closest(plate.intaglio.vertex(v));
    const bool bridge = region && region_of(v) == Region::Cleft;
    // Over a hole or beyond the scan's edge there is no tissue to measure against (as measure_fit).
    bool over_gap = false;
    for (int c = 0; c < 3; ++c) over_gap |= scan_edge[phantom.scan.triangles(hit.triangle, c)] && hit.distance > 0.05;
    if (over_gap) continue;
    if (!bridge && !outline[v]) row.spike = std::max(row.spike, hit.distance);
    // Inside the tissue: the plate's oral normal points away from the scan point.
  }
  // How deep the plate goes into the tissue: its vertices within 0.5 mm of the scan, inside it
  // (behind the scan's surface as its normals face), off its edges.
  {
    const Vertices scan_normals = vertex_normals(phantom.scan, NormalWeighting::Area);
    std::vector<double> inside;
    for (int v = 0; v < plate.solid.num_vertices(); ++v) {
      const SurfacePoint hit = index.locator().closest(plate.solid.vertex(v));
      if (hit.distance > 0.5) continue;
      bool on_edge = false;
      for (int c = 0; c < 3; ++c) on_edge |= scan_edge[phantom.scan.triangles(hit.triangle, c)] != 0;
      if (on_edge) continue;
      const Eigen::Vector3d n = interpolated_normal(phantom.scan, scan_normals, hit);
      inside.push_back(std::max(0.0, (hit.point - plate.solid.vertex(v)).dot(n)));
    }
    row.penetration_p99 = quantile(inside, 0.99);
  }
  row.coverage = testing::region_coverage(phantom, plate.intaglio, Region::Ridge);
  row.crest_line = testing::crest_coverage(phantom, plate.intaglio, false);
  row.holes = genus(plate.solid);
  row.outlines = holes_through(plate);
  {
    const Eigen::Matrix4d back = phantom.pose.inverse();
    const auto* bridge = plate.intaglio.property("bridge");
    const SurfaceLocator on_intaglio(plate.intaglio);
    for (const PlateHole& h : row.outlines) {
      const SurfacePoint at = on_intaglio.closest(h.centre);
      const int v = plate.intaglio.triangles(at.triangle, 0);
      const Eigen::Vector3d c = back.topLeftCorner<3, 3>() * h.centre + back.topRightCorner<3, 1>();
      std::fprintf(stderr, "seed %d: a hole %.2f mm wide (outline %.1f mm) at (%.1f, %.1f, %.1f) canonical, %s, %s\n", seed, h.width_mm,
                   h.outline_mm, c.x(), c.y(), c.z(), region ? region_name(region_of(v)) : "-",
                   bridge && bridge->values[v] ? "on the bridge" : "off the bridge");
    }
  }
  return row;
}

}  // namespace

int main(int argc, char** argv) {
  int seeds = 2, first = 101, triangles = 60000;
  std::string only, csv_path, dump;
  int single = -1;
  PlateOptions plate_options;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--seeds")) seeds = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--first")) first = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--triangles")) triangles = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--family")) only = argv[i + 1];
    else if (!std::strcmp(argv[i], "--csv")) csv_path = argv[i + 1];
    else if (!std::strcmp(argv[i], "--dump")) dump = argv[i + 1];
    else if (!std::strcmp(argv[i], "--only")) single = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--follow-hollows")) plate_options.block_out = std::strcmp(argv[i + 1], "1") != 0;
  }
  FILE* csv = csv_path.empty() ? stdout : std::fopen(csv_path.c_str(), "w");
  std::fprintf(csv, "family,type,style,seed,printable,pairs,pairs_tissue,pairs_oral,pairs_rim,folds,stretch,thickness_within,ridge_median,"
                    "penetration_p99,spike,crest_coverage,seconds,landmark_residual,set_aside,volume,cut_away_mm2,thickness_attainable,"
                    "spike_off_bridge,bridge_widened_mm2,holes,volume_for_thickness,spanned,hole_outlines,widest_hole_mm,spanned_beside_holes,crest_line_coverage\n");
  std::vector<Row> rows;
  int k = 0;
  for (const PhantomFamily family : {PhantomFamily::Sculpted, PhantomFamily::Heightfield}) {
    if (!only.empty() && only != family_name(family)) continue;
    for (int s = 0; s < seeds; ++s)
      for (const auto& diagnosis : testing::kEveryDiagnosis)
        for (const Style& style : kStyles) {
          const int seed = first + (k++);
          if (single >= 0 && seed != single) continue;
          const Row r = run(family, diagnosis, style, seed, triangles, dump, plate_options);
          rows.push_back(r);
          std::fprintf(csv, "%s,%s,%s,%d,%d,%d,%d,%d,%d,%d,%.3f,%.4f,%.4f,%.4f,%.3f,%.3f,%.2f,%.2f,%s,%d,%.1f,%.4f,%.3f,%.1f,%d,%d,%d,%d,%.2f,%d,%.3f\n", r.family.c_str(),
                       r.type.c_str(), r.style.c_str(), r.seed, r.printable, r.pairs, r.pairs_tissue, r.pairs_oral, r.pairs_rim, r.folds, r.stretch,
                       r.thickness_within, r.ridge_median, r.penetration_p99, r.spike, r.coverage, r.seconds, r.landmark_residual, r.set_aside.c_str(),
                       r.volume, r.cut_away, r.thickness_attainable, r.spike_off_bridge, r.bridge_widened, r.holes,
                       r.volume_for_thickness, r.spanned, static_cast<int>(r.outlines.size()),
                       r.outlines.empty() ? 0.0 : r.outlines.front().width_mm, r.spanned_holes, r.crest_line);
          std::fflush(csv);
        }
  }
  // Per family, type and style.
  std::map<std::string, std::vector<const Row*>> groups;
  for (const Row& r : rows) groups[r.family + " | " + r.type + " | " + r.style].push_back(&r);
  std::printf("\n| family | type | style | scans | printable | as a volume | thickness ±10%% (worst) | ridge median (worst) | p99 depth (worst) | spike (worst) | ridge covered (worst) | crest covered (worst) |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (const auto& [key, group] : groups) {
    int printable = 0, volume = 0;
    double within = 1, ridge = 0, depth = 0, spike = 0, covered = 1, crest = 1;
    for (const Row* r : group) {
      printable += r->printable;
      volume += r->volume;
      within = std::min(within, r->thickness_within);
      ridge = std::max(ridge, r->ridge_median);
      depth = std::max(depth, r->penetration_p99);
      spike = std::max(spike, r->spike);
      covered = std::min(covered, r->coverage);
      crest = std::min(crest, r->crest_line);
    }
    std::printf("| %s | %zu | %d | %d | %.1f%% | %.3f | %.3f | %.2f | %.1f%% | %.1f%% |\n", key.c_str(), group.size(), printable, volume,
                100 * within, ridge, depth, spike, 100 * covered, 100 * crest);
  }
  int printable = 0;
  for (const Row& r : rows) printable += r.printable;
  std::printf("printable: %d of %zu\n", printable, rows.size());
}
