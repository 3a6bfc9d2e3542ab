#include "landmarks/model.h"
#include "landmarks/engine.h"
#include "landmarks/plain_network.h"
#include "landmarks/training.h"

#include "anatomy/phantom.h"
#include "mesh/error.h"
#include "mesh/io.h"
#include "mesh/spatial.h"
#include "support/cases.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <limits>
#include <tuple>

namespace cleftplate {
namespace {

NetworkOperators phantom_operators(CleftType type, std::uint64_t seed, Phantom* phantom_out = nullptr) {
  PhantomOptions options;
  options.diagnosis = make_diagnosis(type, type == CleftType::Uclp ? Side::Left : Side::None);
  options.seed = seed;
  options.triangles = 30000;
  const Phantom phantom = make_phantom(options);
  if (phantom_out) *phantom_out = phantom;
  return compute_network_operators(phantom.scan);
}

TEST(LearnedDiffusion, DiffusesAnEigenfunctionByItsExponential) {
  torch::set_num_threads(1);
  const NetworkOperators ops = phantom_operators(CleftType::Cp, 2);
  const OperatorTensors t = to_tensors(ops);
  LearnedTimeDiffusion diffusion(2);
  {
    torch::NoGradGuard no_grad;
    diffusion->times.copy_(torch::tensor({0.0f, 0.05f}));
  }
  // Two channels: the 6th eigenfunction itself (in network units).
  const torch::Tensor phi = t.eigenvectors.select(1, 5).unsqueeze(1).repeat({1, 2});
  const torch::Tensor out = diffusion(phi, t);
  const double lambda = t.eigenvalues[5].item<double>();
  EXPECT_LT((out.select(1, 0) - phi.select(1, 0)).abs().max().item<double>(), 1e-3 * phi.abs().max().item<double>());
  EXPECT_LT((out.select(1, 1) - std::exp(-0.05 * lambda) * phi.select(1, 1)).abs().max().item<double>(),
            1e-3 * phi.abs().max().item<double>());
}

TEST(DiffusionNet, TinyNetworkOverfitsOneLandmarkOnOneMesh) {
  torch::set_num_threads(1);
  torch::manual_seed(3);
  Phantom phantom;
  const NetworkOperators ops = phantom_operators(CleftType::Uclp, 5, &phantom);
  const OperatorTensors t = to_tensors(ops);
  const Eigen::Vector3d truth = phantom.landmarks.at(landmark::kCanineLeft);
  // Target: a probability map 2 mm wide around the left canine; input: HKS only.
  const SurfaceLocator locator(ops.mesh);
  const Eigen::VectorXd d = geodesic_distances(ops.mesh, locator.closest(truth), 8.0);
  Eigen::VectorXd target = Eigen::VectorXd::Zero(ops.mesh.num_vertices());
  for (int v = 0; v < target.size(); ++v)
    if (std::isfinite(d[v])) target[v] = ops.mass[v] * std::exp(-0.5 * d[v] * d[v] / 4.0);
  target /= target.sum();
  const torch::Tensor target_t = to_tensor(target);
  DiffusionNet net(DiffusionNetOptions{16, 1, 16, 2, 0.0});
  torch::optim::Adam optimizer(net->parameters(), torch::optim::AdamOptions(1e-2));
  const torch::Tensor x = to_tensor(ops.hks);
  double first_loss = 0, loss_value = 0;
  for (int step = 0; step < 150; ++step) {
    const torch::Tensor loss = -(target_t * spatial_log_softmax(net(x, t), t.mass)).sum();
    optimizer.zero_grad();
    loss.backward();
    optimizer.step();
    loss_value = loss.item<double>();
    if (step == 0) first_loss = loss_value;
  }
  EXPECT_LT(loss_value, first_loss - 1.0);
  torch::NoGradGuard no_grad;
  net->eval();
  const torch::Tensor logits = net(x, t).select(1, 0);
  const int64_t best = logits.argmax().item<int64_t>();
  EXPECT_LT((ops.mesh.vertex(static_cast<int>(best)) - truth).norm(), 2.0);  // mm
}

TEST(LandmarkModel, SaveLoadRoundTripGivesIdenticalOutputs) {
  torch::set_num_threads(1);
  torch::manual_seed(11);
  const NetworkOperators ops = phantom_operators(CleftType::Bclp, 8);
  const OperatorTensors t = to_tensors(ops);
  LandmarkModel model = LandmarkModel::create(ModelShape{24, 2, 0.1, 16, 3});
  model.set_training(false);
  const std::string path = (std::filesystem::temp_directory_path() / "cleftplate_roundtrip.pt").string();
  model.save(path);
  LandmarkModel loaded = LandmarkModel::load(path);
  torch::NoGradGuard no_grad;
  const torch::Tensor x = stage1_input(ops);
  EXPECT_TRUE(torch::equal(model.stage1->forward(x, t), loaded.stage1->forward(x, t)));
  const torch::Tensor x2 = stage2_input(ops, Eigen::Matrix4d::Identity());
  EXPECT_TRUE(torch::equal(model.stage2->forward(x2, t), loaded.stage2->forward(x2, t)));
  const Eigen::Vector3d centre = ops.mesh.vertex(0);
  const NetworkOperators patch = compute_patch_operators(ops.mesh, centre);
  const OperatorTensors pt = to_tensors(patch, false, kLocalLength);
  const torch::Tensor x3 = local_input(patch, centre, Eigen::Matrix3d::Identity());
  ASSERT_FALSE(loaded.local.is_empty());
  EXPECT_TRUE(torch::equal(model.local->forward(x3, pt), loaded.local->forward(x3, pt)));
  EXPECT_EQ(loaded.shape.width, 24);
  EXPECT_EQ(loaded.shape.local_width, 16);
  EXPECT_EQ(loaded.shape.local_blocks, 3);

  // Without the local stage the file is of the first format, and loads without one.
  LandmarkModel two_stages = LandmarkModel::create(ModelShape{24, 2, 0.1, 0, 0});
  two_stages.save(path);
  const LandmarkModel loaded_two = LandmarkModel::load(path);
  EXPECT_TRUE(loaded_two.local.is_empty());
  EXPECT_EQ(loaded_two.parameters().size(), two_stages.parameters().size());
  std::filesystem::remove(path);
}

/// The largest difference between two outputs, relative to the largest output (at least 1).
double relative_difference(const torch::Tensor& expected, const Eigen::MatrixXd& got) {
  const torch::Tensor e = expected.contiguous().to(torch::kDouble);
  const Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> m(
      e.data_ptr<double>(), e.size(0), e.size(1));
  if (m.rows() != got.rows() || m.cols() != got.cols()) return std::numeric_limits<double>::infinity();
  return (m - got).cwiseAbs().maxCoeff() / std::max(1.0, m.cwiseAbs().maxCoeff());
}

TEST(PlainNetwork, EveryStageGivesWhatLibtorchGivesAndTheShippedCopyMatchesTheShippedWeights) {
  torch::set_num_threads(1);
  const std::string shipped = default_network_path();
  const LandmarkModel model = LandmarkModel::load(shipped);
  const std::string path = (std::filesystem::temp_directory_path() / "cleftplate_plain_test.pt.plain").string();
  network_module().export_plain(shipped, path);
  const PlainLandmarkModel plain = load_plain_model(path);
  // The committed copy is the copy of the committed weights.
  EXPECT_TRUE(has_plain_weights(shipped));
  EXPECT_EQ(read_file(path), read_file(plain_weights_path(shipped)));

  Phantom phantom;
  const NetworkOperators ops = phantom_operators(CleftType::Uclp, 7, &phantom);
  const OperatorTensors t = to_tensors(ops);
  torch::NoGradGuard no_grad;
  DiffusionNet stage1 = model.stage1, stage2 = model.stage2, local = model.local;
  EXPECT_LT(relative_difference(stage1->forward(stage1_input(ops), t), plain.stage1.forward(stage1_features(ops), ops, kNetworkLength)),
            1e-4);
  Eigen::Matrix4d pose = Eigen::Matrix4d::Identity();
  pose.topLeftCorner<3, 3>() = Eigen::AngleAxisd(0.3, Eigen::Vector3d(0.2, 1, 0.1).normalized()).toRotationMatrix();
  EXPECT_LT(relative_difference(stage2->forward(stage2_input(ops, pose), t),
                                plain.stage2.forward(stage2_features(ops, pose), ops, kNetworkLength)),
            1e-4);
  const Eigen::Vector3d centre = phantom.landmarks.at(landmark::kIncisal);
  const NetworkOperators patch = compute_patch_operators(phantom.scan, centre);
  const Eigen::Matrix3d turn = pose.topLeftCorner<3, 3>();
  EXPECT_LT(relative_difference(local->forward(local_input(patch, centre, turn), to_tensors(patch, false, kLocalLength)),
                                plain.local.forward(local_features(patch, centre, turn), patch, kLocalLength)),
            1e-4);

  // A file that is not a plain copy is refused, and then not used.
  {
    std::ofstream broken(path, std::ios::binary);
    broken << "CPPLAIN1 and then too little";
  }
  EXPECT_THROW(load_plain_model(path), InputError);
  std::filesystem::remove(path);
}

/// `ops` of the mirror image x → −x of its mesh (faces flipped, so that they face as before):
/// the tangent frames recomputed on the mirrored mesh; mass, eigenpairs and HKS are intrinsic.
NetworkOperators mirrored_operators(const NetworkOperators& ops) {
  NetworkOperators m = ops;
  mirror_x(m.mesh);
  m.gradient = tangent_gradient(m.mesh);
  return m;
}

// A model converted into the mirrored frame gives, on the mirror image of a mesh (whose inputs
// are in the mirrored template frame), what the model gave on the mesh: each of the three stages.
TEST(LandmarkModel, ConvertedIntoTheMirroredFrameItGivesTheSameOnTheMirrorImage) {
  torch::set_num_threads(1);
  torch::manual_seed(17);
  const NetworkOperators ops = phantom_operators(CleftType::Uclp, 9);
  const NetworkOperators mirror = mirrored_operators(ops);
  LandmarkModel model = LandmarkModel::create(ModelShape{24, 2, 0.1, 16, 2});
  model.set_training(false);
  const std::string path = (std::filesystem::temp_directory_path() / "cleftplate_mirror.pt").string();
  model.save(path);
  LandmarkModel converted = LandmarkModel::load(path);
  std::filesystem::remove(path);
  converted.mirror_frame();
  torch::NoGradGuard no_grad;
  const OperatorTensors t = to_tensors(ops), tm = to_tensors(mirror);
  // Some pose, and the same pose seen in the mirror: M R M (a rotation) after M.
  const Eigen::Matrix3d turn = Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, -2, 1).normalized()).toRotationMatrix();
  const Eigen::Matrix3d flip = Eigen::Vector3d(-1, 1, 1).asDiagonal();
  Eigen::Matrix4d pose = Eigen::Matrix4d::Identity(), mirrored_pose = Eigen::Matrix4d::Identity();
  pose.topLeftCorner<3, 3>() = turn;
  pose.topRightCorner<3, 1>() = Eigen::Vector3d(3, -1, 2);
  mirrored_pose.topLeftCorner<3, 3>() = flip * turn * flip;
  mirrored_pose.topRightCorner<3, 1>() = flip * Eigen::Vector3d(3, -1, 2);
  const auto expect_same = [](const torch::Tensor& a, const torch::Tensor& b, const char* what) {
    const double scale = a.abs().max().item<double>();
    EXPECT_LT((a - b).abs().max().item<double>(), 1e-4 * scale) << what;
  };
  const auto expect_different = [](const torch::Tensor& a, const torch::Tensor& b, const char* what) {
    EXPECT_GT((a - b).abs().max().item<double>(), 1e-2 * a.abs().max().item<double>()) << what;
  };
  const torch::Tensor out1 = model.stage1->forward(stage1_input(ops), t);
  expect_same(out1, converted.stage1->forward(stage1_input(mirror), tm), "stage 1");
  // Unconverted, the mirror image changes stage 1's answer: the tangent frames turned the other way.
  expect_different(out1, model.stage1->forward(stage1_input(mirror), tm), "stage 1 unconverted");
  const torch::Tensor out2 = model.stage2->forward(stage2_input(ops, pose), t);
  expect_same(out2, converted.stage2->forward(stage2_input(mirror, mirrored_pose), tm), "stage 2");
  expect_different(out2, model.stage2->forward(stage2_input(mirror, mirrored_pose), tm), "stage 2 unconverted");
  const int centre_vertex = ops.mesh.num_vertices() / 3;
  const NetworkOperators patch = compute_patch_operators(ops.mesh, ops.mesh.vertex(centre_vertex));
  const NetworkOperators patch_mirror = mirrored_operators(patch);
  const Eigen::Vector3d centre = ops.mesh.vertex(centre_vertex), centre_mirror = flip * centre;
  const torch::Tensor out3 = model.local->forward(local_input(patch, centre, turn), to_tensors(patch, false, kLocalLength));
  expect_same(out3,
              converted.local->forward(local_input(patch_mirror, centre_mirror, flip * turn * flip),
                                       to_tensors(patch_mirror, false, kLocalLength)),
              "local stage");
}

