#include "autonomy/control/mpc_transcription.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace shark::autonomy {

using namespace mpc;

namespace {

constexpr double kInf = 2e19;  // Ipopt treats |bound| >= 1e19 as none

// Derivatives over the kNl variables that enter nonlinearly.
using JacDer = Eigen::Matrix<double, kNl, 1>;
using JacAd = Eigen::AutoDiffScalar<JacDer>;

// Inequality rows of a node k >= 1, after the defects.
enum : int { kCorrUpper = 0, kCorrLower, kSlipUpper, kSlipLower, kNumIneq };

}  // namespace

MpcTranscription::MpcTranscription(const MpcProblemSettings& s) : s_(s), n_(s.horizon_steps) {
  if (n_ < 2) throw std::invalid_argument("mpc: horizon_steps must be >= 2");
  if (!(s_.step_s > 0.0)) throw std::invalid_argument("mpc: step_s must be > 0");
  kappa_.assign(n_ + 1, 0.0);
  eymax_.assign(n_ + 1, 1e3);
  eymin_.assign(n_ + 1, -1e3);
  vref_.assign(n_ + 1, 0.0);
  node_jac_.assign(static_cast<std::size_t>((n_ + 1) * kNf * kNin), 0.0);
  scratch_g_.assign(num_constraints(), 0.0);
  scratch_l_.assign(num_variables(), 0.0);
  scratch_u_.assign(num_variables(), 0.0);
  scratch_gl_.assign(num_constraints(), 0.0);
  scratch_gu_.assign(num_constraints(), 0.0);

  // Jacobian: defects of interval k, row i: column i and the node function's
  // dependencies, at node k and at node k+1.
  for (int k = 0; k < n_; ++k) {
    for (int i = 0; i < kNs; ++i) {
      for (int node = k; node <= k + 1; ++node) {
        for (int j = 0; j < kNin; ++j) {
          if (j != i && !kDeps[kNlpToModel[i]][kNlpToModel[j]]) continue;
          jac_rows_.push_back(k * kNs + i);
          jac_cols_.push_back(node * kNode + j);
        }
      }
    }
  }
  for (int k = 1; k <= n_; ++k) {
    const int row = n_ * kNs + (k - 1) * kNumIneq;
    const int base = k * kNode;
    for (int c = 0; c < 2; ++c) {
      jac_rows_.push_back(row + c), jac_cols_.push_back(base + nEy);
      jac_rows_.push_back(row + c), jac_cols_.push_back(base + nSlackCorridor);
    }
    for (int c = 0; c < 2; ++c) {
      for (int j = 0; j < kNin; ++j) {
        if (!kDeps[10 + c][kNlpToModel[j]]) continue;
        jac_rows_.push_back(row + kSlipUpper + c);
        jac_cols_.push_back(base + j);
      }
      jac_rows_.push_back(row + kSlipUpper + c);
      jac_cols_.push_back(base + nSlackSideslip);
    }
  }

  // Hessian block of one node: the nonlinear pairs, then cost diagonals.
  for (int a = 0; a < kNode; ++a) hess_diag_pos_[a] = -1;
  for (int p = 0; p < kNl; ++p) {
    for (int q = 0; q <= p; ++q) {
      hess_nl_pos_[p][q] = hess_nl_pos_[q][p] = static_cast<int>(hess_local_.size());
      hess_local_.push_back({kNonlinear[p], kNonlinear[q]});
      if (p == q) hess_diag_pos_[kNonlinear[p]] = hess_nl_pos_[p][p];
    }
  }
  for (int a : {nU, nAx, nEy, nEpsi, nSteerRate, nJerk, nSlackCorridor, nSlackSideslip}) {
    if (hess_diag_pos_[a] >= 0) continue;
    hess_diag_pos_[a] = static_cast<int>(hess_local_.size());
    hess_local_.push_back({a, a});
  }
  for (int k = 0; k <= n_; ++k) {
    for (const auto& rc : hess_local_) {
      hess_rows_.push_back(k * kNode + rc[0]);
      hess_cols_.push_back(k * kNode + rc[1]);
    }
  }
}

void MpcTranscription::set_node(int k, double kappa, double ey_max_m, double ey_min_m,
                                double v_ref_mps) {
  kappa_[k] = kappa;
  eymax_[k] = ey_max_m;
  eymin_[k] = ey_min_m;
  vref_[k] = v_ref_mps;
}

