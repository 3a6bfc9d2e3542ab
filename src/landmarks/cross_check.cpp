#include "landmarks/cross_check.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>

namespace cleftplate {
namespace {

constexpr double kDegree = M_PI / 180;
// Around the arch from behind the right tuberosity (−25°) through the incisal point (90°) to behind
// the left one, seen from a centre inside the arch; the alveolar clefts lie between 15° and 165°.
constexpr double kFirst = -25, kLast = 205;
constexpr double kGapFirst = 15, kGapLast = 165;
// A notch rises at least this far above the crest beside it (real notches: 1.2 mm and deeper);
// the lateral sulcus and the lobes of a segment stay under it.
constexpr double kMinDepth = 1.0;

}  // namespace

bool gaps_contradict(const std::vector<RidgeGap>& gaps, const CleftDiagnosis& diagnosis) {
  for (const RidgeGap& gap : gaps) {
    if (diagnosis.type == CleftType::Cp || diagnosis.type == CleftType::Prs) return true;
    if (diagnosis.type == CleftType::Uclp && gap.side != diagnosis.side) return true;
  }
  return false;
}

bool gaps_overrule(const std::vector<RidgeGap>& gaps, const CleftDiagnosis& diagnosis) {
  std::vector<RidgeGap> wide;
  for (const RidgeGap& gap : gaps)
    if (gap.width >= kMinOverrulingWidth) wide.push_back(gap);
  return gaps_contradict(wide, diagnosis);
}

std::optional<CleftDiagnosis> diagnosis_of_gaps(const std::vector<RidgeGap>& gaps) {
  bool left = false, right = false;
  for (const RidgeGap& gap : gaps)
    if (gap.width >= kMinGapsAloneWidth) (gap.side == Side::Left ? left : right) = true;
  if (left && right) return CleftDiagnosis{CleftType::Bclp, Side::None};
  if (left || right) return CleftDiagnosis{CleftType::Uclp, left ? Side::Left : Side::Right};
  return std::nullopt;
}

RidgeCheck check_ridge(const Mesh& scan, const Eigen::Matrix4d& scan_to_template, const CleftDiagnosis& diagnosis,
                       const Landmarks& landmarks) {
  RidgeCheck check;
  const int bins = static_cast<int>(kLast - kFirst);
  const auto polar = [&](const Eigen::Vector3d& q) {
    const Eigen::Vector2d d = q.head<2>() - kArchCentre.head<2>();
    double angle = std::atan2(d.y(), d.x()) / kDegree;
    if (angle < kFirst) angle += 360;
    return std::pair{angle, d.norm()};
  };
  // The arch through the crest landmarks: its radius at each angle.
  std::vector<std::pair<double, double>> arch;
  for (const char* name : {landmark::kTuberosityRight, landmark::kCanineRight, landmark::kIncisal, landmark::kCanineLeft,
                           landmark::kTuberosityLeft})
    if (const auto it = landmarks.find(name); it != landmarks.end())
      arch.push_back(polar(scan_to_template.topLeftCorner<3, 3>() * it->second + scan_to_template.topRightCorner<3, 1>()));
  std::sort(arch.begin(), arch.end());
  const auto arch_radius = [&](double angle) {
    if (angle <= arch.front().first) return arch.front().second;
    if (angle >= arch.back().first) return arch.back().second;
    for (size_t k = 1; k < arch.size(); ++k)
      if (angle <= arch[k].first) {
        const double f = (angle - arch[k - 1].first) / std::max(1e-9, arch[k].first - arch[k - 1].first);
        return arch[k - 1].second + f * (arch[k].second - arch[k - 1].second);
      }
    return arch.back().second;
  };
  // Per 1° bin: the lowest few heights (the crest is the tissue's lowest part along a radius).
  std::vector<std::array<double, 3>> lowest(bins, {1e9, 1e9, 1e9});
  std::vector<int> lowest_vertex(bins, -1);
  std::vector<double> radius(bins, 0);
  const Eigen::Matrix3d rotation = scan_to_template.topLeftCorner<3, 3>();
  const Eigen::Vector3d translation = scan_to_template.topRightCorner<3, 1>();
  for (int v = 0; v < scan.num_vertices(); ++v) {
    const Eigen::Vector3d q = rotation * scan.vertex(v) + translation;
    if (q.z() < -10 || q.z() > 15) continue;
    const auto [angle, r] = polar(q);
    if (r < 5 || r > 45) continue;
    if (arch.size() >= 3 && std::abs(r - arch_radius(angle)) > 6) continue;
    const int bin = static_cast<int>(std::floor(angle - kFirst));
    if (bin < 0 || bin >= bins) continue;
    auto& l = lowest[bin];
    if (q.z() < l[2]) {
      l[2] = q.z();
      std::sort(l.begin(), l.end());
      if (q.z() == l[0]) lowest_vertex[bin] = v, radius[bin] = r;
    }
  }
  std::vector<double> height(bins, std::numeric_limits<double>::quiet_NaN());
  int seen = 0;
  for (int b = 0; b < bins; ++b)
    if (lowest[b][2] < 1e8) height[b] = lowest[b][2], ++seen;  // the third lowest: robust to a stray vertex
  if (seen < bins / 2) {
    check.summary = "the crest could not be read (too little of the arch in the network's frame)";
    return check;
  }
  check.measured = true;
  // Each bin against the median crest within ±30° (its own ±5° left out).
  std::vector<double> rise(bins, 0);
  std::vector<char> gap(bins, 0);
  for (int b = 0; b < bins; ++b) {
    std::vector<double> around;
    int window = 0;
    for (int k = b - 30; k <= b + 30; ++k) {
      if (k < 0 || k >= bins || std::abs(k - b) <= 5) continue;
      ++window;
      if (!std::isnan(height[k])) around.push_back(height[k]);
    }
    const double angle = kFirst + b + 0.5;
    if (angle < kGapFirst || angle > kGapLast || around.size() < 10) continue;
    std::nth_element(around.begin(), around.begin() + around.size() / 2, around.end());
    const double baseline = around[around.size() / 2];
    if (std::isnan(height[b])) {
      // Nothing seen here while the arch around is there: a scan's hole in a cleft.
      gap[b] = around.size() >= 0.6 * window;
      rise[b] = 0;
    } else {
      rise[b] = height[b] - baseline;
      gap[b] = rise[b] > kMinDepth;
    }
  }
  for (int b = 0; b < bins;) {
    if (!gap[b]) {
      ++b;
      continue;
    }
    int end = b;
    while (end < bins && gap[end]) ++end;
    if (end - b >= 2) {
      int deepest = b;
      for (int k = b; k < end; ++k)
        if (rise[k] > rise[deepest] || lowest_vertex[deepest] < 0) deepest = k;
      RidgeGap g;
      g.depth = rise[deepest];
      double r = 0;
      int counted = 0;
      for (int k = b; k < end; ++k)
        if (radius[k] > 0) r += radius[k], ++counted;
      g.width = (end - b) * kDegree * (counted ? r / counted : 20.0);
      const double mid = kFirst + 0.5 * (b + end);
      const Eigen::Vector2d direction(std::cos(mid * kDegree), std::sin(mid * kDegree));
      // The patient's right is +x in the template frame.
      g.side = direction.x() > 0 ? Side::Right : Side::Left;
      // Between the crest ends beside the gap (where the clefts' landmarks are).
      const int before = std::max(0, b - 1), after = std::min(bins - 1, end);
      if (lowest_vertex[before] >= 0 && lowest_vertex[after] >= 0)
        g.centre = 0.5 * (scan.vertex(lowest_vertex[before]) + scan.vertex(lowest_vertex[after]));
      else if (lowest_vertex[deepest] >= 0)
        g.centre = scan.vertex(lowest_vertex[deepest]);
      check.gaps.push_back(g);
    }
    b = end;
  }
  check.contradicts = gaps_contradict(check.gaps, diagnosis);
  char text[256];
  if (check.gaps.empty()) {
    std::snprintf(text, sizeof text, "no gap in the alveolar crest");
  } else {
    std::string parts;
    for (const RidgeGap& g : check.gaps) {
      char part[96];
      std::snprintf(part, sizeof part, "%s%s, %.1f mm deep, %.1f mm wide", parts.empty() ? "" : "; ", side_name(g.side), g.depth, g.width);
      parts += part;
    }
    std::snprintf(text, sizeof text, "%zu gap%s in the alveolar crest (%s)", check.gaps.size(), check.gaps.size() == 1 ? "" : "s",
                  parts.c_str());
  }
  check.summary = text;
  if (check.contradicts) check.summary += std::string(": not what ") + type_name(diagnosis.type) +
                                          (diagnosis.side == Side::None ? "" : std::string(" ") + side_name(diagnosis.side)) +
                                          " has";
  return check;
}

PalatalCleftShape measure_palatal_cleft(const Mesh& scan, const Eigen::Matrix4d& scan_to_template, const Landmarks& landmarks) {
  PalatalCleftShape shape;
  const auto apex_it = landmarks.find(landmark::kCleftApex);
  const auto right_it = landmarks.find(landmark::kTuberosityRight), left_it = landmarks.find(landmark::kTuberosityLeft);
  if (apex_it == landmarks.end() || right_it == landmarks.end() || left_it == landmarks.end()) {
    shape.summary = "the palatal cleft's shape was not read (no apex or tuberosities)";
    return shape;
  }
  const Eigen::Matrix3d rotation = scan_to_template.topLeftCorner<3, 3>();
  const Eigen::Vector3d translation = scan_to_template.topRightCorner<3, 1>();
  auto to_template = [&](const Eigen::Vector3d& p) -> Eigen::Vector3d { return rotation * p + translation; };
  const Eigen::Vector3d apex = to_template(apex_it->second);
  const Eigen::Vector3d middle = 0.5 * (to_template(right_it->second) + to_template(left_it->second));
  Eigen::Vector2d back = (middle - apex).head<2>();
  if (back.norm() < 5) {
    shape.summary = "the palatal cleft's shape was not read (its apex lies between the tuberosities)";
    return shape;
  }
  back.normalize();
  const Eigen::Vector2d across(-back.y(), back.x());
  // Rows 1 mm apart behind the apex, columns 0.5 mm apart across the axis: in each cell the lowest
  // tissue, which is what the plate rests on (the cleft rises out of the vault into the nose).
  constexpr double kRow = 1.0, kColumn = 0.5, kHalfSpan = 12.0, kReachBack = 40.0;
  const int rows = static_cast<int>(kReachBack / kRow), columns = static_cast<int>(2 * kHalfSpan / kColumn);
  std::vector<double> low(static_cast<size_t>(rows * columns), std::numeric_limits<double>::infinity());
  std::vector<double> along;  // how far behind the apex the palate's tissue lies
  for (int v = 0; v < scan.num_vertices(); ++v) {
    const Eigen::Vector3d q = to_template(scan.vertex(v));
    if (q.z() < -10 || q.z() > 20) continue;
    const Eigen::Vector2d d = (q - apex).head<2>();
    const double s = d.dot(back), l = d.dot(across);
    if (s < 0 || s >= kReachBack || std::abs(l) >= kHalfSpan) continue;
    if (std::abs(l) < 6) along.push_back(s);
    double& cell = low[static_cast<size_t>(static_cast<int>(s / kRow) * columns + static_cast<int>((l + kHalfSpan) / kColumn))];
    cell = std::min(cell, q.z());
  }
  if (along.size() < 50) {
    shape.summary = "the palatal cleft's shape was not read (little tissue behind its apex)";
    return shape;
  }
  // The palate ends where 97% of its tissue near the axis lies in front.
  std::sort(along.begin(), along.end());
  shape.length = along[along.size() * 97 / 100];
  if (shape.length < 8) {
    shape.summary = "the palatal cleft's shape was not read (the palate behind its apex is under 8 mm long)";
    return shape;
  }
  // Each row's width: between the cleft's walls, the first places on either side of the axis
  // where the tissue falls by kWall or more over 1 mm going outwards (a wall at 39° or steeper;
  // the vault beside the cleft slopes less), each at the steepest millimetre there. A hole counts
  // as the inside of the cleft (an intraoral scan often sees nothing in it).
  constexpr double kWall = 0.8;  // mm per mm
  auto width_of_row = [&](int row) -> double {
    const int centre = columns / 2, per_mm = static_cast<int>(std::lround(1.0 / kColumn));
    // A hole on the axis is the cleft's inside, seen through; a hole beside it (the scan missed a
    // patch of vault) is bridged by a straight line.
    std::vector<double> h(low.begin() + row * columns, low.begin() + (row + 1) * columns);
    for (int c = 0; c < columns;) {
      if (std::isfinite(h[c])) {
        ++c;
        continue;
      }
      int end = c;
      while (end < columns && !std::isfinite(h[end])) ++end;
      const bool on_axis = c <= centre + 3 && end > centre - 3;
      const double a = c > 0 ? h[c - 1] : (end < columns ? h[end] : 0.0), b = end < columns ? h[end] : a;
      for (int k = c; k < end; ++k) h[k] = on_axis ? 1e3 : a + (b - a) * (k - c + 1) / (end - c + 1);
      c = end;
    }
    double edges[2];
    for (int side = 0; side < 2; ++side) {
      const int step = side == 0 ? -1 : 1;
      auto drop = [&](int c) { return std::min(5.0, h[c] - h[c + per_mm * step]); };
      auto inside = [&](int c) { return c >= 0 && c < columns; };
      int found = -1;
      for (int c = centre; inside(c + per_mm * step); c += step) {
        if (drop(c) < kWall) continue;
        found = c;
        for (int k = 1; k <= per_mm && inside(c + (k + per_mm) * step); ++k)
          if (drop(c + k * step) > drop(found)) found = c + k * step;
        // Beside a vomer hanging into the cleft the tissue rises again within 3 mm: the cleft's
        // wall lies farther out.
        const double below = h[found + per_mm * step];
        double beyond = below;
        for (int k = 1; k <= 3 * per_mm && inside(found + (per_mm + k) * step); ++k) beyond = std::max(beyond, h[found + (per_mm + k) * step]);
        if (beyond - below < 1.0) break;
        c = found + per_mm * step;
        found = -1;
      }
      if (found < 0) return std::numeric_limits<double>::quiet_NaN();
      edges[side] = (found + 0.5 + 0.5 * per_mm * step) * kColumn - kHalfSpan;
    }
    return edges[1] - edges[0];
  };
  auto median_width = [&](double from, double to) {
    std::vector<double> widths;
    for (int row = static_cast<int>(from * shape.length / kRow); row <= static_cast<int>(to * shape.length / kRow) && row < rows; ++row)
      if (const double w = width_of_row(row); !std::isnan(w)) widths.push_back(w);
    if (widths.size() < 2) return std::numeric_limits<double>::quiet_NaN();
    std::nth_element(widths.begin(), widths.begin() + widths.size() / 2, widths.end());
    return widths[widths.size() / 2];
  };
  shape.front_width = median_width(0.3, 0.5);
  shape.back_width = median_width(0.75, 0.9);
  if (std::isnan(shape.front_width) || std::isnan(shape.back_width) || shape.back_width < 1.0) {
    shape.summary = "the palatal cleft's shape was not read (no cleft rising out of the vault behind its apex)";
    shape.front_width = shape.back_width = 0;
    return shape;
  }
  shape.measured = true;
  shape.ratio = shape.front_width / shape.back_width;
  const auto reading = palatal_cleft_reading(shape);
  char text[200];
  std::snprintf(text, sizeof text, "the palatal cleft is %.1f mm wide half way back and %.1f mm near the back (%s)", shape.front_width,
                shape.back_width, !reading ? (shape.ratio >= kUShapedBelow ? "narrowing towards the back: not read" : "neither U- nor V-shaped") : *reading == CleftType::Prs ? "U-shaped, as in Pierre Robin" : "V-shaped, as an isolated cleft palate");
  shape.summary = text;
  return shape;
}

std::optional<CleftType> palatal_cleft_reading(const PalatalCleftShape& shape) {
  if (!shape.measured) return std::nullopt;
  if (shape.ratio < kVShapedBelow) return CleftType::Cp;
  if (shape.ratio > kUShapedAbove && shape.ratio < kUShapedBelow) return CleftType::Prs;
  return std::nullopt;
}

}  // namespace cleftplate
