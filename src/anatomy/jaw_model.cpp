#include "anatomy/jaw_model.h"

#include "anatomy/ramps.h"
#include "anatomy/random.h"
#include "mesh/error.h"
#include "mesh/spatial.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <cmath>

namespace cleftplate {

namespace {

constexpr double kDegree = M_PI / 180.0;
constexpr double kCrestSpacing = 0.05;   // mm between samples of the crest curve
constexpr double kPosteriorExtension = 10.0;  // crest continued behind each tuberosity, mm
constexpr double kLandmarkCleftWeight = 0.01;  // a crest end is where the groove begins

Eigen::Vector2d perp(const Eigen::Vector2d& v) { return {-v.y(), v.x()}; }
double cross(const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); }

Eigen::Vector2d apply(const SegmentMotion& m, const Eigen::Vector2d& healthy) {
  return Eigen::Rotation2Dd(m.rotation) * (healthy - m.pivot) + m.pivot + m.translation;
}
Eigen::Vector2d invert(const SegmentMotion& m, const Eigen::Vector2d& moved) {
  return Eigen::Rotation2Dd(-m.rotation) * (moved - m.pivot - m.translation) + m.pivot;
}
double lift_at(const SegmentMotion& m, const Eigen::Vector2d& healthy) {
  return m.lift + std::tan(m.twist) * (healthy.x() - m.pivot.x());
}

/// A path through the oral plane that is a function x = f(y), with a half-width w(y).
struct CleftPath {
  std::vector<double> ys, xs, half_widths;  // increasing y
  double x_at(double y) const { return interpolate(xs, y); }
  double half_width_at(double y) const { return interpolate(half_widths, y); }
  bool empty() const { return ys.empty(); }

private:
  double interpolate(const std::vector<double>& values, double y) const {
    if (y <= ys.front()) return values.front();
    if (y >= ys.back()) return values.back();
    const auto it = std::upper_bound(ys.begin(), ys.end(), y);
    const size_t i = static_cast<size_t>(it - ys.begin());
    const double t = (y - ys[i - 1]) / (ys[i] - ys[i - 1]);
    return values[i - 1] + t * (values[i] - values[i - 1]);
  }
};

/// Catmull–Rom through the control points, densely sampled; y must decrease along them.
CleftPath make_path(const std::vector<Eigen::Vector2d>& control, const std::function<double(double)>& half_width) {
  std::vector<Eigen::Vector2d> points;
  for (size_t i = 0; i + 1 < control.size(); ++i) {
    const Eigen::Vector2d p0 = control[i == 0 ? 0 : i - 1], p1 = control[i], p2 = control[i + 1],
                          p3 = control[std::min(i + 2, control.size() - 1)];
    for (int k = 0; k < 40; ++k) {
      const double t = k / 40.0, t2 = t * t, t3 = t2 * t;
      points.push_back(0.5 * ((2 * p1) + (-p0 + p2) * t + (2 * p0 - 5 * p1 + 4 * p2 - p3) * t2 +
                              (-p0 + 3 * p1 - 3 * p2 + p3) * t3));
    }
  }
  points.push_back(control.back());
  CleftPath path;
  for (auto it = points.rbegin(); it != points.rend(); ++it) {
    if (!path.ys.empty() && it->y() <= path.ys.back() + 1e-9) continue;  // keep y strictly increasing
    path.ys.push_back(it->y());
    path.xs.push_back(it->x());
    path.half_widths.push_back(half_width(it->y()));
  }
  return path;
}

struct CrestPoint {
  Eigen::Vector2d position;
  double s;  // arch parameter; < 0 or > 1 on the extensions behind the tuberosities
};

struct CrestQuery {
  double signed_distance;  // + buccal
  double s;
  double behind_tuberosity;  // mm along the extension, 0 on the arch
};

}  // namespace

struct JawModel::Impl {
  JawParameters given;  // as the caller passed them
  JawParameters p;      // as used: uclp right is built as uclp left
  // The model is built in its own model frame, the mirror image of the canonical one: the
  // patient's left at +x, and a unilateral cleft always on the left. The canonical frame
  // (DESIGN.md §2, right-handed, the patient's left at −x) is its mirror image, x → −x. A right
  // unilateral cleft is the left one's mirror image, so it is the model frame itself with the
  // sides' names swapped.
  bool mirror_x = true;     // the answers' x = −(model x): the canonical frame (JawFrame::Mirrored: false)
  bool swap_sides = false;  // uclp right: left and right names (and the arch parameter) swapped
  std::vector<CrestPoint> crest;
  std::unique_ptr<PointIndex> crest_index;
  CleftPath path_left, path_right;  // left: the only path of uclp; right: bclp's second
  double premaxilla_back = 0;       // bclp: y where the premaxilla ends and the palatal cleft begins
  double apex_y = 0;                // cp/prs
  double vomer_start_y = 0;         // uclp: the vomer shows behind the alveolar gap (model frame)
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();  // the canonical origin in the model frame
  Landmarks landmarks;