TEST(LocalStage, InputIsInTheTemplateFrameAboutTheCentreWithNormalsFacingTheTissueWay) {
  const NetworkOperators ops = phantom_operators(CleftType::Cp, 3);
  const Eigen::Vector3d centre = ops.mesh.vertex(ops.mesh.num_vertices() / 2);
  const NetworkOperators patch = compute_patch_operators(ops.mesh, centre);
  const Eigen::Matrix3d turn = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  const torch::Tensor x = local_input(patch, centre, turn);
  ASSERT_EQ(x.size(0), patch.mesh.num_vertices());
  ASSERT_EQ(x.size(1), kLocalInputs);
  for (int v = 0; v < patch.mesh.num_vertices(); v += 97) {
    const Eigen::Vector3d expected = turn * (patch.mesh.vertex(v) - centre) / kLocalLength;
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(x[v][k].item<double>(), expected[k], 1e-5);
  }
  // The normals, turned, face −z on the whole (mass-weighted), whichever way the triangles face.
  Mesh flipped = ops.mesh;
  flipped.triangles.col(1).swap(flipped.triangles.col(2));
  const NetworkOperators flipped_patch = compute_patch_operators(flipped, centre);
  const torch::Tensor y = local_input(flipped_patch, centre, turn);
  for (const auto& [features, p] : {std::pair{x, &patch}, std::pair{y, &flipped_patch}}) {
    const torch::Tensor mass = to_tensor(p->mass).reshape({-1});
    EXPECT_LT((features.select(1, 5) * mass).sum().item<double>(), 0);
    EXPECT_NEAR(features.slice(1, 3, 6).norm(2, 1).mean().item<double>(), 1.0, 1e-4);
  }
  // So both facings give the same features.
  EXPECT_TRUE(torch::allclose(x.slice(1, 3, 6), y.slice(1, 3, 6), 1e-4, 1e-4));
}

