// The MPC's optimal control problem as an NLP, without any solver types (the
// Ipopt adapter lives in mpc.cpp), so tests can check it directly.
//
// Transcription: direct collocation with the trapezoidal rule on N intervals of
// h (Betts, Practical Methods for Optimal Control, 2nd ed., sec. 4.6), inputs
// piecewise linear, defects
//   xi_{k+1} - xi_k - h/2 (f(w_k, kappa_k) + f(w_{k+1}, kappa_{k+1})) = 0.
// Trapezoidal collocation is A-stable, which matters here: the lateral and
// yaw modes of the brush-tyre car have time constants of ~3-30 ms at
// 10-1 m/s, far below h = 50 ms, where explicit RK4 would diverge.
//
// Reformulation: the NLP holds only the states that feed back. x, y and psi
// of eq. 18 appear in no cost term, no constraint and no other state's rate
// (mpc_model.h), and their trapezoidal defects
//   psi_{k+1} = psi_k + h/2 (r_k + r_{k+1})
//   x_{k+1} = x_k + h/2 (U_k cos psi_k - V_k sin psi_k + U_{k+1} cos psi_{k+1} - V_{k+1} sin
//   psi_{k+1}) (y likewise with U sin psi + V cos psi)
// can always be met, one node after the other, once the other states are
// known. So the NLP over the 7 other states has the same solution in those
// states as the NLP over all 10, and integrate_pose() recovers x, y, psi of
// that solution exactly by the same rule (nothing is approximated). It saves
// 3 of 10 defects per interval (30 % of the KKT system's rows) and takes psi
// out of the Hessian. Nodes k = 0..N each hold
//   w_k = [U, V, r, delta_f, a_x, e_y, e_psi, steer rate, jerk, s_corr, s_slip].
//
// Bounds: node 0 states fixed to the measured state; for k >= 1 eq. 21-23
// (delta_f, U, a_x); eq. 24-25 on the inputs of every node; slacks >= 0.
// Inequalities per node k >= 1 (eq. 27 and 26, soft):
//   e_y - s_corr <= e_y,max^k - d_s,    e_y + s_corr >= e_y,min^k + d_s
//   V - l_r r - lim U_eff - s_slip <= 0, V - l_r r + lim U_eff + s_slip >= 0
// Cost (eq. 28 plus speed tracking). The steering change of eq. 28,
// delta_k - delta_{k-1}, is h times the steering rate over the step, so it is
// penalised as (h sr_k)^2, which keeps the cost separable per node:
//   sum_k W_u (h sr_k)^2 + W_j jerk_k^2 + [k >= 1] (W_ey e_y^2 + W_epsi e_psi^2
//        + W_v (U - v_ref^k)^2 + W_a a_x^2 + W_s1 (s_c + s_s) + W_s2 (s_c^2 + s_s^2))
// Derivatives: the node function is differentiated by Eigen AutoDiff over
// the 5 variables that enter it nonlinearly (U, V, r, delta_f, e_psi), with a
// fixed 5-wide derivative vector (Jacobian; the 3 linear rates a_x, steer
// rate and jerk have the constant derivative 1) and second-order forward AD
// over the same 5 (Jet2, mpc_model.h) for the Hessian of lambda^T g at each
// node (bench_mpc: a third of the nested 5x5 AutoDiff's time, the same
// values to rounding); the cost is quadratic
// plus linear, its derivatives are written out. The sparsity is per node and
// fixed.
#pragma once

#include <array>
#include <vector>

#include "autonomy/control/mpc_model.h"

