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
const Eigen::Vector2d kCentre(0, 10);  // mm, template frame (origin between the tuberosities)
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

RidgeCheck check_ridge(const Mesh& scan, const Eigen::Matrix4d& scan_to_template, const CleftDiagnosis& diagnosis,
                       const Landmarks& landmarks) {
  RidgeCheck check;
  const int bins = static_cast<int>(kLast - kFirst);
  const auto polar = [&](const Eigen::Vector3d& q) {
    const Eigen::Vector2d d = q.head<2>() - kCentre;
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

}  // namespace cleftplate
