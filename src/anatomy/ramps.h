#pragma once
// The smooth ramps the jaw models are shaped with.
#include <algorithm>

namespace cleftplate {

inline double clamp01(double t) { return std::clamp(t, 0.0, 1.0); }

/// 0 below 0, 1 above 1, and the cubic 3t² − 2t³ between (zero slope at both ends).
inline double smoothstep(double t) {
  t = clamp01(t);
  return t * t * (3 - 2 * t);
}

}  // namespace cleftplate