  struct Bump {
    Eigen::Vector2d centre;
    double radius, height;
  };
  std::vector<Bump> bumps;
  std::array<Eigen::Vector3d, 4> waves;  // kx, ky, phase
  std::array<double, 4> rugae_offsets;
  double arch_length_right = 0, arch_length_left = 0;  // crest length of each half (s 0–0.5, 0.5–1)
  struct Sulcus {
    double s = 0;          // arch parameter of the canine point, healthy frame
    double depth = 0;      // mm
    double direction = 1;  // +1 when the incisal point lies at larger s
  };
  std::array<Sulcus, 2> sulci;  // right, left; depth 0 until the canines are known

  // ---------------------------------------------------------------------------------------
  // Healthy jaw

  void build_crest() {
    const double n = p.exponent;
    std::vector<Eigen::Vector2d> raw;
    auto superellipse = [&](double a, double sigma, double phi) {
      return Eigen::Vector2d(sigma * a * std::pow(std::sin(phi), 2 / n), p.depth * std::pow(std::cos(phi), 2 / n));
    };
    const int samples = 4000;
    for (int k = samples; k >= 0; --k) raw.push_back(superellipse(p.half_width_right, -1, M_PI / 2 * k / samples));
    for (int k = 1; k <= samples; ++k) raw.push_back(superellipse(p.half_width_left, 1, M_PI / 2 * k / samples));
    // Arc-length resampling; s runs 0 → 0.5 over the right half and 0.5 → 1 over the left.
    std::vector<double> arc(raw.size(), 0);
    for (size_t i = 1; i < raw.size(); ++i) arc[i] = arc[i - 1] + (raw[i] - raw[i - 1]).norm();
    const double half_right = arc[samples], total = arc.back();
    arch_length_right = half_right;
    arch_length_left = total - half_right;
    auto s_of_arc = [&](double a) {
      return a <= half_right ? 0.5 * a / half_right : 0.5 + 0.5 * (a - half_right) / (total - half_right);
    };
    crest.clear();
    for (double e = kPosteriorExtension; e > 0; e -= kCrestSpacing)
      crest.push_back({{-p.half_width_right, -e}, -e / kPosteriorExtension});
    size_t j = 0;
    for (double a = 0; a <= total; a += kCrestSpacing) {
      while (j + 2 < arc.size() && arc[j + 1] < a) ++j;
      const double t = (a - arc[j]) / std::max(1e-12, arc[j + 1] - arc[j]);
      crest.push_back({raw[j] + clamp01(t) * (raw[j + 1] - raw[j]), s_of_arc(a)});
    }
    for (double e = kCrestSpacing; e <= kPosteriorExtension; e += kCrestSpacing)
      crest.push_back({{p.half_width_left, -e}, 1 + e / kPosteriorExtension});
    Vertices points(static_cast<Eigen::Index>(crest.size()), 3);
    for (size_t i = 0; i < crest.size(); ++i) points.row(i) << crest[i].position.x(), crest[i].position.y(), 0;
    crest_index = std::make_unique<PointIndex>(points);
  }

  CrestQuery query_crest(const Eigen::Vector2d& q) const {
    const int i = crest_index->nearest({q.x(), q.y(), 0}, 1).front().index;
    // Exact distance to the two polyline pieces around the nearest sample.
    double best = std::numeric_limits<double>::infinity(), s = crest[i].s, sign = 1;
    for (int k : {i - 1, i}) {
      if (k < 0 || k + 1 >= static_cast<int>(crest.size())) continue;
      const Eigen::Vector2d a = crest[k].position, b = crest[k + 1].position, ab = b - a;
      const double t = clamp01((q - a).dot(ab) / ab.squaredNorm());
      const Eigen::Vector2d c = a + t * ab;
      const double d = (q - c).norm();
      if (d < best) {
        best = d;
        s = crest[k].s + t * (crest[k + 1].s - crest[k].s);
        // The crest runs right → left around the front: the palate lies to its right-hand side.
        sign = cross(ab, q - c) > 0 ? 1 : -1;
      }
    }
    if (!std::isfinite(best)) best = (q - crest[i].position).norm();
    const double behind = s < 0 ? -s * kPosteriorExtension : (s > 1 ? (s - 1) * kPosteriorExtension : 0);
    return {sign * best, std::clamp(s, 0.0, 1.0), behind};
  }

