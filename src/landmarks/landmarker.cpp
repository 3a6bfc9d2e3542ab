#include "landmarks/landmarker.h"

#include "landmarks/plain_network.h"

#include "anatomy/jaw_model.h"
#include "landmarks/engine.h"
#include "landmarks/training.h"
#include "mesh/error.h"

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <future>
#include <optional>
#include <map>
#include <mutex>

namespace cleftplate {
namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

const CleftDiagnosis kClasses[kDiagnosisClasses] = {
    {CleftType::Uclp, Side::Left}, {CleftType::Uclp, Side::Right}, {CleftType::Bclp, Side::None},
    {CleftType::Cp, Side::None},   {CleftType::Prs, Side::None}};

}  // namespace

double vault_side(const Eigen::Vector3d& incisal, const Eigen::Vector3d& tuberosity_a, const Eigen::Vector3d& tuberosity_b,
                  const Eigen::Vector3d& up, const Eigen::MatrixXd& vertices, const Eigen::VectorXd& mass) {
  const Eigen::Vector3d centre = (incisal + tuberosity_a + tuberosity_b) / 3;
  const Eigen::Vector3d a = centre + 0.7 * (incisal - centre), b = centre + 0.7 * (tuberosity_a - centre),
                        c = centre + 0.7 * (tuberosity_b - centre);
  const Eigen::Vector3d ab = b - a, ac = c - a;
  const double d00 = ab.dot(ab), d01 = ab.dot(ac), d11 = ac.dot(ac), denominator = d00 * d11 - d01 * d01;
  double inside = 0, inside_height = 0, all_height = 0;
  for (Eigen::Index v = 0; v < vertices.rows(); ++v) {
    const Eigen::Vector3d p = vertices.row(v).transpose();
    const double height = up.dot(p - incisal);
    all_height += mass[v] * height;
    const Eigen::Vector3d q = p - height * up - a;  // along `up` onto the plane, from a
    const double d20 = q.dot(ab), d21 = q.dot(ac);
    const double u = (d11 * d20 - d01 * d21) / denominator, w = (d00 * d21 - d01 * d20) / denominator;
    if (u >= 0 && w >= 0 && u + w <= 1) {
      inside += mass[v];
      inside_height += mass[v] * height;
    }
  }
  return inside > 0 ? inside_height : all_height;
}

Eigen::Vector3d patient_left(const Eigen::Vector3d& incisal, const Eigen::Vector3d& tuberosity_a,
                             const Eigen::Vector3d& tuberosity_b, const Eigen::MatrixXd& vertices,
                             const Eigen::VectorXd& mass) {
  Eigen::Vector3d superior = (tuberosity_a - incisal).cross(tuberosity_b - incisal);
  if (superior.norm() < 1e-9) throw InputError("the incisal and tuberosity landmarks lie on one line: is this a jaw?");
  superior.normalize();
  if (vault_side(incisal, tuberosity_a, tuberosity_b, superior, vertices, mass) < 0) superior = -superior;
  return superior.cross(incisal - 0.5 * (tuberosity_a + tuberosity_b)).normalized();
}

CleftDiagnosis diagnosis_of_class(int index) { return kClasses[index]; }

int class_of_diagnosis(const CleftDiagnosis& diagnosis) {
  for (int c = 0; c < kDiagnosisClasses; ++c)
    if (kClasses[c].type == diagnosis.type && (diagnosis.type != CleftType::Uclp || kClasses[c].side == diagnosis.side))
      return c;
  return 0;
}

std::string class_name(int index) {
  const CleftDiagnosis d = kClasses[index];
  return d.side == Side::None ? type_name(d.type) : std::string(type_name(d.type)) + "-" + side_name(d.side);
}

