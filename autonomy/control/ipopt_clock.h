// Ipopt 3.11's clocks, Ipopt::CpuTime() and Ipopt::SysTime(), replaced by
// ones that read the kernel at most once a millisecond.
//
// Why: Ipopt 3.11 times some 25 of its own tasks in every iteration (its
// TimedTask, for the timing statistics that print_timing_statistics prints),
// each start and end reading both clocks through getrusage(2): about 100
// system calls an iteration, which 3.11 has no option to turn off (3.14's
// timing_statistics does). On the development VM a system call costs
// ~1.3 us, and the calls were ~15 % of the MPC's time (bench_mpc). The
// statistics are never printed here; the one reading that matters is the
// convergence check's against max_cpu_time, a safety cap of a second.
//
// How: libipopt calls both functions through its PLT, so the definitions in
// ipopt_clock.cpp, linked into the executable and exported to its dynamic
// symbol table, take their place for the whole process (ELF symbol
// interposition). They return the process' user and system CPU time of the
// last getrusage reading, re-read when more than a millisecond of monotonic
// time has passed; in between the user time goes on with the monotonic
// clock, never backwards. So Ipopt's CPU time is the real one to within a
// millisecond, and its cap works as before.
#pragma once

namespace shark::autonomy {

// True once the replacement is what Ipopt calls (the dynamic linker bound
// libipopt's calls to it); mpc.cpp calls this, which also links it in.
bool ipopt_clock_interposed();

}  // namespace shark::autonomy