  /// Height of the healthy tissue in the healthy frame, with its crest coordinates.
  double healthy_height(const Eigen::Vector2d& q, CrestQuery* out = nullptr) const {
    const CrestQuery c = query_crest(q);
    if (out) *out = c;
    const double u = std::abs(2 * c.s - 1);
    const double crest_z = p.tuberosity_rise * u * u + 0.45 * c.behind_tuberosity;
    const double d = c.signed_distance;
    const double vault = p.vault_height * (0.88 + 0.12 * clamp01((p.depth - q.y()) / p.depth));
    double profile;
    if (d < 0) {
      profile = vault * (1 - std::exp(-(d / p.palatal_width) * (d / p.palatal_width)));
    } else if (d <= p.fold_distance) {
      profile = p.buccal_rise * 0.5 * (1 - std::cos(M_PI * d / p.fold_distance));
    } else {
      profile = p.buccal_rise - p.cheek_drop * 0.5 * (1 - std::cos(M_PI * clamp01((d - p.fold_distance) / p.cheek_width)));
    }
    // Behind the tuberosity the ridge fades into the rising soft tissue.
    const double fade = std::exp(-std::pow(c.behind_tuberosity / 3.0, 2));
    double z = crest_z + fade * profile + (1 - fade) * vault;

    // Palatal rugae: transverse folds on the anterior palate, curving forward laterally.
    const double palatal_weight = smoothstep((-d - 1.5) / 1.5);
    if (palatal_weight > 0) {
      const double ax = std::abs(q.x());
      const double lateral = smoothstep((ax - 0.4) / 1.0) * smoothstep((9.0 - ax) / 3.0);
      for (int k = 0; k < 4; ++k) {
        const double yk = p.depth - 4.5 - 2.4 * k + rugae_offsets[k] + 0.12 * ax + 0.025 * ax * ax;
        z -= p.rugae_height * (1 - 0.18 * k) * palatal_weight * lateral *
             std::exp(-std::pow((q.y() - yk) / 0.55, 2));
      }
      // Incisive papilla behind the incisal point.
      z -= 0.55 * palatal_weight *
           std::exp(-(q.x() * q.x() / 1.2 + std::pow(q.y() - (p.depth - 3.4), 2) / 2.5));
    }
    for (const auto& w : waves) z += 0.5 * p.undulation * std::sin(w.x() * q.x() + w.y() * q.y() + w.z());
    for (const auto& b : bumps) z += b.height * std::exp(-(q - b.centre).squaredNorm() / (b.radius * b.radius));
    z += canine_relief(c);
    return z;
  }

  /// The lateral sulcus and the canine eminence: a narrow groove (towards +z, into the tissue)
  /// across the crest and the buccal slope at the canine point, and a broad swelling of the gum
  /// pad just behind it, fading out on the palatal slope.
  double canine_relief(const CrestQuery& c) const {
    double z = 0;
    for (const Sulcus& sulcus : sulci) {
      if (sulcus.depth <= 0 || c.behind_tuberosity > 0) continue;
      const double length = c.s < 0.5 ? arch_length_right : arch_length_left;
      if ((c.s < 0.5) != (sulcus.s < 0.5)) continue;
      const double along = sulcus.direction * (c.s - sulcus.s) * 2 * length;  // mm, + towards the incisal point
      const double across = smoothstep((3.5 + std::min(0.0, c.signed_distance)) / 2.0) *
                            smoothstep((p.fold_distance - c.signed_distance) / 1.5);
      z += across * (sulcus.depth * std::exp(-std::pow(along / 0.7, 2)) -
                     0.6 * sulcus.depth * std::exp(-std::pow((along + 2.8) / 1.8, 2)));
    }
    return z;
  }

  // ---------------------------------------------------------------------------------------
  // Segments and grooves (model frame: before recentring)

  const SegmentMotion* motion_at(const Eigen::Vector2d& xy, bool* in_middle = nullptr) const {
    if (in_middle) *in_middle = false;
    switch (p.diagnosis.type) {
      case CleftType::Uclp: return xy.x() < path_left.x_at(xy.y()) ? &p.greater : &p.lesser;
      case CleftType::Bclp:
        if (xy.x() < path_right.x_at(xy.y())) return &p.right_lateral;
        if (xy.x() > path_left.x_at(xy.y())) return &p.lesser;
        if (in_middle) *in_middle = true;
        return &p.premaxilla;
      default: return nullptr;
    }
  }

  /// Groove weight of a band around a path; `apex` (cp/prs) closes the band in front.
  double band_weight(const CleftPath& path, const Eigen::Vector2d& xy,
                     double apex = std::numeric_limits<double>::infinity()) const {
    const double across = std::abs(xy.x() - path.x_at(xy.y()));
    // In front of an apex the groove ends round: distance to the apex point itself.
    const double delta = xy.y() > apex ? std::hypot(across, xy.y() - apex)
                                       : across - path.half_width_at(xy.y());
    return smoothstep(1 - delta / p.wall_width);
  }

  double cleft_weight(const Eigen::Vector2d& xy) const {
    switch (p.diagnosis.type) {
      case CleftType::Uclp: return band_weight(path_left, xy);
      case CleftType::Bclp: {
        double g = std::max(band_weight(path_left, xy), band_weight(path_right, xy));
        if (xy.x() > path_right.x_at(xy.y()) && xy.x() < path_left.x_at(xy.y()))
          g = std::max(g, smoothstep(1 - (xy.y() - premaxilla_back) / p.wall_width));
        return g;
      }
      case CleftType::Cp:
      case CleftType::Prs:
        if (xy.y() > apex_y + p.wall_width) return 0;
        return band_weight(path_left, xy, apex_y);
    }
    return 0;
  }