int coarse_group_of(const std::string& name) {
  if (name == landmark::kTuberosityLeft || name == landmark::kTuberosityRight) return 0;
  if (name == landmark::kCanineLeft || name == landmark::kCanineRight) return 1;
  if (name == landmark::kIncisal) return 2;
  if (name == landmark::kCleftLeftMedial || name == landmark::kCleftRightMedial) return 3;
  if (name == landmark::kCleftLeftLateral || name == landmark::kCleftRightLateral) return 4;
  if (name == landmark::kCleftApex) return 5;
  return -1;
}

int coarse_group_count(const CleftDiagnosis& diagnosis, int group) {
  int count = 0;
  for (const auto& name : landmark_names(diagnosis)) count += coarse_group_of(name) == group;
  return count;
}

const Landmarks& reference_landmarks(const CleftDiagnosis& diagnosis) {
  static std::mutex mutex;
  static std::map<int, Landmarks> cache;
  std::lock_guard lock(mutex);
  const int key = class_of_diagnosis(diagnosis);
  auto it = cache.find(key);
  if (it == cache.end()) it = cache.emplace(key, JawModel(mean_jaw(diagnosis_of_class(key))).landmarks()).first;
  return it->second;
}
std::string default_network_path() {
  const char* assets = std::getenv("CLEFTPLATE_ASSETS");
  const std::string root = assets && *assets ? assets : CLEFTPLATE_ASSET_DIR;
  return root + "/landmarks/network.pt";
}

// The network itself lives in the module (landmarks/engine.h): the operators are computed on this
// side, while the module may still be loading. The torch-free rest of the landmarker is above.

struct LandmarkNetwork::Impl {
  std::shared_future<std::shared_ptr<const NetworkEngine>> engine;
  const NetworkEngine& get() const { return *engine.get(); }  // waits; rethrows a failed load
};