void MpcTranscription::bounds(double* x_l, double* x_u, double* g_l, double* g_u) const {
  const double u0 = xi0_[kU];
  const double ax0 = xi0_[kAx];
  for (int k = 0; k <= n_; ++k) {
    double* l = x_l + k * kNode;
    double* u = x_u + k * kNode;
    for (int j = 0; j < kNode; ++j) l[j] = -kInf, u[j] = kInf;
    l[nSteerRate] = -s_.max_steer_rate_radps, u[nSteerRate] = s_.max_steer_rate_radps;
    l[nJerk] = -s_.max_jerk_mps3, u[nJerk] = s_.max_jerk_mps3;
    if (k == 0) {
      for (int j = 0; j < kNs; ++j) l[j] = u[j] = xi0_[kNlpToModel[j]];
      l[nSlackCorridor] = u[nSlackCorridor] = 0.0;
      l[nSlackSideslip] = u[nSlackSideslip] = 0.0;
      continue;
    }
    l[nDelta] = -s_.max_steer_rad, u[nDelta] = s_.max_steer_rad;
    // A measured state outside eq. 22-23 widens the bound rather than making
    // the problem infeasible.
    l[nU] = std::min(s_.min_speed_mps, u0), u[nU] = std::max(s_.max_speed_mps, u0);
    l[nAx] = std::min(s_.min_accel_mps2, ax0), u[nAx] = std::max(s_.max_accel_mps2, ax0);
    l[nSlackCorridor] = 0.0;
    l[nSlackSideslip] = 0.0;
  }
  for (int r = 0; r < n_ * kNs; ++r) g_l[r] = g_u[r] = 0.0;
  for (int k = 1; k <= n_; ++k) {
    const int row = n_ * kNs + (k - 1) * kNumIneq;
    g_l[row + kCorrUpper] = -kInf, g_u[row + kCorrUpper] = eymax_[k] - s_.comfort_distance_m;
    g_l[row + kCorrLower] = eymin_[k] + s_.comfort_distance_m, g_u[row + kCorrLower] = kInf;
    g_l[row + kSlipUpper] = -kInf, g_u[row + kSlipUpper] = 0.0;
    g_l[row + kSlipLower] = 0.0, g_u[row + kSlipLower] = kInf;
  }
}

double MpcTranscription::objective(const double* w) const {
  const double h = s_.step_s;
  double f = 0.0;
  for (int k = 0; k <= n_; ++k) {
    const double* x = w + k * kNode;
    f += s_.weight_steer_change * (h * x[nSteerRate]) * (h * x[nSteerRate]) +
         s_.weight_jerk * x[nJerk] * x[nJerk];
    if (k == 0) continue;
    const double du = x[nU] - vref_[k];
    const double sc = x[nSlackCorridor], ss = x[nSlackSideslip];
    f += s_.weight_lateral_error * x[nEy] * x[nEy] + s_.weight_heading_error * x[nEpsi] * x[nEpsi] +
         s_.weight_speed * du * du + s_.weight_accel * x[nAx] * x[nAx] +
         s_.weight_slack_linear * (sc + ss) + s_.weight_slack_quadratic * (sc * sc + ss * ss);
  }
  return f;
}

void MpcTranscription::gradient(const double* w, double* grad) const {
  const double h = s_.step_s;
  for (int k = 0; k <= n_; ++k) {
    const double* x = w + k * kNode;
    double* gr = grad + k * kNode;
    for (int j = 0; j < kNode; ++j) gr[j] = 0.0;
    gr[nSteerRate] = 2.0 * s_.weight_steer_change * h * h * x[nSteerRate];
    gr[nJerk] = 2.0 * s_.weight_jerk * x[nJerk];
    if (k == 0) continue;
    gr[nEy] = 2.0 * s_.weight_lateral_error * x[nEy];
    gr[nEpsi] = 2.0 * s_.weight_heading_error * x[nEpsi];
    gr[nU] = 2.0 * s_.weight_speed * (x[nU] - vref_[k]);
    gr[nAx] = 2.0 * s_.weight_accel * x[nAx];
    gr[nSlackCorridor] =
        s_.weight_slack_linear + 2.0 * s_.weight_slack_quadratic * x[nSlackCorridor];
    gr[nSlackSideslip] =
        s_.weight_slack_linear + 2.0 * s_.weight_slack_quadratic * x[nSlackSideslip];
  }
}

namespace {

// The model inputs of NLP node x (x, y, psi are not read by feedback_function).
template <class T>
void model_inputs(const double* x, T* in) {
  for (int j = 0; j < kNw; ++j) in[j] = T(0.0);
  for (int j = 0; j < kNin; ++j) in[kNlpToModel[j]] = T(x[j]);
}

}  // namespace

