#include "landmarks/plain_network.h"

#include "mesh/error.h"
#include "mesh/io.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <optional>

namespace cleftplate {

namespace {

constexpr char kMagic[8] = {'C', 'P', 'P', 'L', 'A', 'I', 'N', '1'};

using Matrix = PlainDiffusionNet::Matrix;

/// The operators in network units, as float32 (what to_tensors makes for libtorch).
struct UnitOperators {
  Eigen::VectorXf mass, values;
  Eigen::MatrixXf vectors;
  Eigen::SparseMatrix<float, Eigen::RowMajor> grad_x, grad_y;
  UnitOperators(const NetworkOperators& ops, double length)
      : mass((ops.mass / (length * length)).cast<float>()),
        values((ops.eigenpairs.values * (length * length)).cast<float>()),
        vectors((ops.eigenpairs.vectors * length).cast<float>()),
        grad_x((ops.gradient.grad_x * length).cast<float>()),
        grad_y((ops.gradient.grad_y * length).cast<float>()) {}
};

class Writer {
public:
  explicit Writer(const std::string& path) : path_(path), out_(path, std::ios::binary) {
    if (!out_) throw InputError("cannot write '" + path + "': is its folder there and writable?");
  }
  void raw(const void* data, size_t bytes) { out_.write(static_cast<const char*>(data), static_cast<std::streamsize>(bytes)); }
  void u32(std::uint32_t v) { raw(&v, sizeof v); }
  void u64(std::uint64_t v) { raw(&v, sizeof v); }
  void floats(const float* data, Eigen::Index count) { raw(data, sizeof(float) * static_cast<size_t>(count)); }
  void close() {
    out_.close();
    if (!out_) throw InputError("cannot write '" + path_ + "'");
  }

private:
  std::string path_;
  std::ofstream out_;
};

class Reader {
public:
  Reader(const std::string& path, std::string bytes) : path_(path), bytes_(std::move(bytes)) {}
  void raw(void* data, size_t bytes) {
    if (at_ + bytes > bytes_.size()) fail();
    std::memcpy(data, bytes_.data() + at_, bytes);
    at_ += bytes;
  }
  std::uint32_t u32() {
    std::uint32_t v = 0;
    raw(&v, sizeof v);
    return v;
  }
  std::uint64_t u64() {
    std::uint64_t v = 0;
    raw(&v, sizeof v);
    return v;
  }
  void floats(float* data, Eigen::Index count) { raw(data, sizeof(float) * static_cast<size_t>(count)); }
  bool done() const { return at_ == bytes_.size(); }
  [[noreturn]] void fail() const { throw InputError("'" + path_ + "' is not a plain landmark network written by cleftplate"); }

private:
  std::string path_, bytes_;
  size_t at_ = 0;
};

void write_net(Writer& w, const PlainDiffusionNet& net) {
  w.u32(static_cast<std::uint32_t>(net.inputs));
  w.u32(static_cast<std::uint32_t>(net.outputs));
  w.u32(static_cast<std::uint32_t>(net.width));
  w.u32(static_cast<std::uint32_t>(net.blocks.size()));
  if (net.width == 0) return;
  w.floats(net.first_weight.data(), net.first_weight.size());
  w.floats(net.first_bias.data(), net.first_bias.size());
  for (const auto& b : net.blocks) {
    w.floats(b.times.data(), b.times.size());
    w.floats(b.complex_weights.data(), b.complex_weights.size());
    w.floats(b.hidden_weight.data(), b.hidden_weight.size());
    w.floats(b.hidden_bias.data(), b.hidden_bias.size());
    w.floats(b.output_weight.data(), b.output_weight.size());
    w.floats(b.output_bias.data(), b.output_bias.size());
  }
  w.floats(net.last_weight.data(), net.last_weight.size());
  w.floats(net.last_bias.data(), net.last_bias.size());
}

PlainDiffusionNet read_net(Reader& r) {
  PlainDiffusionNet net;
  net.inputs = static_cast<int>(r.u32());
  net.outputs = static_cast<int>(r.u32());
  net.width = static_cast<int>(r.u32());
  const std::uint32_t blocks = r.u32();
  if (net.width == 0) return net;
  if (net.inputs <= 0 || net.outputs <= 0 || net.width > 4096 || net.inputs > 4096 || net.outputs > 4096 || blocks > 64)
    r.fail();
  const int c = net.width;
  auto matrix = [&](int rows, int cols) {
    Matrix m(rows, cols);
    r.floats(m.data(), m.size());
    return m;
  };
  auto vector = [&](int size) {
    Eigen::VectorXf v(size);
    r.floats(v.data(), v.size());
    return v;
  };
  net.first_weight = matrix(c, net.inputs);
  net.first_bias = vector(c);
  for (std::uint32_t k = 0; k < blocks; ++k) {
    PlainDiffusionNet::Block b;
    b.times = vector(c);
    b.complex_weights = matrix(2 * c, c);
    b.hidden_weight = matrix(c, 3 * c);
    b.hidden_bias = vector(c);
    b.output_weight = matrix(c, c);
    b.output_bias = vector(c);
    net.blocks.push_back(std::move(b));
  }
  net.last_weight = matrix(net.outputs, c);
  net.last_bias = vector(net.outputs);
  return net;
}

/// x W^T + b, row by row.
Eigen::MatrixXf linear(const Eigen::MatrixXf& x, const Matrix& weight, const Eigen::VectorXf& bias) {
  Eigen::MatrixXf y = x * weight.transpose();
  y.rowwise() += bias.transpose();
  return y;
}

class PlainStages final : public LandmarkStages {
public:
  explicit PlainStages(const PlainLandmarkModel& model) : model_(model) {}
  Eigen::MatrixXd stage1(const NetworkOperators& operators, const Eigen::MatrixXd& input) const override {
    return model_.stage1.forward(input, operators, kNetworkLength);
  }
  Eigen::MatrixXd stage2(const NetworkOperators& operators, const Eigen::MatrixXd& input) const override {
    return model_.stage2.forward(input, operators, kNetworkLength);
  }
  bool has_local_stage() const override { return model_.local.width > 0; }
  Eigen::MatrixXd local(const NetworkOperators& patch, const Eigen::MatrixXd& input) const override {
    return model_.local.forward(input, patch, kLocalLength);
  }
  bool concurrent() const override { return true; }  // const weights, no state

private:
  const PlainLandmarkModel& model_;
};

class PlainEngine final : public NetworkEngine {
public:
  explicit PlainEngine(PlainLandmarkModel model) : model_(std::move(model)) {}
  bool has_local_stage() const override { return model_.local.width > 0; }
  LandmarkPrediction run(const NetworkOperators& operators, const Mesh* scan, const Landmarks* known,
                         const SurfaceLocator* scan_locator) const override {
    return run_landmark_stages(PlainStages(model_), operators, scan, known, scan_locator);
  }
  void refine(const Mesh& scan, const CleftDiagnosis& diagnosis, LandmarkPrediction& prediction,
              const SurfaceLocator* scan_locator) const override {
    refine_given_diagnosis(PlainStages(model_), scan, diagnosis, prediction, scan_locator);
  }

private:
  PlainLandmarkModel model_;
};

}  // namespace

Eigen::MatrixXd PlainDiffusionNet::forward(const Eigen::MatrixXd& x, const NetworkOperators& operators,
                                           double length) const {
  if (x.cols() != inputs) throw std::logic_error("PlainDiffusionNet: wrong number of input channels");
  const UnitOperators ops(operators, length);
  const Eigen::Index n = x.rows(), c = width;
  // Every step but the diffusion's projection works on each vertex's row alone: the rows go in
  // fixed chunks, side by side, and the projection's chunks are summed in order (the same answer
  // on any number of threads).
  constexpr Eigen::Index kChunk = 512;
  const Eigen::Index chunks = (n + kChunk - 1) / kChunk;
  const auto rows = [&](Eigen::Index k) { return std::pair{k * kChunk, std::min(kChunk, n - k * kChunk)}; };
  const auto each_chunk = [&](const auto& work) {
    tbb::parallel_for(Eigen::Index{0}, chunks, [&](Eigen::Index k) {
      const auto [first, count] = rows(k);
      work(first, count);
    });
  };
  Eigen::MatrixXf h(n, c);
  const Eigen::MatrixXf xf = x.cast<float>();
  each_chunk([&](Eigen::Index first, Eigen::Index count) {
    h.middleRows(first, count) = linear(xf.middleRows(first, count), first_weight, first_bias);
  });
  const Eigen::Index k_pairs = ops.vectors.cols();
  std::vector<Eigen::MatrixXf> partial(static_cast<size_t>(chunks));
  Eigen::MatrixXf diffused(n, c);
  for (const Block& b : blocks) {
    // Learned diffusion in the spectral basis (DiffusionNet eq. 5).
    each_chunk([&](Eigen::Index first, Eigen::Index count) {
      partial[static_cast<size_t>(first / kChunk)] =
          ops.vectors.middleRows(first, count).transpose() *
          (h.middleRows(first, count).array().colwise() * ops.mass.segment(first, count).array()).matrix();
    });
    Eigen::MatrixXf spectral = Eigen::MatrixXf::Zero(k_pairs, c);
    for (const auto& p : partial) spectral += p;
    const Eigen::VectorXf t = b.times.cwiseMax(1e-8f);
    spectral.array() *= (-(ops.values * t.transpose()).array()).exp();
    each_chunk([&](Eigen::Index first, Eigen::Index count) {
      diffused.middleRows(first, count) = ops.vectors.middleRows(first, count) * spectral;
    });
    each_chunk([&](Eigen::Index first, Eigen::Index count) {
      // Spatial gradient features (eq. 8): Re(conj(∇u) · A ∇u), tanh.
      Eigen::MatrixXf gradients(2 * count, c);
      gradients.topRows(count) = ops.grad_x.middleRows(first, count) * diffused;
      gradients.bottomRows(count) = ops.grad_y.middleRows(first, count) * diffused;
      const Eigen::MatrixXf products = gradients * b.complex_weights.transpose();  // 2count × 2C
      const auto gx = gradients.topRows(count).array(), gy = gradients.bottomRows(count).array();
      const Eigen::ArrayXXf bx = products.topLeftCorner(count, c).array() - products.bottomRightCorner(count, c).array();
      const Eigen::ArrayXXf by = products.bottomLeftCorner(count, c).array() + products.topRightCorner(count, c).array();
      // The per-vertex MLP on [x, diffused, features], and the residual.
      Eigen::MatrixXf joined(count, 3 * c);
      joined << h.middleRows(first, count), diffused.middleRows(first, count), (gx * bx + gy * by).tanh().matrix();
      const Eigen::MatrixXf hidden = linear(joined, b.hidden_weight, b.hidden_bias).cwiseMax(0.0f);
      h.middleRows(first, count) += linear(hidden, b.output_weight, b.output_bias);
    });
  }
  Eigen::MatrixXd out(n, outputs);
  each_chunk([&](Eigen::Index first, Eigen::Index count) {
    out.middleRows(first, count) = linear(h.middleRows(first, count), last_weight, last_bias).cast<double>();
  });
  return out;
}

std::string plain_weights_path(const std::string& network_path) { return network_path + ".plain"; }

std::uint64_t file_hash(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return 0;
  std::uint64_t h = 1469598103934665603ull;
  char buffer[1 << 16];
  while (in) {
    in.read(buffer, sizeof buffer);
    for (std::streamsize i = 0; i < in.gcount(); ++i) {
      h ^= static_cast<unsigned char>(buffer[i]);
      h *= 1099511628211ull;
    }
  }
  return h;
}

void save_plain_model(const PlainLandmarkModel& model, const std::string& path) {
  const std::string temporary = path + ".part";
  {
    Writer w(temporary);
    w.raw(kMagic, sizeof kMagic);
    w.u64(model.source_hash);
    write_net(w, model.stage1);
    write_net(w, model.stage2);
    write_net(w, model.local);
    w.close();
  }
  std::filesystem::rename(temporary, path);
}

PlainLandmarkModel load_plain_model(const std::string& path) {
  if (!std::filesystem::is_regular_file(path)) throw InputError("plain landmark network '" + path + "' not found");
  Reader r(path, read_file(path));
  char magic[sizeof kMagic];
  r.raw(magic, sizeof magic);
  if (std::memcmp(magic, kMagic, sizeof kMagic) != 0) r.fail();
  PlainLandmarkModel model;
  model.source_hash = r.u64();
  model.stage1 = read_net(r);
  model.stage2 = read_net(r);
  model.local = read_net(r);
  if (!r.done() || model.stage1.width == 0 || model.stage1.inputs != kStage1Inputs || model.stage1.outputs != kStage1Outputs ||
      model.stage2.width == 0 || model.stage2.inputs != kStage2Inputs || model.stage2.outputs != kStage2Outputs ||
      (model.local.width > 0 && (model.local.inputs != kLocalInputs || model.local.outputs != kLocalOutputs)))
    r.fail();
  return model;
}

namespace {
/// The plain copy of `network_path`, when it is there and matches the archive.
std::optional<PlainLandmarkModel> matching_plain_model(const std::string& network_path) {
  const std::string plain = plain_weights_path(network_path);
  if (!std::filesystem::is_regular_file(plain) || !std::filesystem::is_regular_file(network_path)) return std::nullopt;
  PlainLandmarkModel model = load_plain_model(plain);
  if (model.source_hash != file_hash(network_path)) return std::nullopt;
  return model;
}
}  // namespace

std::unique_ptr<NetworkEngine> load_plain_engine(const std::string& network_path) {
  std::optional<PlainLandmarkModel> model = matching_plain_model(network_path);
  if (!model) return nullptr;
  return std::make_unique<PlainEngine>(std::move(*model));
}

bool has_plain_weights(const std::string& network_path) {
  // The header alone: the magic and the archive's hash.
  std::ifstream in(plain_weights_path(network_path), std::ios::binary);
  char magic[sizeof kMagic] = {};
  std::uint64_t hash = 0;
  if (!in.read(magic, sizeof magic) || !in.read(reinterpret_cast<char*>(&hash), sizeof hash)) return false;
  return std::memcmp(magic, kMagic, sizeof kMagic) == 0 && hash == file_hash(network_path);
}

std::unique_ptr<LandmarkStages> plain_stages(const PlainLandmarkModel& model) { return std::make_unique<PlainStages>(model); }

}  // namespace cleftplate