  /// Nasal floor with the vomer hanging from it, model frame.
  double floor_height(const Eigen::Vector2d& xy) const {
    double z = p.nasal_depth + 0.7 * std::sin(0.35 * xy.x() + 1.3) * std::cos(0.22 * xy.y() + waves[0].z());
    double vomer_x = 0, drop = p.vomer_drop, presence = 1;
    switch (p.diagnosis.type) {
      case CleftType::Uclp: {
        const double ridge_y = vomer_start_y;
        vomer_x = path_left.x_at(xy.y()) - 0.55 * path_left.half_width_at(xy.y());
        presence = smoothstep((ridge_y - 3.0 - xy.y()) / 3.0);
        break;
      }
      case CleftType::Bclp: {
        vomer_x = 0.5 * (path_left.x_at(xy.y()) + path_right.x_at(xy.y()));
        presence = smoothstep((premaxilla_back + 1.0 - xy.y()) / 1.0);
        // Joined to the premaxilla: the lower edge reaches the premaxilla's palatal level there.
        const double joined = p.nasal_depth - (p.vault_height * 0.6 + p.premaxilla.lift);
        drop += (joined - drop) * std::exp(-std::max(0.0, premaxilla_back - xy.y()) / 4.0);
        break;
      }
      case CleftType::Cp:
      case CleftType::Prs:
        vomer_x = path_left.x_at(xy.y());
        drop *= 0.5;
        break;
    }
    return z - presence * drop * std::exp(-std::pow((xy.x() - vomer_x) / p.vomer_width, 2));
  }

  JawSample sample_model(const Eigen::Vector2d& xy, bool carve) const {
    JawSample out;
    bool in_middle = false;
    const SegmentMotion* motion = motion_at(xy, &in_middle);
    const Eigen::Vector2d healthy = motion ? invert(*motion, xy) : xy;
    CrestQuery crest_query;
    double tissue = healthy_height(healthy, &crest_query);
    if (motion) tissue += lift_at(*motion, healthy);
    out.buccal_distance = crest_query.signed_distance;
    out.arch_parameter = crest_query.s;
    const double g = carve ? cleft_weight(xy) : 0.0;
    out.cleft_weight = g;
    out.height = g > 0 ? (1 - g) * tissue + g * floor_height(xy) : tissue;

    const bool beyond_border = out.buccal_distance > p.fold_distance - 0.5 || xy.y() < p.posterior_border + 1.0;
    if (beyond_border) out.region = Region::Outside;
    else if (cleft_weight(xy) > 0.5) out.region = Region::Cleft;
    else if (in_middle) out.region = Region::Premaxilla;
    else if (std::abs(out.buccal_distance) <= p.ridge_half_width) out.region = Region::Ridge;
    else if (out.buccal_distance < 0) out.region = Region::Palate;
    else out.region = Region::Buccal;
    return out;
  }

  // ---------------------------------------------------------------------------------------
  // Construction

  size_t crest_index_at(double s) const {
    size_t best = 0;
    for (size_t i = 0; i < crest.size(); ++i)
      if (std::abs(crest[i].s - s) < std::abs(crest[best].s - s) && crest[i].s >= 0 && crest[i].s <= 1) best = i;
    return best;
  }
  size_t crest_index_at_y(double y, bool left) const {
    size_t best = crest_index_at(left ? 0.75 : 0.25);
    for (size_t i = 0; i < crest.size(); ++i) {
      if (crest[i].s < 0 || crest[i].s > 1 || (crest[i].s > 0.5) != left) continue;
      if (std::abs(crest[i].position.y() - y) < std::abs(crest[best].position.y() - y)) best = i;
    }
    return best;
  }
  Eigen::Vector2d moved_crest(size_t i, const SegmentMotion* m) const {
    return m ? apply(*m, crest[i].position) : crest[i].position;
  }
  Eigen::Vector2d outward_normal(size_t i) const {
    const Eigen::Vector2d t = (crest[std::min(i + 1, crest.size() - 1)].position - crest[i > 0 ? i - 1 : 0].position).normalized();
    return perp(t);  // the palate lies to the right of the crest's direction, the vestibule to its left
  }

