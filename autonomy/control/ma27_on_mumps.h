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
//
// The MPC's systems go instead to the block-tridiagonal solver of
// kkt_block_ldl.h when the caller names each row's block (set_kkt_blocks
// below) and the pattern fits those blocks; the pivot tolerance does not
// apply to it (it pivots by Bunch-Kaufman within each block).
#pragma once

#include <vector>

namespace shark::autonomy {

// MUMPS' ordering (ICNTL(7), 6 = QAMD) and workspace margin (ICNTL(14), %),
// here and for Ipopt's own MUMPS interface (mpc.cpp's mumps_* options):
// QAMD saved ~15 % of a solve against the automatic choice; 50 % instead of
// Ipopt's 1000 % saved the bigger block's allocation (docs/mpc.md).
inline constexpr int kMumpsPivotOrder = 6;
inline constexpr int kMumpsMemPercent = 50;

// Hands the routines to Ipopt (the first call; later calls do nothing).
void install_ma27_on_mumps();

// Counters of the calling thread, for tests and benchmarks.
struct Ma27OnMumpsStats {
  long analyses = 0, factorizations = 0, solves = 0;
  long block_analyses = 0, block_factorizations = 0;  // of them on KktBlockLdl
};

// The calling thread's KKT systems of n = block_of_row->size() rows go to
// the block-tridiagonal solver (kkt_block_ldl.h) with these row blocks,
// when their pattern fits (no entry between blocks more than one apart;
// otherwise MUMPS); nullptr: all on MUMPS. The vector must outlive the
// solves. Rows are in the order of Ipopt's augmented system: x (free
// variables), s (inequality slacks), y_c, y_d.
void set_kkt_blocks(const std::vector<int>* block_of_row);
Ma27OnMumpsStats ma27_on_mumps_stats();

}  // namespace shark::autonomy
