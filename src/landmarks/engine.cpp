// The libtorch side of the landmark network: the three DiffusionNets, their file, the stages as
// libtorch runs them (for the inference in landmarks/inference.h), the plain copy of the weights
// (landmarks/plain_network.h), and the module's table (landmarks/engine.h). Built into the network
// module that the command line loads when it needs libtorch, and linked directly into the tests.
#include "landmarks/engine.h"
#include "landmarks/landmarker.h"

#include "landmarks/model.h"
#include "landmarks/plain_network.h"
#include "mesh/error.h"

#include <algorithm>
#include <filesystem>
#include <string>

namespace cleftplate {

LandmarkModel LandmarkModel::create(const ModelShape& shape) {
  LandmarkModel model;
  model.shape = shape;
  model.stage1 = DiffusionNet(DiffusionNetOptions{kStage1Inputs, kStage1Outputs, shape.width, shape.blocks, shape.dropout});
  model.stage2 = DiffusionNet(DiffusionNetOptions{kStage2Inputs, kStage2Outputs, shape.width, shape.blocks, shape.dropout});
  if (shape.local_width > 0)
    model.local = DiffusionNet(
        DiffusionNetOptions{kLocalInputs, kLocalOutputs, shape.local_width, shape.local_blocks, shape.dropout});
  return model;
}

void LandmarkModel::save(const std::string& path) const {
  torch::serialize::OutputArchive archive, first, second, third;
  stage1->save(first);
  stage2->save(second);
  const bool has_local = !local.is_empty();
  archive.write("format", torch::tensor({has_local ? kModelFormat : 1}));
  archive.write("shape", torch::tensor({shape.width, shape.blocks}));
  archive.write("dropout", torch::tensor({shape.dropout}));
  archive.write("stage1", first);
  archive.write("stage2", second);
  if (has_local) {
    local->save(third);
    archive.write("local_shape", torch::tensor({shape.local_width, shape.local_blocks}));
    archive.write("local", third);
  }
  const std::string temporary = path + ".part";
  try {
    archive.save_to(temporary);
  } catch (const c10::Error&) {
    throw InputError("cannot write the landmark network '" + path + "': is its folder there and writable?");
  }
  std::filesystem::rename(temporary, path);
}

LandmarkModel LandmarkModel::load(const std::string& path) {
  if (!std::filesystem::is_regular_file(path)) throw InputError("landmark network '" + path + "' not found");
  try {
    torch::serialize::InputArchive archive;
    archive.load_from(path);
    torch::Tensor format, shape_tensor, dropout, local_shape;
    archive.read("format", format);
    const int64_t version = format.item<int64_t>();
    if (version != 1 && version != kModelFormat) throw InputError("landmark network '" + path + "' has an unknown format");
    archive.read("shape", shape_tensor);
    archive.read("dropout", dropout);
    ModelShape shape{static_cast<int>(shape_tensor[0].item<int64_t>()), static_cast<int>(shape_tensor[1].item<int64_t>()),
                     dropout.item<double>(), 0, 0};
    if (version >= 2) {
      archive.read("local_shape", local_shape);
      shape.local_width = static_cast<int>(local_shape[0].item<int64_t>());
      shape.local_blocks = static_cast<int>(local_shape[1].item<int64_t>());
    }
    LandmarkModel model = create(shape);
    torch::serialize::InputArchive first, second, third;
    archive.read("stage1", first);
    archive.read("stage2", second);
    model.stage1->load(first);
    model.stage2->load(second);
    if (version >= 2) {
      archive.read("local", third);
      model.local->load(third);
    }
    model.set_training(false);
    return model;
  } catch (const c10::Error&) {
    throw InputError("'" + path + "' is not a landmark network written by 'cleftplate train'");
  }
}

void LandmarkModel::set_training(bool on) {
  stage1->train(on);
  stage2->train(on);
  if (!local.is_empty()) local->train(on);
}

std::vector<torch::Tensor> LandmarkModel::parameters() const {
  std::vector<torch::Tensor> all = stage1->parameters();
  for (const auto& p : stage2->parameters()) all.push_back(p);
  if (!local.is_empty())
    for (const auto& p : local->parameters()) all.push_back(p);
  return all;
}

void LandmarkModel::mirror_frame() {
  stage1->mirror({});  // heat kernel signatures are intrinsic
  stage2->mirror({0});  // x in the template frame
  if (!local.is_empty()) local->mirror({0, 3});  // x of the position and of the normal
}

torch::Tensor stage1_input(const NetworkOperators& operators) { return to_tensor(stage1_features(operators)); }

torch::Tensor stage2_input(const NetworkOperators& operators, const Eigen::Matrix4d& scan_to_template) {
  return to_tensor(stage2_features(operators, scan_to_template));
}

torch::Tensor local_input(const NetworkOperators& patch, const Eigen::Vector3d& centre, const Eigen::Matrix3d& to_template) {
  return to_tensor(local_features(patch, centre, to_template));
}

namespace {

Eigen::MatrixXd to_eigen(const torch::Tensor& t) {
  const torch::Tensor d = t.contiguous().to(torch::kDouble);
  return Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(d.data_ptr<double>(),
                                                                                                d.size(0), d.size(1));
}

/// The model's networks as the stages, with the operators of the scan as tensors (made once).
class TorchStages final : public LandmarkStages {
public:
  TorchStages(const LandmarkModel& model, const OperatorTensors& tensors) : model_(model), tensors_(tensors) {}
  Eigen::MatrixXd stage1(const NetworkOperators&, const Eigen::MatrixXd& input) const override {
    torch::NoGradGuard no_grad;
    DiffusionNet net = model_.stage1;  // holders share the module
    return to_eigen(net->forward(to_tensor(input), tensors_));
  }
  Eigen::MatrixXd stage2(const NetworkOperators&, const Eigen::MatrixXd& input) const override {
    torch::NoGradGuard no_grad;
    DiffusionNet net = model_.stage2;  // holders share the module
    return to_eigen(net->forward(to_tensor(input), tensors_));
  }
  bool has_local_stage() const override { return !model_.local.is_empty(); }
  Eigen::MatrixXd local(const NetworkOperators& patch, const Eigen::MatrixXd& input) const override {
    torch::NoGradGuard no_grad;
    DiffusionNet net = model_.local;  // holders share the module
    return to_eigen(net->forward(to_tensor(input), to_tensors(patch, false, kLocalLength)));
  }

private:
  const LandmarkModel& model_;
  OperatorTensors tensors_;
};

}  // namespace

LandmarkPrediction run_landmark_model(const LandmarkModel& model, const NetworkOperators& operators,
                                      const OperatorTensors& tensors, const Mesh* scan, const Landmarks* known,
                                      const SurfaceLocator* scan_locator) {
  return run_landmark_stages(TorchStages(model, tensors), operators, scan, known, scan_locator);
}

namespace {

/// The trained network on this side of the module's boundary.
class TorchEngine final : public NetworkEngine {
public:
  explicit TorchEngine(LandmarkModel model) : model_(std::move(model)) {}