  /// A ridge cleft between two segments: the path passes between their crest ends and runs
  /// back to the posterior border at `palatal_x`.
  CleftPath ridge_cleft_path(double s_cleft, const SegmentMotion& medial, const SegmentMotion& lateral, bool left,
                             double palatal_x, double palatal_y, double widening) {
    // Crest samples are kCrestSpacing apart: the healthy crest ends lie half the gap either side.
    const long centre = static_cast<long>(crest_index_at(s_cleft));
    const long half_gap = std::lround(0.5 * p.ridge_gap / kCrestSpacing);
    const size_t i_medial = static_cast<size_t>(left ? centre - half_gap : centre + half_gap);
    const size_t i_lateral = static_cast<size_t>(left ? centre + half_gap : centre - half_gap);
    const Eigen::Vector2d e_medial = apply(medial, crest[i_medial].position);
    const Eigen::Vector2d e_lateral = apply(lateral, crest[i_lateral].position);
    const Eigen::Vector2d m = 0.5 * (e_medial + e_lateral);
    Eigen::Vector2d out = perp(e_lateral - e_medial).normalized();
    if (out.dot(outward_normal(crest_index_at(s_cleft))) < 0) out = -out;
    if (out.y() < 0.2) out = Eigen::Vector2d(out.x(), 0.2).normalized();  // keep the path a function of y
    const double w_ridge = std::max(0.4, 0.5 * (e_lateral - e_medial).norm() - 0.5 * p.wall_width);
    const double y_ridge = m.y(), y_end = p.posterior_border - 8.0;
    const double post = p.posterior_border;
    auto half_width = [=](double y) {
      return y >= y_ridge ? w_ridge : w_ridge + widening * clamp01((y_ridge - y) / (y_ridge - post));
    };
    const std::vector<Eigen::Vector2d> control = {m + 14.0 * out, m, {palatal_x, std::min(palatal_y, m.y() - 3.0)},
                                                  {palatal_x + (left ? 0.6 : -0.6), y_end}};
    return make_path(control, half_width);
  }

  void build(const JawParameters& parameters, JawFrame frame) {
    given = parameters;
    p = parameters;
    swap_sides = p.diagnosis.type == CleftType::Uclp && p.diagnosis.side == Side::Right;
    mirror_x = !swap_sides != (frame == JawFrame::Mirrored);
    if (swap_sides) p.diagnosis.side = Side::Left;
    Random random(p.seed ^ 0x5eedULL);
    for (auto& w : waves) {
      const double k = random.uniform(0.15, 0.5), angle = random.uniform(0, 2 * M_PI);
      w = {k * std::cos(angle), k * std::sin(angle), random.uniform(0, 2 * M_PI)};
    }
    for (auto& r : rugae_offsets) r = random.uniform(-0.5, 0.5);
    for (int k = 0; k < 28; ++k)
      bumps.push_back({{random.uniform(-22, 22), random.uniform(-5, 34)}, random.uniform(1.0, 3.0),
                       random.uniform(-0.15, 0.15) * (p.undulation > 0 ? 1 : 0)});
    build_crest();

    const double post = p.posterior_border;
    switch (p.diagnosis.type) {
      case CleftType::Uclp:
        path_left = ridge_cleft_path(p.cleft_position, p.greater, p.lesser, true, p.palatal_offset, p.depth - 9.0,
                                     p.posterior_widening);
        break;
      case CleftType::Bclp: {
        // The premaxilla's palatal part ends here (healthy frame), then the palatal cleft begins.
        const double healthy_back = p.depth - 8.0;
        premaxilla_back = apply(p.premaxilla, {0, healthy_back}).y();
        const double s_right = 1 - p.cleft_position;
        path_left = ridge_cleft_path(p.cleft_position, p.premaxilla, p.lesser, true, p.palatal_offset,
                                     premaxilla_back - 1.0, p.posterior_widening);
        path_right = ridge_cleft_path(s_right, p.premaxilla, p.right_lateral, false, -p.palatal_offset,
                                      premaxilla_back - 1.0, p.posterior_widening);
        break;
      }
      case CleftType::Cp:
      case CleftType::Prs: {
        apex_y = post + p.apex_distance;
        const double w_post = 0.5 * p.posterior_cleft_width;
        const bool u_shape = p.diagnosis.type == CleftType::Prs;
        const double y_round = apex_y - w_post;  // prs: the rounded end of the U
        const double apex = apex_y;
        auto half_width = [=](double y) {
          if (u_shape) {
            if (y <= y_round) return w_post;
            const double t = (y - y_round) / w_post;
            return w_post * std::sqrt(std::max(0.0, 1 - t * t));
          }
          return w_post * clamp01((apex - y) / (apex - post));
        };
        const double drift = random.uniform(-0.8, 0.8);
        path_left = make_path({{0, apex_y + 8.0}, {0, apex_y}, {drift, post - 8.0}}, half_width);
        break;
      }
    }
    compute_landmarks();
  }

  /// The crest index of a canine: at its depth behind the incisal point, or, where a wide cleft
  /// reaches that far, 2 mm beyond the end of the lateral segment. `away` is the index
  /// direction away from the cleft.
  size_t canine_index(size_t by_depth, int away, const SegmentMotion* m, bool has_cleft) const {
    if (!has_cleft) return by_depth;
    size_t i = by_depth;
    while (i > 0 && i + 1 < crest.size() && cleft_weight(moved_crest(i, m)) > 0) i += away;
    long moved_on = static_cast<long>(i) + away * std::lround(2.0 / kCrestSpacing);
    return i == by_depth ? by_depth : static_cast<size_t>(std::clamp(moved_on, 0L, static_cast<long>(crest.size()) - 1));
  }

