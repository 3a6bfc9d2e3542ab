// The landmark network's inference on computed operators (landmarks/inference.h).
#include "landmarks/inference.h"

#include "anatomy/jaw_model.h"
#include "landmarks/arch_frame.h"
#include "landmarks/cross_check.h"
#include "mesh/error.h"
#include "mesh/spatial.h"
#include "mesh/topology.h"
#include "registration/procrustes.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>
#include <optional>
#include <tuple>

namespace cleftplate {
namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }


/// The landmark of a probability map: the most probable vertex (outside `excluded` discs), then
/// the probability-weighted mean of the vertices within `radius` mm of it along the surface, which
/// is robust to a second mode elsewhere and resolves the peak finer than the vertex spacing.
struct PeakFinder {
  const Mesh& mesh;
  std::vector<std::vector<int>> incident;

  explicit PeakFinder(const Mesh& m) : mesh(m), incident(vertex_triangles(m)) {}

  Eigen::Vector3d find(const Eigen::VectorXd& log_probability, const std::vector<Eigen::Vector3d>& excluded,
                       double excluded_radius, double radius = 3.0) const {
    int best = -1;
    for (int v = 0; v < mesh.num_vertices(); ++v) {
      if (incident[v].empty()) continue;
      bool allowed = true;
      for (const auto& p : excluded) allowed = allowed && (mesh.vertex(v) - p).norm() > excluded_radius;
      if (allowed && (best < 0 || log_probability[v] > log_probability[best])) best = v;
    }
    if (best < 0) throw InputError("the landmark network found no peak on the scan");
    SurfacePoint source;
    source.point = mesh.vertex(best);
    source.triangle = incident[best].front();
    const Eigen::VectorXd distance = geodesic_distances(mesh, incident, source, radius);
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    double total = 0;
    for (int v = 0; v < mesh.num_vertices(); ++v) {
      if (!std::isfinite(distance[v])) continue;
      const double w = std::exp(log_probability[v] - log_probability[best]);
      sum += w * mesh.vertex(v);
      total += w;
    }
    return sum / total;
  }
};

constexpr int kCrestPeakCandidates = 3;   // peaks of each stage-1 crest map tried
constexpr double kArchFitResidual = 3.0;   // mm: above this RMS the strongest peaks are no arch
// mm: final crest points that fit the template worse than this are read again in the frame turned
// half round (192 held-out sculpted scans read right: p95 4.3 mm, largest 5.0 mm)
constexpr double kTurnedFrameResidual = 5.0;
constexpr double kDistinctPeaks = 4.0;     // mm: candidates closer than this are one point of the crest
// Stage 1's frame and the geometric one disagree beyond this (the geometric frame's own error on
// held-out phantoms: median 2.5-4.4°, 1.7-2.0 mm; p90 12°, 5 mm).
constexpr double kFramesDisagreeDegrees = 25, kFramesDisagreeMillimetres = 10;
// mm: the reading in the geometric frame is kept where its crest points fit the template worse
// than stage 1's reading by less than this (a wrong arch can fit the template as well as the
// right one), and within kTurnedFrameResidual.
constexpr double kGeometricFrameMargin = 1.0;

/// The mass-weighted mean over the vertices of each channel: the global (per-scan) outputs.
Eigen::VectorXd pooled(const Eigen::MatrixXd& per_vertex, const Eigen::VectorXd& mass) {
  return (per_vertex.transpose() * mass) / mass.sum();
}

std::vector<double> probabilities(const Eigen::VectorXd& logits) {
  const Eigen::ArrayXd e = (logits.array() - logits.maxCoeff()).exp();
  const Eigen::VectorXd p = e / e.sum();
  return std::vector<double>(p.data(), p.data() + p.size());
}

int argmax(const std::vector<double>& values) {
  return static_cast<int>(std::max_element(values.begin(), values.end()) - values.begin());
}

/// The crest peaks of stage 1 that the coarse landmarks are made of: the incisal point, two
/// tuberosities and two canines.
struct CrestPeaks {
  Eigen::Vector3d incisal, tuberosity[2], canine[2];
};

/// The peaks of stage 1's cleft maps, found once: they do not depend on the crest peaks chosen.
struct CleftPeaks {
  Eigen::Vector3d medial[2], lateral[2], apex;
};

CleftPeaks cleft_peaks(const PeakFinder& peaks, const Eigen::MatrixXd& log_maps) {
  const Eigen::VectorXd medial_map = log_maps.col(3), lateral_map = log_maps.col(4);
  CleftPeaks c;
  c.medial[0] = peaks.find(medial_map, {}, 0);
  c.medial[1] = peaks.find(medial_map, {c.medial[0]}, 8.0);
  c.lateral[0] = peaks.find(lateral_map, {}, 0);
  c.lateral[1] = peaks.find(lateral_map, {c.lateral[0]}, 8.0);
  c.apex = peaks.find(log_maps.col(5), {}, 0);
  return c;
}