TEST(LandmarkModel, RefusesFilesThatAreNotNetworks) {
  const std::string path = (std::filesystem::temp_directory_path() / "cleftplate_not_a_network.pt").string();
  { std::ofstream(path) << "solid nothing\n"; }
  EXPECT_THROW(LandmarkModel::load(path), InputError);
  EXPECT_THROW(LandmarkModel::load(path + ".missing"), InputError);
  std::filesystem::remove(path);
}

TEST(LandmarkGroups, EveryLandmarkHasAGroupAndCountsMatchTheDiagnosis) {
  for (const auto& name : all_landmark_names()) EXPECT_GE(coarse_group_of(name), 0) << name;
  EXPECT_EQ(coarse_group_count(make_diagnosis(CleftType::Bclp, Side::None), 3), 2);
  EXPECT_EQ(coarse_group_count(make_diagnosis(CleftType::Uclp, Side::Right), 4), 1);
  EXPECT_EQ(coarse_group_count(make_diagnosis(CleftType::Prs, Side::None), 5), 1);
  for (int c = 0; c < kDiagnosisClasses; ++c) EXPECT_EQ(class_of_diagnosis(diagnosis_of_class(c)), c);
}

// The frame between the stages: a rigid pose of the template's crest points is found exactly; with
// one point 15 mm off, the full fit misses by millimetres and leaving that point out (what the
// fallback of stage 1 tries) finds the pose again, better than leaving out any other.
TEST(TemplateFit, LeavingOutTheWrongCrestPointRecoversThePose) {
  const CleftDiagnosis bclp = make_diagnosis(CleftType::Bclp, Side::None);
  const Landmarks& reference = reference_landmarks(bclp);
  const Eigen::Matrix3d rotation =
      (Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()) * Eigen::AngleAxisd(2.0, Eigen::Vector3d::UnitZ()))
          .toRotationMatrix();
  const Eigen::Vector3d shift(40, -12, 7);
  Landmarks scan;
  for (const char* name : kCrestLandmarks) scan[name] = rotation * reference.at(name) + shift;
  double residual = 1;
  const Eigen::Matrix4d exact = fit_to_template(scan, bclp, &residual);
  EXPECT_LT(residual, 1e-9);
  EXPECT_LT((exact.topLeftCorner<3, 3>() - rotation.transpose()).norm(), 1e-9);

  scan[landmark::kCanineLeft] += Eigen::Vector3d(9, -12, 0);  // 15 mm
  fit_to_template(scan, bclp, &residual);
  EXPECT_GT(residual, 3.0);
  const int wrong = 2;
  ASSERT_STREQ(kCrestLandmarks[wrong], landmark::kCanineLeft);
  const Eigen::Matrix4d without = fit_to_template(scan, bclp, &residual, wrong);
  EXPECT_LT(residual, 1e-9);
  const Eigen::Vector3d truth = reference.at(landmark::kCanineLeft);
  const Eigen::Vector3d moved_back =
      without.topLeftCorner<3, 3>() * (rotation * truth + shift) + without.topRightCorner<3, 1>();
  EXPECT_LT((moved_back - truth).norm(), 1e-9);  // the true canine maps onto the template's
  for (int k = 0; k < static_cast<int>(std::size(kCrestLandmarks)); ++k) {
    if (k == wrong) continue;
    double other = 0;
    fit_to_template(scan, bclp, &other, k);
    EXPECT_GT(other, 1.0) << kCrestLandmarks[k];
  }
}

