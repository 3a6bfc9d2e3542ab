#include "pipeline/jaw_shape.h"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <vector>

namespace cleftplate {
namespace {

// Measured (tests/pipeline/jaw_shape_test.cpp prints them): on 20 phantoms of both families and
// styles in random poses, a concave fraction of 0.45 and more, a solidity of 0.9 and more, no
// hollow; a sphere, a hollow sphere, a box and a flat plate have no concave cell at all; the arches
// of a phantom without its palate have a solidity of 0.42–0.43 and 295–472 mm² of hollow.
constexpr double kMinConcaveFraction = 0.06;
constexpr double kMinSolidity = 0.75;
constexpr double kConcaveDepth = 2.0;  // mm behind the envelope for a cell to count as concave
// An arch without a palate leaves a hollow inside its hull: cells farther than 5 mm from any
// surface, over 150 mm² of them (a jaw's own holes and clefts are narrower than that).
constexpr double kHollowDistance = 5.0;
constexpr double kMaxHollow = 150.0;

double cross(const Eigen::Vector2d& o, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
}

/// The convex hull of points, counter-clockwise (Andrew's monotone chain).
std::vector<Eigen::Vector2d> convex_hull(std::vector<Eigen::Vector2d> points) {
  if (points.size() < 3) return points;
  std::sort(points.begin(), points.end(), [](const auto& a, const auto& b) { return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y()); });
  std::vector<Eigen::Vector2d> hull(2 * points.size());
  size_t k = 0;
  for (const auto& p : points) {
    while (k >= 2 && cross(hull[k - 2], hull[k - 1], p) <= 0) --k;
    hull[k++] = p;
  }
  for (size_t i = points.size() - 1, t = k + 1; i-- > 0;) {
    while (k >= t && cross(hull[k - 2], hull[k - 1], points[i]) <= 0) --k;
    hull[k++] = points[i];
  }
  hull.resize(k - 1);
  return hull;
}

double polygon_area(const std::vector<Eigen::Vector2d>& polygon) {
  double area = 0;
  for (size_t i = 0; i < polygon.size(); ++i) {
    const auto& a = polygon[i];
    const auto& b = polygon[(i + 1) % polygon.size()];
    area += a.x() * b.y() - a.y() * b.x();
  }
  return 0.5 * std::abs(area);
}

bool inside_convex(const std::vector<Eigen::Vector2d>& hull, const Eigen::Vector2d& p) {
  for (size_t i = 0; i < hull.size(); ++i)
    if (cross(hull[i], hull[(i + 1) % hull.size()], p) < 0) return false;
  return hull.size() >= 3;
}

/// Along one line of cells (index, depth), each cell's depth behind the lower convex envelope.
void behind_envelope(const std::vector<std::pair<int, double>>& line, std::vector<double>& behind, const std::vector<int>& cell_of) {
  if (line.size() < 3) return;
  std::vector<std::pair<int, double>> hull;
  for (const auto& p : line) {
    while (hull.size() >= 2) {
      const auto& a = hull[hull.size() - 2];
      const auto& b = hull.back();
      // Keep b only if it lies below the chord from a to p.
      if ((b.first - a.first) * (p.second - a.second) - (b.second - a.second) * (p.first - a.first) <= 0) hull.pop_back();
      else break;
    }
    hull.push_back(p);
  }
  size_t h = 0;
  for (size_t i = 0; i < line.size(); ++i) {
    const int x = line[i].first;
    while (h + 1 < hull.size() && hull[h + 1].first < x) ++h;
    double envelope = hull[h].second;
    if (h + 1 < hull.size() && hull[h + 1].first != hull[h].first) {
      const double f = static_cast<double>(x - hull[h].first) / (hull[h + 1].first - hull[h].first);
      envelope = hull[h].second + f * (hull[h + 1].second - hull[h].second);
    }
    double& b = behind[cell_of[i]];
    b = std::max(b, line[i].second - envelope);
  }
}

struct View {
  double concave_fraction = 0, deepest = 0, solidity = 0, hollow = 0;
};

View look(const Mesh& scan, const Eigen::Vector3d& direction, const Eigen::Vector3d& u, const Eigen::Vector3d& w, double cell) {
  const int n = scan.num_vertices();
  std::vector<Eigen::Vector3d> p(n);
  Eigen::Vector2d lo(1e300, 1e300), hi(-1e300, -1e300);
  for (int v = 0; v < n; ++v) {
    const Eigen::Vector3d x = scan.vertex(v);
    p[v] = {x.dot(u), x.dot(w), x.dot(direction)};
    lo = lo.cwiseMin(p[v].head<2>());
    hi = hi.cwiseMax(p[v].head<2>());
  }
  const int nx = static_cast<int>(std::ceil((hi.x() - lo.x()) / cell)) + 1, ny = static_cast<int>(std::ceil((hi.y() - lo.y()) / cell)) + 1;
  std::vector<double> depth(static_cast<size_t>(nx) * ny, std::numeric_limits<double>::infinity());
  for (int t = 0; t < scan.num_triangles(); ++t) {
    const Eigen::Vector3d a = p[scan.triangles(t, 0)], b = p[scan.triangles(t, 1)], c = p[scan.triangles(t, 2)];
    const double det = (b.x() - a.x()) * (c.y() - a.y()) - (c.x() - a.x()) * (b.y() - a.y());
    if (std::abs(det) < 1e-14) continue;
    const int i0 = std::max(0, static_cast<int>(std::ceil((std::min({a.x(), b.x(), c.x()}) - lo.x()) / cell)));
    const int i1 = std::min(nx - 1, static_cast<int>(std::floor((std::max({a.x(), b.x(), c.x()}) - lo.x()) / cell)));
    const int j0 = std::max(0, static_cast<int>(std::ceil((std::min({a.y(), b.y(), c.y()}) - lo.y()) / cell)));
    const int j1 = std::min(ny - 1, static_cast<int>(std::floor((std::max({a.y(), b.y(), c.y()}) - lo.y()) / cell)));
    for (int j = j0; j <= j1; ++j)
      for (int i = i0; i <= i1; ++i) {
        const double x = lo.x() + i * cell, y = lo.y() + j * cell;
        const double l1 = ((b.y() - c.y()) * (x - c.x()) + (c.x() - b.x()) * (y - c.y())) / det;
        const double l2 = ((c.y() - a.y()) * (x - c.x()) + (a.x() - c.x()) * (y - c.y())) / det;
        const double l3 = 1 - l1 - l2;
        if (l1 < -1e-9 || l2 < -1e-9 || l3 < -1e-9) continue;
        double& d = depth[static_cast<size_t>(j) * nx + i];
        d = std::min(d, l1 * a.z() + l2 * b.z() + l3 * c.z());
      }
  }
  std::vector<Eigen::Vector2d> corners;
  int filled = 0;
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i)
      if (std::isfinite(depth[static_cast<size_t>(j) * nx + i])) {
        ++filled;
        for (double di : {-0.5, 0.5})
          for (double dj : {-0.5, 0.5}) corners.emplace_back(i + di, j + dj);
      }
  View view;
  if (filled < 10) return view;
  const std::vector<Eigen::Vector2d> hull = convex_hull(corners);
  view.solidity = filled / std::max(1.0, polygon_area(hull));
  // Hollow: empty cells inside the hull farther than kHollowDistance from any surface (chamfer
  // distance from the filled cells, in cells).
  {
    std::vector<double> distance(depth.size(), 1e9);
    for (size_t c = 0; c < depth.size(); ++c)
      if (std::isfinite(depth[c])) distance[c] = 0;
    const auto relax = [&](int i, int j, int di, int dj, double step) {
      const int a = i + di, b = j + dj;
      if (a < 0 || b < 0 || a >= nx || b >= ny) return;
      double& d = distance[static_cast<size_t>(j) * nx + i];
      d = std::min(d, distance[static_cast<size_t>(b) * nx + a] + step);
    };
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) relax(i, j, -1, 0, 1), relax(i, j, 0, -1, 1), relax(i, j, -1, -1, M_SQRT2), relax(i, j, 1, -1, M_SQRT2);
    for (int j = ny - 1; j >= 0; --j)
      for (int i = nx - 1; i >= 0; --i) relax(i, j, 1, 0, 1), relax(i, j, 0, 1, 1), relax(i, j, 1, 1, M_SQRT2), relax(i, j, -1, 1, M_SQRT2);
    int hollow = 0;
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i)
        if (distance[static_cast<size_t>(j) * nx + i] * cell > kHollowDistance && inside_convex(hull, Eigen::Vector2d(i, j))) ++hollow;
    view.hollow = hollow * cell * cell;
  }
  // Each cell's depth behind the envelope of its row and of its column.
  std::vector<double> behind(depth.size(), 0.0);
  std::vector<std::pair<int, double>> line;
  std::vector<int> cells;
  for (int j = 0; j < ny; ++j) {
    line.clear(), cells.clear();
    for (int i = 0; i < nx; ++i)
      if (const size_t c = static_cast<size_t>(j) * nx + i; std::isfinite(depth[c])) line.emplace_back(i, depth[c] / cell), cells.push_back(static_cast<int>(c));
    behind_envelope(line, behind, cells);
  }
  for (int i = 0; i < nx; ++i) {
    line.clear(), cells.clear();
    for (int j = 0; j < ny; ++j)
      if (const size_t c = static_cast<size_t>(j) * nx + i; std::isfinite(depth[c])) line.emplace_back(j, depth[c] / cell), cells.push_back(static_cast<int>(c));
    behind_envelope(line, behind, cells);
  }
  std::vector<double> values;
  int concave = 0;
  for (size_t c = 0; c < depth.size(); ++c)
    if (std::isfinite(depth[c])) {
      values.push_back(behind[c] * cell);
      concave += behind[c] * cell >= kConcaveDepth;
    }
  std::sort(values.begin(), values.end());
  view.concave_fraction = static_cast<double>(concave) / filled;
  view.deepest = values[static_cast<size_t>(0.99 * (values.size() - 1))];
  return view;
}

}  // namespace