/// Stage 1's peaks → coarse landmarks, the sides from the scan's geometry (patient_left, with the
/// network's copy of the scan).
Landmarks coarse_landmarks(const NetworkOperators& operators, CleftType type, const CrestPeaks& crest,
                           const CleftPeaks& cleft) {
  const Eigen::Vector3d incisal = crest.incisal, t1 = crest.tuberosity[0], t2 = crest.tuberosity[1];
  const Eigen::Vector3d c1 = crest.canine[0], c2 = crest.canine[1];
  const Eigen::Vector3d middle = 0.5 * (t1 + t2);
  const Eigen::Vector3d left = patient_left(incisal, t1, t2, operators.mesh.vertices, operators.mass);
  const auto left_of = [&](const Eigen::Vector3d& p) { return (p - middle).dot(left); };
  // The pair's member further to the patient's left, then the other.
  const auto sorted = [&](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    return left_of(a) > left_of(b) ? std::pair{a, b} : std::pair{b, a};
  };

  Landmarks out;
  out[landmark::kIncisal] = incisal;
  std::tie(out[landmark::kTuberosityLeft], out[landmark::kTuberosityRight]) = sorted(t1, t2);
  std::tie(out[landmark::kCanineLeft], out[landmark::kCanineRight]) = sorted(c1, c2);
  if (type == CleftType::Uclp) {
    const Eigen::Vector3d medial = cleft.medial[0], lateral = cleft.lateral[0];
    const bool on_left = left_of(medial) + left_of(lateral) > 0;
    out[on_left ? landmark::kCleftLeftMedial : landmark::kCleftRightMedial] = medial;
    out[on_left ? landmark::kCleftLeftLateral : landmark::kCleftRightLateral] = lateral;
  } else if (type == CleftType::Bclp) {
    std::tie(out[landmark::kCleftLeftMedial], out[landmark::kCleftRightMedial]) =
        sorted(cleft.medial[0], cleft.medial[1]);
    std::tie(out[landmark::kCleftLeftLateral], out[landmark::kCleftRightLateral]) =
        sorted(cleft.lateral[0], cleft.lateral[1]);
  } else {
    out[landmark::kCleftApex] = cleft.apex;
  }
  return out;
}

/// The diagnosis without a side for stage 1's type; uclp takes the side of its cleft landmarks.
CleftDiagnosis coarse_diagnosis_of(CleftType type, const Landmarks& coarse) {
  CleftDiagnosis d{type, Side::None};
  if (type == CleftType::Uclp) d.side = coarse.count(landmark::kCleftLeftMedial) ? Side::Left : Side::Right;
  return d;
}

Eigen::Vector3d on_scan(const SurfaceLocator* locator, const Eigen::Vector3d& p) {
  return locator ? locator->closest(p).point : p;
}

// A tuberosity lies on the alveolar crest, the jaw's lowest tissue along the occlusal axis: one
// that stands this far above the lowest tissue within kCrestColumn of it (across the axis) is not
// on the crest. Stage 2 puts a tuberosity of a cast now and then on the base's back wall, 18–21 mm
// above the crest; a tuberosity at the crest's end stands 0–2 mm above what is beside it.
constexpr double kAboveCrest = 5.0;   // mm
constexpr double kCrestColumn = 4.0;  // mm
// The crest beneath a point: the lowest tissue within this of it across the axis (narrower than
// kCrestColumn, which reaches farther down the crest's slope).
constexpr double kBeneathColumn = 2.0;  // mm
// Two crest points this close are one point in two roles (the nearest pair of a jaw's, a canine
// and a tuberosity, lie 12 mm apart and more).
constexpr double kSameCrestPoint = 6.0;  // mm
// The tuberosities lie across the jaw from each other: at least this share of the template's
// distance apart (35 mm). Stage 2 puts one of a cast now and then at the back of the vault, near
// the midline, 18-19 mm from the other.
constexpr double kNarrowestPair = 0.65;
constexpr int kCandidatePeaks = 3;  // peaks of a stage-2 map (the first is stage 2's point)

/// The lowest of `vertices` along the template frame's z (scan → template: `to_template`) within
/// `radius` of `point` across that axis: its index and its z, or nullopt where none is.
std::optional<std::pair<Eigen::Index, double>> lowest_in_column(const Eigen::Vector3d& point, const Eigen::MatrixXd& vertices,
                                                                const Eigen::Matrix4d& to_template, double radius) {
  const Eigen::Matrix3d rotation = to_template.topLeftCorner<3, 3>();
  const Eigen::Vector3d p = rotation * point;
  std::optional<std::pair<Eigen::Index, double>> lowest;
  for (Eigen::Index v = 0; v < vertices.rows(); ++v) {
    const Eigen::Vector3d q = rotation * vertices.row(v).transpose();
    if ((q - p).head<2>().squaredNorm() < radius * radius && (!lowest || q.z() < lowest->second)) lowest.emplace(v, q.z());
  }
  return lowest;
}

/// How far `point` stands above the lowest of `vertices` within kCrestColumn of it, along the
/// template frame's z (scan → template: `to_template`), mm.
double height_above_crest(const Eigen::Vector3d& point, const Eigen::MatrixXd& vertices, const Eigen::Matrix4d& to_template) {
  const double z = (to_template.topLeftCorner<3, 3>() * point).z();
  const auto lowest = lowest_in_column(point, vertices, to_template, kCrestColumn);
  return z - (lowest ? std::min(z, lowest->second) : z);
}

