#include "landmarks/training.h"

#include "anatomy/random.h"
#include "landmarks/cleftmeter.h"
#include "landmarks/model.h"
#include "mesh/clean.h"
#include "mesh/error.h"
#include "mesh/io.h"
#include "mesh/spatial.h"

#include <nlohmann/json.hpp>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <numeric>
#include <thread>

namespace cleftplate {
namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

/// The local stage's view around one landmark of a training scan.
struct Patch {
  NetworkOperators operators;  // mesh, mass and normals only (the rest lives in `tensors`)
  OperatorTensors tensors;
  torch::Tensor flipped_grad_y;
  Eigen::Vector3d centre;      // the true landmark moved as stage 2 would err, on the scan
  torch::Tensor target;        // n × 1 distribution around the true landmark
  int channel = 0;             // the landmark's map
};

/// Drops the double-precision basis and gradients, which the float tensors carry: training keeps
/// only the mesh, the mass, the normals and the HKS, or a large training set takes twice the memory.
void drop_double_operators(NetworkOperators& operators) {
  operators.eigenpairs.vectors.resize(0, 0);
  operators.gradient.grad_x = {};
  operators.gradient.grad_y = {};
}

/// How far stage 2 misses, as the local stage is trained to correct: about its measured error
/// (RMS 0.5–1.3 mm per axis), in every direction, at most 3.5 mm.
Eigen::Vector3d stage2_miss(Random& random) {
  Eigen::Vector3d miss(random.normal(0, 1.2), random.normal(0, 1.2), random.normal(0, 1.2));
  return miss.norm() > 3.5 ? Eigen::Vector3d(miss * (3.5 / miss.norm())) : miss;
}

/// One annotated scan, ready for the network.
struct Sample {
  NetworkOperators operators;
  OperatorTensors tensors;
  torch::Tensor flipped_grad_y;
  torch::Tensor hks;
  torch::Tensor target1, mask1;  // n × 6 distributions over the surface, 6
  torch::Tensor target2, mask2;  // n × 10, 10
  int type = 0;                  // stage 1 class (CleftType)
  int diagnosis_class = 0;       // stage 2 class
  CleftDiagnosis diagnosis;
  Eigen::Matrix4d scan_to_template = Eigen::Matrix4d::Identity();  // from the true landmarks
  Landmarks truth;               // scan coordinates
  Mesh scan;                     // validation only: predictions are projected onto it
  std::vector<Patch> patches;    // one per landmark
};

/// A normalised distribution on `mesh` around `point`: exp(−d²/2σ²) of the geodesic distance d,
/// times the vertex mass.
Eigen::VectorXd target_map(const NetworkOperators& operators, const SurfaceLocator& locator, const Eigen::Vector3d& point,
                           double sigma) {
  const Eigen::VectorXd distance = geodesic_distances(operators.mesh, locator.closest(point), 4 * sigma);
  Eigen::VectorXd map = Eigen::VectorXd::Zero(operators.mesh.num_vertices());
  for (int v = 0; v < map.size(); ++v)
    if (std::isfinite(distance[v])) map[v] = operators.mass[v] * std::exp(-0.5 * std::pow(distance[v] / sigma, 2));
  return map;
}

std::vector<Patch> make_patches(const Mesh& scan, const Landmarks& truth, std::uint64_t seed) {
  Random random(seed ^ 0x10ca1ull);
  const SurfaceLocator on_scan(scan);
  const auto& names = all_landmark_names();
  std::vector<Patch> patches;
  for (int c = 0; c < kLandmarkCount; ++c) {
    const auto it = truth.find(names[c]);
    if (it == truth.end()) continue;
    Patch patch;
    patch.channel = c;
    patch.centre = on_scan.closest(it->second + stage2_miss(random)).point;
    try {
      patch.operators = compute_patch_operators(scan, patch.centre);
    } catch (const InputError&) {
      continue;  // a scrap of surface: no patch (inference keeps stage 2's landmark there too)
    }
    patch.tensors = to_tensors(patch.operators, false, kLocalLength);
    patch.flipped_grad_y = -patch.tensors.grad_y;
    const SurfaceLocator on_patch(patch.operators.mesh);
    Eigen::VectorXd map = target_map(patch.operators, on_patch, it->second, kLocalSigma);
    if (!(map.sum() > 0)) continue;  // the landmark fell outside its patch
    patch.target = to_tensor(map / map.sum());
    drop_double_operators(patch.operators);
    patches.push_back(std::move(patch));
  }
  return patches;
}

Sample make_sample(const Mesh& scan, const Landmarks& truth, const CleftDiagnosis& diagnosis, double sigma,
                   bool keep_scan, std::uint64_t seed) {
  Sample s;
  s.operators = compute_network_operators(scan);
  s.tensors = to_tensors(s.operators);
  s.flipped_grad_y = -s.tensors.grad_y;
  s.hks = stage1_input(s.operators);
  drop_double_operators(s.operators);
  const int n = s.operators.mesh.num_vertices();
  Eigen::MatrixXd target1 = Eigen::MatrixXd::Zero(n, kCoarseGroups), target2 = Eigen::MatrixXd::Zero(n, kLandmarkCount);
  Eigen::VectorXd mask1 = Eigen::VectorXd::Zero(kCoarseGroups), mask2 = Eigen::VectorXd::Zero(kLandmarkCount);
  const SurfaceLocator locator(s.operators.mesh);
  const auto& names = all_landmark_names();
  for (int c = 0; c < kLandmarkCount; ++c) {
    const auto it = truth.find(names[c]);
    if (it == truth.end()) continue;
    target2.col(c) = target_map(s.operators, locator, it->second, sigma);
    const int group = coarse_group_of(names[c]);
    target1.col(group) += target2.col(c);
    mask2[c] = 1;
    mask1[group] = 1;
  }
  for (int c = 0; c < kLandmarkCount; ++c)
    if (mask2[c] > 0) target2.col(c) /= target2.col(c).sum();
  for (int g = 0; g < kCoarseGroups; ++g)
    if (mask1[g] > 0) target1.col(g) /= target1.col(g).sum();
  s.target1 = to_tensor(target1);
  s.target2 = to_tensor(target2);
  s.mask1 = to_tensor(mask1).reshape({-1});
  s.mask2 = to_tensor(mask2).reshape({-1});
  s.type = static_cast<int>(diagnosis.type);
  s.diagnosis = diagnosis;
  s.diagnosis_class = class_of_diagnosis(diagnosis);
  s.scan_to_template = fit_to_template(truth, diagnosis);
  s.truth = truth;
  if (keep_scan) s.scan = scan;
  else s.patches = make_patches(scan, truth, seed);  // validation runs the whole model instead
  return s;
}

/// Builds samples [0, count) with `threads` workers; each sample depends only on its index.
std::vector<Sample> build_samples(int count, int threads, const std::function<Sample(int)>& make,
                                  const std::function<void(int)>& done) {
  std::vector<Sample> samples(count);
  std::atomic<int> next{0}, finished{0};
  std::mutex error_mutex;
  std::string error;
  auto work = [&] {
    for (int i = next++; i < count; i = next++) {
      try {
        samples[i] = make(i);
      } catch (const std::exception& e) {
        std::lock_guard lock(error_mutex);
        if (error.empty()) error = e.what();
      }
      done(++finished);
    }
  };
  std::vector<std::thread> pool;
  for (int t = 0; t < std::max(1, threads); ++t) pool.emplace_back(work);
  for (auto& t : pool) t.join();
  if (!error.empty()) throw InputError("a training scan failed: " + error);
  return samples;
}

/// The diagnosis of an annotated scan: from its "cleft" entry, else from the landmarks it has
/// (cp and prs cannot be told apart by landmarks, so they need the entry).
CleftDiagnosis diagnosis_of_annotation(const nlohmann::json& j, const Landmarks& landmarks, const std::string& path) {
  if (const auto stated = stated_diagnosis(j)) return *stated;
  if (const auto named = diagnosis_from_landmark_names(landmarks)) return *named;
  throw InputError("'" + path + "' has no \"cleft\": {\"type\": …} entry and its landmarks do not tell the type");
}

/// Scans of a folder with their annotations: NAME.json (a landmark or truth file), or a CleftMeter
/// point file NAME.txt (with NAME.json holding only {"cleft": …} where the points cannot tell the
/// type).
/// `validation_only`: every scan validates (and keeps its full resolution); otherwise every fifth.
std::vector<Sample> folder_samples(const std::string& folder, double sigma, int threads, bool validation_only = false) {
  if (!std::filesystem::is_directory(folder)) throw InputError("'" + folder + "' is not a folder of annotated scans");
  std::vector<std::string> scans;
  for (const auto& entry : std::filesystem::directory_iterator(folder)) {
    const auto ext = entry.path().extension().string();
    if (ext != ".stl" && ext != ".ply" && ext != ".obj" && ext != ".off") continue;
    auto json = entry.path(), txt = entry.path();
    json.replace_extension(".json");
    txt.replace_extension(".txt");
    if (std::filesystem::exists(json) || std::filesystem::exists(txt)) scans.push_back(entry.path().string());
  }
  std::sort(scans.begin(), scans.end());
  if (scans.size() < 2)
    throw InputError("'" + folder + "' holds fewer than two scans with a NAME.json or NAME.txt (CleftMeter) annotation");
  return build_samples(static_cast<int>(scans.size()), threads, [&](int i) {
    Mesh scan = read_mesh(scans[i]);
    clean(scan);
    std::filesystem::path json = scans[i], txt = scans[i];
    json.replace_extension(".json");
    txt.replace_extension(".txt");
    nlohmann::json stated = nlohmann::json::object();
    if (std::filesystem::exists(json)) {
      std::ifstream in(json);
      stated = nlohmann::json::parse(in, nullptr, false);
      if (stated.is_discarded()) throw InputError("'" + json.string() + "' is not JSON");
    }
    if (stated.contains("landmarks")) {
      const Landmarks landmarks = read_landmarks(json.string());
      return make_sample(scan, landmarks, diagnosis_of_annotation(stated, landmarks, json.string()), sigma,
                         validation_only || i % 5 == 4, i);
    }
    if (!std::filesystem::exists(txt)) throw InputError("'" + json.string() + "' has no \"landmarks\"");
    const CleftMeterPoints points = read_cleftmeter(txt.string(), scan);
    CleftDiagnosis diagnosis = points.diagnosis;
    if (stated.contains("cleft")) {
      diagnosis = diagnosis_of_annotation(stated, points.landmarks, json.string());
    } else if (!points.has_cleft_points) {
      throw InputError("'" + txt.string() + "' has no cleft points (P, P'), so cp and prs cannot be told apart: add " +
                       json.string() + " with {\"cleft\": {\"type\": \"cp\"}} or prs");
    }
    return make_sample(scan, points.landmarks, diagnosis, sigma, validation_only || i % 5 == 4, i);
  }, [](int) {});
}

/// A small random rigid motion (about 4°, 1.5 mm): stage 1's error, so that stage 2 learns to
/// correct it.
Eigen::Matrix4d perturbation(Random& random) {
  Eigen::Vector3d axis(random.normal(), random.normal(), random.normal());
  axis.normalize();
  const double angle = random.normal(0, 4.0) * M_PI / 180;
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = Eigen::AngleAxisd(angle, axis).toRotationMatrix();
  for (int k = 0; k < 3; ++k) m(k, 3) = random.normal(0, 1.5);
  return m;
}

torch::Tensor map_loss(const torch::Tensor& logits, const torch::Tensor& mass, const torch::Tensor& target,
                       const torch::Tensor& mask) {
  const torch::Tensor cross_entropy = -(target * spatial_log_softmax(logits, mass)).sum(0);
  return (cross_entropy * mask).sum() / mask.sum().clamp_min(1);
}

/// Forward and backward of both stages on one scan; the gradients accumulate in `model`, whose
/// gradients are zeroed first. Everything random comes from `seed`.
double train_on(LandmarkModel& model, const Sample& s, std::uint64_t seed) {
  Random random(seed);
  for (const auto& p : model.parameters())
    if (p.grad().defined()) p.mutable_grad().zero_();
  model.stage1->set_dropout_seed(seed);
  model.stage2->set_dropout_seed(seed ^ 0x5bd1e995ull);
  OperatorTensors ops = s.tensors;
  if (random.chance(0.5)) ops.grad_y = s.flipped_grad_y;
  const torch::Tensor out1 = model.stage1->forward(s.hks, ops);
  const torch::Tensor type_logits = pooled(out1.slice(1, kCoarseGroups, kStage1Outputs), ops.mass);
  const torch::Tensor loss1 =
      map_loss(out1.slice(1, 0, kCoarseGroups), ops.mass, s.target1, s.mask1) +
      0.5 * torch::nn::functional::cross_entropy(type_logits.unsqueeze(0), torch::tensor({int64_t{s.type}}));
  const Eigen::Matrix4d frame = perturbation(random) * s.scan_to_template;
  const torch::Tensor out2 = model.stage2->forward(stage2_input(s.operators, frame), ops);
  const torch::Tensor presence = pooled(out2.slice(1, kLandmarkCount, 2 * kLandmarkCount), ops.mass);
  const torch::Tensor class_logits = pooled(out2.slice(1, 2 * kLandmarkCount, kStage2Outputs), ops.mass);
  const torch::Tensor loss2 =
      map_loss(out2.slice(1, 0, kLandmarkCount), ops.mass, s.target2, s.mask2) +
      0.2 * torch::nn::functional::binary_cross_entropy_with_logits(presence, s.mask2) +
      0.5 * torch::nn::functional::cross_entropy(class_logits.unsqueeze(0), torch::tensor({int64_t{s.diagnosis_class}}));
  torch::Tensor loss = loss1 + loss2;
  if (!model.local.is_empty() && !s.patches.empty()) {
    model.local->set_dropout_seed(seed ^ 0x27d4eb2full);
    torch::Tensor loss3 = torch::zeros({});
    for (const Patch& patch : s.patches) {
      OperatorTensors pt = patch.tensors;
      if (random.chance(0.5)) pt.grad_y = patch.flipped_grad_y;
      const Eigen::Matrix3d to_template = (perturbation(random) * s.scan_to_template).topLeftCorner<3, 3>();
      const torch::Tensor out3 = model.local->forward(local_input(patch.operators, patch.centre, to_template), pt);
      loss3 = loss3 - (patch.target * spatial_log_softmax(out3.slice(1, patch.channel, patch.channel + 1), pt.mass)).sum();
    }
    loss = loss + loss3 / static_cast<double>(s.patches.size());
  }
  loss.backward();
  return loss.item<double>();
}

/// Copies the first replica's weights into the others.
void synchronise(std::vector<LandmarkModel>& replicas) {
  torch::NoGradGuard no_grad;
  const auto master = replicas[0].parameters();
  for (size_t r = 1; r < replicas.size(); ++r) {
    const auto other = replicas[r].parameters();
    for (size_t k = 0; k < master.size(); ++k) other[k].copy_(master[k]);
  }
}

struct Evaluation {
  double stage1_error = 0, stage2_error = 0, local_error = 0, type_accuracy = 0, coarse_type_accuracy = 0;
};

Evaluation evaluate(const LandmarkModel& model, const std::vector<Sample>& samples) {
  double sum1 = 0, sum2 = 0, sum3 = 0;
  int count = 0, right = 0, coarse_right = 0;
  for (const auto& s : samples) {
    LandmarkPrediction p;
    try {
      p = run_landmark_model(model, s.operators, s.tensors, s.scan.num_vertices() ? &s.scan : nullptr);
    } catch (const InputError&) {
      p.diagnosis = diagnosis_of_class((s.diagnosis_class + 1) % kDiagnosisClasses);  // a failure counts as wrong
      p.coarse_type = static_cast<CleftType>((s.type + 1) % 4);
    }
    right += class_of_diagnosis(p.diagnosis) == s.diagnosis_class;
    coarse_right += p.coarse_type == s.diagnosis.type;
    // A landmark the prediction lacks (wrong type) counts with the error of the scan's extent.
    const auto error = [](const Landmarks& found, const std::string& name, const Eigen::Vector3d& truth) {
      const auto it = found.find(name);
      return it == found.end() ? 20.0 : (it->second - truth).norm();
    };
    for (const auto& [name, truth] : s.truth) {
      sum1 += error(p.coarse_landmarks, name, truth);
      sum2 += error(p.stage2_landmarks, name, truth);
      sum3 += error(p.landmarks, name, truth);
      ++count;
    }
  }
  Evaluation e;
  e.stage1_error = sum1 / std::max(1, count);
  e.stage2_error = sum2 / std::max(1, count);
  e.local_error = sum3 / std::max(1, count);
  e.type_accuracy = static_cast<double>(right) / std::max<size_t>(1, samples.size());
  e.coarse_type_accuracy = static_cast<double>(coarse_right) / std::max<size_t>(1, samples.size());
  return e;
}

std::string format(const char* pattern, auto... values) {
  char line[512];
  std::snprintf(line, sizeof line, pattern, values...);
  return line;
}

}  // namespace

