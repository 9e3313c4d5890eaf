#include "sim/faults.h"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace shark::sim {

namespace {
constexpr FaultKind kAllKinds[] = {
    FaultKind::Off,         FaultKind::Frozen,    FaultKind::NoiseScaled, FaultKind::Delayed,
    FaultKind::RateReduced, FaultKind::BadValues, FaultKind::Jump};
}  // namespace

const char* to_string(FaultKind k) {
  switch (k) {
    case FaultKind::Off:
      return "off";
    case FaultKind::Frozen:
      return "frozen";
    case FaultKind::NoiseScaled:
      return "noise_scaled";
    case FaultKind::Delayed:
      return "delayed";
    case FaultKind::RateReduced:
      return "rate_reduced";
    case FaultKind::BadValues:
      return "bad_values";
    case FaultKind::Jump:
      return "jump";
  }
  return "?";
}

FaultKind fault_kind_from_string(const std::string& name) {
  for (FaultKind k : kAllKinds)
    if (name == to_string(k)) return k;
  std::ostringstream msg;
  msg << "unknown fault kind '" << name << "' (expected one of:";
  for (FaultKind k : kAllKinds) msg << ' ' << to_string(k);
  msg << ')';
  throw std::invalid_argument(msg.str());
}

void validate(const FaultSchedule& faults, const char* sensor, bool allow_jump) {
  for (std::size_t i = 0; i < faults.windows.size(); ++i) {
    const FaultWindow& w = faults.windows[i];
    auto fail = [&](const std::string& what) {
      std::ostringstream msg;
      msg << sensor << " fault window " << i << " (" << to_string(w.kind) << "): " << what;
      throw std::invalid_argument(msg.str());
    };
    if (!std::isfinite(w.start_s) || std::isnan(w.end_s)) fail("start_s/end_s must be numbers");
    if (w.end_s < w.start_s) fail("end_s is before start_s");
    switch (w.kind) {
      case FaultKind::NoiseScaled:
        if (!std::isfinite(w.factor) || w.factor < 0.0) fail("factor must be >= 0");
        break;
      case FaultKind::RateReduced:
        if (!std::isfinite(w.factor) || w.factor < 1.0) fail("factor must be >= 1 (keep 1 in N)");
        break;
      case FaultKind::Delayed:
        if (!std::isfinite(w.delay_s) || w.delay_s < 0.0) fail("delay_s must be >= 0");
        break;
      case FaultKind::Jump:
        if (!allow_jump) fail("jump applies to GNSS only");
        if (!std::isfinite(w.jump_east_m) || !std::isfinite(w.jump_north_m))
          fail("jump_east_m/jump_north_m must be finite");
        break;
      case FaultKind::Off:
      case FaultKind::Frozen:
      case FaultKind::BadValues:
        break;
    }
  }
}

}  // namespace shark::sim
