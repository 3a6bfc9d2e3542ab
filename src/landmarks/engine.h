#pragma once
// The boundary between the project and the landmark network's libtorch side. libtorch and the
// libraries it pulls in take about 0.8 s to load and start on the reference machine, on every
// command that links them; so the command line does not. The network's libtorch side is a module
// (libcleftplate_network.so, beside the executable) that is loaded the first time a command needs
// the network, in the background, while the scan is read and its operators are computed. The tests
// and benchmarks link the same code in directly. This header is free of torch.
#include "landmarks/landmarker.h"
#include "landmarks/training.h"

#include <memory>
#include <string>

namespace cleftplate {

/// A loaded network, on the module's side.
class NetworkEngine {
public:
  virtual ~NetworkEngine() = default;
  virtual bool has_local_stage() const = 0;
  /// The full prediction on computed operators (LandmarkNetwork::predict and ::complete).
  /// `scan_locator`: the scan's, when built already (else built inside).
  virtual LandmarkPrediction run(const NetworkOperators& operators, const Mesh* scan, const Landmarks* known,
                                 const SurfaceLocator* scan_locator) const = 0;
  virtual void refine(const Mesh& scan, const CleftDiagnosis& diagnosis, LandmarkPrediction& prediction,
                      const SurfaceLocator* scan_locator) const = 0;
};

/// Raised with every change to this table or to the types it passes.
inline constexpr int kNetworkModuleVersion = 3;

/// What the module offers.
struct NetworkModule {
  int version;
  std::unique_ptr<NetworkEngine> (*load)(const std::string& path);  // throws InputError for a bad file
  TrainingSummary (*train)(const TrainingOptions& options);
  void (*convert_mirrored)(const std::string& from, const std::string& to);
  void (*export_plain)(const std::string& from, const std::string& to);  // plain_network.h
  void (*single_threaded_kernels)();  // one thread inside torch's operations
};

/// The module's side of train_landmark_network.
TrainingSummary run_training(const TrainingOptions& options);

/// Starts loading the module in the background (once; nothing to do where it is linked in).
void preload_network_module();
/// The module, loaded: waits for a load under way. Throws InputError when it cannot be loaded.
const NetworkModule& network_module();

}  // namespace cleftplate

/// The module's one entry point.
extern "C" const cleftplate::NetworkModule* cleftplate_network_module();
