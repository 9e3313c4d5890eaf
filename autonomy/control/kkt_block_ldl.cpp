#include "autonomy/control/kkt_block_ldl.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>

namespace shark::autonomy {

namespace {

// Bunch-Kaufman's alpha = (1 + sqrt(17)) / 8: it bounds the growth of a 1x1
// against a 2x2 step alike.
const double kAlpha = (1.0 + std::sqrt(17.0)) / 8.0;

}  // namespace

bool KktBlockLdl::analyse(int n, int nz, const int* irn, const int* jcn,
                          const std::vector<int>& block_of_row) {
  n_ = 0;
  factored_ = false;
  blocks_.clear();
  targets_.clear();
  if (n < 1 || nz < 0 || static_cast<int>(block_of_row.size()) != n) return false;
  int nb = 0;
  for (const int b : block_of_row) {
    if (b < 0) return false;
    nb = std::max(nb, b + 1);
  }
  std::vector<Block> blocks(static_cast<std::size_t>(nb));
  std::vector<int> local(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    Block& b = blocks[static_cast<std::size_t>(block_of_row[i])];
    local[i] = b.m++;
    b.rows.push_back(i);
  }
  for (const Block& b : blocks)
    if (b.m == 0) return false;
  // First pass: the coupled rows and columns of each block.
  std::vector<std::vector<int>> cr_of(blocks.size()), cc_of(blocks.size());
  for (int e = 0; e < nz; ++e) {
    const int i = irn[e] - 1, j = jcn[e] - 1;
    if (i < 0 || j < 0 || i >= n || j >= n) return false;
    const int bi = block_of_row[i], bj = block_of_row[j];
    if (std::abs(bi - bj) > 1) return false;
    if (bi == bj) continue;
    const int hi = bi > bj ? i : j, lo = bi > bj ? j : i;
    const auto b = static_cast<std::size_t>(std::max(bi, bj));
    cr_of[b].push_back(local[hi]);
    cc_of[b].push_back(local[lo]);
  }
  for (std::size_t b = 0; b < blocks.size(); ++b) {
    auto uniq = [](std::vector<int>& v) {
      std::sort(v.begin(), v.end());
      v.erase(std::unique(v.begin(), v.end()), v.end());
    };
    uniq(cr_of[b]);
    uniq(cc_of[b]);
    blocks[b].cr = cr_of[b];
    blocks[b].cc = cc_of[b];
    blocks[b].c.assign(blocks[b].cr.size() * blocks[b].cc.size(), 0.0);
    const auto m = static_cast<std::size_t>(blocks[b].m);
    blocks[b].a.assign(m * m, 0.0);
    blocks[b].perm.assign(m, 0);
    blocks[b].two.assign(m, 0);
  }
  // Second pass: where each entry's value goes.
  targets_.resize(static_cast<std::size_t>(nz));
  for (int e = 0; e < nz; ++e) {
    const int i = irn[e] - 1, j = jcn[e] - 1;
    const int bi = block_of_row[i], bj = block_of_row[j];
    Target& t = targets_[static_cast<std::size_t>(e)];
    if (bi == bj) {
      const int m = blocks[static_cast<std::size_t>(bi)].m;
      t = {bi, local[i] * m + local[j], i == j ? -1 : local[j] * m + local[i], false};
    } else {
      const int hi = bi > bj ? i : j, lo = bi > bj ? j : i;
      const int b = std::max(bi, bj);
      const Block& B = blocks[static_cast<std::size_t>(b)];
      const auto r = std::lower_bound(B.cr.begin(), B.cr.end(), local[hi]) - B.cr.begin();
      const auto c = std::lower_bound(B.cc.begin(), B.cc.end(), local[lo]) - B.cc.begin();
      t = {b, static_cast<int>(r * static_cast<std::ptrdiff_t>(B.cc.size()) + c), -1, true};
    }
  }
  blocks_ = std::move(blocks);
  n_ = n;
  nz_ = nz;
  int mmax = 0;
  offset_.assign(blocks_.size(), 0);
  for (std::size_t b = 0; b < blocks_.size(); ++b) {
    offset_[b] = b == 0 ? 0 : offset_[b - 1] + blocks_[b - 1].m;
    mmax = std::max(mmax, blocks_[b].m);
  }
  xr_.assign(static_cast<std::size_t>(n), 0.0);
  work_.assign(static_cast<std::size_t>(mmax), 0.0);
  work2_.assign(static_cast<std::size_t>(mmax), 0.0);
  return true;
}

// Bunch-Kaufman on the block's values in place (the lower triangle is read
// and written; the upper is stale afterwards). Counts the negative pivots
// into negatives_. False on an exactly zero (or non-finite) pivot.
bool KktBlockLdl::factor_block(Block& B) {
  const int m = B.m;
  double* A = B.a.data();
  // Column-major: column j's entries contiguous, as the elimination sweeps them.
  auto at = [&](int i, int j) -> double& { return A[j * m + i]; };  // i >= j: the lower triangle
  auto sym = [&](int i, int j) -> double& { return i >= j ? at(i, j) : at(j, i); };
  for (int i = 0; i < m; ++i) B.perm[i] = i;
  std::fill(B.two.begin(), B.two.end(), 0);
  // Swaps rows/columns p < q of the active part (from column k on) and the
  // finished columns' L rows, so that P A P^T = L D L^T keeps holding.
  auto interchange = [&](int k, int p, int q) {
    if (p == q) return;
    for (int j = 0; j < k; ++j) std::swap(at(p, j), at(q, j));  // L rows of finished columns
    std::swap(at(p, p), at(q, q));
    for (int j = k; j < p; ++j) std::swap(at(p, j), at(q, j));
    for (int i = p + 1; i < q; ++i) std::swap(at(i, p), at(q, i));
    for (int i = q + 1; i < m; ++i) std::swap(at(i, p), at(i, q));
    std::swap(B.perm[p], B.perm[q]);
  };
  int k = 0;
  while (k < m) {
    // The largest entry below the diagonal in column k.
    double lambda = 0.0;
    int r = k;
    for (int i = k + 1; i < m; ++i) {
      const double v = std::abs(at(i, k));
      if (v > lambda) lambda = v, r = i;
    }
    const double akk = std::abs(at(k, k));
    if (!std::isfinite(akk) || !std::isfinite(lambda)) return false;
    if (akk == 0.0 && lambda == 0.0) return false;  // a zero column: singular
    bool two_by_two = false;
    if (akk < kAlpha * lambda) {
      // The largest off-diagonal entry of row/column r in the active part.
      double sigma = 0.0;
      for (int j = k; j < m; ++j)
        if (j != r) sigma = std::max(sigma, std::abs(sym(r, j)));
      if (akk * sigma >= kAlpha * lambda * lambda) {
        // 1x1 on k as it is.
      } else if (std::abs(at(r, r)) >= kAlpha * sigma) {
        interchange(k, k, r);  // 1x1 on r
      } else {
        interchange(k, k + 1, r);  // 2x2 on k, r
        two_by_two = true;
      }
    }
    if (!two_by_two) {
      const double d = at(k, k);
      if (d == 0.0 || !std::isfinite(d)) return false;
      if (d < 0.0) ++negatives_;
      const double inv = 1.0 / d;
      // l_i = a_ik / d; a_ij -= l_i a_jk for the trailing lower triangle.
      for (int j = k + 1; j < m; ++j) {
        const double ajk = at(j, k);
        if (ajk == 0.0) continue;
        const double lj = ajk * inv;
        for (int i = j; i < m; ++i) at(i, j) -= at(i, k) * lj;
      }
      for (int i = k + 1; i < m; ++i) at(i, k) *= inv;
      k += 1;
    } else {
      const double a = at(k, k), b = at(k + 1, k), c = at(k + 1, k + 1);
      const double det = a * c - b * b;
      if (det == 0.0 || !std::isfinite(det)) return false;
      // Eigenvalue signs of [a b; b c]: det < 0 one of each, else the sign of a.
      negatives_ += det < 0.0 ? 1 : (a < 0.0 ? 2 : 0);
      B.two[k] = 1;
      const double ia = c / det, ib = -b / det, ic = a / det;  // the 2x2's inverse
      // [l_i1 l_i2] = [a_ik a_i,k+1] D^-1, the trailing part minus l D l^T.
      for (int j = k + 2; j < m; ++j) {
        const double x1 = at(j, k), x2 = at(j, k + 1);
        if (x1 == 0.0 && x2 == 0.0) continue;
        const double l1 = x1 * ia + x2 * ib, l2 = x1 * ib + x2 * ic;
        for (int i = j; i < m; ++i) at(i, j) -= at(i, k) * l1 + at(i, k + 1) * l2;
      }
      for (int i = k + 2; i < m; ++i) {
        const double x1 = at(i, k), x2 = at(i, k + 1);
        at(i, k) = x1 * ia + x2 * ib;
        at(i, k + 1) = x1 * ib + x2 * ic;
      }
      k += 2;
    }
  }
  return true;
}

// The three steps of a solve with a factorized block, P D P^T = L Dd L^T,
// on y in factor order: y <- L^-1 y (unit lower; the two columns of a 2x2
// pivot have no entry between them), y <- Dd^-1 y, y <- L^-T y. `from`:
// y's entries before it are zero.
void KktBlockLdl::forward(const Block& B, double* y, int from) {
  const int m = B.m;
  const double* L = B.a.data();
  // Start at the pivot that holds `from` (the first row of its 2x2, if any).
  int k = from > 0 && B.two[from - 1] ? from - 1 : from;
  for (; k < m; ++k) {
    const int w = B.two[k] ? 2 : 1;
    for (int c = k; c < k + w; ++c) {
      const double v = y[c];
      if (v == 0.0) continue;
      const double* lcol = L + c * m;
      for (int i = k + w; i < m; ++i) y[i] -= lcol[i] * v;
    }
    k += w - 1;
  }
}

void KktBlockLdl::divide(const Block& B, double* y) {
  const int m = B.m;
  const double* L = B.a.data();
  for (int k = 0; k < m; ++k) {
    if (B.two[k]) {
      const double a = L[k * m + k], b = L[k * m + k + 1], c = L[(k + 1) * m + k + 1];
      const double det = a * c - b * b;
      const double y1 = y[k], y2 = y[k + 1];
      y[k] = (c * y1 - b * y2) / det;
      y[k + 1] = (a * y2 - b * y1) / det;
      ++k;
    } else {
      y[k] /= L[k * m + k];
    }
  }
}

void KktBlockLdl::backward(const Block& B, double* y) {
  const int m = B.m;
  const double* L = B.a.data();
  for (int k = m - 1; k >= 0; --k) {
    const bool second = k > 0 && B.two[k - 1];
    const int first = second ? k - 1 : k;
    const int w = second ? 2 : 1;
    for (int c = first; c < first + w; ++c) {
      const double* lcol = L + c * m;
      double s = y[c];
      for (int i = first + w; i < m; ++i) s -= lcol[i] * y[i];
      y[c] = s;
    }
    k = first;
  }
}

// x <- D_b^{-1} x for a factorized block (x in the block's own row order).
void KktBlockLdl::block_solve(const Block& B, double* x) const {
  const int m = B.m;
  double* y = work2_.data();
  for (int i = 0; i < m; ++i) y[i] = x[B.perm[i]];
  forward(B, y, 0);
  divide(B, y);
  backward(B, y);
  for (int i = 0; i < m; ++i) x[B.perm[i]] = y[i];
}

KktBlockLdl::Status KktBlockLdl::factorize(const double* values) {
  factored_ = false;
  negatives_ = 0;
  for (Block& b : blocks_) {
    std::fill(b.a.begin(), b.a.end(), 0.0);
    std::fill(b.c.begin(), b.c.end(), 0.0);
  }
  for (int e = 0; e < nz_; ++e) {
    const Target& t = targets_[static_cast<std::size_t>(e)];
    Block& b = blocks_[static_cast<std::size_t>(t.block)];
    if (t.cross) {
      b.c[static_cast<std::size_t>(t.p)] += values[e];
    } else {
      b.a[static_cast<std::size_t>(t.p)] += values[e];
      if (t.q >= 0) b.a[static_cast<std::size_t>(t.q)] += values[e];
    }
  }
  std::vector<double>& m_rr = m_rr_;
  std::vector<double>& t = t_;
  for (int bi = static_cast<int>(blocks_.size()) - 1; bi >= 0; --bi) {
    Block& B = blocks_[static_cast<std::size_t>(bi)];
    if (!factor_block(B)) return Status::Singular;
    if (bi == 0 || B.cr.empty()) continue;
    // The previous block minus C^T D^-1 C on the coupled rows/columns:
    // M = (D^-1) restricted to cr x cr = W^T Dd^-1 W with W = L^-1 P E_cr,
    // one forward substitution per coupled row (from its factor position).
    const std::size_t nr = B.cr.size(), nc = B.cc.size();
    const auto m = static_cast<std::size_t>(B.m);
    std::vector<int>& at_factor = inv_perm_;
    at_factor.resize(m);
    for (std::size_t i = 0; i < m; ++i)
      at_factor[static_cast<std::size_t>(B.perm[i])] = static_cast<int>(i);
    w_.assign(nr * m, 0.0);
    v_.resize(nr * m);
    for (std::size_t s = 0; s < nr; ++s) {
      double* w = w_.data() + s * m;
      const int pos = at_factor[static_cast<std::size_t>(B.cr[s])];
      w[pos] = 1.0;
      forward(B, w, pos);
      double* v = v_.data() + s * m;
      std::copy(w, w + m, v);
      divide(B, v);
    }
    m_rr.resize(nr * nr);
    for (std::size_t r = 0; r < nr; ++r)
      for (std::size_t s = r; s < nr; ++s) {
        const double* wr = w_.data() + r * m;
        const double* vs = v_.data() + s * m;
        double acc = 0.0;
        for (std::size_t i = 0; i < m; ++i) acc += wr[i] * vs[i];
        m_rr[r * nr + s] = m_rr[s * nr + r] = acc;
      }
    Block& P = blocks_[static_cast<std::size_t>(bi - 1)];
    // T = M C (nr x nc), then P[cc, cc] -= C^T T.
    t.assign(nr * nc, 0.0);
    for (std::size_t r = 0; r < nr; ++r)
      for (std::size_t s = 0; s < nr; ++s) {
        const double mrs = m_rr[r * nr + s];
        if (mrs == 0.0) continue;
        for (std::size_t q = 0; q < nc; ++q) t[r * nc + q] += mrs * B.c[s * nc + q];
      }
    for (std::size_t p = 0; p < nc; ++p)
      for (std::size_t q = 0; q < nc; ++q) {
        double s = 0.0;
        for (std::size_t r = 0; r < nr; ++r) s += B.c[r * nc + p] * t[r * nc + q];
        P.a[static_cast<std::size_t>(B.cc[p]) * P.m + B.cc[q]] -= s;
      }
  }
  factored_ = true;
  return Status::Ok;
}

void KktBlockLdl::solve(double* rhs) const {
  if (!factored_) {
    std::fill(rhs, rhs + n_, std::numeric_limits<double>::quiet_NaN());
    return;
  }
  const int nb = static_cast<int>(blocks_.size());
  // The right-hand side by blocks (block b at offset_[b], in its row order).
  double* r = xr_.data();
  for (int bi = 0; bi < nb; ++bi) {
    const Block& B = blocks_[static_cast<std::size_t>(bi)];
    double* rb = r + offset_[bi];
    for (int i = 0; i < B.m; ++i) rb[i] = rhs[B.rows[i]];
  }
  // Forward: z_b = D_b^-1 r_b, r_{b-1} -= C_b^T z_b.
  for (int bi = nb - 1; bi >= 1; --bi) {
    const Block& B = blocks_[static_cast<std::size_t>(bi)];
    double* rb = r + offset_[bi];
    block_solve(B, rb);
    const std::size_t nr = B.cr.size(), nc = B.cc.size();
    double* prev = r + offset_[bi - 1];
    for (std::size_t q = 0; q < nc; ++q) {
      double s = 0.0;
      for (std::size_t k = 0; k < nr; ++k) s += B.c[k * nc + q] * rb[B.cr[k]];
      prev[B.cc[q]] -= s;
    }
  }
  block_solve(blocks_[0], r + offset_[0]);
  // Back: x_b = z_b - D_b^-1 C_b x_{b-1}.
  double* u = work_.data();
  for (int bi = 1; bi < nb; ++bi) {
    const Block& B = blocks_[static_cast<std::size_t>(bi)];
    const std::size_t nr = B.cr.size(), nc = B.cc.size();
    if (nr == 0) continue;
    std::fill(u, u + B.m, 0.0);
    const double* xp = r + offset_[bi - 1];
    for (std::size_t k = 0; k < nr; ++k) {
      double s = 0.0;
      for (std::size_t q = 0; q < nc; ++q) s += B.c[k * nc + q] * xp[B.cc[q]];
      u[B.cr[k]] = s;
    }
    block_solve(B, u);
    double* rb = r + offset_[bi];
    for (int i = 0; i < B.m; ++i) rb[i] -= u[i];
  }
  for (int bi = 0; bi < nb; ++bi) {
    const Block& B = blocks_[static_cast<std::size_t>(bi)];
    const double* rb = r + offset_[bi];
    for (int i = 0; i < B.m; ++i) rhs[B.rows[i]] = rb[i];
  }
}

}  // namespace shark::autonomy