// The shipped weights on held-out phantoms (seeds outside every training and validation range),
// one of each diagnosis, in the training mix of styles and artefacts.
class ShippedNetwork : public ::testing::TestWithParam<int> {};

TEST_P(ShippedNetwork, FindsTheDiagnosisAndTheLandmarksOfAHeldOutPhantom) {
  set_single_threaded_kernels();
  const LandmarkNetwork network = LandmarkNetwork::load(default_network_path());
  const int expected = GetParam();
  const Phantom phantom = make_phantom(training_phantom_options(held_out_seed(1000 + expected), expected, 60000, 60000));
  const LandmarkPrediction p = network.predict(phantom.scan);
  EXPECT_EQ(class_name(class_of_diagnosis(p.diagnosis)), class_name(expected));
  ASSERT_EQ(p.landmarks.size(), phantom.landmarks.size());
  double sum = 0;
  for (const auto& [name, truth] : phantom.landmarks) {
    ASSERT_TRUE(p.landmarks.count(name)) << name;
    const double error = (p.landmarks.at(name) - truth).norm();
    // mm: on 200 held-out scans of this family the p95 is 1.29 mm and the largest error 7.83 mm
    // (bench/landmark_accuracy); here the uclp-left scan's left canine lies 4.3 mm off.
    EXPECT_LT(error, 5.0) << name;
    sum += error;
  }
  // mm: the held-out mean is 0.52 mm; one scan's mean varies around it.
  EXPECT_LT(sum / phantom.landmarks.size(), 2.0);
  EXPECT_GT(p.presence.at(landmark::kIncisal), 0.5);
}