std::uint64_t training_seed(std::uint64_t seed, int index) { return seed * 1000003ull + static_cast<std::uint64_t>(index); }
std::uint64_t validation_seed(std::uint64_t seed, int index) { return 700000000ull + seed * 1009ull + index; }
std::uint64_t held_out_seed(int index) { return 900000000ull + static_cast<std::uint64_t>(index); }

PhantomFamily training_family(const std::vector<PhantomFamily>& families, int index) {
  if (families.empty()) return PhantomFamily::Heightfield;
  return families[static_cast<size_t>(index / kDiagnosisClasses) % families.size()];
}

bool training_warp(std::uint64_t seed, double fraction) {
  Random random(seed ^ 0x3c6ef372fe94f82bull);
  return random.uniform() < fraction;
}

PhantomOptions training_phantom_options(std::uint64_t seed, int index, int min_triangles, int max_triangles,
                                        PhantomFamily family) {
  Random random(seed ^ 0x9e3779b97f4a7c15ull);
  PhantomOptions o;
  o.family = family;
  o.seed = seed;
  o.diagnosis = diagnosis_of_class(index % kDiagnosisClasses);
  o.cast_base = random.chance(0.4);
  if (!o.cast_base) {
    o.sparse_buccal = random.chance(0.35);
    o.holes = random.chance(0.35);
  }
  o.noise = random.chance(0.8) ? random.uniform(0.0, 0.08) : 0.0;
  o.random_pose = true;
  o.triangles = random.integer(min_triangles, max_triangles);
  return o;
}

