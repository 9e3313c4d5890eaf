#include "sim/box2d_timer.h"

#include <box2d/b2_timer.h>
#include <dlfcn.h>

// The replacements (b2_timer.h declares them; Box2D's own read gettimeofday).
b2Timer::b2Timer() : m_start_sec(0), m_start_usec(0) {}

void b2Timer::Reset() {}

float b2Timer::GetMilliseconds() const { return 0.0f; }

namespace shark::sim {

bool box2d_timers_are_noops() {
  // Where the name resolves for the whole process (RTLD_DEFAULT searches the
  // executable first, as the dynamic linker does for libbox2d's PLT): in the
  // object that holds this function, or in libbox2d.
  void* const bound = dlsym(RTLD_DEFAULT, "_ZNK7b2Timer15GetMillisecondsEv");
  Dl_info at{}, here{};
  if (!bound || !dladdr(bound, &at) ||
      !dladdr(reinterpret_cast<void*>(&box2d_timers_are_noops), &here))
    return false;
  return at.dli_fbase == here.dli_fbase;
}

}  // namespace shark::sim
