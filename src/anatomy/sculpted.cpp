#include "anatomy/sculpted.h"

#include "anatomy/ramps.h"
#include "anatomy/random.h"
#include "mesh/clean.h"
#include "mesh/error.h"
#include "mesh/geometry.h"
#include "mesh/march.h"
#include "mesh/remesh.h"
#include "mesh/spatial.h"
#include "mesh/topology.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <unordered_map>

namespace cleftplate {
namespace {

constexpr double kDegree = M_PI / 180;

/// Polynomial smooth minimum and maximum (blend radius k, mm).
double smin(double a, double b, double k) {
  if (k <= 0) return std::min(a, b);
  const double h = clamp01(0.5 + 0.5 * (b - a) / k);
  return b + (a - b) * h - k * h * (1 - h);
}
double smax(double a, double b, double k) { return -smin(-a, -b, k); }

/// Smooth 3D value noise in [−1, 1] of unit feature size, deterministic for a seed.
class ValueNoise {
public:
  explicit ValueNoise(std::uint64_t seed) : seed_(seed) {}
  double operator()(double x, double y, double z) const {
    const double fx = std::floor(x), fy = std::floor(y), fz = std::floor(z);
    const auto ix = static_cast<std::int64_t>(fx), iy = static_cast<std::int64_t>(fy), iz = static_cast<std::int64_t>(fz);
    const double u = fade(x - fx), v = fade(y - fy), w = fade(z - fz);
    double c[2][2][2];
    for (int a = 0; a < 2; ++a)
      for (int b = 0; b < 2; ++b)
        for (int d = 0; d < 2; ++d) c[a][b][d] = lattice(ix + a, iy + b, iz + d);
    const auto lerp = [](double p, double q, double t) { return p + (q - p) * t; };
    return lerp(lerp(lerp(c[0][0][0], c[1][0][0], u), lerp(c[0][1][0], c[1][1][0], u), v),
                lerp(lerp(c[0][0][1], c[1][0][1], u), lerp(c[0][1][1], c[1][1][1], u), v), w);
  }

private:
  static double fade(double t) { return t * t * t * (t * (t * 6 - 15) + 10); }
  double lattice(std::int64_t x, std::int64_t y, std::int64_t z) const {
    std::uint64_t h = seed_ ^ (static_cast<std::uint64_t>(x) * 0x9E3779B97F4A7C15ULL) ^
                      (static_cast<std::uint64_t>(y) * 0xC2B2AE3D27D4EB4FULL) ^ (static_cast<std::uint64_t>(z) * 0x165667B19E3779F9ULL);
    h ^= h >> 33;
    h *= 0xFF51AFD7ED558CCDULL;
    h ^= h >> 33;
    h *= 0xC4CEB9FE1A85EC53ULL;
    h ^= h >> 33;
    return static_cast<double>(h >> 11) * 0x1.0p-52 - 1.0;
  }
  std::uint64_t seed_;
};

/// A smooth random function of a length coordinate: a few sines.
struct Wiggle {
  std::array<double, 4> amplitude{}, frequency{}, phase{};
  Wiggle() = default;
  Wiggle(Random& r, double scale, double shortest_wavelength, double longest_wavelength) {
    for (int k = 0; k < 4; ++k) {
      amplitude[k] = r.uniform(-scale, scale);
      frequency[k] = 2 * M_PI / r.uniform(shortest_wavelength, longest_wavelength);
      phase[k] = r.uniform(0, 2 * M_PI);
    }
  }
  double operator()(double t) const {
    double v = 0;
    for (int k = 0; k < 4; ++k) v += amplitude[k] * std::sin(frequency[k] * t + phase[k]);
    return v;
  }
};

/// A dense planar polyline with arclength, and the nearest point on it.
struct Curve {
  std::vector<Eigen::Vector2d> points;
  std::vector<double> length;  // arclength at each point, from the first
  double origin = 0;           // arclength where the curve's own parameter is 0

