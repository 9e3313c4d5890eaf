#include "sim/box2d_timer.h"

#include <box2d/b2_timer.h>

#include "common/interposition.h"

// The replacements (b2_timer.h declares them; Box2D's own read gettimeofday).
b2Timer::b2Timer() : m_start_sec(0), m_start_usec(0) {}

void b2Timer::Reset() {}

float b2Timer::GetMilliseconds() const { return 0.0f; }

namespace shark::sim {

bool box2d_timers_are_noops() {
  return bound_in_object_of("_ZNK7b2Timer15GetMillisecondsEv",
                            reinterpret_cast<const void*>(&box2d_timers_are_noops));
}

}  // namespace shark::sim
