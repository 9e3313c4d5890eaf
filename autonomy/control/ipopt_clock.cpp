#include "autonomy/control/ipopt_clock.h"

#include <sys/resource.h>
#include <coin/IpUtils.hpp>

#include <algorithm>
#include <ctime>

#include "common/interposition.h"

namespace {

constexpr double kRereadS = 1e-3;  // monotonic time between two getrusage readings [s]

struct Reading {
  double wall_s = -1e300;  // monotonic clock at the reading [s]
  double user_s = 0.0, sys_s = 0.0;
  double last_user_s = 0.0;  // the last user time returned (kept monotone)
};
thread_local Reading reading;

double monotonic_s() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);  // the vDSO: no system call
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

double seconds(const timeval& t) {
  return static_cast<double>(t.tv_sec) + 1e-6 * static_cast<double>(t.tv_usec);
}

// Re-reads the kernel's figures when the last reading is too old; returns
// the monotonic time now.
double refresh() {
  const double now = monotonic_s();
  if (now - reading.wall_s > kRereadS) {
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    reading.wall_s = now;
    reading.user_s = seconds(u.ru_utime);
    reading.sys_s = seconds(u.ru_stime);
  }
  return now;
}

}  // namespace

// The replacements (IpUtils.hpp declares them; Ipopt's own read
// getrusage's ru_utime and ru_stime on every call).
namespace Ipopt {

Number CpuTime() {
  const double now = refresh();
  const double t = std::max(reading.last_user_s, reading.user_s + (now - reading.wall_s));
  reading.last_user_s = t;
  return t;
}

Number SysTime() {
  refresh();
  return reading.sys_s;
}

}  // namespace Ipopt

namespace shark::autonomy {

bool ipopt_clock_interposed() {
  return bound_in_object_of("_ZN5Ipopt7CpuTimeEv", reinterpret_cast<const void*>(&Ipopt::CpuTime));
}

}  // namespace shark::autonomy