void MpcTranscription::constraints(const double* w, double* g) const {
  const double h = s_.step_s;
  double in[kNw], f_prev[kNf], f_next[kNf];
  model_inputs(w, in);
  feedback_function(s_.model, s_.alpha_rear_limit_rad, in, kappa_[0], f_prev);
  for (int k = 0; k < n_; ++k) {
    const double* a = w + k * kNode;
    const double* b = w + (k + 1) * kNode;
    model_inputs(b, in);
    feedback_function(s_.model, s_.alpha_rear_limit_rad, in, kappa_[k + 1], f_next);
    for (int i = 0; i < kNs; ++i) {
      const int m = kNlpToModel[i];
      g[k * kNs + i] = b[i] - a[i] - 0.5 * h * (f_prev[m] + f_next[m]);
    }
    const int row = n_ * kNs + k * kNumIneq;  // node k+1
    g[row + kCorrUpper] = b[nEy] - b[nSlackCorridor];
    g[row + kCorrLower] = b[nEy] + b[nSlackCorridor];
    g[row + kSlipUpper] = f_next[10] - b[nSlackSideslip];
    g[row + kSlipLower] = f_next[11] + b[nSlackSideslip];
    std::copy(f_next, f_next + kNf, f_prev);
  }
}

void MpcTranscription::jacobian_structure(int* rows, int* cols) const {
  std::copy(jac_rows_.begin(), jac_rows_.end(), rows);
  std::copy(jac_cols_.begin(), jac_cols_.end(), cols);
}

void MpcTranscription::node_jacobian(const double* wk, double kappa, double* jac) const {
  JacAd in[kNw], out[kNf];
  for (JacAd& o : out) o = JacAd(0.0);  // x', y', psi' are not computed
  model_inputs(wk, in);
  for (int p = 0; p < kNl; ++p) {
    const int j = kNonlinear[p];
    in[kNlpToModel[j]] = JacAd(wk[j], kNl, p);
  }
  feedback_function(s_.model, s_.alpha_rear_limit_rad, in, kappa, out);
  for (int i = 0; i < kNf * kNin; ++i) jac[i] = 0.0;
  for (int i = 0; i < kNf; ++i)
    for (int p = 0; p < kNl; ++p) jac[i * kNin + kNonlinear[p]] = out[i].derivatives()(p);
  // The linear rates: U' = a_x, delta' = steer rate, a_x' = jerk.
  jac[kU * kNin + nAx] = 1.0;
  jac[kDelta * kNin + nSteerRate] = 1.0;
  jac[kAx * kNin + nJerk] = 1.0;
}

void MpcTranscription::jacobian_values(const double* w, double* values) const {
  const double h = s_.step_s;
  for (int k = 0; k <= n_; ++k)
    node_jacobian(w + k * kNode, kappa_[k], node_jac_.data() + k * kNf * kNin);
  int p = 0;
  for (int k = 0; k < n_; ++k) {
    for (int i = 0; i < kNs; ++i) {
      const int m = kNlpToModel[i];
      for (int node = k; node <= k + 1; ++node) {
        const double* jac = node_jac_.data() + node * kNf * kNin;
        const double sign = node == k ? -1.0 : 1.0;
        for (int j = 0; j < kNin; ++j) {
          if (j != i && !kDeps[m][kNlpToModel[j]]) continue;
          values[p++] = (j == i ? sign : 0.0) - 0.5 * h * jac[m * kNin + j];
        }
      }
    }
  }
  for (int k = 1; k <= n_; ++k) {
    const double* jac = node_jac_.data() + k * kNf * kNin;
    values[p++] = 1.0, values[p++] = -1.0;  // corridor upper: e_y, slack
    values[p++] = 1.0, values[p++] = 1.0;   // corridor lower
    for (int c = 0; c < 2; ++c) {
      for (int j = 0; j < kNin; ++j) {
        if (!kDeps[10 + c][kNlpToModel[j]]) continue;
        values[p++] = jac[(10 + c) * kNin + j];
      }
      values[p++] = c == 0 ? -1.0 : 1.0;
    }
  }
}

void MpcTranscription::hessian_structure(int* rows, int* cols) const {
  std::copy(hess_rows_.begin(), hess_rows_.end(), rows);
  std::copy(hess_cols_.begin(), hess_cols_.end(), cols);
}