/// The crest beneath `point`: the lowest of `vertices` within kBeneathColumn of it across the
/// template frame's z, or nullopt where the scan has no tissue in that column.
std::optional<Eigen::Vector3d> crest_below(const Eigen::Vector3d& point, const Eigen::MatrixXd& vertices,
                                           const Eigen::Matrix4d& to_template) {
  const auto lowest = lowest_in_column(point, vertices, to_template, kBeneathColumn);
  if (!lowest) return std::nullopt;
  return Eigen::Vector3d(vertices.row(lowest->first).transpose());
}

}  // namespace

std::vector<std::string> keep_crest_points_on_the_crest(Landmarks& landmarks, const Eigen::Matrix4d& scan_to_template,
                                                        const Eigen::MatrixXd& vertices, const CleftDiagnosis& diagnosis,
                                                        const std::map<std::string, std::vector<Eigen::Vector3d>>& candidates) {
  const auto is_tuberosity = [](const char* name) { return name == landmark::kTuberosityLeft || name == landmark::kTuberosityRight; };
  const auto clear_of_the_others = [&](const char* name, const Eigen::Vector3d& p) {
    for (const char* other : kCrestLandmarks)
      if (other != name && (landmarks.at(other) - p).norm() < kSameCrestPoint) return false;
    return true;
  };
  const Landmarks& reference = reference_landmarks(diagnosis);
  const auto other_tuberosity = [](const char* name) {
    return name == landmark::kTuberosityLeft ? landmark::kTuberosityRight : landmark::kTuberosityLeft;
  };
  // A tuberosity's offset from the frame's midline, as a share of the template's own.
  const auto lateral_share = [&](const char* name, const Eigen::Vector3d& p) {
    return (scan_to_template.topLeftCorner<3, 3>() * p + scan_to_template.topRightCorner<3, 1>()).x() / reference.at(name).x();
  };
  // Those found doubtful and not yet replaced.
  std::vector<const char*> unresolved;
  const auto settled = [&](const char* name) { return std::find(unresolved.begin(), unresolved.end(), name) == unresolved.end(); };
  // The tuberosities lie apart across the jaw (the frame alone can be a few millimetres off where
  // its points are, so the test is of the pair), where the other one is settled.
  const double template_width = (reference.at(landmark::kTuberosityLeft) - reference.at(landmark::kTuberosityRight)).norm();
  const auto wide_apart = [&](const char* name, const Eigen::Vector3d& p) {
    const char* other = other_tuberosity(name);
    return !settled(other) || (p - landmarks.at(other)).norm() >= kNarrowestPair * template_width;
  };
  const auto on_the_crest = [&](const char* name, const Eigen::Vector3d& p) {
    return !is_tuberosity(name) || height_above_crest(p, vertices, scan_to_template) <= kAboveCrest;
  };
  const auto in_place = [&](const char* name, const Eigen::Vector3d& p) {
    return clear_of_the_others(name, p) && on_the_crest(name, p) && (!is_tuberosity(name) || wide_apart(name, p));
  };
  for (const char* name : kCrestLandmarks) {
    const Eigen::Vector3d& p = landmarks.at(name);
    // Of a pair too narrow, the one nearer the midline is doubtful.
    const bool narrow_and_medial = is_tuberosity(name) && !wide_apart(name, p) &&
                                   lateral_share(name, p) < lateral_share(other_tuberosity(name), landmarks.at(other_tuberosity(name)));
    if (!clear_of_the_others(name, p) || !on_the_crest(name, p) || narrow_and_medial) unresolved.push_back(name);
  }
  // First the network's candidates; then, for a tuberosity that none of them will do for (once the
  // other tuberosity is settled), where the template fitted to the other crest points puts it, or
  // else the other tuberosity mirrored across stage 1's midline, brought down onto the crest there.
  std::vector<std::string> moved;
  for (int pass = 0; pass < 2; ++pass)
    for (auto it = unresolved.begin(); it != unresolved.end();) {
      const char* name = *it;
      std::optional<Eigen::Vector3d> replacement;
      if (pass == 0) {
        for (const Eigen::Vector3d& c : candidates.at(name))
          if (in_place(name, c)) {
            replacement = c;
            break;
          }
      } else if (is_tuberosity(name) && settled(other_tuberosity(name))) {
        const auto index = std::find(std::begin(kCrestLandmarks), std::end(kCrestLandmarks), name) - std::begin(kCrestLandmarks);
        const Eigen::Matrix4d fit = fit_to_template(landmarks, diagnosis, nullptr, static_cast<int>(index));
        const Eigen::Matrix4d mirror = scan_to_template.inverse() * Eigen::Vector4d(-1, 1, 1, 1).asDiagonal() * scan_to_template;
        const std::pair<Eigen::Vector3d, const Eigen::Matrix4d*> guesses[] = {
            {(fit.inverse() * reference.at(name).homogeneous()).head<3>(), &fit},
            {(mirror * landmarks.at(other_tuberosity(name)).homogeneous()).head<3>(), &scan_to_template}};
        for (const auto& [guess, frame] : guesses)
          if (const std::optional<Eigen::Vector3d> crest = crest_below(guess, vertices, *frame); crest && in_place(name, *crest)) {
            replacement = crest;
            break;
          }
      }
      if (!replacement) {
        ++it;
        continue;
      }
      landmarks.at(name) = *replacement;
      moved.push_back(name);
      it = unresolved.erase(it);
    }
  return moved;
}