  /// Walks along the crest from index `from` in direction `step` until the groove begins.
  Eigen::Vector2d crest_end(size_t from, int step, const SegmentMotion* m) const {
    Eigen::Vector2d previous = moved_crest(from, m);
    for (long i = static_cast<long>(from) + step; i >= 0 && i < static_cast<long>(crest.size()); i += step) {
      const Eigen::Vector2d here = moved_crest(static_cast<size_t>(i), m);
      if (cleft_weight(here) >= kLandmarkCleftWeight) {
        // Bisect to the point where the weight reaches the threshold.
        Eigen::Vector2d a = previous, b = here;
        for (int k = 0; k < 30; ++k) {
          const Eigen::Vector2d mid = 0.5 * (a + b);
          (cleft_weight(mid) < kLandmarkCleftWeight ? a : b) = mid;
        }
        return a;
      }
      previous = here;
    }
    throw std::logic_error("crest never reaches the cleft");
  }

  void compute_landmarks() {
    using namespace landmark;
    const SegmentMotion *right = nullptr, *left = nullptr, *front = nullptr;
    if (p.diagnosis.type == CleftType::Uclp) right = front = &p.greater, left = &p.lesser;
    if (p.diagnosis.type == CleftType::Bclp) right = &p.right_lateral, left = &p.lesser, front = &p.premaxilla;
    Landmarks xy;  // z filled in below
    auto put = [&](const char* name, const Eigen::Vector2d& q) { xy[name] = {q.x(), q.y(), 0}; };
    put(kTuberosityRight, moved_crest(crest_index_at(0.0), right));
    put(kTuberosityLeft, moved_crest(crest_index_at(1.0), left));
    const bool cleft_left = p.diagnosis.type == CleftType::Uclp || p.diagnosis.type == CleftType::Bclp;
    const bool cleft_right = p.diagnosis.type == CleftType::Bclp;
    const size_t canine_r = canine_index(crest_index_at_y(p.depth - p.canine_depth, false), -1, right, cleft_right);
    const size_t canine_l = canine_index(crest_index_at_y(p.depth - p.canine_depth, true), +1, left, cleft_left);
    put(kCanineRight, moved_crest(canine_r, right));
    put(kCanineLeft, moved_crest(canine_l, left));
    {
      Random random(p.seed ^ 0x5a1c05ULL);
      sulci[0] = {crest[canine_r].s, p.lateral_sulcus_depth * random.uniform(0.6, 1.4), +1};
      sulci[1] = {crest[canine_l].s, p.lateral_sulcus_depth * random.uniform(0.6, 1.4), -1};
    }
    const size_t centre = crest_index_at(0.5);
    if (p.diagnosis.type == CleftType::Bclp) {
      // The anterior-most crest point of the (possibly turned) premaxilla.
      Eigen::Vector2d best = moved_crest(centre, front);
      for (size_t i = crest_index_at(0.45); i <= crest_index_at(0.55); ++i)
        if (moved_crest(i, front).y() > best.y() && cleft_weight(moved_crest(i, front)) < kLandmarkCleftWeight)
          best = moved_crest(i, front);
      put(kIncisal, best);
    } else {
      put(kIncisal, moved_crest(centre, front));
    }
    // Landmarks are needed by floor_height (uclp vomer start): set a provisional one first.
    landmarks = xy;
    if (p.diagnosis.type == CleftType::Uclp || p.diagnosis.type == CleftType::Bclp) {
      put(kCleftLeftMedial, crest_end(centre, +1, front));
      put(kCleftLeftLateral, crest_end(canine_l, -1, left));
      vomer_start_y = xy.at(kCleftLeftMedial).y();
    }
    if (p.diagnosis.type == CleftType::Bclp) {
      put(kCleftRightMedial, crest_end(centre, -1, front));
      put(kCleftRightLateral, crest_end(canine_r, +1, right));
    }
    if (p.diagnosis.type == CleftType::Cp || p.diagnosis.type == CleftType::Prs) {
      // Along the midline from the anterior palate backwards to where the cleft begins.
      Eigen::Vector2d a(path_left.x_at(p.depth - 6), p.depth - 6), b = a;
      for (double y = p.depth - 6; y > p.posterior_border; y -= 0.05) {
        b = {path_left.x_at(y), y};
        if (cleft_weight(b) >= kLandmarkCleftWeight) break;
        a = b;
      }
      for (int k = 0; k < 30; ++k) {
        const Eigen::Vector2d mid = 0.5 * (a + b);
        (cleft_weight(mid) < kLandmarkCleftWeight ? a : b) = mid;
      }
      put(kCleftApex, a);
    }
    landmarks = xy;
    for (auto& [name, q] : landmarks) q.z() = sample_model(q.head<2>(), true).height;
    offset = 0.5 * (landmarks.at(kTuberosityLeft) + landmarks.at(kTuberosityRight));
    Landmarks canonical;
    for (const auto& [name, q] : landmarks) {
      const Eigen::Vector3d c = q - offset;
      canonical[swap_sides ? mirrored_landmark_name(name) : name] = {mirror_x ? -c.x() : c.x(), c.y(), c.z()};
    }
    landmarks = canonical;
  }

