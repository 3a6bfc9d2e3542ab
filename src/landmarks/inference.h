#pragma once
// The landmark network's inference on computed operators, whatever runs its three DiffusionNets:
// the stages' inputs, their outputs turned into maps, peaks, landmarks, a frame and a diagnosis.
// Free of torch: the module's libtorch engine (engine.cpp) and the plain engine (plain_network.h)
// share it, so that both give one answer from one set of outputs.
#include "landmarks/landmarker.h"
#include "landmarks/operators.h"

#include <map>
#include <string>
#include <vector>

namespace cleftplate {

inline constexpr double kNetworkLength = 20.0;  // mm: the network's unit of length
inline constexpr int kStage1Inputs = 16;  // log HKS
inline constexpr int kStage1Outputs = kCoarseGroups + 4;  // group maps, then 4 type logits
inline constexpr int kLandmarkCount = 10;  // all_landmark_names()
inline constexpr int kStage2Inputs = 3 + 16;  // xyz in the template frame, log HKS
inline constexpr int kStage2Outputs = kLandmarkCount + kLandmarkCount + kDiagnosisClasses;  // maps, presence, class
/// The local stage: one network on a fine copy of the scan around each landmark of stage 2.
inline constexpr int kLocalInputs = 3 + 3;  // position about the patch centre and normal, template frame
inline constexpr int kLocalOutputs = kLandmarkCount;  // a map per landmark; a patch uses its landmark's
inline constexpr double kLocalLength = 5.0;  // mm: the local network's unit of length
inline constexpr double kLocalSigma = 1.0;   // mm: width of the local stage's target maps
inline constexpr double kLocalPeakRadius = 1.5;  // mm: the local peak's weighted mean reaches this far

/// The three networks as functions: per-vertex outputs (n × outputs, before any softmax) of the
/// inputs below, on the operators they are given.
class LandmarkStages {
public:
  virtual ~LandmarkStages() = default;
  virtual Eigen::MatrixXd stage1(const NetworkOperators& operators, const Eigen::MatrixXd& input) const = 0;
  virtual Eigen::MatrixXd stage2(const NetworkOperators& operators, const Eigen::MatrixXd& input) const = 0;
  virtual bool has_local_stage() const = 0;
  virtual Eigen::MatrixXd local(const NetworkOperators& patch, const Eigen::MatrixXd& input) const = 0;
  /// Whether the stages may run side by side on several threads (the local stage's patches).
  virtual bool concurrent() const { return false; }
};

/// Stage 1's input: log HKS.
Eigen::MatrixXd stage1_features(const NetworkOperators& operators);
/// Stage 2's: xyz of the resampled vertices in the template frame (network units), then log HKS.
Eigen::MatrixXd stage2_features(const NetworkOperators& operators, const Eigen::Matrix4d& scan_to_template);
/// The local stage's on a patch (compute_patch_operators): vertex positions about `centre` and
/// unit normals, both turned into the template frame by `to_template` (the rotation of scan →
/// template); the normals are flipped, all together, to face −z (the tissue's facing).
Eigen::MatrixXd local_features(const NetworkOperators& patch, const Eigen::Vector3d& centre, const Eigen::Matrix3d& to_template);

/// Per-channel spatial log-probabilities: log q_i = log m_i + z_i − log Σ_j m_j e^{z_j}, so that the
/// distribution is a density over the surface rather than over vertices.
Eigen::MatrixXd spatial_log_softmax(const Eigen::MatrixXd& logits, const Eigen::VectorXd& mass);

/// The full prediction on computed operators. `known`: landmarks placed by the user (scan
/// coordinates); with three crest landmarks or more among them, stage 2 and the local stage work in
/// the template frame fitted to those instead of stage 1's.
LandmarkPrediction run_landmark_stages(const LandmarkStages& stages, const NetworkOperators& operators, const Mesh* scan,
                                       const Landmarks* known = nullptr, const SurfaceLocator* scan_locator = nullptr);

/// The local stage on the landmarks of `diagnosis` that only stage 2 placed (a diagnosis given by
/// the user): LandmarkNetwork::refine.
void refine_given_diagnosis(const LandmarkStages& stages, const Mesh& scan, const CleftDiagnosis& diagnosis,
                            LandmarkPrediction& prediction, const SurfaceLocator* scan_locator);

/// The checks of the crest points (scan coordinates; `scan_to_template`: the frame of stage 1's
/// fit, `vertices`: the scan's, `diagnosis`: stage 1's). Doubtful are stage 2's crest points that
/// lie on another crest point (within 6 mm: both tuberosity maps at the back of the vault, say),
/// tuberosities that stand off the crest (over 5 mm above the lowest tissue within 4 mm across the
/// axis), and of two tuberosities nearer each other than 0.65 of the template's distance apart,
/// the one nearer the frame's midline. Each is replaced by its first candidate in order (stage 1's
/// point, the map's next peaks) that is clear of the other crest points and, for a tuberosity, on
/// the crest and far enough from the other one. A tuberosity that no candidate will do for takes,
/// once the other one is settled, the crest where the template fitted to the other crest points
/// puts it, or else beneath the other tuberosity mirrored across the frame's midline, where that is
/// in place. Returns the names of those replaced. The incisal point and the canines may stand
/// above the crest beside them: at a cleft's edge, over a segment that sits lower.
std::vector<std::string> keep_crest_points_on_the_crest(Landmarks& landmarks, const Eigen::Matrix4d& scan_to_template,
                                                        const Eigen::MatrixXd& vertices, const CleftDiagnosis& diagnosis,
                                                        const std::map<std::string, std::vector<Eigen::Vector3d>>& candidates);

/// The incisal point and a cleft's medial edges are crest points, and a cleft beside them leaves a
/// wall above them that the network (trained where phantoms had their incisal point up such a wall)
/// now and then climbs. One that stands over 5 mm above the lowest tissue within 4 mm across the
/// axis (`scan_to_template`: stage 1's frame, `vertices`: the scan's) comes down onto the crest
/// beneath it, the lowest tissue within 2 mm. Returns the names of those moved (onto a vertex).
std::vector<std::string> settle_onto_the_crest(Landmarks& landmarks, const Eigen::Matrix4d& scan_to_template,
                                               const Eigen::MatrixXd& vertices);

/// The order of the arch at a cleft of the ridge: its lateral point lies on the lateral segment,
/// nearer that side's canine than the incisal point, and its medial point nearer the incisal
/// point than the canine. Stage 2 now and then puts a bilateral cleft's lateral point on the
/// premaxilla (beside the incisal point, 18–22 mm from its place). A point that is twice as near
/// the wrong neighbour is replaced by its first candidate in order (stage 1's point, the map's
/// next peaks) that is nearer the right one. Returns the names of those replaced.
std::vector<std::string> keep_cleft_points_in_order(Landmarks& landmarks,
                                                    const std::map<std::string, std::vector<Eigen::Vector3d>>& candidates);

/// The rigid fit of crest landmarks (scan coordinates: stage 1's between the stages, the final ones
/// for the jaw check) onto the reference landmarks of `diagnosis` (tuberosities, canines,
/// incisal). Returns scan → template.
/// `residual`, if given, receives the RMS distance of the fit (mm). `left_out` ≥ 0 leaves that
/// one of kCrestLandmarks out of the fit and of the residual.
inline constexpr const char* kCrestLandmarks[] = {landmark::kTuberosityLeft, landmark::kTuberosityRight,
                                                  landmark::kCanineLeft, landmark::kCanineRight, landmark::kIncisal};
Eigen::Matrix4d fit_to_template(const Landmarks& coarse, const CleftDiagnosis& diagnosis, double* residual = nullptr,
                                int left_out = -1);

}  // namespace cleftplate