TrainingSummary run_training(const TrainingOptions& options) {
  if (options.output.empty()) throw InputError("training needs an output path for the weights (-o)");
  if (options.epochs < 1 || options.train_scans < 2 || options.validation_scans < 1)
    throw InputError("training needs at least one epoch, two training scans and one validation scan");
  if (options.min_triangles < 2000 || options.max_triangles < options.min_triangles)
    throw InputError("the phantom triangle range is empty or below 2,000");
  const auto start = Clock::now();
  const auto say = [&](const std::string& line) {
    if (options.progress) options.progress(line);
  };
  // One thread inside each operation: the workers run whole scans in parallel instead, which
  // keeps the cores busy with useful work rather than with thread pools waiting on each other.
  set_single_threaded_kernels();
  keep_freed_memory();  // a step allocates and frees its tensors thousands of times per epoch
  torch::manual_seed(options.seed);

  // Data.
  std::vector<Sample> train, validation;
  const auto make = [&](std::uint64_t seed, int index, bool keep) {
    Phantom phantom = make_phantom(training_phantom_options(seed, index, options.min_triangles, options.max_triangles,
                                                            training_family(options.families, index)));
    if (training_warp(seed, options.warp_fraction)) random_warp(phantom, seed);
    return make_sample(phantom.scan, phantom.landmarks, phantom.diagnosis, options.target_sigma, keep, seed);
  };
  if (!options.data_folder.empty()) {
    std::vector<Sample> all = folder_samples(options.data_folder, options.target_sigma, options.threads);
    if (options.validation_folder.empty()) {
      // Every fifth scan validates.
      for (size_t i = 0; i < all.size(); ++i) (i % 5 == 4 ? validation : train).push_back(std::move(all[i]));
    } else {
      train = std::move(all);
      validation = folder_samples(options.validation_folder, options.target_sigma, options.threads, true);
    }
    say(format("data: %zu training and %zu validation scans from %s", train.size(), validation.size(),
               options.data_folder.c_str()));
    if (options.mixed_phantoms > 0) {
      std::vector<Sample> phantoms = build_samples(options.mixed_phantoms, options.threads,
                                                   [&](int i) { return make(training_seed(options.seed, i), i, false); }, [](int) {});
      for (auto& p : phantoms) train.push_back(std::move(p));
      say(format("data: %d phantoms beside them", options.mixed_phantoms));
    }
  } else {
    const int total = options.train_scans + options.validation_scans;
    const auto report = [&](int done) {
      if (done % 50 == 0 || done == total)
        say(format("data: %d/%d phantoms ready (%.0f s)", done, total, seconds_since(start)));
    };
    train = build_samples(options.train_scans, options.threads,
                          [&](int i) { return make(training_seed(options.seed, i), i, false); }, report);
    validation = build_samples(options.validation_scans, options.threads, [&](int i) {
      return make(validation_seed(options.seed, i), i, true);
    }, [&](int done) { report(options.train_scans + done); });
  }

  LandmarkModel model = options.fine_tune_from.empty()
                            ? LandmarkModel::create(ModelShape{options.width, options.blocks, options.dropout,
                                                               options.local_width, options.local_blocks})
                            : LandmarkModel::load(options.fine_tune_from);
  torch::optim::Adam optimizer(model.parameters(), torch::optim::AdamOptions(options.learning_rate));
  const std::string checkpoint = options.checkpoint.empty() ? options.output + ".checkpoint" : options.checkpoint;
  int first_epoch = 0;
  if (options.resume && std::filesystem::exists(checkpoint) && std::filesystem::exists(checkpoint + ".json")) {
    const LandmarkModel saved = LandmarkModel::load(checkpoint);
    {
      torch::NoGradGuard no_grad;
      const auto from = saved.parameters();
      auto to = model.parameters();
      if (from.size() != to.size()) throw InputError("the checkpoint '" + checkpoint + "' has another network shape");
      for (size_t i = 0; i < to.size(); ++i) to[i].copy_(from[i]);
    }
    torch::load(optimizer, checkpoint + ".optimizer");
    std::ifstream in(checkpoint + ".json");
    first_epoch = nlohmann::json::parse(in).at("epochs_done").get<int>();
    say(format("resumed from %s after epoch %d", checkpoint.c_str(), first_epoch));
  }

  const int workers = std::clamp(options.threads, 1, 8);
  std::vector<LandmarkModel> replicas{model};
  for (int r = 1; r < workers; ++r) replicas.push_back(LandmarkModel::create(model.shape));
  synchronise(replicas);
  const auto step_seed = [&](int epoch, size_t position) {
    return options.seed * 0x9e3779b97f4a7c15ull + static_cast<std::uint64_t>(epoch) * 1000003ull + position;
  };

  TrainingSummary summary;
  summary.resumed_after = first_epoch;
  if (!options.fine_tune_from.empty() && first_epoch == 0) {
    model.set_training(false);
    const Evaluation e = evaluate(model, validation);
    summary.before_local_error = e.local_error;
    summary.before_stage2_error = e.stage2_error;
    summary.before_type_accuracy = e.type_accuracy;
    say(format("before fine-tuning: validation: stage 2 %.2f mm (type+side %.1f%%), local %.2f mm", e.stage2_error,
               100 * e.type_accuracy, e.local_error));
  }
  for (int epoch = first_epoch; epoch < options.epochs; ++epoch) {
    const auto epoch_start = Clock::now();
    // Everything random in an epoch derives from (seed, epoch), so a resumed run continues exactly.
    Random random(options.seed * 104729 + epoch);
    const double rate = options.learning_rate * std::pow(0.5, epoch / options.halving_epochs);
    for (auto& group : optimizer.param_groups()) static_cast<torch::optim::AdamOptions&>(group.options()).lr(rate);
    std::vector<int> order(train.size());
    std::iota(order.begin(), order.end(), 0);
    for (int i = static_cast<int>(order.size()) - 1; i > 0; --i) std::swap(order[i], order[random.integer(0, i)]);

    // Data parallel: each worker runs one scan on its own replica; the gradients are averaged in
    // a fixed order, so the result does not depend on thread timing.
    for (auto& r : replicas) r.set_training(true);
    double loss_sum = 0;
    for (size_t at = 0; at < order.size(); at += replicas.size()) {
      const size_t count = std::min(replicas.size(), order.size() - at);
      std::vector<double> losses(count);
      std::vector<std::thread> helpers;
      for (size_t r = 1; r < count; ++r)
        helpers.emplace_back([&, r] {
          set_single_threaded_kernels();  // OpenMP's thread count is per thread
          losses[r] = train_on(replicas[r], train[order[at + r]], step_seed(epoch, at + r));
        });
      losses[0] = train_on(replicas[0], train[order[at]], step_seed(epoch, at));
      for (auto& h : helpers) h.join();
      {
        torch::NoGradGuard no_grad;
        const auto master = replicas[0].parameters();
        for (size_t r = 1; r < count; ++r) {
          const auto other = replicas[r].parameters();
          for (size_t k = 0; k < master.size(); ++k)
            if (other[k].grad().defined()) master[k].mutable_grad().add_(other[k].grad());
        }
        if (count > 1)
          for (const auto& p : master) p.mutable_grad().div_(static_cast<double>(count));
      }
      // Each stage has its own loss, so each is clipped on its own: a large step of one does not
      // shrink the others'.
      torch::nn::utils::clip_grad_norm_(replicas[0].stage1->parameters(), 5.0);
      torch::nn::utils::clip_grad_norm_(replicas[0].stage2->parameters(), 5.0);
      if (!replicas[0].local.is_empty()) torch::nn::utils::clip_grad_norm_(replicas[0].local->parameters(), 5.0);
      optimizer.step();
      synchronise(replicas);
      for (double l : losses) loss_sum += l;
    }
    model.set_training(false);
    const Evaluation e = evaluate(model, validation);
    summary.epochs = epoch + 1;
    summary.stage1_error = e.stage1_error;
    summary.stage2_error = e.stage2_error;
    summary.local_error = e.local_error;
    summary.type_accuracy = e.type_accuracy;
    summary.seconds = seconds_since(start);
    say(format("epoch %d/%d  loss %.3f  validation: stage 1 %.2f mm (type %.1f%%), stage 2 %.2f mm (type+side %.1f%%), "
               "local %.2f mm  lr %.2g  %.0f s (total %.0f s)",
               epoch + 1, options.epochs, loss_sum / train.size(), e.stage1_error, 100 * e.coarse_type_accuracy,
               e.stage2_error, 100 * e.type_accuracy, e.local_error, rate, seconds_since(epoch_start),
               seconds_since(start)));
    model.save(checkpoint);
    torch::save(optimizer, checkpoint + ".optimizer");
    write_file_atomically(checkpoint + ".json", nlohmann::json{{"epochs_done", epoch + 1}}.dump() + "\n");
  }
  model.save(options.output);
  summary.seconds = seconds_since(start);
  return summary;
}

}  // namespace cleftplate