std::vector<std::string> settle_onto_the_crest(Landmarks& landmarks, const Eigen::Matrix4d& scan_to_template,
                                               const Eigen::MatrixXd& vertices) {
  std::vector<std::string> moved;
  for (const char* name : {landmark::kIncisal, landmark::kCleftLeftMedial, landmark::kCleftRightMedial}) {
    const auto it = landmarks.find(name);
    if (it == landmarks.end() || height_above_crest(it->second, vertices, scan_to_template) <= kAboveCrest) continue;
    if (const std::optional<Eigen::Vector3d> crest = crest_below(it->second, vertices, scan_to_template)) {
      it->second = *crest;
      moved.push_back(name);
    }
  }
  return moved;
}

std::vector<std::string> keep_cleft_points_in_order(Landmarks& landmarks,
                                                    const std::map<std::string, std::vector<Eigen::Vector3d>>& candidates) {
  std::vector<std::string> moved;
  const Eigen::Vector3d incisal = landmarks.at(landmark::kIncisal);
  for (const bool left : {true, false}) {
    const Eigen::Vector3d canine = landmarks.at(left ? landmark::kCanineLeft : landmark::kCanineRight);
    for (const bool lateral : {true, false}) {
      const std::string name = left ? (lateral ? landmark::kCleftLeftLateral : landmark::kCleftLeftMedial)
                                    : (lateral ? landmark::kCleftRightLateral : landmark::kCleftRightMedial);
      const Eigen::Vector3d& own = lateral ? canine : incisal;
      const Eigen::Vector3d& other = lateral ? incisal : canine;
      const auto out_of_order = [&](const Eigen::Vector3d& p, double margin) {
        return margin * (p - other).norm() < (p - own).norm();
      };
      Eigen::Vector3d& point = landmarks.at(name);
      if (!out_of_order(point, 2.0)) continue;
      for (const Eigen::Vector3d& c : candidates.at(name))
        if (!out_of_order(c, 1.0)) {
          point = c;
          moved.push_back(name);
          break;
        }
    }
  }
  return moved;
}

Eigen::Matrix4d fit_to_template(const Landmarks& coarse, const CleftDiagnosis& diagnosis, double* residual,
                                int left_out) {
  const Landmarks& reference = reference_landmarks(diagnosis);
  std::vector<Eigen::Vector3d> source, target;
  for (const char* name : kCrestLandmarks) {
    source.push_back(coarse.at(name));
    target.push_back(reference.at(name));
  }
  std::vector<double> weights(source.size(), 1.0);
  if (left_out >= 0) weights.at(left_out) = 0;
  const SimilarityTransform fit = weighted_procrustes(source, target, weights, false);
  if (residual) {
    double sum = 0;
    for (size_t k = 0; k < source.size(); ++k) sum += weights[k] * (fit.apply(source[k]) - target[k]).squaredNorm();
    *residual = std::sqrt(sum / std::accumulate(weights.begin(), weights.end(), 0.0));
  }
  return fit.matrix();
}

Eigen::MatrixXd stage1_features(const NetworkOperators& operators) { return operators.hks.array().log().matrix(); }

Eigen::MatrixXd stage2_features(const NetworkOperators& operators, const Eigen::Matrix4d& scan_to_template) {
  const Eigen::Matrix3d rotation = scan_to_template.topLeftCorner<3, 3>();
  const Eigen::Vector3d translation = scan_to_template.topRightCorner<3, 1>();
  const Eigen::MatrixXd xyz =
      ((operators.mesh.vertices * rotation.transpose()).rowwise() + translation.transpose()) / kNetworkLength;
  Eigen::MatrixXd features(xyz.rows(), kStage2Inputs);
  features << xyz, operators.hks.array().log().matrix();
  return features;
}

Eigen::MatrixXd local_features(const NetworkOperators& patch, const Eigen::Vector3d& centre, const Eigen::Matrix3d& to_template) {
  const Eigen::MatrixXd xyz = ((patch.mesh.vertices.rowwise() - centre.transpose()) * to_template.transpose()) / kLocalLength;
  Eigen::MatrixXd normals = patch.gradient.normals * to_template.transpose();
  if (normals.col(2).dot(patch.mass) > 0) normals = -normals;
  Eigen::MatrixXd features(xyz.rows(), kLocalInputs);
  features << xyz, normals;
  return features;
}