INSTANTIATE_TEST_SUITE_P(Diagnoses, ShippedNetwork, ::testing::Range(0, kDiagnosisClasses),
                         [](const auto& info) { return std::to_string(info.param) + "_" + [&] {
                           std::string name = class_name(info.param);
                           std::replace(name.begin(), name.end(), '-', '_');
                           return name;
                         }(); });

// A low cast of the second family on which one tuberosity peak of stage 1 is 17 mm off: the three
// points that tell the sides then point the wrong way, and without the upright test of the fitted
// frame the canines and tuberosities came out 15-27 mm off, left for right.
TEST(ShippedNetwork, ReadsALowCastOfTheSecondFamilyTheRightWayUp) {
  set_single_threaded_kernels();
  const LandmarkNetwork network = LandmarkNetwork::load(default_network_path());
  const PhantomOptions options = training_phantom_options(held_out_seed(0), 0, 60000, 60000, PhantomFamily::Sculpted);
  ASSERT_TRUE(options.cast_base);
  const Phantom phantom = make_phantom(options);
  const LandmarkPrediction p = network.predict(phantom.scan);
  EXPECT_EQ(class_name(class_of_diagnosis(p.diagnosis)), "uclp-left");
  for (const char* name : kCrestLandmarks) {
    ASSERT_TRUE(p.landmarks.count(name)) << name;
    EXPECT_LT((p.landmarks.at(name) - phantom.landmarks.at(name)).norm(), 5.0) << name;  // mm
  }
}

// Held-out casts and scans of the second family on which weights trained at its version 1 put a
// tuberosity off the crest in stage 2 (15-20 mm from its place: a bilateral cast, scan 7; a
// unilateral one, scan 56; a bilateral intraoral scan, scan 62), and the arch checks put it back.
// The weights trained at version 3 place them on the crest themselves (among the 200 held-out
// sculpted scans of bench/landmark_accuracy --worst, the checks replaced no tuberosity); whichever
// placed it, it lies on the crest by its place.
// (cross_check_test.cpp tests the checks on made-up points.)
TEST(ShippedNetwork, KeepsCrestPointsOnTheCrest) {
  set_single_threaded_kernels();
  const LandmarkNetwork network = LandmarkNetwork::load(default_network_path());
  const std::tuple<int, const char*> cases[] = {{7, "bclp"}, {56, "uclp-right"}, {62, "bclp"}};
  for (const auto& [index, diagnosis] : cases) {
    SCOPED_TRACE("scan " + std::to_string(index));
    const Phantom phantom = make_phantom(training_phantom_options(held_out_seed(index), index, 60000, 60000, PhantomFamily::Sculpted));
    const LandmarkPrediction p = network.predict(phantom.scan);
    ASSERT_EQ(class_name(class_of_diagnosis(p.diagnosis)), diagnosis);
    for (const char* name : {landmark::kTuberosityLeft, landmark::kTuberosityRight})
      EXPECT_LT((p.landmarks.at(name) - phantom.landmarks.at(name)).norm(), 5.0) << name;  // mm
  }
}

// A bilateral intraoral scan of the second family whose arch stage 1 fits back to front: read in
// that frame, every landmark came out 28-36 mm off, crest points that fit no arch (final fit
// 11.9 mm; held-out sculpted scan 362 of bench/landmark_accuracy --first 200). Read again in the
// frame turned half round, the reading that fits the template better is kept: the right one.
TEST(ShippedNetwork, ReadsAnArchFittedBackToFrontAgainTurnedHalfRound) {
  set_single_threaded_kernels();
  const LandmarkNetwork network = LandmarkNetwork::load(default_network_path());
  const Phantom phantom = make_phantom(training_phantom_options(held_out_seed(362), 362, 60000, 60000, PhantomFamily::Sculpted));
  const LandmarkPrediction p = network.predict(phantom.scan);
  EXPECT_TRUE(p.turned_frame);
  ASSERT_EQ(class_name(class_of_diagnosis(p.diagnosis)), "bclp");
  for (const auto& [name, truth] : phantom.landmarks) {
    ASSERT_TRUE(p.landmarks.count(name)) << name;
    EXPECT_LT((p.landmarks.at(name) - truth).norm(), 3.0) << name;  // mm
  }
  EXPECT_LT(p.landmark_fit_residual, 5.0);
}

