#pragma once
// DiffusionNet (Sharp, Attaiki, Crane & Ovsjanikov, TOG 2022) in libtorch. This header is the only
// one that exposes torch; the rest of the project uses landmarks/landmarker.h.
#include "landmarks/inference.h"
#include "landmarks/operators.h"

#include <torch/torch.h>

#include <cstdint>
#include <string>
#include <vector>

namespace cleftplate {

/// The operators of one scan as tensors (float32). Geometry is expressed in units of
/// kNetworkLength mm, so that diffusion times and gradients are O(1) for a jaw.
struct OperatorTensors {
  torch::Tensor mass;         // n
  torch::Tensor eigenvalues;  // k
  torch::Tensor eigenvectors; // n × k
  torch::Tensor grad_x;       // sparse n × n
  torch::Tensor grad_y;       // sparse n × n
};

/// `flip_handedness` negates the frames' y axis (the gradient's second component): used in
/// training so that the network does not depend on which way the scan's triangles face.
/// `length` is the unit of length in mm (kNetworkLength for the whole scan).
OperatorTensors to_tensors(const NetworkOperators& operators, bool flip_handedness = false, double length = kNetworkLength);

/// Dense double matrix → float tensor.
torch::Tensor to_tensor(const Eigen::MatrixXd& matrix);

struct DiffusionNetOptions {
  int in_channels = 16;
  int out_channels = 1;
  int width = 64;        // C: channels of every block
  int blocks = 4;        // DiffusionNet blocks
  double dropout = 0.1;  // in each block's MLP
};

/// Learned diffusion, one time per channel, in the spectral basis (DiffusionNet §3.2, eq. 5).
class LearnedTimeDiffusionImpl : public torch::nn::Module {
public:
  explicit LearnedTimeDiffusionImpl(int channels);
  torch::Tensor forward(const torch::Tensor& x, const OperatorTensors& ops);
  torch::Tensor times;  // C, in kNetworkLength² units
};
TORCH_MODULE(LearnedTimeDiffusion);

/// Spatial gradient features (§3.3, eq. 8): Re(conj(∇u) · A ∇u) with a learned complex A, tanh.
class SpatialGradientFeaturesImpl : public torch::nn::Module {
public:
  explicit SpatialGradientFeaturesImpl(int channels);
  torch::Tensor forward(const torch::Tensor& gradient_x, const torch::Tensor& gradient_y);
  torch::nn::Linear complex_weights{nullptr};  // C → 2C: Re A, then Im A
};
TORCH_MODULE(SpatialGradientFeatures);

/// One block: diffusion, gradient features, a per-vertex MLP on [x, diffused, gradient features]
/// with dropout, and a residual connection (§3.4).
class DiffusionNetBlockImpl : public torch::nn::Module {
public:
  DiffusionNetBlockImpl(int channels, double dropout);
  torch::Tensor forward(const torch::Tensor& x, const OperatorTensors& ops);
  LearnedTimeDiffusion diffusion{nullptr};
  SpatialGradientFeatures gradient_features{nullptr};
  torch::nn::Linear hidden{nullptr}, output{nullptr};  // the MLP: 3C → C → C
  double dropout = 0;
  std::uint64_t dropout_seed = 0;  // the channel mask of the next training forward pass
};
TORCH_MODULE(DiffusionNetBlock);

class DiffusionNetImpl : public torch::nn::Module {
public:
  explicit DiffusionNetImpl(const DiffusionNetOptions& options);
  /// x: n × in_channels → n × out_channels.
  torch::Tensor forward(const torch::Tensor& x, const OperatorTensors& ops);
  const DiffusionNetOptions& options() const { return options_; }
  /// Seeds the dropout masks of the next training pass (deterministic, thread-independent).
  void set_dropout_seed(std::uint64_t seed);
  /// Turns the weights into those that give, on a scan's mirror image, what these gave on the scan.
  /// `mirrored_inputs`: the input channels that change sign under the mirror (the x coordinate, a
  /// normal's x component). A mirror also reverses the handedness of the tangent frames (the
  /// gradient's second component changes sign), which conjugates each block's complex gradient map
  /// A of eq. 8: its imaginary part changes sign. Diffusion is intrinsic and does not change.
  void mirror(const std::vector<int>& mirrored_inputs);

private:
  DiffusionNetOptions options_;
  torch::nn::Linear first{nullptr}, last{nullptr};
  torch::nn::ModuleList blocks{nullptr};
};
TORCH_MODULE(DiffusionNet);

/// Mass-weighted mean over vertices of some output channels: the global (per-scan) outputs.
torch::Tensor pooled(const torch::Tensor& per_vertex, const torch::Tensor& mass);

/// Per-channel spatial log-probabilities: log q_i = log m_i + z_i − log Σ_j m_j e^{z_j}, so that the
/// distribution is a density over the surface rather than over vertices.
torch::Tensor spatial_log_softmax(const torch::Tensor& logits, const torch::Tensor& mass);

}  // namespace cleftplate