namespace {

/// The local stage on one landmark: its map on the patch around `centre` (scan coordinates), the
/// peak, onto the scan.
Eigen::Vector3d refine_landmark(const LandmarkStages& stages, const NetworkOperators& patch, const SurfaceLocator* locator,
                                const Eigen::Vector3d& centre, const Eigen::Matrix3d& to_template, int channel) {
  const Eigen::MatrixXd out = stages.local(patch, local_features(patch, centre, to_template));
  const Eigen::MatrixXd map = spatial_log_softmax(out.col(channel), patch.mass);
  const PeakFinder peaks(patch.mesh);
  return on_scan(locator, peaks.find(map.col(0), {}, 0, kLocalPeakRadius));
}

/// The local stage on `refined`: each landmark moves from its stage-2 place in all_landmarks to
/// the peak of the local map around it, in all_landmarks and, where it is one, in landmarks.
void refine_landmarks(const LandmarkStages& stages, const Mesh& surface, const SurfaceLocator* locator,
                      const std::vector<std::string>& refined, LandmarkPrediction& prediction) {
  const auto& names = all_landmark_names();
  const Eigen::Matrix3d to_template = prediction.scan_to_template.topLeftCorner<3, 3>();
  // The patches' operators in parallel (each depends on its landmark only), then the network.
  std::vector<std::optional<NetworkOperators>> patches(refined.size());
  tbb::parallel_for(size_t{0}, refined.size(), [&](size_t k) {
    try {
      patches[k] = compute_patch_operators(surface, prediction.all_landmarks.at(refined[k]));
    } catch (const InputError&) {
      // The landmark at a scrap of surface: it stays stage 2's.
    }
  });
  // The network on each patch: side by side where the stages may run so, else in turn.
  std::vector<Eigen::Vector3d> refined_points(refined.size());
  const auto on_patch = [&](size_t k) {
    if (!patches[k]) return;
    const std::string& name = refined[k];
    const int channel = static_cast<int>(std::find(names.begin(), names.end(), name) - names.begin());
    refined_points[k] = refine_landmark(stages, *patches[k], locator, prediction.all_landmarks.at(name), to_template, channel);
  };
  if (stages.concurrent())
    tbb::parallel_for(size_t{0}, refined.size(), on_patch);
  else
    for (size_t k = 0; k < refined.size(); ++k) on_patch(k);
  for (size_t k = 0; k < refined.size(); ++k) {
    if (!patches[k]) continue;
    const std::string& name = refined[k];
    prediction.all_landmarks.at(name) = refined_points[k];
    if (prediction.landmarks.count(name)) prediction.landmarks[name] = refined_points[k];
  }
}

}  // namespace