// Stage 1 blind (every map flat, every type equally likely): it finds no arch, as on a scan quite
// unlike its training data. The arch's frame read from the geometry stands in for its fit, and
// stage 2 and the local stage, which see the scan in that frame, find the landmarks: the scan is
// read, not refused.
class BlindStage1 : public LandmarkStages {
public:
  explicit BlindStage1(const LandmarkStages& inner) : inner_(inner) {}
  Eigen::MatrixXd stage1(const NetworkOperators& operators, const Eigen::MatrixXd&) const override {
    return Eigen::MatrixXd::Zero(operators.mesh.num_vertices(), kStage1Outputs);
  }
  Eigen::MatrixXd stage2(const NetworkOperators& operators, const Eigen::MatrixXd& input) const override {
    return inner_.stage2(operators, input);
  }
  bool has_local_stage() const override { return inner_.has_local_stage(); }
  Eigen::MatrixXd local(const NetworkOperators& patch, const Eigen::MatrixXd& input) const override {
    return inner_.local(patch, input);
  }

private:
  const LandmarkStages& inner_;
};

TEST(ShippedNetwork, ABlindStage1LeavesTheArchsFrameFromTheGeometryToStage2) {
  set_single_threaded_kernels();
  const PlainLandmarkModel model = load_plain_model(plain_weights_path(default_network_path()));
  const std::unique_ptr<LandmarkStages> shipped = plain_stages(model);
  const BlindStage1 blind(*shipped);
  for (PhantomFamily family : {PhantomFamily::Heightfield, PhantomFamily::Sculpted}) {
    SCOPED_TRACE(family_name(family));
    const Phantom phantom = make_phantom(training_phantom_options(held_out_seed(3), 3, 60000, 60000, family));
    const NetworkOperators operators = compute_network_operators(phantom.scan);
    const LandmarkPrediction p = run_landmark_stages(blind, operators, &phantom.scan);
    EXPECT_TRUE(p.geometric_frame);
    EXPECT_EQ(class_name(class_of_diagnosis(p.diagnosis)), class_name(class_of_diagnosis(phantom.diagnosis)));
    for (const char* name : kCrestLandmarks) {
      ASSERT_TRUE(p.landmarks.count(name)) << name;
      EXPECT_LT((p.landmarks.at(name) - phantom.landmarks.at(name)).norm(), 4.0) << name;  // mm
    }
  }
}

// The crest's gaps overrule a diagnosis that has no cleft where a gap is. A second-family uclp
// cast, read (in this made-up prediction) as an isolated cleft palate with the true crest
// landmarks, becomes uclp-left: the class of the network's with a cleft at the gap, its cleft
// landmarks through the local stage, its confidence that class's share of the consistent ones.
// Where the network gives no consistent class any probability (sure of cp, as weights trained on
// one family are of jaws of the other), the gap gives the class itself, at a confidence of 0.7.
TEST(ShippedNetwork, TheCrestsGapOverrulesADiagnosisWithoutARidgeCleft) {
  set_single_threaded_kernels();
  const LandmarkNetwork network = LandmarkNetwork::load(default_network_path());
  PhantomOptions options;
  options.family = PhantomFamily::Sculpted;
  options.diagnosis = make_diagnosis(CleftType::Uclp, Side::Left);
  options.seed = 21;
  options.cast_base = true;
  options.triangles = 60000;
  const Phantom phantom = make_phantom(options);
  LandmarkPrediction read_as_cp;
  read_as_cp.diagnosis = make_diagnosis(CleftType::Cp, Side::None);
  read_as_cp.scan_to_template = phantom.pose.inverse();
  read_as_cp.class_probabilities = {0.04, 0.01, 0.02, 0.9, 0.03};  // uclp-left, uclp-right, bclp, cp, prs
  read_as_cp.confidence = 0.9;
  read_as_cp.all_landmarks = phantom.landmarks;
  read_as_cp.all_landmarks[landmark::kCleftApex] = phantom.landmarks.at(landmark::kIncisal);
  for (const auto& name : landmark_names(read_as_cp.diagnosis)) read_as_cp.landmarks[name] = read_as_cp.all_landmarks.at(name);
  for (const auto& name : {landmark::kCleftLeftMedial, landmark::kCleftLeftLateral})  // for the local stage to find
    read_as_cp.all_landmarks[name] += Eigen::Vector3d(0.8, -0.5, 0.3);

  LandmarkPrediction p = read_as_cp;
  network.cross_check(phantom.scan, p);
  SCOPED_TRACE(p.ridge.summary);
  EXPECT_TRUE(p.ridge_diagnosis);
  EXPECT_EQ(class_name(class_of_diagnosis(p.diagnosis)), "uclp-left");
  EXPECT_FALSE(p.ridge.contradicts);
  EXPECT_NEAR(p.confidence, 0.04 / (0.04 + 0.02), 1e-9);
  EXPECT_FALSE(p.landmarks.count(landmark::kCleftApex));
  for (const auto& name : landmark_names(p.diagnosis)) {
    ASSERT_TRUE(p.landmarks.count(name)) << name;
    EXPECT_LT((p.landmarks.at(name) - phantom.landmarks.at(name)).norm(), 2.5) << name;  // mm
  }
  EXPECT_NE(p.landmarks.at(landmark::kCleftLeftMedial), read_as_cp.all_landmarks.at(landmark::kCleftLeftMedial));

  LandmarkPrediction sure = read_as_cp;
  sure.class_probabilities = {1e-4, 1e-4, 1e-4, 0.9997, 1e-4};
  network.cross_check(phantom.scan, sure);
  EXPECT_TRUE(sure.ridge_diagnosis);
  EXPECT_EQ(class_name(class_of_diagnosis(sure.diagnosis)), "uclp-left");
  EXPECT_FALSE(sure.ridge.contradicts);
  EXPECT_EQ(sure.confidence, 0.7);
  for (const auto& name : landmark_names(sure.diagnosis)) {
    ASSERT_TRUE(sure.landmarks.count(name)) << name;
    EXPECT_LT((sure.landmarks.at(name) - phantom.landmarks.at(name)).norm(), 2.5) << name;  // mm
  }

  LandmarkPrediction right = read_as_cp;
  right.diagnosis = options.diagnosis;
  right.landmarks.clear();
  for (const auto& name : landmark_names(right.diagnosis)) right.landmarks[name] = phantom.landmarks.at(name);
  network.cross_check(phantom.scan, right);
  EXPECT_FALSE(right.ridge_diagnosis);
  EXPECT_FALSE(right.ridge.contradicts);
  EXPECT_EQ(right.confidence, 0.9);
}

