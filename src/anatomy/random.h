#pragma once
// A seeded random source whose sequence is the same on every platform: std::mt19937_64 is
// specified exactly, the standard distributions are not, so the distributions are written here.
#include <cmath>
#include <cstdint>
#include <random>

namespace cleftplate {

class Random {
public:
  explicit Random(std::uint64_t seed) : engine_(seed) {}
  /// Uniform in [0, 1).
  double uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  /// Standard normal (Box–Muller).
  double normal() {
    const double u = 1.0 - uniform(), v = uniform();
    return std::sqrt(-2.0 * std::log(u)) * std::cos(2.0 * M_PI * v);
  }
  double normal(double mean, double sigma) { return mean + sigma * normal(); }
  /// An integer in [lo, hi].
  int integer(int lo, int hi) { return lo + static_cast<int>(uniform() * (hi - lo + 1)); }
  bool chance(double p) { return uniform() < p; }
  /// An independent stream derived from this one (for sub-models that must not shift each other).
  std::uint64_t fork() { return engine_(); }

private:
  std::mt19937_64 engine_;
};

}  // namespace cleftplate
