#include "landmarks/network.h"

#include "landmarks/landmarker.h"

#include "anatomy/random.h"


namespace cleftplate {
namespace {

torch::Tensor sparse_tensor(const Eigen::SparseMatrix<double>& matrix, double scale, bool negate) {
  const int64_t nnz = matrix.nonZeros();
  torch::Tensor indices = torch::empty({2, nnz}, torch::kLong);
  torch::Tensor values = torch::empty({nnz}, torch::kFloat);
  auto index = indices.accessor<int64_t, 2>();
  auto value = values.accessor<float, 1>();
  int64_t at = 0;
  for (int col = 0; col < matrix.outerSize(); ++col)
    for (Eigen::SparseMatrix<double>::InnerIterator it(matrix, col); it; ++it, ++at) {
      index[0][at] = it.row();
      index[1][at] = it.col();
      value[at] = static_cast<float>((negate ? -scale : scale) * it.value());
    }
  return torch::sparse_coo_tensor(indices, values, {matrix.rows(), matrix.cols()}).coalesce();
}

}  // namespace

torch::Tensor to_tensor(const Eigen::MatrixXd& matrix) {
  const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> rows = matrix.cast<float>();
  return torch::from_blob(const_cast<float*>(rows.data()), {rows.rows(), rows.cols()}, torch::kFloat).clone();
}

OperatorTensors to_tensors(const NetworkOperators& operators, bool flip_handedness, double length) {
  OperatorTensors t;
  t.mass = to_tensor(operators.mass / (length * length)).reshape({-1});
  t.eigenvalues = to_tensor(operators.eigenpairs.values * (length * length)).reshape({-1});
  // φ is M-orthonormal in mm²; in network units M shrinks by length², so φ grows by length.
  t.eigenvectors = to_tensor(operators.eigenpairs.vectors * length);
  t.grad_x = sparse_tensor(operators.gradient.grad_x, length, false);
  t.grad_y = sparse_tensor(operators.gradient.grad_y, length, flip_handedness);
  return t;
}

LearnedTimeDiffusionImpl::LearnedTimeDiffusionImpl(int channels) {
  // Times spread log-uniformly over the channels, from about 2 to 30 mm of diffusion length
  // (√(4t)·kNetworkLength), so that every scale is seen from the first step; the reference
  // starts all at 0 and needs many more steps to grow them.
  torch::Tensor initial = torch::empty({channels});
  for (int c = 0; c < channels; ++c)
    initial[c] = std::exp(std::log(0.002) + (std::log(0.5) - std::log(0.002)) * (channels > 1 ? c / (channels - 1.0) : 0.5));
  times = register_parameter("times", initial);
}

torch::Tensor LearnedTimeDiffusionImpl::forward(const torch::Tensor& x, const OperatorTensors& ops) {
  const torch::Tensor t = torch::clamp(times, 1e-8);
  const torch::Tensor spectral = torch::matmul(ops.eigenvectors.t(), x * ops.mass.unsqueeze(1));  // k × C
  const torch::Tensor decay = torch::exp(-ops.eigenvalues.unsqueeze(1) * t.unsqueeze(0));         // k × C
  return torch::matmul(ops.eigenvectors, spectral * decay);
}

SpatialGradientFeaturesImpl::SpatialGradientFeaturesImpl(int channels) {
  // [Re A | Im A] in one product: one large matrix product is cheaper than four small ones.
  complex_weights = register_module("complex_weights", torch::nn::Linear(torch::nn::LinearOptions(channels, 2 * channels).bias(false)));
}

torch::Tensor SpatialGradientFeaturesImpl::forward(const torch::Tensor& gx, const torch::Tensor& gy) {
  const int64_t n = gx.size(0), c = gx.size(1);
  const torch::Tensor products = complex_weights(torch::cat({gx, gy}, 0));  // 2n × 2C
  const torch::Tensor re_x = products.slice(0, 0, n).slice(1, 0, c), im_x = products.slice(0, 0, n).slice(1, c, 2 * c);
  const torch::Tensor re_y = products.slice(0, n, 2 * n).slice(1, 0, c), im_y = products.slice(0, n, 2 * n).slice(1, c, 2 * c);
  const torch::Tensor bx = re_x - im_y;  // Re(A ∇u)
  const torch::Tensor by = re_y + im_x;  // Im(A ∇u)
  return torch::tanh(gx * bx + gy * by);
}

DiffusionNetBlockImpl::DiffusionNetBlockImpl(int channels, double dropout) : dropout(dropout) {
  diffusion = register_module("diffusion", LearnedTimeDiffusion(channels));
  gradient_features = register_module("gradient_features", SpatialGradientFeatures(channels));
  hidden = register_module("hidden", torch::nn::Linear(3 * channels, channels));
  output = register_module("output", torch::nn::Linear(channels, channels));
}

torch::Tensor DiffusionNetBlockImpl::forward(const torch::Tensor& x, const OperatorTensors& ops) {
  const torch::Tensor diffused = diffusion(x, ops);
  const torch::Tensor gx = torch::mm(ops.grad_x, diffused);
  const torch::Tensor gy = torch::mm(ops.grad_y, diffused);
  const torch::Tensor features = gradient_features(gx, gy);
  torch::Tensor h = torch::relu(hidden(torch::cat({x, diffused, features}, 1)));
  if (is_training() && dropout > 0) {
    // Dropout of whole channels (one draw per channel, not per vertex): the same regularisation
    // of the MLP for a scan, at a cost independent of the vertex count.
    // The draw comes from the block's own seed, so that replicas trained in parallel threads stay
    // deterministic.
    Random random(dropout_seed);
    torch::Tensor keep = torch::empty({1, h.size(1)});
    for (int64_t c = 0; c < h.size(1); ++c) keep[0][c] = random.uniform() >= dropout ? 1.0 / (1 - dropout) : 0.0;
    h = h * keep;
  }
  return x + output(h);
}

DiffusionNetImpl::DiffusionNetImpl(const DiffusionNetOptions& options) : options_(options) {
  first = register_module("first", torch::nn::Linear(options.in_channels, options.width));
  blocks = register_module("blocks", torch::nn::ModuleList());
  for (int b = 0; b < options.blocks; ++b) blocks->push_back(DiffusionNetBlock(options.width, options.dropout));
  last = register_module("last", torch::nn::Linear(options.width, options.out_channels));
}

void DiffusionNetImpl::set_dropout_seed(std::uint64_t seed) {
  for (size_t b = 0; b < blocks->size(); ++b) blocks[b]->as<DiffusionNetBlock>()->dropout_seed = seed * 31 + b;
}

void DiffusionNetImpl::mirror(const std::vector<int>& mirrored_inputs) {
  torch::NoGradGuard no_grad;
  for (int channel : mirrored_inputs) first->weight.select(1, channel).neg_();
  const int64_t c = options_.width;
  for (const auto& block : *blocks)
    block->as<DiffusionNetBlock>()->gradient_features->complex_weights->weight.slice(0, c, 2 * c).neg_();
}

torch::Tensor DiffusionNetImpl::forward(const torch::Tensor& x, const OperatorTensors& ops) {
  torch::Tensor h = first(x);
  for (const auto& block : *blocks) h = block->as<DiffusionNetBlock>()->forward(h, ops);
  return last(h);
}

torch::Tensor pooled(const torch::Tensor& per_vertex, const torch::Tensor& mass) {
  return (per_vertex * mass.unsqueeze(1)).sum(0) / mass.sum();
}

torch::Tensor spatial_log_softmax(const torch::Tensor& logits, const torch::Tensor& mass) {
  const torch::Tensor weighted = logits + torch::log(mass).unsqueeze(1);
  return weighted - torch::logsumexp(weighted, 0, true);
}

}  // namespace cleftplate