// The palatal cleft's own shape weighs in between cp and prs: a U-shaped cleft (a sculpted Pierre
// Robin cast) turns an unsure cp into prs, and a V-shaped one (a sculpted intraoral scan of an
// isolated cleft palate) an unsure prs into cp; a sure cp turns too, its confidence below the
// design's 0.5 (the clinician is asked for the type).
TEST(ShippedNetwork, ThePalatalCleftsShapeWeighsBetweenCpAndPrs) {
  set_single_threaded_kernels();
  const LandmarkNetwork network = LandmarkNetwork::load(default_network_path());
  auto phantom_of = [](CleftType type, std::uint64_t seed, bool cast) {
    PhantomOptions options = testing::noisy_cast({type, Side::None}, seed, 60000);
    options.family = PhantomFamily::Sculpted;
    options.cast_base = cast;
    options.holes = !cast;
    return make_phantom(options);
  };
  auto given = [](const Phantom& phantom, CleftType type, std::array<double, kDiagnosisClasses> probabilities) {
    LandmarkPrediction p;
    p.diagnosis = make_diagnosis(type, Side::None);
    p.scan_to_template = phantom.pose.inverse();
    p.class_probabilities = probabilities;  // uclp-left, uclp-right, bclp, cp, prs
    p.confidence = probabilities[class_of_diagnosis(p.diagnosis)];
    p.landmarks = phantom.landmarks;
    return p;
  };
  const Phantom u = phantom_of(CleftType::Prs, 5000, true), v = phantom_of(CleftType::Cp, 5007, false);

  LandmarkPrediction unsure = given(u, CleftType::Cp, {0.01, 0.01, 0.02, 0.5, 0.46});
  network.cross_check(u.scan, unsure);
  SCOPED_TRACE(unsure.palatal_cleft.summary);
  ASSERT_TRUE(unsure.palatal_cleft.measured);
  EXPECT_EQ(palatal_cleft_reading(unsure.palatal_cleft), CleftType::Prs);
  EXPECT_TRUE(unsure.palatal_shape_diagnosis);
  EXPECT_STREQ(unsure.diagnosis_source(), "cleft_shape");
  EXPECT_EQ(unsure.diagnosis.type, CleftType::Prs);
  EXPECT_FALSE(unsure.palatal_cleft.contradicts);
  EXPECT_NEAR(unsure.confidence, 0.7, 1e-12);  // 4.6 / 5.14, capped

  // A network surer of its class than the reading weighs: the reading's class all the same, as
  // unsure as a contradicted crest (not 0.6 / (0.6 + 0.04 + 0.9)).
  LandmarkPrediction sure = given(u, CleftType::Cp, {0.01, 0.01, 0.02, 0.9, 0.06});
  network.cross_check(u.scan, sure);
  EXPECT_EQ(sure.diagnosis.type, CleftType::Prs);
  EXPECT_TRUE(sure.palatal_shape_diagnosis);
  EXPECT_TRUE(sure.palatal_cleft.contradicts);
  EXPECT_NEAR(sure.confidence, 0.45, 1e-12);

  LandmarkPrediction as_prs = given(v, CleftType::Prs, {0.0, 0.0, 0.0, 0.3, 0.7});
  network.cross_check(v.scan, as_prs);
  SCOPED_TRACE(as_prs.palatal_cleft.summary);
  EXPECT_EQ(as_prs.diagnosis.type, CleftType::Cp);
  EXPECT_TRUE(as_prs.palatal_shape_diagnosis);
  EXPECT_NEAR(as_prs.confidence, 0.7, 1e-12);  // 3 / 3.7, capped

  LandmarkPrediction right = given(u, CleftType::Prs, {0.01, 0.01, 0.02, 0.3, 0.66});
  network.cross_check(u.scan, right);
  EXPECT_EQ(right.diagnosis.type, CleftType::Prs);
  EXPECT_FALSE(right.palatal_shape_diagnosis);
  EXPECT_FALSE(right.palatal_cleft.contradicts);
  EXPECT_EQ(right.confidence, 0.66);
}

