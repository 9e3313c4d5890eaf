// The block-tridiagonal KKT solver against dense Eigen: solutions and
// inertia of interior-point-like systems, including the barrier terms'
// extreme scales, and the patterns and pivots it must refuse.
#include "autonomy/control/kkt_block_ldl.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <vector>

#include "common/rng.h"

namespace shark::autonomy {
namespace {

// A matrix in MA27's triplet form (1-based, lower triangle) with its dense twin.
struct Triplets {
  int n = 0;
  std::vector<int> irn, jcn;
  std::vector<double> a;
  Eigen::MatrixXd dense;
  void add(int i, int j, double v) {  // 0-based, any triangle
    if (i < j) std::swap(i, j);
    irn.push_back(i + 1);
    jcn.push_back(j + 1);
    a.push_back(v);
    dense(i, j) += v;
    if (i != j) dense(j, i) += v;
  }
};

// An optimal-control-like KKT system over `nodes` blocks: per node nv
// primal variables (an indefinite Hessian block plus barrier terms from
// 1e-6 to 1e9), ni inequalities with slack and multiplier rows (-I between
// them, a slack's barrier term Sigma_s), and per node after the first ns
// defect multipliers coupling it to the previous node. Rows are shuffled so
// that a block's rows are not contiguous (as in Ipopt's x, s, y_c, y_d order).
Triplets ocp_kkt(int nodes, int nv, int ni, int ns, Rng& rng, std::vector<int>& block_of) {
  struct Row {
    int node, kind, index;
  };
  std::vector<Row> rows;
  for (int k = 0; k < nodes; ++k) {
    for (int v = 0; v < nv; ++v) rows.push_back({k, 0, v});
    for (int i = 0; i < ni; ++i) rows.push_back({k, 1, i});  // slack
    for (int i = 0; i < ni; ++i) rows.push_back({k, 2, i});  // inequality multiplier
    if (k > 0)
      for (int i = 0; i < ns; ++i) rows.push_back({k, 3, i});  // defect multiplier
  }
  // Ipopt's order: all x, all s, all y_c, all y_d.
  std::vector<int> order;
  for (int kind : {0, 1, 3, 2})
    for (int r = 0; r < static_cast<int>(rows.size()); ++r)
      if (rows[r].kind == kind) order.push_back(r);
  std::vector<int> pos(rows.size());
  for (int p = 0; p < static_cast<int>(order.size()); ++p) pos[order[p]] = p;
  auto find = [&](int node, int kind, int index) {
    for (int r = 0; r < static_cast<int>(rows.size()); ++r)
      if (rows[r].node == node && rows[r].kind == kind && rows[r].index == index) return pos[r];
    return -1;
  };
  Triplets t;
  t.n = static_cast<int>(rows.size());
  t.dense = Eigen::MatrixXd::Zero(t.n, t.n);
  block_of.assign(t.n, 0);
  for (int r = 0; r < t.n; ++r) block_of[pos[r]] = rows[r].node;
  auto scale = [&] { return std::pow(10.0, rng.uniform(-6.0, 9.0)); };
  for (int k = 0; k < nodes; ++k) {
    for (int v = 0; v < nv; ++v) {
      t.add(find(k, 0, v), find(k, 0, v),
            rng.uniform(-1.0, 2.0) + (rng.uniform() < 0.3 ? scale() : 0.0));
      for (int w = 0; w < v; ++w)
        if (rng.uniform() < 0.4) t.add(find(k, 0, v), find(k, 0, w), rng.uniform(-1.0, 1.0));
    }
    for (int i = 0; i < ni; ++i) {
      const int s = find(k, 1, i), y = find(k, 2, i);
      t.add(s, s, scale());
      t.add(y, s, -1.0);
      for (int v = 0; v < nv; ++v)
        if (rng.uniform() < 0.3) t.add(y, find(k, 0, v), rng.uniform(-1.0, 1.0));
    }
    if (k > 0)
      for (int i = 0; i < ns; ++i) {
        const int y = find(k, 3, i);
        t.add(y, find(k, 0, i), 1.0);  // the defect's own state: full row rank
        for (int v = 0; v < nv; ++v) {
          if (rng.uniform() < 0.3) t.add(y, find(k, 0, v), rng.uniform(-0.2, 0.2));
          if (rng.uniform() < 0.5) t.add(y, find(k - 1, 0, v), rng.uniform(-1.5, 1.5));
        }
      }
  }
  return t;
}

int dense_negatives(const Eigen::MatrixXd& m) {
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(m);
  int neg = 0;
  for (int i = 0; i < m.rows(); ++i) neg += es.eigenvalues()(i) < 0.0;
  return neg;
}

TEST(KktBlockLdl, SolvesOcpSystemsWithTheirInertiaAcrossBarrierScales) {
  Rng rng(7);
  int checked = 0;
  for (int trial = 0; trial < 40; ++trial) {
    std::vector<int> block_of;
    const Triplets t = ocp_kkt(8, 6, 2, 4, rng, block_of);
    KktBlockLdl ldl;
    ASSERT_TRUE(
        ldl.analyse(t.n, static_cast<int>(t.a.size()), t.irn.data(), t.jcn.data(), block_of));
    EXPECT_EQ(ldl.blocks(), 8);
    ASSERT_EQ(ldl.factorize(t.a.data()), KktBlockLdl::Status::Ok) << trial;
    EXPECT_EQ(ldl.negative_eigenvalues(), dense_negatives(t.dense)) << trial;
    Eigen::VectorXd b(t.n);
    for (int i = 0; i < t.n; ++i) b(i) = rng.uniform(-1.0, 1.0);
    Eigen::VectorXd x = b;
    ldl.solve(x.data());
    // Backward error, relative to the matrix and the solution (the barrier
    // terms make the condition number huge; the residual stays small).
    const double resid = (t.dense * x - b).lpNorm<Eigen::Infinity>();
    const double scale = t.dense.lpNorm<Eigen::Infinity>() * x.lpNorm<Eigen::Infinity>() +
                         b.lpNorm<Eigen::Infinity>();
    EXPECT_LT(resid / scale, 1e-13) << trial;
    ++checked;
  }
  EXPECT_EQ(checked, 40);
}

TEST(KktBlockLdl, TwoByTwoPivotsForZeroDiagonals) {
  // [0 1; 1 0] and its like need a 2x2 pivot: inertia (1, 1), exact solve.
  Triplets t;
  t.n = 3;
  t.dense = Eigen::MatrixXd::Zero(3, 3);
  t.add(1, 0, 1.0);
  t.add(2, 2, -3.0);
  t.add(2, 0, 0.5);
  KktBlockLdl ldl;
  ASSERT_TRUE(ldl.analyse(3, 3, t.irn.data(), t.jcn.data(), {0, 0, 0}));
  ASSERT_EQ(ldl.factorize(t.a.data()), KktBlockLdl::Status::Ok);
  EXPECT_EQ(ldl.negative_eigenvalues(), dense_negatives(t.dense));
  Eigen::Vector3d x(1.0, 2.0, 3.0);
  const Eigen::Vector3d b = x;
  ldl.solve(x.data());
  EXPECT_LT((t.dense * x - b).norm(), 1e-14);
}

TEST(KktBlockLdl, RefusesFarCouplingsAndReportsSingularity) {
  // An entry between blocks 0 and 2: not block-tridiagonal.
  const std::vector<int> irn{1, 2, 3, 3}, jcn{1, 2, 3, 1};
  KktBlockLdl ldl;
  EXPECT_FALSE(ldl.analyse(3, 4, irn.data(), jcn.data(), {0, 1, 2}));
  EXPECT_FALSE(ldl.analysed());
  // Rows out of range, a block map of the wrong size, an empty block.
  const std::vector<int> bad_r{4}, bad_c{1};
  EXPECT_FALSE(ldl.analyse(3, 1, bad_r.data(), bad_c.data(), {0, 0, 0}));
  EXPECT_FALSE(ldl.analyse(3, 4, irn.data(), jcn.data(), {0, 0}));
  EXPECT_FALSE(ldl.analyse(3, 4, irn.data(), jcn.data(), {0, 2, 2}));
  // A zero row (row 2 has no entry): singular.
  const std::vector<int> r2{1, 3}, c2{1, 3};
  ASSERT_TRUE(ldl.analyse(3, 2, r2.data(), c2.data(), {0, 0, 1}));
  const std::vector<double> v{2.0, -1.0};
  EXPECT_EQ(ldl.factorize(v.data()), KktBlockLdl::Status::Singular);
  // The same pattern with a non-finite value: singular, not a wrong inertia.
  const std::vector<int> r3{1, 2, 3}, c3{1, 2, 3};
  ASSERT_TRUE(ldl.analyse(3, 3, r3.data(), c3.data(), {0, 0, 1}));
  const std::vector<double> nan_v{2.0, std::nan(""), 1.0};
  EXPECT_EQ(ldl.factorize(nan_v.data()), KktBlockLdl::Status::Singular);
  const std::vector<double> ok_v{2.0, -1.0, 1.0};
  ASSERT_EQ(ldl.factorize(ok_v.data()), KktBlockLdl::Status::Ok);
  EXPECT_EQ(ldl.negative_eigenvalues(), 1);
  std::vector<double> x{2.0, 3.0, 4.0};
  ldl.solve(x.data());
  EXPECT_DOUBLE_EQ(x[0], 1.0);
  EXPECT_DOUBLE_EQ(x[1], -3.0);
  EXPECT_DOUBLE_EQ(x[2], 4.0);
}

}  // namespace
}  // namespace shark::autonomy