  struct Query {
    double t = 0;         // arclength parameter, minus origin
    double signed_distance = 0;  // + on the right of the direction of travel
    Eigen::Vector2d foot, tangent;
  };
  void finish() {
    length.assign(points.size(), 0);
    for (size_t i = 1; i < points.size(); ++i) length[i] = length[i - 1] + (points[i] - points[i - 1]).norm();
  }
  Query nearest(const Eigen::Vector2d& q) const {
    Query best;
    double best_d2 = 1e300;
    for (size_t i = 0; i + 1 < points.size(); ++i) {
      const Eigen::Vector2d a = points[i], ab = points[i + 1] - a;
      const double t = std::clamp((q - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
      const Eigen::Vector2d f = a + t * ab;
      const double d2 = (q - f).squaredNorm();
      if (d2 < best_d2) {
        best_d2 = d2;
        best.t = length[i] + t * (length[i + 1] - length[i]) - origin;
        best.foot = f;
        best.tangent = ab.normalized();
      }
    }
    const Eigen::Vector2d right(best.tangent.y(), -best.tangent.x());
    best.signed_distance = (q - best.foot).dot(right);
    return best;
  }
  Eigen::Vector2d at(double t) const {
    const double a = std::clamp(t + origin, 0.0, length.back());
    const size_t i = std::min<size_t>(std::upper_bound(length.begin(), length.end(), a) - length.begin(), points.size() - 1);
    if (i == 0) return points[0];
    const double f = (a - length[i - 1]) / std::max(1e-12, length[i] - length[i - 1]);
    return points[i - 1] + f * (points[i] - points[i - 1]);
  }
  double total() const { return length.back(); }
};

/// Catmull–Rom spline through control points, `per_span` samples per span.
Curve catmull_rom(const std::vector<Eigen::Vector2d>& c, int per_span) {
  Curve curve;
  const int n = static_cast<int>(c.size());
  for (int i = 0; i + 1 < n; ++i) {
    const Eigen::Vector2d p0 = c[std::max(i - 1, 0)], p1 = c[i], p2 = c[i + 1], p3 = c[std::min(i + 2, n - 1)];
    for (int k = 0; k < per_span; ++k) {
      const double t = static_cast<double>(k) / per_span, t2 = t * t, t3 = t2 * t;
      curve.points.push_back(0.5 * ((2 * p1) + (-p0 + p2) * t + (2 * p0 - 5 * p1 + 4 * p2 - p3) * t2 +
                                    (-p0 + 3 * p1 - 3 * p2 + p3) * t3));
    }
  }
  curve.points.push_back(c.back());
  curve.finish();
  return curve;
}

/// One cleft carved out of the jaw, along a path from the lip through the ridge into the palate.
struct CleftCut {
  Curve path;                 // t = 0 at the crest (ridge clefts) or at the apex (cp, prs); + posterior
  double lateral_sign = 1;    // the sign of the signed distance on the lesser segment's side
  bool ridge = true;          // through the alveolus (uclp, bclp) or palatal only (cp, prs)
  // At the ridge: the notch.
  double notch_depth = 3;     // below the neighbouring crest, mm
  double notch_half_width = 3.5;  // at half depth
  double notch_slope = 55 * kDegree;
  double bridge = 0;          // > 0: the crest is bridged; the notch is only this deep there
  // Behind it, in the palate.
  double palatal_extent = 100;    // how far back the groove reaches (short: lip and alveolus only)
  double floor_height = 12;   // groove floor above the crest level, deep in the palate
  double palatal_half_width = 4;  // of the floor's top, deep in the palate
  double palatal_slope = 70 * kDegree;
  double transition = 6;      // from the notch to the palatal groove, mm along the path
  Wiggle width_wiggle;        // relative, along the path
  // cp/prs: the half-width as a function of t (0 at the apex), prs rounded.
  bool rounded = false;
  double posterior_half_width = 4;
  double apex_to_border = 15;

  // The carving is the highest of round kernels along the path, every 0.4 mm: continuous
  // wherever the path bends (a nearest-point parameter would jump on the inside of a bend).
  struct Sample {
    Eigen::Vector2d at;
    double t;
  };
  std::vector<Sample> samples;
  void sample_path() {
    const double first = ridge ? -12.0 : 0.0;
    const double last = std::min(path.total() - path.origin, ridge ? palatal_extent + 3.0 : 1e9);
    for (double t = first; t <= last; t += 0.4) samples.push_back({path.at(t), t});
  }

  /// The carved surface's height above the crest level at a column — plaster is removed below
  /// it — or −∞ where this cleft does not reach. `vault`: the vault's height there; `guard`: 0 on
  /// a crest, 1 well inside the arch (the palatal groove does not cut into the other segments'
  /// crests; the notch does, it is the gap).
  double height(const Eigen::Vector2d& xy, double vault, double guard) const {
    // Only the notch itself cuts the crest: elsewhere the crests stay whole.
    if (ridge) {
      const double reach = notch_half_width + 0.5 * notch_depth / std::tan(notch_slope) + 1.0;
      guard = std::max(guard, 1 - smoothstep(((xy - path.at(0)).norm() - reach) / 3.0));
    }
    double best = -1e9;
    for (const Sample& sample : samples) {
      const double r = (xy - sample.at).norm();
      if (r > 16) continue;
      best = std::max(best, profile(sample.t, r, vault));
    }
    return best > 0 ? best * guard - 2.0 * (1 - guard) : best;
  }

  double profile(double t, double r, double vault) const {
    if (ridge) {
      // A cleft of the lip and alveolus only never becomes a palatal groove: it keeps the notch's
      // shape to where it ends.
      const double behind = smoothstep(std::min(t, palatal_extent) / transition);
      const double wiggle = 1 + width_wiggle(t);
      const double half = wiggle * (notch_half_width + (palatal_half_width - notch_half_width) * behind);
      const double slope = notch_slope + (palatal_slope - notch_slope) * behind;
      double top = notch_depth + (std::max(floor_height, vault + 1.5) - notch_depth) * behind;
      if (bridge > 0 && t < 0.5 * transition) top = std::min(top, bridge + (top - bridge) * smoothstep(t / (0.5 * transition)));
      if (t > palatal_extent) top *= 1 - smoothstep((t - palatal_extent) / 3.0);
      if (t < -6) top *= std::max(0.0, 1 - (-6 - t) / 6);  // the lip end, beyond the ridge
      // The floor is top up to the walls, which fall at the slope; at r = half it is half way.
      return std::min(top, 0.5 * top + (half - r) * std::tan(slope));
    }
    double half;
    if (rounded) {
      const double u = clamp01(t / posterior_half_width);
      half = posterior_half_width * std::sqrt(std::max(0.0, 1 - (1 - u) * (1 - u)));
    } else {
      half = posterior_half_width * clamp01(t / apex_to_border);
    }
    half *= 1 + width_wiggle(t);
    const double top = std::max(floor_height, vault + 1.5);
    return std::min(top, vault + (half - r) * std::tan(palatal_slope));
  }
};

/// A rigid move of a segment: translation in the oral plane and a lift.
struct Move {
  Eigen::Vector2d shift = Eigen::Vector2d::Zero();
  double lift = 0;
};

struct Sphere {
  Eigen::Vector3d centre;
  double radius;
  bool nodule;  // plaster added (a nodule) or taken away (a bubble)
};

/// Every number of one sculpted jaw (canonical frame, the cleft of uclp on the patient's left, −x).
struct Sculpture {
  CleftDiagnosis diagnosis;
  Curve crest;          // t = 0 at the right tuberosity; crest_length at the left; extends beyond
  double crest_length = 0;
  double arch_depth = 25, canine_y = 17;
  double tuberosity_rise = 1, tilt_ap = 0, tilt_lr = 0;
  Wiggle wander, lobe_buccal, lobe_palatal, lobe_height, wall_wiggle;
  double ridge_height = 4, buccal_half = 3.5, palatal_half = 3.5;
  double vault = 8, palatal_scale = 4.5, dome = 1.0;
  double wall_ratio = 1.0;     // wall distance from the crest over the buccal half-width
  double base_top = 20;        // z of the base's flat top above the crest level at the incisal point
  double posterior_cut = -3, posterior_cut_slope = 0;
  std::vector<CleftCut> cuts;  // uclp: the left; bclp: left, right; cp/prs: one
  Move lesser, right_lateral, premaxilla;  // uclp: lesser (left); bclp: lesser = left lateral
  double texture[3] = {0.12, 0.05, 0.015};
  double texture_scale[3] = {4.0, 2.0, 1.0};
  ValueNoise noise{1};
  std::vector<Sphere> spheres;
};

/// What a column (x, y) of the canonical frame knows, whatever z.
struct Column {
  double t = 0, d = 0;   // along the crest and signed distance from it (+ buccal), after the moves
  double crest_z = 0;    // crest level at the nearest crest point (for the ridge)
  double plane_z = 0;    // crest level of this column itself (for the vault and the clefts: smooth)
  double lift = 0;
  double buccal_half = 3.5, palatal_half = 3.5, ridge_height = 4, wall = 4;
  double vault = 0;      // vault height above the crest level
  double cut = -1e9;     // carved height above the crest level
  double premaxilla_weight = 0;
  Eigen::Vector2d xy;
};

class SculptedJaw {
public:
  explicit SculptedJaw(Sculpture s) : s_(std::move(s)) {}
  const Sculpture& sculpture() const { return s_; }

  /// The lesser/premaxilla weights and moves at a point of the canonical frame.
  Move move_at(const Eigen::Vector2d& xy, double* premaxilla_weight = nullptr) const {
    Move m;
    double pm = 0;
    if (s_.diagnosis.type == CleftType::Uclp) {
      const auto q = s_.cuts[0].path.nearest(xy);
      const double w = smoothstep(0.5 + q.signed_distance * s_.cuts[0].lateral_sign / 1.5);
      m.shift = w * s_.lesser.shift;
      m.lift = w * s_.lesser.lift;
    } else if (s_.diagnosis.type == CleftType::Bclp) {
      const auto ql = s_.cuts[0].path.nearest(xy), qr = s_.cuts[1].path.nearest(xy);
      const double wl = smoothstep(0.5 + ql.signed_distance * s_.cuts[0].lateral_sign / 1.5);
      const double wr = smoothstep(0.5 + qr.signed_distance * s_.cuts[1].lateral_sign / 1.5);
      // The premaxilla: medial to both clefts and in front of where their grooves begin.
      pm = (1 - wl) * (1 - wr) * smoothstep((xy.y() - (s_.arch_depth - 9.0)) / 3.0);
      m.shift = wl * s_.lesser.shift + wr * s_.right_lateral.shift + pm * s_.premaxilla.shift;
      m.lift = wl * s_.lesser.lift + wr * s_.right_lateral.lift + pm * s_.premaxilla.lift;
    }
    if (premaxilla_weight) *premaxilla_weight = pm;
    return m;
  }

  Column column(const Eigen::Vector2d& xy) const {
    Column c;
    c.xy = xy;
    const Move m = move_at(xy, &c.premaxilla_weight);
    const Eigen::Vector2d model = xy - m.shift;
    c.lift = m.lift;
    const Curve::Query q = s_.crest.nearest(model);
    c.t = q.t;
    const double u = q.t / s_.crest_length;  // 0 right tuberosity, 1 left
    c.d = q.signed_distance - s_.wander(q.t);
    c.crest_z = crest_level(q.foot);
    c.plane_z = crest_level(model);
    (void)u;
    c.buccal_half = s_.buccal_half * (1 + s_.lobe_buccal(q.t));
    c.palatal_half = s_.palatal_half * (1 + s_.lobe_palatal(q.t));
    c.ridge_height = s_.ridge_height * (1 + s_.lobe_height(q.t));
    c.wall = c.buccal_half * (s_.wall_ratio + s_.wall_wiggle(q.t));
    // The vault rises from the palatal slope of the ridge to its dome.
    const double inside = std::max(0.0, -q.signed_distance);
    const double centre = (model - Eigen::Vector2d(0, 0.45 * s_.arch_depth)).norm();
    c.vault = s_.vault * (1 - std::exp(-std::pow(inside / s_.palatal_scale, 2))) + s_.dome * std::exp(-std::pow(centre / 12.0, 2));
    const double guard = smoothstep((-c.d - 0.6 * c.palatal_half) / 2.5);
    for (const CleftCut& cut : s_.cuts) c.cut = std::max(c.cut, cut.height(xy, c.vault, guard));
    return c;
  }

  /// The crest level over a point of the oral plane: a smooth surface through the crest, rising
  /// to the tuberosities, tilted against the base.
  double crest_level(const Eigen::Vector2d& xy) const {
    const double rise = s_.tuberosity_rise * std::pow(clamp01(1 - xy.y() / s_.arch_depth), 2);
    return rise + std::tan(s_.tilt_ap) * (xy.y() - s_.arch_depth) + std::tan(s_.tilt_lr) * xy.x();
  }

  struct Parts {
    double tissue, base, carved;  // the tissue alone, the base block alone, and the whole
  };

  /// The field (negative in the plaster) at height z over a column.
  Parts field(const Column& c, double z, bool textured = true) const {
    const double h = z - c.lift - c.crest_z;   // above the crest level, for the ridge
    const double hp = z - c.lift - c.plane_z;  // the same for the vault and the clefts
    // The ridge: an ellipse of the cross-section, centred ridge_height above the crest.
    const double a = c.d > 0 ? c.buccal_half : c.palatal_half, b = c.ridge_height;
    const double k = std::sqrt(std::pow(c.d / a, 2) + std::pow((h - b) / b, 2));
    const double ridge = (k - 1) * std::min(a, b);
    // The vault: plaster above it, inside the arch.
    const double palate = std::max(c.vault - hp, c.d + 0.5 * c.palatal_half);
    double tissue = smin(ridge, palate, 1.5);
    if (textured) {
      const Eigen::Vector3d p(c.xy.x(), c.xy.y(), z);
      for (int o = 0; o < 3; ++o) {
        const double f = 1.0 / s_.texture_scale[o];
        tissue += s_.texture[o] * s_.noise(p.x() * f + 17 * o, p.y() * f, p.z() * f);
      }
    }
    // The base block: above the ridge's middle, from its palatal side out to the walls (the
    // vault is the palate's).
    const double base = std::max({0.7 * c.ridge_height - h, c.d - c.wall, -c.d - c.palatal_half});
    double solid = smin(tissue, base, 0.8);
    if (textured)
      for (const Sphere& sphere : s_.spheres) {
        const double dx = c.xy.x() - sphere.centre.x(), dy = c.xy.y() - sphere.centre.y();
        if (std::abs(dx) > 1.5 || std::abs(dy) > 1.5) continue;
        const double ds = std::sqrt(dx * dx + dy * dy + std::pow(z - sphere.centre.z(), 2)) - sphere.radius;
        solid = sphere.nodule ? smin(solid, ds, 0.15) : smax(solid, -ds, 0.15);
      }
    // The clefts carved away, then the base's top and the posterior cut.
    // Never through the base: the carving stops 2.5 mm under its top.
    const double cut = std::min(c.cut, s_.base_top - 2.5 - c.plane_z - c.lift);
    double carved = smax(solid, cut - hp, 0.6);
    const double cut_plane = s_.posterior_cut + s_.posterior_cut_slope * c.xy.x() - c.xy.y();
    carved = std::max({carved, z - s_.base_top, cut_plane});
    return {tissue, base, carved};
  }

  /// The tissue surface's height over a column, seen from below (the lowest z in the plaster).
  double surface_z(const Eigen::Vector2d& xy) const {
    const Column c = column(xy);
    double lo = c.crest_z + c.lift - 8, hi = s_.base_top;
    if (field(c, lo).carved < 0) return lo;
    // March up to the first plaster, then bisect.
    double z = lo;
    for (; z < hi; z += 0.1)
      if (field(c, z).carved < 0) break;
    lo = z - 0.1;
    hi = z;
    for (int k = 0; k < 40; ++k) {
      const double mid = 0.5 * (lo + hi);
      (field(c, mid).carved < 0 ? hi : lo) = mid;
    }
    return hi;
  }

  /// The crest point at parameter t of the segment that moves by `segment` (none: it stays).
  Eigen::Vector2d crest_point(double t, const Move* segment) const {
    const Eigen::Vector2d a = s_.crest.at(t - 0.05), b = s_.crest.at(t + 0.05);
    const Eigen::Vector2d tangent = (b - a).normalized();
    // The wander moves the crest sideways, towards the buccal (right) normal.
    return s_.crest.at(t) + (segment ? segment->shift : Eigen::Vector2d::Zero()) +
           s_.wander(t) * Eigen::Vector2d(tangent.y(), -tangent.x());
  }

  /// > 0 on the lateral (lesser segment's) side of a cleft's path.
  double lateral_side(const CleftCut& cut, const Eigen::Vector2d& xy) const {
    return cut.path.nearest(xy).signed_distance * cut.lateral_sign;
  }

  /// How deep the carving cuts into the crest at parameter t, mm.
  double carving(const Eigen::Vector2d& xy) const { return column(xy).cut; }

private:
  Sculpture s_;
};

// ---------------------------------------------------------------------------------------------

Sculpture draw_sculpture(const CleftDiagnosis& diagnosis, std::uint64_t seed) {
  Random r(seed * 0xBF58476D1CE4E5B9ULL + static_cast<std::uint64_t>(diagnosis.type) * 104729 + 5);
  Sculpture s;
  s.diagnosis = diagnosis;
  const bool prs = diagnosis.type == CleftType::Prs;
  // Arch: tuberosities 26–38 mm apart, canines 22–30 mm, depth 21–28 mm (REAL_CASTS.md).
  const double half_tub = r.uniform(13.0, 19.0), asym = r.uniform(-0.06, 0.06);
  const double wr = half_tub * (1 - asym), wl = half_tub * (1 + asym);
  s.arch_depth = prs ? r.uniform(20.0, 24.0) : r.uniform(21.0, 28.0);
  const double canine_back = r.uniform(6.0, 9.5);
  s.canine_y = s.arch_depth - canine_back;
  const double half_canine = r.uniform(11.0, 15.0);
  const double hook = r.uniform(0.0, 2.5);  // posterior crests hooking inwards
  const double molar_bulge = r.uniform(0.0, 1.5);
  std::vector<Eigen::Vector2d> control = {
      {wr - hook - 0.5, -9.0},
      {wr, 0.0},
      {wr + molar_bulge + r.uniform(-0.8, 0.8), 0.45 * s.canine_y},
      {half_canine * (1 + r.uniform(-0.05, 0.05)), s.canine_y},
      {0.55 * half_canine, s.arch_depth - 1.8 + r.uniform(-0.6, 0.6)},
      {0.0, s.arch_depth},
      {-0.55 * half_canine, s.arch_depth - 1.8 + r.uniform(-0.6, 0.6)},
      {-half_canine * (1 + r.uniform(-0.05, 0.05)), s.canine_y},
      {-wl - molar_bulge + r.uniform(-0.8, 0.8), 0.45 * s.canine_y},
      {-wl, 0.0},
      {-wl + hook + 0.5, -9.0}};
  s.crest = catmull_rom(control, 60);
  // The curve's own parameter: 0 at the right tuberosity (the second control point).
  s.crest.origin = s.crest.length[60];
  s.crest_length = s.crest.length[s.crest.points.size() - 1 - 60] - s.crest.origin;

  s.wander = Wiggle(r, r.uniform(0.05, 0.25), 6, 20);
  const double lobes = r.chance(0.4) ? r.uniform(0.15, 0.35) : r.uniform(0.03, 0.12);
  s.lobe_buccal = Wiggle(r, lobes, 8, 25);
  s.lobe_palatal = Wiggle(r, lobes, 8, 25);
  s.lobe_height = Wiggle(r, 0.5 * lobes, 10, 30);
  s.wall_wiggle = Wiggle(r, 0.06, 10, 30);
  s.ridge_height = r.uniform(2.8, 4.8);
  s.buccal_half = r.uniform(2.6, 4.6);
  s.palatal_half = r.uniform(2.6, 4.4);
  s.tuberosity_rise = r.uniform(0.3, 2.5);
  s.tilt_ap = r.uniform(-12, 5) * kDegree;
  s.tilt_lr = r.uniform(-4, 3.5) * kDegree;
  s.vault = r.uniform(5.5, 12.5);
  s.palatal_scale = r.uniform(3.5, 6.0);
  s.dome = r.uniform(0.0, 1.5);
  s.wall_ratio = r.uniform(0.8, 1.15);
  s.base_top = r.uniform(13.5, 22.5);
  s.posterior_cut = r.uniform(-5.0, -1.5);
  s.posterior_cut_slope = std::tan(r.uniform(-6, 6) * kDegree);
  // The cut stays at least 1 mm behind both tuberosities (at y = 0, a lesser segment moved up to
  // 1 mm back): a slanted cut in front of one left that tuberosity's column without tissue, and
  // its landmark on the base's top, about 19 mm above the crest.
  s.posterior_cut = std::min(s.posterior_cut, -2.0 - std::abs(s.posterior_cut_slope) * std::max(wl, wr));
  s.texture[0] = r.uniform(0.08, 0.16);
  s.texture[1] = r.uniform(0.03, 0.07);
  s.texture[2] = r.uniform(0.008, 0.02);
  s.texture_scale[0] = r.uniform(3.5, 5.0);
  s.texture_scale[1] = r.uniform(1.7, 2.4);
  s.texture_scale[2] = r.uniform(0.9, 1.2);
  s.noise = ValueNoise(r.fork());

  // A ridge cleft on one side: the notch drawn first, its centre `beyond` mm (along the crest,
  // from the incisal point) past the notch's own half-width at the crest.
  const auto ridge_cut = [&](bool left, double beyond, double max_half_width, double offset) {
    CleftCut cut;
    cut.ridge = true;
    cut.notch_depth = r.chance(0.75) ? r.uniform(1.2, 5.6) : r.uniform(5.6, 11.7);
    cut.notch_slope = r.uniform(35, 85) * kDegree;
    cut.notch_half_width = std::min(r.uniform(1.2, 5.6), max_half_width);
    // No wider than 15 mm at the crest: a deep notch has steep walls.
    cut.notch_slope = std::max(cut.notch_slope, std::atan(0.5 * cut.notch_depth / (7.5 - cut.notch_half_width)));
    const double gap_centre = beyond + cut.notch_half_width + 0.5 * cut.notch_depth / std::tan(cut.notch_slope);
    const double t_mid = 0.5 * s.crest_length;
    const Eigen::Vector2d mid = s.crest.at(t_mid);
    double t = t_mid;
    for (const double step = left ? 0.05 : -0.05; std::abs(t - t_mid) < 30; t += step)
      if ((s.crest.at(t) - mid).norm() >= gap_centre) break;
    const Eigen::Vector2d crest_point = s.crest.at(t);
    const Eigen::Vector2d tangent = (s.crest.at(t + 0.1) - s.crest.at(t - 0.1)).normalized();
    const Eigen::Vector2d buccal(tangent.y(), -tangent.x());
    // Through the ridge, then back along the palate `offset` mm from the midline.
    const double x = offset * (left ? -1 : 1), drift = r.uniform(-1.0, 1.0);
    cut.path = catmull_rom({crest_point + 8.0 * buccal, crest_point + 3.0 * buccal, crest_point, crest_point - 3.0 * buccal,
                            {x, crest_point.y() - 8.0}, {x + drift, -12.0}},
                           40);
    cut.path.origin = cut.path.length[80];  // t = 0 at the crest point
    // Travelling inwards (posteriorly), the right of the path is −x on the left side: lateral.
    cut.lateral_sign = left ? 1 : -1;
    if (r.uniform() < 0.6) {  // one wide U-valley with the vault
      cut.palatal_half_width = r.uniform(7.5, 10.5);
      cut.palatal_slope = r.uniform(35, 70) * kDegree;
      cut.floor_height = s.vault + r.uniform(1.0, 4.0);
    } else {  // a slot
      cut.palatal_half_width = r.uniform(1.5, 3.0);
      cut.palatal_slope = r.uniform(60, 85) * kDegree;
      cut.floor_height = s.vault + r.uniform(3.0, 6.5);
    }
    const double variant = r.uniform();
    if (variant < 0.15) cut.bridge = r.uniform(0.2, 0.9);              // bridged at the crest
    else if (variant < 0.3) cut.palatal_extent = r.uniform(2.0, 5.0);  // lip and alveolus only
    cut.transition = r.uniform(4.0, 8.0);
    cut.width_wiggle = Wiggle(r, r.uniform(0.03, 0.2), 6, 20);
    cut.sample_path();
    return cut;
  };
  // At least 3.5 mm of plaster over the highest point of the vault, wherever the tilt lifts it.
  const double highest_crest = s.tuberosity_rise + std::max(0.0, -std::tan(s.tilt_ap)) * s.arch_depth +
                               std::abs(std::tan(s.tilt_lr)) * 16.0;
  s.base_top = std::max(s.base_top, s.vault + s.dome + highest_crest + 3.5);
  switch (diagnosis.type) {
    case CleftType::Uclp:
      // The greater segment crosses the midline: its crest end lies 1–3 mm left of it.
      s.cuts.push_back(ridge_cut(true, r.uniform(1.0, 3.0), 5.6, r.uniform(1.5, 3.5)));
      s.lesser = {{r.uniform(0.0, 2.5), r.uniform(-1.0, 1.0)}, r.uniform(0.0, 1.5)};
      break;
    case CleftType::Bclp: {
      const double premaxilla_half = r.uniform(4.0, 6.5);  // a premaxilla 8–13 mm wide at the crest
      // Behind the premaxilla both grooves run back beside the midline, as one central cleft.
      s.cuts.push_back(ridge_cut(true, premaxilla_half, 4.0, r.uniform(0.5, 1.5)));
      s.cuts.push_back(ridge_cut(false, premaxilla_half, 4.0, r.uniform(0.5, 1.5)));
      s.lesser = {{r.uniform(0.0, 2.0), 0}, r.uniform(0.0, 1.0)};
      s.right_lateral = {{-r.uniform(0.0, 2.0), 0}, r.uniform(0.0, 1.0)};
      s.premaxilla = {{r.uniform(-1.5, 1.5), r.uniform(0.0, 6.0)}, r.uniform(-0.5, 1.5)};
      break;
    }
    case CleftType::Cp:
    case CleftType::Prs: {
      CleftCut cut;
      cut.ridge = false;
      cut.rounded = prs;
      cut.apex_to_border = prs ? r.uniform(14.0, 20.0) : r.uniform(9.0, 22.0);
      const double apex_y = s.posterior_cut + cut.apex_to_border;
      const double drift = r.uniform(-0.8, 0.8);
      cut.path = catmull_rom({{0, apex_y + 6}, {0, apex_y}, {drift, -12.0}}, 40);
      cut.path.origin = cut.path.length[40];
      cut.posterior_half_width = prs ? r.uniform(4.5, 8.5) : r.uniform(2.8, 6.0);
      cut.palatal_slope = r.uniform(prs ? 40.0 : 55.0, 85.0) * kDegree;
      cut.floor_height = s.vault + r.uniform(3.0, 7.0);
      cut.width_wiggle = Wiggle(r, r.uniform(0.03, 0.15), 6, 20);
      cut.sample_path();
      s.cuts.push_back(cut);
      break;
    }
  }
  return s;
}

/// Bubbles and nodules on the tissue: 2.5–16 per 1,000 mm².
void add_spheres(Sculpture& s, const SculptedJaw& jaw, Random& r) {
  const int count = static_cast<int>(std::lround(r.uniform(2.5, 16.0) * 2.1));
  std::vector<Sphere> spheres;
  for (int attempt = 0; attempt < 20 * count && static_cast<int>(spheres.size()) < count; ++attempt) {
    const Eigen::Vector2d xy(r.uniform(-22, 22), r.uniform(-3, s.arch_depth + 3));
    const Column c = jaw.column(xy);
    if (c.d > c.wall - 0.5 || c.cut > c.vault - 0.5) continue;  // off the tissue or in a cleft
    const double radius = r.uniform(0.25, 0.6);
    const bool nodule = r.chance(0.5);
    const double z = jaw.surface_z(xy);
    spheres.push_back({{xy.x(), xy.y(), z + (nodule ? 0.5 : -0.3) * radius}, radius, nodule});
  }
  s.spheres = spheres;
}

/// The cast meshed: the field on a lattice of spacing h, marched, cleaned.
Mesh mesh_cast(const SculptedJaw& jaw, double h) {
  const Sculpture& s = jaw.sculpture();
  double x_extent = 0, y_max = 0;
  for (const auto& p : s.crest.points) {
    x_extent = std::max(x_extent, std::abs(p.x()));
    y_max = std::max(y_max, p.y());
  }
  const double margin = 9.0;  // the buccal half-width, lobes and wall beyond the crest
  const Eigen::Vector3d lo(-x_extent - margin, -8.0, -14.0);
  const Eigen::Vector3d hi(x_extent + margin, y_max + margin + 7.0, s.base_top + 1.0);
  const Eigen::Vector3i n = ((hi - lo) / h).array().ceil().cast<int>();
  const int nx = n.x() + 1, ny = n.y() + 1, nz = n.z() + 1;
  std::vector<double> values(static_cast<size_t>(nx) * ny * nz);
  tbb::parallel_for(0, ny, [&](int j) {
    for (int i = 0; i < nx; ++i) {
      const Column c = jaw.column({lo.x() + h * i, lo.y() + h * j});
      for (int k = 0; k < nz; ++k) {
        double f = jaw.field(c, lo.z() + h * k).carved;
        if (k == 0 || k == nz - 1 || i == 0 || i == nx - 1 || j == 0 || j == ny - 1) f = std::max(f, 1e-3);
        // No lattice node on or next to the surface itself: no sliver triangles.
        if (std::abs(f) < 1e-4 * h) f = f < 0 ? -1e-4 * h : 1e-4 * h;
        values[(static_cast<size_t>(k) * ny + j) * nx + i] = f;
      }
    }
  });
  Mesh mesh = march(lo, h, n, values);
  keep_largest_component(mesh);
  return mesh;
}

// Where each vertex lies against the crest (Phantom::crest_arc, crest_offset), carried as vertex
// properties while the scan is cut and reordered, then taken off it: the scan is what a scanner gives.
constexpr const char* kCrestArc = "crest_arc";
constexpr const char* kCrestOffset = "crest_offset";

void set_crest_properties(Mesh& mesh, const std::vector<double>& crest_t, const std::vector<double>& crest_offset) {
  mesh.set_property(kCrestArc, PropertyType::Float64, crest_t);
  mesh.set_property(kCrestOffset, PropertyType::Float64, crest_offset);
}

void take_crest_properties(Mesh& mesh, double crest_length, bool mirrored, Phantom& phantom) {
  phantom.crest_arc = mesh.property(kCrestArc)->values;
  phantom.crest_offset = mesh.property(kCrestOffset)->values;
  // Drawn as the left cleft, a right one is the mirror image: its arc runs from the other tuberosity.
  for (double& u : phantom.crest_arc) u = mirrored ? 1 - u / crest_length : u / crest_length;
  std::erase_if(mesh.properties, [](const VertexProperty& p) { return p.name == kCrestArc || p.name == kCrestOffset; });
}

}  // namespace

Phantom make_sculpted_phantom(const PhantomOptions& options) {
  const bool right = options.diagnosis.type == CleftType::Uclp && options.diagnosis.side == Side::Right;
  CleftDiagnosis drawn = options.diagnosis;
  if (right) drawn.side = Side::Left;
  Random streams(options.seed * 0x94D049BB133111EBULL + 23);
  const std::uint64_t sphere_seed = streams.fork(), border_seed = streams.fork(), holes_seed = streams.fork(),
                      noise_seed = streams.fork();
  Sculpture sculpture = draw_sculpture(drawn, options.seed);
  {
    const SculptedJaw plain(sculpture);
    Random r(sphere_seed);
    add_spheres(sculpture, plain, r);
  }
  const SculptedJaw jaw(std::move(sculpture));
  const Sculpture& s = jaw.sculpture();

  // Lattice a little finer than the final edges; the cast is then remeshed isotropically.
  // A cast of this family has about 5,000 mm² of surface; an intraoral scan about 2,600.
  const double area_guess = options.cast_base ? 5000.0 : 2600.0;
  const double edge = std::sqrt(4 * area_guess / (std::sqrt(3.0) * options.triangles));
  Mesh mesh = mesh_cast(jaw, std::clamp(1.2 * edge, 0.3, 1.5));
  const double edge_now = std::sqrt(4 * surface_area(mesh) * (options.cast_base ? 1.0 : 0.52) / (std::sqrt(3.0) * options.triangles));
  // The remesher's edges fall short of its target: 1.08 times the target gives the count asked.
  // Where it leaves a thin part non-manifold, a slightly other target does not; the lattice's
  // own mesh is the last resort (sound, but not isotropic).
  {
    const auto sound = [](const Mesh& m) {
      const ManifoldReport r = manifold_report(m, edge_topology(m));
      return r.nonmanifold_edges == 0 && r.nonmanifold_vertices == 0 && r.boundary_edges == 0 && r.inconsistent_edges == 0 &&
             triangle_areas(m).minCoeff() > 1e-10;
    };
    bool done = false;
    for (double factor : {1.08, 1.05, 1.11}) {
      Mesh remeshed = isotropic_remesh(mesh, factor * edge_now, 3);
      if (sound(remeshed)) {
        mesh = std::move(remeshed);
        done = true;
        break;
      }
    }
    if (!done) delaunay_flips(mesh);
  }

  // Regions, and what is base.
  std::vector<double> region(mesh.num_vertices());
  std::vector<char> base(mesh.num_vertices(), 0);
  std::vector<double> above_crest(mesh.num_vertices());
  std::vector<double> crest_t(mesh.num_vertices());
  std::vector<char> buccal_side(mesh.num_vertices(), 0);  // outside the crest line
  std::vector<double> crest_offset(mesh.num_vertices());
  tbb::parallel_for(0, mesh.num_vertices(), [&](int v) {
    const Eigen::Vector3d p = mesh.vertex(v);
    const Column c = jaw.column(p.head<2>());
    const SculptedJaw::Parts f = jaw.field(c, p.z(), false);
    const double h = p.z() - c.lift - c.crest_z;
    above_crest[v] = h;
    crest_t[v] = c.t;
    crest_offset[v] = c.d;
    buccal_side[v] = c.d > 0;
    const bool on_top = p.z() > s.base_top - 0.4;
    const bool on_cut = s.posterior_cut + s.posterior_cut_slope * p.x() - p.y() > -0.4;
    const bool on_wall = f.base < f.tissue && c.d > c.wall - 0.6 && h > 0.5 * c.ridge_height;
    Region reg;
    if (on_top || on_cut || on_wall) {
      reg = Region::Outside;
      base[v] = 1;
    } else if (c.cut > p.z() - c.lift - c.plane_z - 0.3) {
      reg = Region::Cleft;
    } else if (c.premaxilla_weight > 0.5) {
      reg = Region::Premaxilla;
    } else if (std::abs(c.d) <= 0.8 * std::max(c.buccal_half, c.palatal_half)) {
      reg = Region::Ridge;
    } else if (c.d < 0) {
      reg = Region::Palate;
    } else {
      reg = Region::Buccal;
    }
    region[v] = static_cast<int>(reg);
  });

  if (!options.cast_base) {
    // An intraoral scan: the tissue only, ending raggedly on the buccal slope (or well short of
    // it over parts of the arch), with holes deep in the clefts.
    Random r(border_seed);
    const Wiggle ragged(r, 0.6, 2, 8);
    const double reach = r.uniform(0.55, 0.95);
    std::vector<std::array<double, 3>> short_spans;
    if (options.sparse_buccal)
      for (int k = r.integer(1, 3); k > 0; --k)
        short_spans.push_back({r.uniform(0.05, 0.95) * s.crest_length, r.uniform(3.0, 8.0), r.uniform(0.5, 0.9)});
    Random hr(holes_seed);
    std::vector<std::pair<Eigen::Vector3d, double>> holes;
    if (options.holes)
      for (int attempt = 0, count = hr.integer(2, 6); attempt < 400 && static_cast<int>(holes.size()) < count; ++attempt) {
        const int v = hr.integer(0, mesh.num_vertices() - 1);
        if (base[v] || (static_cast<Region>(static_cast<int>(region[v])) != Region::Cleft && !hr.chance(0.1))) continue;
        holes.emplace_back(mesh.vertex(v), hr.uniform(0.8, 2.5));
      }
    std::vector<int> kept;
    for (int t = 0; t < mesh.num_triangles(); ++t) {
      bool keep = true;
      Eigen::Vector3d centre = Eigen::Vector3d::Zero();
      for (int k = 0; k < 3; ++k) {
        const int v = mesh.triangles(t, k);
        centre += mesh.vertex(v) / 3.0;
        double limit = (reach + ragged(crest_t[v]) / 5.0) * 2 * s.ridge_height;
        for (const auto& [at, half, cut] : short_spans)
          if (std::abs(crest_t[v] - at) < half) limit *= 1 - cut * smoothstep(1.5 - 1.5 * std::abs(crest_t[v] - at) / half);
        const Region reg = static_cast<Region>(static_cast<int>(region[v]));
        if (base[v] || ((reg == Region::Buccal || reg == Region::Ridge || reg == Region::Premaxilla) &&
                        above_crest[v] > limit && buccal_side[v]))
          keep = false;
      }
      for (const auto& [at, radius] : holes) keep &= (centre - at).norm() > radius;
      if (keep) kept.push_back(t);
    }
    mesh.set_property("region", PropertyType::UInt8, region);
    set_crest_properties(mesh, crest_t, crest_offset);
    mesh = submesh_by_triangles(mesh, kept);
    remove_nonmanifold_fans(mesh);
    keep_largest_component(mesh);
  } else {
    mesh.set_property("region", PropertyType::UInt8, region);
    set_crest_properties(mesh, crest_t, crest_offset);
  }

  if (options.noise > 0) {
    Random r(noise_seed);
    const Vertices normals = vertex_normals(mesh, NormalWeighting::Area);
    for (int v = 0; v < mesh.num_vertices(); ++v) mesh.vertices.row(v) += r.normal(0, options.noise) * normals.row(v);
  }
  order_vertices_by_first_use(mesh);

  // Landmarks: analytic crest points, then onto the scan.
  using namespace landmark;
  Landmarks landmarks;
  const auto on_surface = [&](const Eigen::Vector2d& xy) { return Eigen::Vector3d(xy.x(), xy.y(), jaw.surface_z(xy)); };
  const double L = s.crest_length;
  const Move* right_segment = s.diagnosis.type == CleftType::Bclp ? &s.right_lateral : nullptr;
  const Move* left_segment = s.diagnosis.type == CleftType::Uclp || s.diagnosis.type == CleftType::Bclp ? &s.lesser : nullptr;
  landmarks[kTuberosityRight] = on_surface(jaw.crest_point(0, right_segment));
  landmarks[kTuberosityLeft] = on_surface(jaw.crest_point(L, left_segment));
  // A cleft's edges on the crest: walking along each segment's crest towards the cleft, the
  // last point before the carving reaches a quarter of the notch's depth, or the seam between
  // the segments.
  const auto carved = [&](const Eigen::Vector2d& xy, const CleftCut& cut) {
    return jaw.carving(xy) > 0.25 * std::max(cut.bridge > 0 ? cut.bridge : cut.notch_depth, 0.2);
  };
  const auto crest_t_at = [&](const Eigen::Vector2d& target) { return s.crest.nearest(target).t; };
  const auto crest_end = [&](const CleftCut& cut, const Move* segment, double from, double step, bool lateral_segment) {
    double t = from;
    for (double next = t + step; next > 0 && next < L; next += step) {
      const Eigen::Vector2d xy = jaw.crest_point(next, segment);
      if (carved(xy, cut) || (jaw.lateral_side(cut, xy) > 0) != lateral_segment) break;
      t = next;
    }
    return t;
  };
  const auto canine = [&](bool left, const double* lateral_edge) {
    // The crest point of that side at the canine's depth, or 2 mm beyond the cleft's lateral edge.
    double t = left ? L : 0, best = 1e9;
    for (double u = 0.5 * L; u >= 0 && u <= L; u += left ? 0.05 : -0.05) {
      const double dy = std::abs(s.crest.at(u).y() - s.canine_y);
      if (dy < best) best = dy, t = u;
    }
    if (lateral_edge && ((left && t < *lateral_edge + 2.0) || (!left && t > *lateral_edge - 2.0)))
      t = *lateral_edge + (left ? 2.0 : -2.0);
    return t;
  };
  const double t_mid = crest_t_at({0.0, s.arch_depth});
  const Move none;
  const Move* front = s.diagnosis.type == CleftType::Bclp ? &s.premaxilla : &none;
  // The incisal point: the crest on the midline, and on a unilateral cleft on the greater segment.
  // A cleft at the midline (or beyond it) has carved the crest there: then the greater segment's
  // intact crest nearest the midline, next to the cleft's medial edge (before version 3 the point
  // inside the cleft, on its wall up to 9 mm above the crest, on 16 of 40 unilateral casts and
  // scans).
  double t_incisal = t_mid;
  if (s.diagnosis.type == CleftType::Uclp) {
    const CleftCut& cut = s.cuts[0];
    constexpr double kIntactCrest = 0.3;  // mm of carving at most
    const auto off_the_greater_segment = [&](double t) {
      const Eigen::Vector2d xy = jaw.crest_point(t, front);
      return jaw.carving(xy) > kIntactCrest || jaw.lateral_side(cut, xy) > 0;
    };
    while (t_incisal > 0.02 && off_the_greater_segment(t_incisal)) t_incisal -= 0.02;  // away from the cleft, on the left
  }
  if (s.diagnosis.type == CleftType::Uclp || s.diagnosis.type == CleftType::Bclp) {
    for (size_t k = 0; k < s.cuts.size(); ++k) {
      const CleftCut& cut = s.cuts[k];
      const bool left = k == 0;
      const Move* lateral_segment = left ? &s.lesser : &s.right_lateral;
      const double towards_left = left ? 1 : -1;
      const double medial = crest_end(cut, front, t_incisal, 0.02 * towards_left, false);
      const double lateral = crest_end(cut, lateral_segment, left ? L - 0.01 : 0.01, -0.02 * towards_left, true);
      landmarks[left ? kCleftLeftMedial : kCleftRightMedial] = on_surface(jaw.crest_point(medial, front));
      landmarks[left ? kCleftLeftLateral : kCleftRightLateral] = on_surface(jaw.crest_point(lateral, lateral_segment));
      landmarks[left ? kCanineLeft : kCanineRight] = on_surface(jaw.crest_point(canine(left, &lateral), lateral_segment));
    }
  }
  if (!landmarks.count(kCanineLeft)) landmarks[kCanineLeft] = on_surface(jaw.crest_point(canine(true, nullptr), nullptr));
  if (!landmarks.count(kCanineRight)) landmarks[kCanineRight] = on_surface(jaw.crest_point(canine(false, nullptr), nullptr));
  if (s.diagnosis.type == CleftType::Bclp) {
    // The premaxilla's anterior-most crest point.
    Eigen::Vector2d best = jaw.crest_point(t_mid, front);
    for (double t = t_mid - 4; t <= t_mid + 4; t += 0.05) {
      const Eigen::Vector2d p = jaw.crest_point(t, front);
      if (p.y() > best.y() && jaw.carving(p) < 0.2 && jaw.lateral_side(s.cuts[0], p) < 0 && jaw.lateral_side(s.cuts[1], p) < 0)
        best = p;
    }
    landmarks[kIncisal] = on_surface(best);
  } else {
    landmarks[kIncisal] = on_surface(jaw.crest_point(t_incisal, nullptr));
  }
  if (s.diagnosis.type == CleftType::Cp || s.diagnosis.type == CleftType::Prs) {
    // Along the path from in front of the apex backwards, to where the carving cuts 1 mm deep into the vault.
    const CleftCut& cut = s.cuts[0];
    double t = -6;
    for (; t < cut.apex_to_border; t += 0.05) {
      const Column c = jaw.column(cut.path.at(t));
      if (c.cut > c.vault + 0.5) break;
    }
    landmarks[kCleftApex] = on_surface(cut.path.at(t));
  }

  Phantom phantom;
  phantom.family = PhantomFamily::Sculpted;
  phantom.diagnosis = options.diagnosis;
  phantom.jaw.diagnosis = options.diagnosis;
  // The origin between the tuberosities, as DESIGN.md §2 has it.
  const Eigen::Vector3d origin = 0.5 * (landmarks.at(kTuberosityLeft) + landmarks.at(kTuberosityRight));
  mesh.vertices.rowwise() -= origin.transpose();
  for (auto& [name, p] : landmarks) p -= origin;
  if (right) {
    mirror_x(mesh);
    Landmarks mirrored;
    for (const auto& [name, p] : landmarks) mirrored[mirrored_landmark_name(name)] = {-p.x(), p.y(), p.z()};
    landmarks = mirrored;
  }
  take_crest_properties(mesh, L, right, phantom);
  const SurfaceLocator locator(mesh);
  for (const auto& [name, p] : landmarks) phantom.landmarks[name] = locator.closest(p).point;
  phantom.scan = std::move(mesh);
  return phantom;
}

}  // namespace cleftplate
