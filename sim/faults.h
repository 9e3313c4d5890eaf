// Sensor faults, set per sensor and time window in the scenario. A channel
// sits between a simulated sensor and the stack and changes what arrives.
#pragma once

#include <cstdint>
#include <limits>
#include <vector>

namespace shark::sim {

enum class FaultKind : std::uint8_t {
  Off,          // nothing arrives
  Frozen,       // the last good message is repeated (same values, new stamps)
  NoiseScaled,  // the sensor's noise is multiplied by `factor`
  Delayed,      // messages arrive `delay_s` later than measured
  RateReduced,  // only every `factor`-th message arrives (factor >= 1, rounded)
  BadValues,    // the values are NaN
  Jump,         // GNSS multipath: position offset by (jump_east_m, jump_north_m)
};
const char* to_string(FaultKind k);

struct FaultWindow {
  FaultKind kind = FaultKind::Off;
  double start_s = 0.0;
  double end_s = std::numeric_limits<double>::infinity();  // inf: stays until the end
  double factor = 1.0;       // NoiseScaled: noise multiplier; RateReduced: keep 1 in N
  double delay_s = 0.0;      // Delayed
  double jump_east_m = 0.0;  // Jump
  double jump_north_m = 0.0;
  bool active(double t) const { return t >= start_s && t < end_s; }
};

// The fault windows of one sensor.
struct FaultSchedule {
  std::vector<FaultWindow> windows;
  // The first window active at t of the given kind, or nullptr.
  const FaultWindow* active(double t, FaultKind kind) const {
    for (const auto& w : windows)
      if (w.kind == kind && w.active(t)) return &w;
    return nullptr;
  }
  double noise_scale(double t) const {
    double s = 1.0;
    for (const auto& w : windows)
      if (w.kind == FaultKind::NoiseScaled && w.active(t)) s *= w.factor;
    return s;
  }
};

}  // namespace shark::sim