LandmarkPrediction run_landmark_stages(const LandmarkStages& stages, const NetworkOperators& operators, const Mesh* scan,
                                       const Landmarks* known, const SurfaceLocator* scan_locator) {
  const auto start = Clock::now();
  LandmarkPrediction prediction;
  const PeakFinder peaks(operators.mesh);
  std::unique_ptr<SurfaceLocator> own_locator;
  if (scan && !scan_locator) own_locator = std::make_unique<SurfaceLocator>(*scan);
  const SurfaceLocator* locator = scan ? (scan_locator ? scan_locator : own_locator.get()) : nullptr;

  // Stage 1: pose-invariant.
  const Eigen::MatrixXd out1 = stages.stage1(operators, stage1_features(operators));
  const Eigen::MatrixXd maps1 = spatial_log_softmax(out1.leftCols(kCoarseGroups), operators.mass);
  const std::vector<double> type_p = probabilities(pooled(out1.middleCols(kCoarseGroups, 4), operators.mass));
  const int type_index = argmax(type_p);
  prediction.coarse_type = static_cast<CleftType>(type_index);
  prediction.coarse_confidence = type_p[type_index];
  // Peaks of each crest map, the strongest first, each outside the discs of those before: two of
  // each at first (the first incisal peak is used).
  const Eigen::VectorXd tuberosity_map = maps1.col(0), canine_map = maps1.col(1), incisal_map = maps1.col(2);
  std::vector<Eigen::Vector3d> tuberosities, canines, incisals;
  const auto more_peaks = [&](int count) {
    while (static_cast<int>(tuberosities.size()) < count) tuberosities.push_back(peaks.find(tuberosity_map, tuberosities, 12.0));
    while (static_cast<int>(canines.size()) < count) canines.push_back(peaks.find(canine_map, canines, 10.0));
    while (static_cast<int>(incisals.size()) < count) incisals.push_back(peaks.find(incisal_map, incisals, 8.0));
  };
  more_peaks(2);
  const CleftPeaks cleft = cleft_peaks(peaks, maps1);
  // `robust`: the best of the fits that leave one of the five crest points out, too.
  const auto fit_labelled = [&](const Landmarks& coarse, double& residual, bool robust) {
    const CleftDiagnosis diagnosis = coarse_diagnosis_of(prediction.coarse_type, coarse);
    Eigen::Matrix4d best = fit_to_template(coarse, diagnosis, &residual);
    for (int k = 0; robust && k < static_cast<int>(std::size(kCrestLandmarks)); ++k) {
      double without = 0;
      const Eigen::Matrix4d m = fit_to_template(coarse, diagnosis, &without, k);
      if (without < residual) residual = without, best = m;
    }
    return best;
  };
  // A frame is upright when, in it, the scan's vault lies over the template's arch. The sides of
  // the coarse landmarks come from three points alone (patient_left), and one wrong tuberosity can
  // turn them over; the frame fitted to all five crest points is then upside down (a rotation
  // about the anterior axis fits a mirrored arch about as well), and the other labelling is taken.
  const auto upright = [&](const Eigen::Matrix4d& frame, const Landmarks& coarse) {
    const Landmarks& reference = reference_landmarks(coarse_diagnosis_of(prediction.coarse_type, coarse));
    const Eigen::Vector3d incisal = reference.at(landmark::kIncisal), a = reference.at(landmark::kTuberosityLeft),
                          b = reference.at(landmark::kTuberosityRight);
    Eigen::Vector3d up = (a - incisal).cross(b - incisal).normalized();
    if (up.z() < 0) up = -up;
    const Eigen::MatrixXd in_template = (operators.mesh.vertices * frame.topLeftCorner<3, 3>().transpose()).rowwise() +
                                        frame.topRightCorner<3, 1>().transpose();
    return vault_side(incisal, a, b, up, in_template, operators.mass) >= 0;
  };
  const auto fit = [&](const CrestPeaks& crest, Landmarks& coarse, double& residual, bool robust) {
    coarse = coarse_landmarks(operators, prediction.coarse_type, crest, cleft);
    Eigen::Matrix4d best = fit_labelled(coarse, residual, robust);
    if (upright(best, coarse)) return best;
    Landmarks swapped;
    for (const auto& [name, p] : coarse) swapped[mirrored_landmark_name(name)] = p;
    double swapped_residual = 0;
    const Eigen::Matrix4d other = fit_labelled(swapped, swapped_residual, robust);
    if (!upright(other, swapped)) return best;
    coarse = swapped;
    residual = swapped_residual;
    return other;
  };
  // Peaks that make no arch at all (the incisal point on a tuberosity's peak, crest points on one
  // line) have no frame: such a candidate is passed over.
  const auto try_fit = [&](const CrestPeaks& crest, Landmarks& fitted, double& residual,
                           bool robust) -> std::optional<Eigen::Matrix4d> {
    try {
      return fit(crest, fitted, residual, robust);
    } catch (const InputError&) {
      return std::nullopt;
    }
  };
  Landmarks coarse;
  const CrestPeaks strongest{incisals[0], {tuberosities[0], tuberosities[1]}, {canines[0], canines[1]}};
  bool found = false;
  if (const auto m = try_fit(strongest, coarse, prediction.fit_residual, false)) {
    prediction.scan_to_template = *m;
    found = true;
  }
  // The strongest peaks are wrong now and then (a second mode at a hole's edge or the scan's
  // border, a tuberosity whose strongest response is in the canine map, a canine with no peak
  // where sparse buccal data and holes meet): when they do not make the shape of an arch, the
  // combination of candidates that fits the template's arch best, with one crest point left out
  // if that fits better, is taken instead. The tuberosity and canine maps' candidates are tried
  // in both roles.
  if (!found || prediction.fit_residual > kArchFitResidual) {
    prediction.fit_residual = std::numeric_limits<double>::infinity();
    if (const auto m = try_fit(strongest, coarse, prediction.fit_residual, true)) prediction.scan_to_template = *m;
    else prediction.fit_residual = std::numeric_limits<double>::infinity();  // a fit that threw may have set it
    more_peaks(kCrestPeakCandidates);
    std::vector<Eigen::Vector3d> pool = tuberosities;
    pool.insert(pool.end(), canines.begin(), canines.end());
    const int n = static_cast<int>(pool.size());
    const auto apart = [&](const std::array<int, 4>& picked) {
      for (int i = 0; i < 4; ++i)
        for (int j = i + 1; j < 4; ++j)
          if ((pool[picked[i]] - pool[picked[j]]).norm() < kDistinctPeaks) return false;
      return true;
    };
    for (const auto& incisal : incisals)
      for (int ta = 0; ta < n; ++ta)
        for (int tb = ta + 1; tb < n; ++tb)
          for (int ca = 0; ca < n; ++ca)
            for (int cb = ca + 1; cb < n; ++cb) {
              if (!apart({ta, tb, ca, cb})) continue;  // one point in two roles, too
              Landmarks candidate;
              double residual = 0;
              const auto m = try_fit({incisal, {pool[ta], pool[tb]}, {pool[ca], pool[cb]}}, candidate, residual, true);
              if (m && residual < prediction.fit_residual) {
                prediction.fit_residual = residual;
                prediction.scan_to_template = *m;
                coarse = candidate;
              }
            }
    found = std::isfinite(prediction.fit_residual);
  }
  // Stage 1 lost on a scan unlike its training data (no arch, or none that fits the template as a
  // jaw's do): the arch's frame from the geometry alone (arch_frame.h) stands in for its fit, and
  // the template's crest points in that frame for its crest landmarks. Only where stage 1 found
  // no arch and the geometry shows none either is the scan refused.
  const std::optional<ArchFrame> geometric = geometric_arch_frame(operators.mesh);
  bool frame_from_geometry = false;
  if (!found && !geometric)
    throw InputError("stage 1 of the landmark network found no arch on the scan, and its geometry shows none: is this an "
                     "upper jaw?");
  if (geometric && (!found || prediction.fit_residual > kTurnedFrameResidual)) {
    prediction.scan_to_template = geometric->scan_to_template;
    prediction.fit_residual = geometric->fit;
    const Eigen::Matrix4d to_scan = geometric->scan_to_template.inverse();
    coarse.clear();
    const Landmarks& reference = reference_landmarks(coarse_diagnosis_of(prediction.coarse_type, coarse));
    for (const char* name : kCrestLandmarks)
      coarse[name] = to_scan.topLeftCorner<3, 3>() * reference.at(name) + to_scan.topRightCorner<3, 1>();
    prediction.geometric_frame = prediction.stage1_lost = frame_from_geometry = true;
  }
  for (const auto& [name, p] : coarse) prediction.coarse_landmarks[name] = on_scan(locator, p);
  bool frame_from_user = false;
  if (known) {
    // The user's crest landmarks, where there are enough of them, fix the frame.
    const Landmarks& reference = reference_landmarks(coarse_diagnosis_of(prediction.coarse_type, coarse));
    std::vector<Eigen::Vector3d> source, target;
    for (const char* name : kCrestLandmarks)
      if (known->count(name)) {
        source.push_back(known->at(name));
        target.push_back(reference.at(name));
      }
    if (source.size() >= 3) {
      prediction.scan_to_template =
          weighted_procrustes(source, target, std::vector<double>(source.size(), 1.0), false).matrix();
      frame_from_user = true;
    }
  }
  prediction.timings.stage1 = seconds_since(start);

  // Stage 2 and after, in the frame of `prediction` (stage 1's result).
  const auto stage2_and_after = [&](LandmarkPrediction prediction) {
    // Stage 2: xyz in the template frame.
    const auto start2 = Clock::now();
    const Eigen::MatrixXd out2 = stages.stage2(operators, stage2_features(operators, prediction.scan_to_template));
    const Eigen::MatrixXd maps2 = spatial_log_softmax(out2.leftCols(kLandmarkCount), operators.mass);
    const Eigen::VectorXd presence =
        (1.0 + (-pooled(out2.middleCols(kLandmarkCount, kLandmarkCount), operators.mass)).array().exp()).inverse().matrix();
    const std::vector<double> class_p =
        probabilities(pooled(out2.middleCols(2 * kLandmarkCount, kDiagnosisClasses), operators.mass));
    const int class_index = argmax(class_p);
    prediction.diagnosis = diagnosis_of_class(class_index);
    prediction.confidence = class_p[class_index];
    std::copy(class_p.begin(), class_p.end(), prediction.class_probabilities.begin());
    const auto& names = all_landmark_names();
    for (int c = 0; c < kLandmarkCount; ++c) prediction.presence[names[c]] = presence[c];
    // Each map's peak; for the crest and ridge-cleft points, candidates besides it for the checks of
    // the arch: stage 1's point of that name, then the map's next peaks.
    std::map<std::string, std::vector<Eigen::Vector3d>> candidates;
    for (int c = 0; c < kLandmarkCount; ++c) {
      const Eigen::VectorXd map = maps2.col(c);
      std::vector<Eigen::Vector3d> found{peaks.find(map, {}, 0)};
      prediction.all_landmarks[names[c]] = on_scan(locator, found[0]);
      if (names[c] == landmark::kCleftApex) continue;
      while (static_cast<int>(found.size()) < kCandidatePeaks) found.push_back(peaks.find(map, found, 10.0));
      std::vector<Eigen::Vector3d>& others = candidates[names[c]];
      if (prediction.coarse_landmarks.count(names[c])) others.push_back(prediction.coarse_landmarks.at(names[c]));
      for (size_t k = 1; k < found.size(); ++k) others.push_back(on_scan(locator, found[k]));
    }
    prediction.replaced_points =
        keep_crest_points_on_the_crest(prediction.all_landmarks, prediction.scan_to_template, operators.mesh.vertices,
                                       coarse_diagnosis_of(prediction.coarse_type, coarse), candidates);
    for (const std::string& name : keep_cleft_points_in_order(prediction.all_landmarks, candidates))
      prediction.replaced_points.push_back(name);
    for (const auto& name : landmark_names(prediction.diagnosis)) prediction.landmarks[name] = prediction.all_landmarks.at(name);
    prediction.stage2_landmarks = prediction.landmarks;
    prediction.timings.stage2 = seconds_since(start2);

    const auto finish = [&] {
      for (const std::string& name : settle_onto_the_crest(prediction.landmarks, prediction.scan_to_template, operators.mesh.vertices)) {
        prediction.landmarks.at(name) = prediction.all_landmarks.at(name) = on_scan(locator, prediction.landmarks.at(name));
        auto& replaced = prediction.replaced_points;
        if (std::find(replaced.begin(), replaced.end(), name) == replaced.end()) replaced.push_back(name);
      }
      fit_to_template(prediction.landmarks, prediction.diagnosis, &prediction.landmark_fit_residual);
      return prediction;
    };
    // The local stage, on the diagnosis's landmarks (the others of all_landmarks stay stage 2's).
    if (!stages.has_local_stage()) return finish();
    const auto start3 = Clock::now();
    std::vector<std::string> refined;
    for (const auto& [name, point] : prediction.landmarks) refined.push_back(name);
    refine_landmarks(stages, scan ? *scan : operators.mesh, locator, refined, prediction);
    prediction.timings.local = seconds_since(start3);
    return finish();
  };
  LandmarkPrediction result = stage2_and_after(prediction);
  // A square arch, strongly warped, fits the template back to front about as well as the right
  // way round: stage 1's frame is then turned half round the vertical, and stage 2's points,
  // read in it, make no arch (tuberosities in front of the canines). Where the final crest
  // points fit the template that badly, stage 2 and after run again in the frame turned half
  // round about the arch's centre; that reading is kept where its crest points fit the template
  // as a jaw's do (within the same bound, so better than the first reading's).
  if (result.landmark_fit_residual > kTurnedFrameResidual) {
    LandmarkPrediction turned = prediction;
    Eigen::Matrix4d half_turn = Eigen::Matrix4d::Identity();
    half_turn(0, 0) = half_turn(1, 1) = -1;
    half_turn.block<3, 1>(0, 3) = 2 * kArchCentre;
    turned.scan_to_template = half_turn * prediction.scan_to_template;
    LandmarkPrediction other = stage2_and_after(turned);
    // Both readings took their time, whichever is kept.
    const double stage2 = result.timings.stage2 + other.timings.stage2, local = result.timings.local + other.timings.local;
    if (other.landmark_fit_residual < kTurnedFrameResidual) {
      other.turned_frame = true;
      result = std::move(other);
    }
    result.timings.stage2 = stage2;
    result.timings.local = local;
  }
  // Stage 1 sees one generator's look; on a jaw unlike it, it can put the whole arch in the wrong
  // place (turned, or on a cast's base), and stage 2 then reads a wrong arch that fits the template
  // about as well, which the half turn above does not right. The arch's frame read from the
  // geometry alone (arch_frame.h) checks the frame of the reading so far: where the two disagree,
  // stage 2 and after run again in the geometric frame, and that reading is kept where its crest
  // points fit the template better, or not much worse while they fit as a jaw's read right do
  // (kTurnedFrameResidual). The geometric frame is wrong now and then too (turned 137° and 177°
  // on 2 of 60 held-out sculpted scans). The user's landmarks, where they fixed the frame, are not
  // overruled.
  if (geometric && !frame_from_user && !frame_from_geometry) {
    const FrameDifference d = frame_difference(result.scan_to_template, geometric->scan_to_template);
    if (d.degrees > kFramesDisagreeDegrees || d.millimetres > kFramesDisagreeMillimetres) {
      LandmarkPrediction in_geometric = prediction;
      in_geometric.scan_to_template = geometric->scan_to_template;
      LandmarkPrediction other = stage2_and_after(in_geometric);
      const double stage2 = result.timings.stage2 + other.timings.stage2, local = result.timings.local + other.timings.local;
      const double fit = other.landmark_fit_residual;
      if (fit < result.landmark_fit_residual ||
          (fit < result.landmark_fit_residual + kGeometricFrameMargin && fit <= kTurnedFrameResidual)) {
        other.geometric_frame = true;
        result = std::move(other);
      }
      result.timings.stage2 = stage2;
      result.timings.local = local;
    }
  }
  return result;
}