  // The frame it answers in (canonical, or JawFrame::Mirrored) → model frame.
  Eigen::Vector2d to_model(const Eigen::Vector2d& xy) const {
    return Eigen::Vector2d(mirror_x ? -xy.x() : xy.x(), xy.y()) + offset.head<2>();
  }
};

// -------------------------------------------------------------------------------------------

JawModel::JawModel(const JawParameters& parameters, JawFrame frame) : impl_(std::make_unique<Impl>()) {
  impl_->build(parameters, frame);
}
JawModel::~JawModel() = default;
JawModel::JawModel(JawModel&&) noexcept = default;
JawModel& JawModel::operator=(JawModel&&) noexcept = default;

const JawParameters& JawModel::parameters() const { return impl_->given; }

JawSample JawModel::sample(const Eigen::Vector2d& xy) const {
  JawSample s = impl_->sample_model(impl_->to_model(xy), true);
  s.height -= impl_->offset.z();
  if (impl_->swap_sides) s.arch_parameter = 1 - s.arch_parameter;
  return s;
}

JawSample JawModel::sample_uncarved(const Eigen::Vector2d& xy) const {
  JawSample s = impl_->sample_model(impl_->to_model(xy), false);
  s.height -= impl_->offset.z();
  if (impl_->swap_sides) s.arch_parameter = 1 - s.arch_parameter;
  return s;
}

const Landmarks& JawModel::landmarks() const { return impl_->landmarks; }

double JawModel::premaxilla_back() const { return impl_->premaxilla_back - impl_->offset.y(); }

Eigen::Vector2d JawModel::outline_centre() const { return {0, 0.42 * impl_->p.depth}; }

double JawModel::outline_radius(double angle, const std::function<double(double)>& beyond_fold) const {
  const Eigen::Vector2d centre = outline_centre(), direction(std::cos(angle), std::sin(angle));
  const double posterior = impl_->p.posterior_border;
  auto inside = [&](double r) {
    const Eigen::Vector2d q = impl_->to_model(centre + r * direction);
    if (q.y() < posterior) return false;
    // Only the crest coordinates matter here: no heights.
    const SegmentMotion* motion = impl_->motion_at(q);
    const CrestQuery c = impl_->query_crest(motion ? invert(*motion, q) : q);
    const double s = impl_->swap_sides ? 1 - c.s : c.s;
    return c.signed_distance <= impl_->p.fold_distance + beyond_fold(s);
  };
  double r = 0;
  while (r < 80 && inside(r + 1.0)) r += 1.0;
  double lo = r, hi = r + 1.0;
  for (int k = 0; k < 20; ++k) {
    const double mid = 0.5 * (lo + hi);
    (inside(mid) ? lo : hi) = mid;
  }
  return lo;
}

// -------------------------------------------------------------------------------------------

ArchMeasures arch_measures(const Landmarks& l) {
  using namespace landmark;
  ArchMeasures m;
  const Eigen::Vector3d tl = l.at(kTuberosityLeft), tr = l.at(kTuberosityRight);
  m.intertuberosity = (tl - tr).norm();
  m.intercanine = (l.at(kCanineLeft) - l.at(kCanineRight)).norm();
  const Eigen::Vector3d axis = (tl - tr).normalized(), v = l.at(kIncisal) - tr;
  m.depth = (v - v.dot(axis) * axis).norm();
  return m;
}

