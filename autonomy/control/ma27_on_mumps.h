// MA27's interface, as Ipopt's HSL loader calls it, on MUMPS, with MUMPS'
// symbolic analysis kept while the matrix's sparsity pattern stays the same.
//
// Why: Ipopt 3.11 builds its algorithm, and with it a new MUMPS instance
// that analyses the KKT matrix afresh, on every OptimizeTNLP and
// ReOptimizeTNLP. The MPC solves the same pattern 20 times a second, and the
// analysis (with MUMPS' set-up) was ~0.6 ms of a ~3.4 ms solve. Ipopt can
// call MA27 through function pointers (LSL_setMA27, Debian's Ipopt has the
// HSL loader); these routines take that role and keep one MUMPS instance,
// analysed once, per pattern (per thread). Ipopt drives them as it drives
// MA27: `linear_solver ma27`, `linear_system_scaling none` (MUMPS scales),
// the pivot tolerance in CNTL(1), the inertia in INFO(15).
#pragma once

namespace shark::autonomy {

struct Ma27OnMumpsOptions {
  int permuting_scaling = 7;  // MUMPS ICNTL(6)
  int pivot_order = 6;        // ICNTL(7): QAMD
  int scaling = 77;           // ICNTL(8)
  int mem_percent = 50;       // ICNTL(14)
};

// Hands the routines to Ipopt (once per process; later calls only update
// the options, which apply to patterns analysed after the call).
void install_ma27_on_mumps(const Ma27OnMumpsOptions& options = {});

// Counters of the calling thread, for tests and benchmarks.
struct Ma27OnMumpsStats {
  long analyses = 0, factorizations = 0, solves = 0;
};
Ma27OnMumpsStats ma27_on_mumps_stats();

}  // namespace shark::autonomy