  bool has_local_stage() const override { return !model_.local.is_empty(); }

  LandmarkPrediction run(const NetworkOperators& operators, const Mesh* scan, const Landmarks* known,
                         const SurfaceLocator* scan_locator) const override {
    return run_landmark_model(model_, operators, to_tensors(operators), scan, known, scan_locator);
  }

  void refine(const Mesh& scan, const CleftDiagnosis& diagnosis, LandmarkPrediction& prediction,
              const SurfaceLocator* scan_locator) const override {
    refine_given_diagnosis(TorchStages(model_, OperatorTensors{}), scan, diagnosis, prediction, scan_locator);
  }

private:
  LandmarkModel model_;
};

std::unique_ptr<NetworkEngine> load_engine(const std::string& path) {
  return std::make_unique<TorchEngine>(LandmarkModel::load(path));
}

void convert_mirrored(const std::string& from, const std::string& to) {
  LandmarkModel model = LandmarkModel::load(from);
  model.mirror_frame();
  model.save(to);
}

PlainDiffusionNet::Matrix plain_matrix(const torch::Tensor& t) {
  const torch::Tensor f = t.detach().contiguous().to(torch::kFloat);
  PlainDiffusionNet::Matrix m(f.size(0), f.size(1));
  std::copy(f.data_ptr<float>(), f.data_ptr<float>() + f.numel(), m.data());
  return m;
}

Eigen::VectorXf plain_vector(const torch::Tensor& t) {
  const torch::Tensor f = t.detach().contiguous().to(torch::kFloat);
  return Eigen::Map<const Eigen::VectorXf>(f.data_ptr<float>(), f.numel());
}

PlainDiffusionNet plain_net(const DiffusionNet& net) {
  const auto parameters = net->named_parameters();
  const auto at = [&](const std::string& name) { return parameters[name]; };
  PlainDiffusionNet plain;
  plain.inputs = net->options().in_channels;
  plain.outputs = net->options().out_channels;
  plain.width = net->options().width;
  plain.first_weight = plain_matrix(at("first.weight"));
  plain.first_bias = plain_vector(at("first.bias"));
  for (int b = 0; b < net->options().blocks; ++b) {
    const std::string prefix = "blocks." + std::to_string(b) + ".";
    PlainDiffusionNet::Block block;
    block.times = plain_vector(at(prefix + "diffusion.times"));
    block.complex_weights = plain_matrix(at(prefix + "gradient_features.complex_weights.weight"));
    block.hidden_weight = plain_matrix(at(prefix + "hidden.weight"));
    block.hidden_bias = plain_vector(at(prefix + "hidden.bias"));
    block.output_weight = plain_matrix(at(prefix + "output.weight"));
    block.output_bias = plain_vector(at(prefix + "output.bias"));
    plain.blocks.push_back(std::move(block));
  }
  plain.last_weight = plain_matrix(at("last.weight"));
  plain.last_bias = plain_vector(at("last.bias"));
  return plain;
}

void export_plain(const std::string& from, const std::string& to) {
  const LandmarkModel model = LandmarkModel::load(from);
  PlainLandmarkModel plain;
  plain.source_hash = file_hash(from);
  plain.stage1 = plain_net(model.stage1);
  plain.stage2 = plain_net(model.stage2);
  if (!model.local.is_empty()) plain.local = plain_net(model.local);
  save_plain_model(plain, to);
}

void single_threaded_torch() { torch::set_num_threads(1); }

const NetworkModule kModule{kNetworkModuleVersion, load_engine,  run_training,
                            convert_mirrored,      export_plain, single_threaded_torch};

}  // namespace

}  // namespace cleftplate

const cleftplate::NetworkModule* cleftplate_network_module() { return &cleftplate::kModule; }
