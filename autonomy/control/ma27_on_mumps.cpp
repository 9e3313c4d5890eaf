#include "autonomy/control/ma27_on_mumps.h"

#include "autonomy/control/kkt_block_ldl.h"

#include <HSLLoader.h>
#include <dmumps_c.h>

#include <algorithm>
#include <limits>
#include <memory>
#include <mutex>
#include <vector>

// What the routines return, in MA27's terms (its specification, HSL 2013):
//  - MA27AD: INFO(1) = 0 or an error; INFO(5) / INFO(6) the real / integer
//    workspace Ipopt should allocate for MA27BD (we need NZ reals for the
//    values and 3 integers, the instance's tag); NSTEPS >= 1.
//  - MA27BD: A(1..NZ) holds the values on entry. INFO(1) = 0, -5 (singular,
//    MUMPS' -10), or another error; INFO(15) the number of negative
//    eigenvalues (MUMPS' INFOG(12)); MAXFRT >= 1. IW(1..3) are written with
//    the instance's tag for MA27CD.
//  - MA27CD: solves in place in RHS with the instance IW names.
// Ipopt keeps ICNTL/CNTL between calls and sets CNTL(1) (the pivot
// tolerance) before each MA27BD; it goes to MUMPS' CNTL(1).

namespace shark::autonomy {

namespace {

constexpr int kTag = 0x53484b4d;  // "SHKM"
constexpr std::size_t kMaxPatterns = 4;

struct Instance {
  DMUMPS_STRUC_C id{};
  std::vector<int> irn, jcn;  // the pattern (1-based); MUMPS points at these
  std::vector<double> a;      // the values of the last factorization
  int generation = 0;
  bool live = false;
  // The row blocks asked for at the analysis (empty: none), and whether the
  // pattern took them: the block-tridiagonal solver (kkt_block_ldl.h)
  // instead of MUMPS.
  std::vector<int> asked;
  bool structured = false;
  KktBlockLdl blocks;
  Instance() = default;
  Instance(const Instance&) = delete;
  Instance& operator=(const Instance&) = delete;
  ~Instance() { end(); }
  void end() {
    if (!live) return;
    if (!structured) {
      id.job = -2;
      dmumps_c(&id);
    }
    asked.clear();
    structured = false;
    blocks = KktBlockLdl{};
    live = false;
  }
  int rows() const { return structured ? blocks.size() : id.n; }
  // The same pattern, analysed for the same request (the same blocks, or none).
  bool same(int n, int nz, const int* r, const int* c, const std::vector<int>* want) const {
    if (!live || rows() != n || static_cast<int>(irn.size()) != nz ||
        !std::equal(irn.begin(), irn.end(), r) || !std::equal(jcn.begin(), jcn.end(), c))
      return false;
    return want ? asked == *want : asked.empty();
  }
};

struct Cache {
  std::vector<std::unique_ptr<Instance>> slots;
  std::size_t next_evict = 0;
  int generations = 0;
  Ma27OnMumpsStats stats;
};
thread_local Cache cache;
thread_local const std::vector<int>* block_hint = nullptr;

// The instance for this pattern, analysed (a new one, or the oldest reused);
// nullptr if MUMPS fails. `slot` is its index.
Instance* instance_for(int n, int nz, const int* irn, const int* jcn, int& slot) {
  const std::vector<int>* want =
      block_hint && static_cast<int>(block_hint->size()) == n ? block_hint : nullptr;
  for (std::size_t i = 0; i < cache.slots.size(); ++i)
    if (cache.slots[i]->same(n, nz, irn, jcn, want)) {
      slot = static_cast<int>(i);
      return cache.slots[i].get();
    }
  std::size_t i = cache.slots.size();
  if (i < kMaxPatterns) {
    cache.slots.push_back(std::make_unique<Instance>());
  } else {
    i = cache.next_evict;
    cache.next_evict = (cache.next_evict + 1) % kMaxPatterns;
    cache.slots[i]->end();
  }
  Instance& s = *cache.slots[i];
  s.irn.assign(irn, irn + nz);
  s.jcn.assign(jcn, jcn + nz);
  s.asked = want ? *want : std::vector<int>{};
  if (want && s.blocks.analyse(n, nz, irn, jcn, *want)) {
    s.structured = true;
    s.live = true;
    s.generation = ++cache.generations;
    ++cache.stats.analyses;
    ++cache.stats.block_analyses;
    slot = static_cast<int>(i);
    return &s;
  }
  s.id = DMUMPS_STRUC_C{};
  s.id.job = -1;
  s.id.par = 1;                 // the host works (sequential MUMPS)
  s.id.sym = 2;                 // symmetric indefinite
  s.id.comm_fortran = -987654;  // MUMPS' USE_COMM_WORLD
  dmumps_c(&s.id);
  if (s.id.info[0] < 0) return nullptr;
  s.live = true;
  s.id.icntl[0] = -1;  // no error messages (errors come back as INFO)
  s.id.icntl[1] = 0;
  s.id.icntl[2] = 0;
  s.id.icntl[3] = 0;
  s.id.icntl[5] = 7;  // permuting and scaling: automatic (Ipopt's default)
  s.id.icntl[6] = kMumpsPivotOrder;
  s.id.icntl[7] = 77;  // scaling: automatic (Ipopt's default)
  s.id.icntl[9] = 0;   // no iterative refinement (Ipopt refines)
  s.id.icntl[12] = 1;  // no ScaLAPACK on the root: an exact inertia
  s.id.icntl[13] = kMumpsMemPercent;
  s.a.assign(static_cast<std::size_t>(nz), 0.0);
  s.id.n = n;
  s.id.nz = nz;
  s.id.irn = s.irn.data();
  s.id.jcn = s.jcn.data();
  s.id.a = s.a.data();
  s.id.job = 1;
  dmumps_c(&s.id);
  if (s.id.info[0] < 0) {
    s.end();
    return nullptr;
  }
  s.generation = ++cache.generations;
  ++cache.stats.analyses;
  slot = static_cast<int>(i);
  return &s;
}

Instance* tagged(const int* iw) {
  if (iw[1] != kTag || iw[0] < 0 || static_cast<std::size_t>(iw[0]) >= cache.slots.size())
    return nullptr;
  Instance* s = cache.slots[static_cast<std::size_t>(iw[0])].get();
  return s->live && s->generation == iw[2] ? s : nullptr;
}

extern "C" {

void shark_ma27id(ipfint* icntl, double* cntl) {
  std::fill(icntl, icntl + 30, 0);
  std::fill(cntl, cntl + 5, 0.0);
  cntl[0] = 0.1;  // MA27's default pivot tolerance; Ipopt sets its own
}

void shark_ma27ad(ipfint* n, ipfint* nz, const ipfint* irn, const ipfint* icn, ipfint* /*iw*/,
                  ipfint* /*liw*/, ipfint* /*ikeep*/, ipfint* /*iw1*/, ipfint* nsteps,
                  ipfint* /*iflag*/, ipfint* /*icntl*/, double* /*cntl*/, ipfint* info,
                  double* ops) {
  std::fill(info, info + 20, 0);
  *ops = 0.0;
  *nsteps = 1;
  int slot = -1;
  if (*n < 1 || *nz < 0 || !instance_for(*n, *nz, irn, icn, slot)) {
    info[0] = -1;
    return;
  }
  info[4] = std::max(*nz, 1);  // reals MA27BD needs: the values
  info[5] = 3;                 // integers: the tag
}

void shark_ma27bd(ipfint* n, ipfint* nz, const ipfint* irn, const ipfint* icn, double* a,
                  ipfint* la, ipfint* iw, ipfint* liw, ipfint* /*ikeep*/, ipfint* /*nsteps*/,
                  ipfint* maxfrt, ipfint* /*iw1*/, ipfint* /*icntl*/, double* cntl, ipfint* info) {
  std::fill(info, info + 20, 0);
  *maxfrt = 1;
  if (*liw < 3) {
    info[0] = -3;
    info[1] = 3;
    return;
  }
  if (*la < *nz) {
    info[0] = -4;
    info[1] = *nz;
    return;
  }
  int slot = -1;
  Instance* s = instance_for(*n, *nz, irn, icn, slot);
  iw[0] = -1;
  iw[1] = 0;
  iw[2] = 0;
  if (!s) {
    info[0] = -1;
    return;
  }
  if (s->structured) {
    ++cache.stats.factorizations;
    ++cache.stats.block_factorizations;
    if (s->blocks.factorize(a) != KktBlockLdl::Status::Ok) {
      info[0] = -5;  // singular: Ipopt perturbs the system and tries again
      return;
    }
    info[14] = s->blocks.negative_eigenvalues();
    iw[0] = slot;
    iw[1] = kTag;
    iw[2] = s->generation;
    return;
  }
  std::copy(a, a + *nz, s->a.begin());
  s->id.cntl[0] = cntl[0];
  s->id.job = 2;
  dmumps_c(&s->id);
  for (int tries = 0; tries < 20 && (s->id.info[0] == -8 || s->id.info[0] == -9); ++tries) {
    s->id.icntl[13] *= 2;  // more workspace, as Ipopt's MUMPS interface does
    dmumps_c(&s->id);
  }
  ++cache.stats.factorizations;
  const int err = s->id.info[0];
  if (err == -10) {
    info[0] = -5;  // numerically singular
    return;
  }
  if (err < 0) {
    info[0] = -1;
    info[1] = err;
    return;
  }
  info[14] = s->id.infog[11];  // negative pivots = negative eigenvalues
  iw[0] = slot;
  iw[1] = kTag;
  iw[2] = s->generation;
}

void shark_ma27cd(ipfint* n, double* /*a*/, ipfint* /*la*/, ipfint* iw, ipfint* /*liw*/,
                  double* /*w*/, ipfint* /*maxfrt*/, double* rhs, ipfint* /*iw1*/,
                  ipfint* /*nsteps*/, ipfint* /*icntl*/, double* /*cntl*/) {
  Instance* s = tagged(iw);
  if (!s || s->rows() != *n) {
    // No factorization to solve with (cannot happen through Ipopt): a NaN
    // solution makes Ipopt reject the step instead of taking a wrong one.
    std::fill(rhs, rhs + *n, std::numeric_limits<double>::quiet_NaN());
    return;
  }
  if (s->structured) {
    s->blocks.solve(rhs);
    ++cache.stats.solves;
    return;
  }
  s->id.rhs = rhs;
  s->id.job = 3;
  dmumps_c(&s->id);
  ++cache.stats.solves;
  if (s->id.info[0] < 0) std::fill(rhs, rhs + *n, std::numeric_limits<double>::quiet_NaN());
}

}  // extern "C"

}  // namespace

void install_ma27_on_mumps() {
  static std::once_flag once;
  std::call_once(once, [] { LSL_setMA27(shark_ma27ad, shark_ma27bd, shark_ma27cd, shark_ma27id); });
}

Ma27OnMumpsStats ma27_on_mumps_stats() { return cache.stats; }

void set_kkt_blocks(const std::vector<int>* block_of_row) { block_hint = block_of_row; }

}  // namespace shark::autonomy