namespace shark::autonomy {

namespace mpc {
// One node of the NLP.
enum : int {
  nU = 0,
  nV,
  nR,
  nDelta,
  nAx,
  nEy,
  nEpsi,
  nSteerRate,
  nJerk,
  nSlackCorridor,
  nSlackSideslip,
};
constexpr int kNs = 7;     // NLP states per node (the model's states but x, y, psi)
constexpr int kNin = 9;    // NLP states + the two inputs (model inputs the NLP holds)
constexpr int kNode = 11;  // NLP variables per node
// NLP index -> model index (mpc_model.h) for the first kNin variables.
constexpr int kNlpToModel[kNin] = {kU, kV, kR, kDelta, kAx, kEy, kEpsi, kSteerRate, kJerk};
// Variables that enter the node function nonlinearly (NLP indices).
constexpr int kNl = 5;
constexpr int kNonlinear[kNl] = {nU, nV, nR, nDelta, nEpsi};
}  // namespace mpc

struct MpcProblemSettings {
  int horizon_steps = 30;  // N
  double step_s = 0.05;    // h [s]
  MpcVehicleModel model;
  double max_steer_rad = 0.45;             // eq. 21 (symmetric)
  double min_speed_mps = 0.0;              // eq. 22
  double max_speed_mps = 30.0;             // eq. 22
  double min_accel_mps2 = -8.0;            // eq. 23
  double max_accel_mps2 = 5.0;             // eq. 23
  double max_steer_rate_radps = 2.0;       // eq. 24 (symmetric)
  double max_jerk_mps3 = 40.0;             // eq. 25 (symmetric)
  double alpha_rear_limit_rad = 0.08;      // eq. 26
  double comfort_distance_m = 1.0;         // d_s of eq. 27 [m]
  double weight_steer_change = 200.0;      // W_u on (delta_k - delta_{k-1})^2 [1/rad^2]
  double weight_jerk = 2e-4;               // [s^6/m^2]
  double weight_lateral_error = 20.0;      // W_ey [1/m^2]
  double weight_heading_error = 10.0;      // W_epsi [1/rad^2]
  double weight_speed = 1.0;               // speed tracking [s^2/m^2]
  double weight_accel = 0.01;              // [s^4/m^2]
  double weight_slack_linear = 200.0;      // W_sh, linear (exact penalty) [1/m]
  double weight_slack_quadratic = 2000.0;  // W_sh, quadratic [1/m^2]
};

class MpcTranscription {
 public:
  explicit MpcTranscription(const MpcProblemSettings& s);

  int horizon() const { return n_; }
  int num_variables() const { return (n_ + 1) * mpc::kNode; }
  int num_constraints() const { return n_ * mpc::kNs + 4 * n_; }
  int num_jacobian_nonzeros() const { return static_cast<int>(jac_rows_.size()); }
  int num_hessian_nonzeros() const { return static_cast<int>(hess_rows_.size()); }
  const MpcProblemSettings& settings() const { return s_; }

  // Per-solve data: the measured state (node 0, all 10 states in the model's
  // order of mpc_model.h) and, per node, the path
  // curvature, the corridor (e_y limits before d_s) and the reference speed.
  void set_initial_state(const std::array<double, mpc::kNx>& xi0) { xi0_ = xi0; }
  void set_node(int k, double kappa, double ey_max_m, double ey_min_m, double v_ref_mps);
  double kappa(int k) const { return kappa_[k]; }
  double ey_max(int k) const { return eymax_[k]; }
  double ey_min(int k) const { return eymin_[k]; }
  double v_ref(int k) const { return vref_[k]; }

  void bounds(double* x_l, double* x_u, double* g_l, double* g_u) const;
  double objective(const double* w) const;
  void gradient(const double* w, double* grad) const;
  void constraints(const double* w, double* g) const;
  // Triplets (row, col); the Hessian's lower triangle (row >= col).
  void jacobian_structure(int* rows, int* cols) const;
  void jacobian_values(const double* w, double* values) const;
  void hessian_structure(int* rows, int* cols) const;
  void hessian_values(const double* w, double obj_factor, const double* lambda,
                      double* values) const;
  // Largest violation of bounds and constraints at w.
  double max_violation(const double* w) const;
  // x, y, psi at nodes 0..N of the solution w (see the reformulation above):
  // pose[3 k + 0..2] = x_k, y_k, psi_k, from the initial state's pose.
  void integrate_pose(const double* w, double* pose) const;

 private:
  // The node function's Jacobian at NLP node wk: kNf x kNin row-major, in
  // model outputs x NLP variables.
  void node_jacobian(const double* wk, double kappa, double* jac) const;

  MpcProblemSettings s_;
  int n_;
  std::array<double, mpc::kNx> xi0_{};
  std::vector<double> kappa_, eymax_, eymin_, vref_;
  std::vector<int> jac_rows_, jac_cols_;
  std::vector<int> hess_rows_, hess_cols_;
  // Per-node Hessian layout: local (row, col) pairs and the position of each
  // nonlinear pair and each cost diagonal within the node's block.
  std::vector<std::array<int, 2>> hess_local_;
  int hess_nl_pos_[mpc::kNl][mpc::kNl] = {};
  int hess_diag_pos_[mpc::kNode] = {};
  mutable std::vector<double> node_jac_;  // (N+1) x kNf x kNw scratch
  mutable std::vector<double> scratch_g_, scratch_l_, scratch_u_, scratch_gl_, scratch_gu_;
};

}  // namespace shark::autonomy
