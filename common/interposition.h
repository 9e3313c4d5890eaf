// Whether a library's function is served by our own definition: the check
// behind the ELF symbol interpositions (autonomy/control/ipopt_clock.h,
// sim/box2d_timer.h), which replace functions a shared library calls through
// its PLT with definitions linked into the executable.
#pragma once

#include <dlfcn.h>

namespace shark {

// True when `symbol` (a mangled name) resolves, for the whole process, to a
// definition in the object (executable or library) that holds `here`.
// RTLD_DEFAULT searches the executable first, as the dynamic linker does
// when it binds a library's PLT entry.
inline bool bound_in_object_of(const char* symbol, const void* here) {
  void* const bound = dlsym(RTLD_DEFAULT, symbol);
  Dl_info at{}, own{};
  if (!bound || !dladdr(bound, &at) || !dladdr(here, &own)) return false;
  return at.dli_fbase == own.dli_fbase;
}

}  // namespace shark