void refine_given_diagnosis(const LandmarkStages& stages, const Mesh& scan, const CleftDiagnosis& diagnosis,
                            LandmarkPrediction& prediction, const SurfaceLocator* scan_locator) {
  if (!stages.has_local_stage()) return;
  std::vector<std::string> stage2_only;
  for (const auto& name : landmark_names(diagnosis))
    if (!prediction.landmarks.count(name) && prediction.all_landmarks.count(name)) stage2_only.push_back(name);
  if (stage2_only.empty()) return;
  std::optional<SurfaceLocator> own_locator;
  const SurfaceLocator& locator = scan_locator ? *scan_locator : own_locator.emplace(scan);
  refine_landmarks(stages, scan, &locator, stage2_only, prediction);
}

Eigen::MatrixXd spatial_log_softmax(const Eigen::MatrixXd& logits, const Eigen::VectorXd& mass) {
  Eigen::MatrixXd weighted = logits.colwise() + mass.array().log().matrix();
  for (Eigen::Index c = 0; c < weighted.cols(); ++c) {
    const double top = weighted.col(c).maxCoeff();
    const double total = top + std::log((weighted.col(c).array() - top).exp().sum());
    weighted.col(c).array() -= total;
  }
  return weighted;
}

}  // namespace cleftplate