// The local stage earns its place: on held-out phantoms of every diagnosis its landmarks are
// closer to the truth than stage 2's, on the whole and for most landmarks.
TEST(ShippedNetwork, LocalStageMovesTheLandmarksCloserThanStage2) {
  set_single_threaded_kernels();
  const LandmarkNetwork network = LandmarkNetwork::load(default_network_path());
  if (!network.has_local_stage()) GTEST_SKIP() << "the shipped weights have no local stage (format 1)";
  double stage2 = 0, local = 0;
  int count = 0, closer = 0;
  for (int c = 0; c < kDiagnosisClasses; ++c) {
    const Phantom phantom = make_phantom(training_phantom_options(held_out_seed(2000 + c), c, 80000, 80000));
    const LandmarkPrediction p = network.predict(phantom.scan);
    for (const auto& [name, truth] : phantom.landmarks) {
      if (!p.landmarks.count(name) || !p.stage2_landmarks.count(name)) continue;
      const double before = (p.stage2_landmarks.at(name) - truth).norm(), after = (p.landmarks.at(name) - truth).norm();
      stage2 += before, local += after, ++count;
      closer += after < before;
    }
  }
  ASSERT_GT(count, 30);
  EXPECT_LT(local / count, 0.8 * stage2 / count) << "mm: stage 2 " << stage2 / count << ", local " << local / count;
  EXPECT_GT(closer, count / 2);
}

// A diagnosis given by the user gets the local stage on the landmarks the network's own diagnosis
// lacks: on a bclp phantom whose prediction is cut back to the crest landmarks, as if the network
// had said another type, `refine` gives the cleft landmarks exactly what the full prediction gave
// them, and leaves the others alone.
TEST(ShippedNetwork, RefineGivesAGivenDiagnosisTheLocalStage) {
  set_single_threaded_kernels();
  const LandmarkNetwork network = LandmarkNetwork::load(default_network_path());
  if (!network.has_local_stage()) GTEST_SKIP() << "the shipped weights have no local stage (format 1)";
  const CleftDiagnosis bclp = make_diagnosis(CleftType::Bclp, Side::None);
  const Phantom phantom = make_phantom(training_phantom_options(held_out_seed(3002), class_of_diagnosis(bclp), 80000, 80000));
  const LandmarkPrediction full = network.predict(phantom.scan);
  ASSERT_EQ(class_of_diagnosis(full.diagnosis), class_of_diagnosis(bclp));
  LandmarkPrediction cut = full;
  const std::vector<std::string> cleft = {landmark::kCleftLeftMedial, landmark::kCleftLeftLateral,
                                          landmark::kCleftRightMedial, landmark::kCleftRightLateral};
  for (const auto& name : cleft) {
    cut.landmarks.erase(name);
    cut.all_landmarks[name] = full.stage2_landmarks.at(name);
  }
  network.refine(phantom.scan, bclp, cut);
  double stage2 = 0, local = 0;
  for (const auto& name : cleft) {
    EXPECT_LT((cut.all_landmarks.at(name) - full.landmarks.at(name)).norm(), 1e-9) << name;
    EXPECT_FALSE(cut.landmarks.count(name)) << name;
    stage2 += (full.stage2_landmarks.at(name) - phantom.landmarks.at(name)).norm();
    local += (cut.all_landmarks.at(name) - phantom.landmarks.at(name)).norm();
  }
  EXPECT_LT(local, stage2);
  for (const auto& [name, point] : cut.landmarks) EXPECT_EQ(point, full.landmarks.at(name)) << name;
  // The network's own diagnosis has nothing left to refine.
  LandmarkPrediction again = full;
  network.refine(phantom.scan, full.diagnosis, again);
  EXPECT_EQ(again.all_landmarks, full.all_landmarks);
}

TEST(ShippedNetworkInference, IsDeterministic) {
  const LandmarkNetwork network = LandmarkNetwork::load(default_network_path());
  PhantomOptions options;
  options.diagnosis = make_diagnosis(CleftType::Bclp, Side::None);
  options.seed = 77;
  options.triangles = 40000;
  options.random_pose = true;
  const Phantom phantom = make_phantom(options);
  const LandmarkPrediction a = network.predict(phantom.scan), b = network.predict(phantom.scan);
  ASSERT_EQ(a.landmarks.size(), b.landmarks.size());
  for (const auto& [name, p] : a.landmarks) EXPECT_TRUE(p == b.landmarks.at(name)) << name;
  EXPECT_EQ(a.confidence, b.confidence);
}

}  // namespace
}  // namespace cleftplate
