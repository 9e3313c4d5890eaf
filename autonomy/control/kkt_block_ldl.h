// A symmetric indefinite solver for block-tridiagonal KKT systems: the MPC's
// interior-point systems, eliminated block by block from the last one, each
// block factorized densely with Bunch-Kaufman pivoting.
//
// Why: MUMPS solves the MPC's 782-row KKT system in ~0.5 ms a factorization,
// nearly all of it per-call set-up at this size; the system is an optimal
// control problem's, whose rows fall into one block per node (the node's
// variables, its inequalities' slacks and multipliers, and the multipliers
// of the defect that ends at it), coupled only to the previous node's block.
// A static pivot order over the whole matrix is unstable (session 19: L's
// entries reached 1e13 when a slack's tiny barrier term was a pivot), so
// the pivoting stays, inside each block, where a slack and its multiplier
// sit together and Bunch-Kaufman pairs them as a 2x2 pivot when it must.
//
// Method: K's blocks 0..B-1 in the caller's order, K(b, b') = 0 for
// |b - b'| > 1. From b = B-1 down to 1: factorize the block,
//   P D_b P^T = L Dd L^T (Bunch-Kaufman, Golub & Van Loan, Matrix
//   Computations, 4th ed., sec. 4.4.4; Bunch & Kaufman, Math. Comp. 31, 1977),
// and update the previous block with its Schur complement,
//   D_{b-1} <- D_{b-1} - C_b^T D_b^{-1} C_b,   C_b = K(b, b-1),
// restricted to the rows of b and columns of b-1 that C_b touches. The
// inertia of K is the sum of the blocks' (Sylvester's law of inertia), which
// is what an interior-point method checks. Solves run the same recursion
// forward and back. A pivot that is exactly zero (or not finite) reports
// the matrix singular.
#pragma once

#include <cstdint>
#include <vector>

namespace shark::autonomy {

class KktBlockLdl {
 public:
  // The pattern: n rows, nz entries (irn, jcn) 1-based as MA27 takes them
  // (either triangle, duplicates summed), block_of_row[i] the block of row
  // i (0-based rows, blocks 0..max). False (and nothing kept) when an entry
  // couples blocks more than one apart or the arguments do not fit.
  bool analyse(int n, int nz, const int* irn, const int* jcn, const std::vector<int>& block_of_row);
  bool analysed() const { return n_ > 0; }

  enum class Status { Ok, Singular };
  // Factorizes the values a[0..nz) of the analysed pattern.
  Status factorize(const double* a);
  int negative_eigenvalues() const { return negatives_; }
  // Solves K x = rhs in place (after an Ok factorization).
  void solve(double* rhs) const;

  int size() const { return n_; }
  int blocks() const { return static_cast<int>(blocks_.size()); }

 private:
  // One dense block and its factors.
  struct Block {
    std::vector<int> rows;  // global rows, ascending
    int m = 0;              // rows.size()
    // Symmetric values (m x m, both triangles) before factorization; then,
    // column-major (a[j * m + i] for i >= j), L (unit lower, strictly below
    // the diagonal) and the pivots' D in the diagonal (and the sub-diagonal
    // of a 2x2 pivot).
    std::vector<double> a;
    std::vector<int> perm;          // factor row i is block row perm[i]
    std::vector<std::uint8_t> two;  // two[i]: rows i, i+1 form a 2x2 pivot (set on i)
    // The coupling to the previous block, C = K(this, previous), on the rows
    // cr (local to this block) and columns cc (local to the previous one):
    // c is cr.size() x cc.size(), row-major.
    std::vector<int> cr, cc;
    std::vector<double> c;
  };
  // Where entry e of the pattern goes: block, then offsets into a (or c).
  struct Target {
    int block;
    int p, q;  // a[p] (and a[q] when q >= 0, the mirrored entry); or c[p] when cross
    bool cross;
  };

  bool factor_block(Block& b);
  void block_solve(const Block& b, double* x) const;  // x local, in place
  static void forward(const Block& b, double* y, int from);
  static void divide(const Block& b, double* y);
  static void backward(const Block& b, double* y);

  int n_ = 0, nz_ = 0;
  std::vector<Block> blocks_;
  std::vector<Target> targets_;
  int negatives_ = 0;
  bool factored_ = false;
  std::vector<int> offset_;               // block b's rows at xr_[offset_[b]..)
  std::vector<double> m_rr_, t_, w_, v_;  // factorize's Schur complement products
  std::vector<int> inv_perm_;
  mutable std::vector<double> work_, work2_, xr_;
};

}  // namespace shark::autonomy