namespace {

/// Approximate crest length from the incisal point to one tuberosity (Ramanujan's ellipse
/// perimeter, a quarter of it), mm.
double quarter_arch(const JawParameters& p) {
  const double a = 0.5 * (p.half_width_left + p.half_width_right), b = p.depth;
  return 0.25 * M_PI * (3 * (a + b) - std::sqrt((3 * a + b) * (a + 3 * b)));
}

JawParameters draw(const CleftDiagnosis& diagnosis, Random& r, bool mean) {
  // Each value is uniform in its range, or the middle of it for the mean jaw.
  auto u = [&](double lo, double hi) { return mean ? 0.5 * (lo + hi) : r.uniform(lo, hi); };
  JawParameters p;
  p.diagnosis = diagnosis;
  const bool prs = diagnosis.type == CleftType::Prs;
  const double half_width = prs ? u(15.2, 17.0) : u(15.6, 19.4);
  const double asymmetry = u(-0.03, 0.03);
  p.half_width_left = half_width * (1 + asymmetry);
  p.half_width_right = half_width * (1 - asymmetry);
  p.depth = prs ? u(20.5, 23.5) : u(21.0, 28.5);
  p.exponent = u(2.3, 3.1);
  p.canine_depth = u(6.5, 9.5);
  p.tuberosity_rise = u(0.3, 2.0);
  p.ridge_half_width = u(2.4, 3.2);
  p.palatal_width = u(3.0, 5.0);
  p.vault_height = u(4.6, 8.4);
  p.buccal_rise = u(3.3, 5.7);
  p.fold_distance = u(4.6, 6.4);
  p.cheek_drop = u(3.0, 5.0);
  p.cheek_width = u(2.5, 3.5);
  p.posterior_border = u(-5.0, -3.0);
  p.wall_width = u(1.5, 2.5);
  p.nasal_depth = u(11.5, 15.0);
  p.vomer_width = u(1.2, 2.0);
  p.undulation = u(0.15, 0.35);
  p.rugae_height = u(0.25, 0.5);
  p.seed = mean ? 0 : r.fork();
  const double highest_tissue = std::max(p.vault_height, p.buccal_rise) + p.tuberosity_rise;
  const double max_drop = p.nasal_depth - highest_tissue - 1.5;

  switch (diagnosis.type) {
    case CleftType::Uclp:
      p.ridge_gap = u(4.0, 13.0);
      // The greater segment crosses the midline: its crest end lies 1.5–4.5 mm left of it.
      p.cleft_position = 0.5 + 0.5 * (0.5 * p.ridge_gap + u(1.5, 4.5)) / quarter_arch(p);
      p.palatal_offset = u(1.5, 3.5);
      p.posterior_widening = u(0.0, 3.5);
      p.vomer_drop = std::min(u(3.0, 6.0), max_drop);
      p.greater = {{-p.half_width_right, 0}, u(1.0, 6.0) * kDegree, {0, 0}, 0, 0};
      p.lesser = {{p.half_width_left, 0}, u(1.0, 5.0) * kDegree, {0, 0}, u(0.0, 1.5), u(-3, 3) * kDegree};
      break;
    case CleftType::Bclp: {
      p.ridge_gap = u(4.0, 12.0);
      // A premaxilla 8–13 mm wide at the crest.
      p.cleft_position = 0.5 + 0.5 * (0.5 * p.ridge_gap + u(4.0, 6.5)) / quarter_arch(p);
      p.palatal_offset = u(2.0, 3.5);
      p.posterior_widening = u(0.0, 2.5);
      p.vomer_drop = std::min(u(3.0, 6.0), max_drop);
      const double protrusion = u(0.0, std::min(10.0, 29.5 - p.depth));
      p.premaxilla = {{0, p.depth - 4.0}, u(-8, 8) * kDegree, {u(-1.5, 1.5), protrusion}, u(-0.5, 1.5),
                      u(-20, 20) * kDegree};
      p.lesser = {{p.half_width_left, 0}, u(1.0, 4.0) * kDegree, {0, 0}, u(0.0, 1.0), 0};
      p.right_lateral = {{-p.half_width_right, 0}, -u(1.0, 4.0) * kDegree, {0, 0}, u(0.0, 1.0), 0};
      break;
    }
    case CleftType::Cp:
      p.apex_distance = u(10.5, std::min(24.5, p.depth - 7.0 - p.posterior_border));
      p.posterior_cleft_width = u(5.5, 11.5);
      p.vomer_drop = std::min(u(3.0, 6.0), max_drop);
      break;
    case CleftType::Prs:
      p.posterior_cleft_width = u(8.5, 17.5);
      p.apex_distance = u(std::min(16.0, p.depth - 8.0 - p.posterior_border), p.depth - 7.0 - p.posterior_border);
      p.vomer_drop = std::min(u(3.0, 6.0), max_drop);
      break;
  }
  return p;
}

bool plausible(const JawModel& model) {
  using namespace landmark;
  const Landmarks& l = model.landmarks();
  const ArchMeasures m = arch_measures(l);
  if (m.intertuberosity < 30 || m.intertuberosity > 40) return false;
  if (m.intercanine < 25 || m.intercanine > 37) return false;
  if (m.depth < 20 || m.depth > 30) return false;
  for (const auto& [medial, lateral] : {std::pair{kCleftLeftMedial, kCleftLeftLateral},
                                        std::pair{kCleftRightMedial, kCleftRightLateral}}) {
    if (!l.count(medial)) continue;
    const double gap = (l.at(medial) - l.at(lateral)).norm();
    if (gap < 3 || gap > 15) return false;
  }
  for (const char* name : {kCanineLeft, kCanineRight, kIncisal, kTuberosityLeft, kTuberosityRight})
    if (model.sample(l.at(name).head<2>()).cleft_weight > 0) return false;
  return true;
}

}  // namespace

JawParameters sample_jaw(const CleftDiagnosis& diagnosis, std::uint64_t seed) {
  Random random(seed * 0x9E3779B97F4A7C15ULL + static_cast<std::uint64_t>(diagnosis.type) * 7919 + 1);
  for (int attempt = 0; attempt < 500; ++attempt) {
    JawParameters p = draw(diagnosis, random, false);
    try {
      if (plausible(JawModel(p))) return p;
    } catch (const std::logic_error&) {
      // a draw whose crest never meets its cleft: draw again
    }
  }
  throw std::logic_error("no plausible jaw drawn in 500 attempts");
}

JawParameters mean_jaw(const CleftDiagnosis& diagnosis) {
  Random unused(0);
  JawParameters p = draw(diagnosis, unused, true);
  p.undulation = 0;
  p.rugae_height = 0;
  p.lateral_sulcus_depth = 0;
  return p;
}

}  // namespace cleftplate