LandmarkNetwork::LandmarkNetwork(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
LandmarkNetwork::LandmarkNetwork(LandmarkNetwork&&) noexcept = default;
LandmarkNetwork& LandmarkNetwork::operator=(LandmarkNetwork&&) noexcept = default;
LandmarkNetwork::~LandmarkNetwork() = default;

namespace {
bool torch_asked_for() {
  const char* engine = std::getenv("CLEFTPLATE_NETWORK_ENGINE");
  return engine && std::string(engine) == "torch";
}
}  // namespace

bool runs_without_module(const std::string& path) { return !torch_asked_for() && has_plain_weights(path); }

LandmarkNetwork LandmarkNetwork::open(const std::string& path) {
  // The weights' plain copy, where it matches them, runs here without the module (plain_network.h);
  // load_plain_engine checks that it matches.
  const bool plain = !torch_asked_for();
  auto impl = std::make_unique<Impl>();
  impl->engine = std::async(std::launch::async, [path, plain]() -> std::shared_ptr<const NetworkEngine> {
                   if (plain) {
                     try {
                       if (std::unique_ptr<NetworkEngine> engine = load_plain_engine(path)) return engine;
                     } catch (const InputError&) {
                       // A damaged copy: the weights themselves, in libtorch.
                     }
                   }
                   return network_module().load(path);
                 }).share();
  return LandmarkNetwork(std::move(impl));
}

LandmarkNetwork LandmarkNetwork::load(const std::string& path) {
  LandmarkNetwork network = open(path);
  network.impl_->get();
  return network;
}

bool LandmarkNetwork::has_local_stage() const { return impl_->get().has_local_stage(); }

void LandmarkNetwork::refine(const Mesh& scan, const CleftDiagnosis& diagnosis, LandmarkPrediction& prediction,
                             const SurfaceLocator* scan_locator) const {
  impl_->get().refine(scan, diagnosis, prediction, scan_locator);
}

namespace {

// A diagnosis that the crest's geometry overrides is held no surer than this: the gaps are read
// from the geometry alone, while the network found the rest of the landmarks.
constexpr double kRidgeDiagnosisConfidence = 0.7;
// A diagnosis that the crest contradicts and cannot overrule is held no surer than this.
constexpr double kContradictedConfidence = 0.45;

/// The confidence of LandmarkPrediction: stage 2's, tempered by the shape of the landmarks.
void temper_confidence(LandmarkPrediction& p) {
  p.network_confidence = p.confidence;
  // On held-out phantoms of the family trained on, the crest landmarks fit the template within
  // 3.4 mm; on scans unlike the training data they reach 12 mm and more.
  const double residual = p.landmark_fit_residual;
  if (residual > 3.5) p.confidence *= std::max(0.3, 1.0 - 0.7 * (residual - 3.5) / 4.5);
}

}  // namespace

void LandmarkNetwork::cross_check(const Mesh& scan, LandmarkPrediction& p, const SurfaceLocator* scan_locator) const {
  check_crest(scan, p, scan_locator);
  check_palatal_cleft(scan, p);
}

void LandmarkNetwork::check_palatal_cleft(const Mesh& scan, LandmarkPrediction& p) const {
  if (p.diagnosis.type != CleftType::Cp && p.diagnosis.type != CleftType::Prs) return;
  p.palatal_cleft = measure_palatal_cleft(scan, p.scan_to_template, p.landmarks);
  const auto reading = palatal_cleft_reading(p.palatal_cleft);
  if (!reading || *reading == p.diagnosis.type) return;
  // The shape is evidence for the class read, kShapeLikelihoodRatio to 1: the network's
  // probabilities weighed by it, over every class.
  const int now = class_of_diagnosis(p.diagnosis), read = class_of_diagnosis({*reading, Side::None});
  const double weighed_read = kShapeLikelihoodRatio * p.class_probabilities[read];
  double total = weighed_read;
  for (int c = 0; c < kDiagnosisClasses; ++c)
    if (c != read) total += p.class_probabilities[c];
  // The class read is the diagnosis. Where the network stays surer of its own class, it is held
  // no surer than a diagnosis that the crest contradicts. Read by weights trained on the other
  // phantom family (600 held-out scans, both ways), the network was wrong on 35 of the 42 scans
  // whose cleft's shape contradicted it, sure of its class all the same (median 0.98); weights
  // trained on the first family only, on 200 sculpted scans: on 12 of 13 (of the 9 that were cp or
  // prs, the shape read 8 right). The shipped weights on 200 sculpted scans: on 1 of 3. Whether a
  // palatal cleft is Pierre Robin's is in the end the clinician's to say: design asks for it then.
  const bool network_surer = weighed_read <= p.class_probabilities[now] || p.class_probabilities[read] < kMinClassProbability;
  p.diagnosis = {*reading, Side::None};
  p.palatal_shape_diagnosis = true;
  p.palatal_cleft.contradicts = network_surer;
  p.confidence = network_surer ? kContradictedConfidence : std::min(kRidgeDiagnosisConfidence, weighed_read / total);
  p.palatal_cleft.summary += ": the diagnosis is " + class_name(read) + " from the cleft's shape, " +
                             (network_surer ? "against" : "not") + " the network's " + class_name(now);
}

void LandmarkNetwork::check_crest(const Mesh& scan, LandmarkPrediction& p, const SurfaceLocator* scan_locator) const {
  p.ridge = check_ridge(scan, p.scan_to_template, p.diagnosis, p.landmarks);
  if (!p.ridge.contradicts) return;
  // The crest has a gap where the diagnosis has no cleft of the ridge. If it is a notch's width
  // (gaps_overrule), the network's most probable class among those with a cleft at every gap is
  // taken instead, when it has any probability at all: the network often reads an unfamiliar
  // jaw's shallow notch as no cleft (cp, prs), or misses one side of a bilateral cleft.
  const bool overrule = gaps_overrule(p.ridge.gaps, p.diagnosis);
  int best = -1;
  double consistent = 0;
  if (overrule)
    for (int c = 0; c < kDiagnosisClasses; ++c) {
      if (gaps_contradict(p.ridge.gaps, diagnosis_of_class(c))) continue;
      consistent += p.class_probabilities[c];
      if (best < 0 || p.class_probabilities[c] > p.class_probabilities[best]) best = c;
    }
  double confidence = 0;
  if (best >= 0 && p.class_probabilities[best] >= kMinClassProbability) {
    confidence = std::min(kRidgeDiagnosisConfidence, p.class_probabilities[best] / consistent);
  } else if (const auto read = overrule ? diagnosis_of_gaps(p.ridge.gaps) : std::nullopt) {
    // The network gives no class with a cleft at every gap any probability: sure of a class that a
    // notch of the crest contradicts, as it is of jaws unlike its training. The gaps give the class
    // themselves. Weights trained on the first family only, on 200 sculpted jaws: right on all 16
    // so read, and no cleft of the palate alone had a gap there (docs/validation/README.md).
    best = class_of_diagnosis(*read);
    confidence = kRidgeDiagnosisConfidence;
  } else {
    p.confidence = std::min(p.confidence, kContradictedConfidence);
    return;
  }
  const CleftDiagnosis network = p.diagnosis;
  p.diagnosis = diagnosis_of_class(best);
  p.ridge_diagnosis = true;
  // The landmarks of the new diagnosis: those it shares with the old one as they are, the others
  // from stage 2 through the local stage.
  Landmarks kept;
  for (const auto& name : landmark_names(p.diagnosis))
    if (p.landmarks.count(name)) kept[name] = p.landmarks.at(name);
  p.landmarks = kept;
  refine(scan, p.diagnosis, p, scan_locator);
  for (const auto& name : landmark_names(p.diagnosis))
    if (!p.landmarks.count(name)) p.landmarks[name] = p.all_landmarks.at(name);
  p.confidence = confidence;
  p.ridge = check_ridge(scan, p.scan_to_template, p.diagnosis, p.landmarks);
  p.ridge.summary += ": the diagnosis is " + class_name(best) + " from the crest, not the network's " +
                     class_name(class_of_diagnosis(network));
}

LandmarkPrediction LandmarkNetwork::predict(const NetworkOperators& operators, const Mesh* scan) const {
  LandmarkPrediction prediction = impl_->get().run(operators, scan, nullptr, nullptr);
  temper_confidence(prediction);
  if (scan) cross_check(*scan, prediction, nullptr);
  return prediction;
}

LandmarkPrediction LandmarkNetwork::complete(const Mesh& scan, const Landmarks& known, const SurfaceLocator* scan_locator,
                                             const NetworkOperators* given) const {
  const auto start = Clock::now();
  std::optional<NetworkOperators> own;
  const NetworkOperators& operators = given ? *given : own.emplace(compute_network_operators(scan));
  const double operator_seconds = given ? 0.0 : seconds_since(start);
  LandmarkPrediction prediction = impl_->get().run(operators, &scan, &known, scan_locator);
  temper_confidence(prediction);
  cross_check(scan, prediction, scan_locator);
  prediction.timings.operators = operator_seconds;
  prediction.timings.total = seconds_since(start);
  return prediction;
}

LandmarkPrediction LandmarkNetwork::predict(const Mesh& scan, const SurfaceLocator* scan_locator,
                                            const NetworkOperators* operators) const {
  return complete(scan, Landmarks{}, scan_locator, operators);
}

void export_plain_network(const std::string& network_path) {
  network_module().export_plain(network_path, plain_weights_path(network_path));
}

void convert_mirrored_network(const std::string& from, const std::string& to) {
  network_module().convert_mirrored(from, to);
  export_plain_network(to);
}

TrainingSummary train_landmark_network(const TrainingOptions& options) {
  TrainingSummary summary = network_module().train(options);
  export_plain_network(options.output);
  return summary;
}

}  // namespace cleftplate
