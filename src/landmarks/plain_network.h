#pragma once
// The trained landmark network without libtorch. libtorch and the ~260 libraries it pulls in take
// about a second of CPU to load and start (landmarks/engine.h), longer than the network's three
// DiffusionNets take to run on a scan. Inference needs none of it: a network is linear maps,
// ReLU, tanh and the spectral diffusion, which this file computes with Eigen, in float32 like
// libtorch, from a plain copy of the weights (the ".plain" file beside the torch archive).
//
// The plain copy is written from the torch archive (`cleftplate export-network`, and by `train`
// and `convert-network` for what they write), and names the archive it came from by a hash of its
// bytes: a copy that does not match its archive is not used, and the network runs in libtorch.
// Training stays in libtorch.
#include "landmarks/engine.h"
#include "landmarks/inference.h"

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace cleftplate {

/// One DiffusionNet's weights, as libtorch holds them (a linear map's weight is outputs × inputs).
struct PlainDiffusionNet {
  using Matrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  struct Block {
    Eigen::VectorXf times;         // C
    Matrix complex_weights;        // 2C × C: Re A, then Im A
    Matrix hidden_weight;          // C × 3C
    Eigen::VectorXf hidden_bias;   // C
    Matrix output_weight;          // C × C
    Eigen::VectorXf output_bias;   // C
  };
  int inputs = 0, outputs = 0, width = 0;
  Matrix first_weight, last_weight;
  Eigen::VectorXf first_bias, last_bias;
  std::vector<Block> blocks;

  /// x: n × inputs → n × outputs, on `operators` in units of `length` mm (as to_tensors).
  Eigen::MatrixXd forward(const Eigen::MatrixXd& x, const NetworkOperators& operators, double length) const;
};

struct PlainLandmarkModel {
  PlainDiffusionNet stage1, stage2, local;  // local.width 0: no local stage
  std::uint64_t source_hash = 0;            // of the torch archive it was written from
};

/// The file beside `network_path` (a torch archive) that holds its plain copy.
std::string plain_weights_path(const std::string& network_path);
/// FNV-1a over a file's bytes; 0 when it cannot be read.
std::uint64_t file_hash(const std::string& path);

void save_plain_model(const PlainLandmarkModel& model, const std::string& path);
/// Throws InputError for a file that is missing or not a plain landmark network.
PlainLandmarkModel load_plain_model(const std::string& path);

/// The engine on the plain copy of `network_path`, when one is there and was written from that
/// very archive; else null (the module's libtorch engine then runs it). Throws InputError for a
/// copy that names the archive but is not whole.
std::unique_ptr<NetworkEngine> load_plain_engine(const std::string& network_path);
/// Whether there is a plain copy that names the archive (its header; no module needed).
bool has_plain_weights(const std::string& network_path);

/// The stages on a plain model (for the engine, and for the tests that hold it beside libtorch's).
std::unique_ptr<LandmarkStages> plain_stages(const PlainLandmarkModel& model);

}  // namespace cleftplate