JawShape assess_jaw_shape(const Mesh& scan) {
  JawShape shape;
  if (scan.num_triangles() < 4) {
    shape.why = "the scan has almost no surface";
    return shape;
  }
  // Principal axes of the surface (area-weighted triangle centroids).
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  double total = 0;
  std::vector<std::pair<Eigen::Vector3d, double>> centroids;
  for (int t = 0; t < scan.num_triangles(); ++t) {
    const Eigen::Vector3d a = scan.vertex(scan.triangles(t, 0)), b = scan.vertex(scan.triangles(t, 1)), c = scan.vertex(scan.triangles(t, 2));
    const double area = 0.5 * (b - a).cross(c - a).norm();
    centroids.emplace_back((a + b + c) / 3, area);
    mean += area * centroids.back().first;
    total += area;
  }
  if (total <= 0) {
    shape.why = "the scan has no area";
    return shape;
  }
  mean /= total;
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  for (const auto& [c, area] : centroids) covariance += area * (c - mean) * (c - mean).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(covariance / total);
  const Eigen::Matrix3d axes = solver.eigenvectors();
  const Eigen::Vector3d extent = scan.vertices.colwise().maxCoeff() - scan.vertices.colwise().minCoeff();
  const double cell = std::max(0.5, extent.maxCoeff() / 200);
  double best_score = -1;
  // Along the axis of least spread only (the eigenvalues ascend): a jaw is flatter than it is wide
  // or deep, and from the side or from behind an arch without a palate looks concave too.
  for (int k = 0; k < 1; ++k)
    for (double sign : {1.0, -1.0}) {
      const Eigen::Vector3d direction = sign * axes.col(k), u = axes.col((k + 1) % 3), w = axes.col((k + 2) % 3);
      const View v = look(scan, direction, u, w, cell);
      const bool pass = v.concave_fraction >= kMinConcaveFraction && v.solidity >= kMinSolidity && v.hollow <= kMaxHollow;
      const double score = (pass ? 10 : 0) + v.concave_fraction * std::min(1.0, v.solidity / kMinSolidity);
      if (score > best_score) {
        best_score = score;
        shape.upper_jaw = pass;
        shape.view = direction;
        shape.concave_fraction = v.concave_fraction;
        shape.deepest_concavity = v.deepest;
        shape.solidity = v.solidity;
        shape.hollow_area = v.hollow;
      }
    }
  if (!shape.upper_jaw) {
    char text[256];
    if (shape.concave_fraction < kMinConcaveFraction)
      std::snprintf(text, sizeof text, "from no side does it hold a vault inside a ridge (%.0f%% of its footprint concave, a jaw has %.0f%% or more)",
                    100 * shape.concave_fraction, 100 * kMinConcaveFraction);
    else
      std::snprintf(text, sizeof text,
                    "its footprint is hollow, as an arch without a palate (%.0f mm² farther than %.0f mm from any surface "
                    "inside its outline, a jaw has under %.0f; solidity %.2f)",
                    shape.hollow_area, kHollowDistance, kMaxHollow, shape.solidity);
    shape.why = text;
  }
  return shape;
}

}  // namespace cleftplate