void MpcTranscription::hessian_values(const double* w, double obj_factor, const double* lambda,
                                      double* values) const {
  const double h = s_.step_s;
  const int block = static_cast<int>(hess_local_.size());
  for (int k = 0; k <= n_; ++k) {
    const double* x = w + k * kNode;
    // Multipliers of this node's outputs: the two defects it appears in and
    // its own sideslip rows.
    double mult[kNf] = {};
    for (int i = 0; i < kNs; ++i) {
      double& mi = mult[kNlpToModel[i]];
      if (k > 0) mi += -0.5 * h * lambda[(k - 1) * kNs + i];
      if (k < n_) mi += -0.5 * h * lambda[k * kNs + i];
    }
    if (k > 0) {
      const int row = n_ * kNs + (k - 1) * kNumIneq;
      mult[10] = lambda[row + kSlipUpper];
      mult[11] = lambda[row + kSlipLower];
    }
    using Jet = Jet2<kNl>;
    Jet in[kNw], out[kNf];
    for (int j = 0; j < kNin; ++j) in[kNlpToModel[j]] = Jet(x[j]);
    for (int p = 0; p < kNl; ++p)
      in[kNlpToModel[kNonlinear[p]]] = Jet::variable(x[kNonlinear[p]], p);
    feedback_function(s_.model, s_.alpha_rear_limit_rad, in, kappa_[k], out);
    // Only the nonlinear outputs have second derivatives.
    double phi[Jet::kH] = {};
    for (int i : {static_cast<int>(kV), static_cast<int>(kR), static_cast<int>(kEy), 10, 11})
      for (int a = 0; a < Jet::kH; ++a) phi[a] += mult[i] * out[i].h[a];
    double* v = values + k * block;
    for (int p = 0; p < kNl; ++p)
      for (int q = 0; q <= p; ++q) v[hess_nl_pos_[p][q]] = phi[p * (p + 1) / 2 + q];
    for (int a = kNl * (kNl + 1) / 2; a < block; ++a) v[a] = 0.0;  // cost-only diagonals
    v[hess_diag_pos_[nSteerRate]] += obj_factor * 2.0 * s_.weight_steer_change * h * h;
    v[hess_diag_pos_[nJerk]] += obj_factor * 2.0 * s_.weight_jerk;
    if (k == 0) continue;
    v[hess_diag_pos_[nEy]] += obj_factor * 2.0 * s_.weight_lateral_error;
    v[hess_diag_pos_[nEpsi]] += obj_factor * 2.0 * s_.weight_heading_error;
    v[hess_diag_pos_[nU]] += obj_factor * 2.0 * s_.weight_speed;
    v[hess_diag_pos_[nAx]] += obj_factor * 2.0 * s_.weight_accel;
    v[hess_diag_pos_[nSlackCorridor]] += obj_factor * 2.0 * s_.weight_slack_quadratic;
    v[hess_diag_pos_[nSlackSideslip]] += obj_factor * 2.0 * s_.weight_slack_quadratic;
  }
}

double MpcTranscription::max_violation(const double* w) const {
  bounds(scratch_l_.data(), scratch_u_.data(), scratch_gl_.data(), scratch_gu_.data());
  constraints(w, scratch_g_.data());
  double worst = 0.0;
  for (int j = 0; j < num_variables(); ++j) {
    if (!std::isfinite(w[j])) return INFINITY;
    worst = std::max({worst, scratch_l_[j] - w[j], w[j] - scratch_u_[j]});
  }
  for (int r = 0; r < num_constraints(); ++r) {
    if (!std::isfinite(scratch_g_[r])) return INFINITY;
    worst = std::max({worst, scratch_gl_[r] - scratch_g_[r], scratch_g_[r] - scratch_gu_[r]});
  }
  return worst;
}

void MpcTranscription::integrate_pose(const double* w, double* pose) const {
  const double h = s_.step_s;
  pose[0] = xi0_[kX], pose[1] = xi0_[kY], pose[2] = xi0_[kPsi];
  double in[kNw] = {}, f_prev[kNf], f_next[kNf];
  in[kPsi] = pose[2];
  in[kU] = w[nU], in[kV] = w[nV], in[kR] = w[nR];
  pose_rates(in, f_prev);
  for (int k = 0; k < n_; ++k) {
    const double* b = w + (k + 1) * kNode;
    double* p = pose + 3 * k;
    // psi first (its rate does not depend on the pose), then x and y.
    in[kPsi] = p[2] + 0.5 * h * (f_prev[kPsi] + b[nR]);
    in[kU] = b[nU], in[kV] = b[nV], in[kR] = b[nR];
    pose_rates(in, f_next);
    p[3] = p[0] + 0.5 * h * (f_prev[kX] + f_next[kX]);
    p[4] = p[1] + 0.5 * h * (f_prev[kY] + f_next[kY]);
    p[5] = in[kPsi];
    std::copy(f_next, f_next + kNf, f_prev);
  }
}

}  // namespace shark::autonomy
