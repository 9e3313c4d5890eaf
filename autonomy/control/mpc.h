// The paper's MPC path-following controller (§II-E, eq. 18-28) on Ipopt.
//
// Each call: project the car onto the path (arc length s0, lateral error e_y,
// heading error e_psi; + = left of the path), predict the progress s_k of the
// horizon nodes from the warm-start guess's speeds, look up the curvature
// kappa(s_k) (circumcircle over +-curvature_stencil_m), the corridor widths
// and the reference speed there, and solve the NLP of mpc_transcription.h
// (model in mpc_model.h) with exact AD derivatives, warm-started from the
// previous solution shifted by one step (primal and dual).
//
// Actuation. Steering: the planned delta_f at steer_lead_s ahead (covers the
// actuator's delay, its lag and the command's hold). Longitudinal: the
// planned a_x averaged over the next step, turned into a force by force
// balance
//   F = M a_x + 0.5 rho CdA U|U| + c_rr (M g + 0.5 rho ClA U^2)
//       [+ F_yf sin delta - M V r   (cornering_feedforward)]
// The model's U' = a_x (eq. 18) is the net rate of U; in a corner the front
// tyre's lateral force leans back with the wheel and the body frame adds V r,
// which on the test field at 10.5 m/s costs ~0.2 m/s^2: without the last
// term the car settles ~0.3 m/s under the reference (measured, table2_a).
// then throttle = F / min(F_drive, eta P / max(U, 1)) for F >= 0, else
// brake = -F / F_brake (both clamped to 0..1): accel_to_pedals (mpc_model.h).
//
// Failure policy (a failed solve is a status, never an exception):
//   - success (Ipopt Solve_Succeeded or Solved_To_Acceptable_Level, finite, and
//     the plan's constraint violation <= max_violation): use the new plan.
//   - anything else (iteration cap, cpu-time cap, infeasible, restoration
//     failure, NaN): count a failure and keep driving on the previous good plan
//     shifted by the time elapsed since it was made, while it lasts.
//   - after reset_warm_start_after consecutive failures: the next solves start
//     cold (the warm start may be what is wrong).
//   - after fallback_after consecutive failures, or when no plan is left: steer
//     and drive with the own PurePursuit; the MPC keeps trying each step and
//     takes over again after recover_after consecutive successes.
//   - after emergency_after consecutive failures: request_emergency() latches
//     true (the stack turns it into AS Emergency); reset() clears it.
// Launch: from a standstill until the car first reaches engage_speed_mps the
// controller drives with its own PurePursuit and does not solve (launch_steps).
// The model's slip angles divide by the speed (mpc_model.h keeps them finite
// with u0), and a cold solve there took the 30-iteration cap: on the default
// scenario the solves at 0 and 0.3 m/s failed, ~45 ms each, and the car
// launched on the fallback all the same. At 1.3 m/s the cold solve took 20.
// No allocation in the solve loop once the path buffers have grown; Ipopt
// allocates internally. The solve time is not measured here (no wall clock in
// the simulation); max_cpu_time_s is Ipopt's own safety cap.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <vector>

#include "autonomy/control/mpc_transcription.h"
#include "autonomy/control/pure_pursuit.h"
#include "autonomy/io.h"

namespace shark::autonomy {

struct MpcConfig {
  // Model, bounds (eq. 21-27) and weights (eq. 28): see mpc_transcription.h.
  MpcProblemSettings problem;
  // kappa from the circle through points this far either side [m]
  double curvature_stencil_m = 1.5;
  // Steering command taken this far ahead in the plan [s]: what the car's
  // wheel angle lags a command by, so that it turns when the plan does: the
  // actuation delay (20 ms) + the steering's first-order lag (50 ms, the lag
  // behind a ramp) + half the command's hold at the 20 Hz control rate
  // (25 ms). At 50 ms (the lag alone) the wheel angle trailed the plan by
  // 45 ms, which in a direction change at 11 m/s (autocross_c's S, 12 m/s^2
  // each way) put the car 0.2-0.7 m wide of the second bend, at the tyres'
  // limit, and in trackdrive lap 4 it spun (2026-12-13).
  double steer_lead_s = 0.095;
  // The path's first metres and what lies behind it are replaced by the arc
  // through the path points at offset, offset + span and offset + 2 span:
  // a local path starts at the first cone pair ahead (the car up to a pair
  // spacing behind it) and its spline's first segment is the least reliable.
  // span 0: no arc (straight extension of the first segment).
  double start_arc_offset_m = 1.5;  // [m]
  double start_arc_span_m = 2.5;    // [m]
  double speed_preview_m = 1.0;     // where the profile is slow, the reference this far on [m]
  double preview_below_mps = 1.0;   // ... i.e. below this speed [m/s]
  // Ipopt
  int max_iterations = 30;  // iteration cap per solve
  // Ipopt's own clock: a safety cap only. Set well above any solve time so
  // the iteration cap decides, or runs would depend on the machine's load
  // (bench_mpc measures the real solve times).
  double max_cpu_time_s = 1.0;         // [s]
  double tolerance = 1e-4;             // Ipopt tol
  double acceptable_tolerance = 1e-3;  // Ipopt acceptable_tol
  double max_violation = 1e-3;         // largest constraint violation of a plan that is used
  bool warm_start = true;              // shifted previous primal and dual solution
  bool adaptive_mu = true;             // mu_strategy adaptive (bench_mpc: half the iterations)
  // mu_oracle for the adaptive strategy: LOQO's rule (Vanderbei & Shanno
  // 1999) instead of Ipopt's quality function, which needs extra linear
  // solves per iteration (bench_mpc: -15 % CPU per solve, 1.79 instead of
  // 1.58 iterations, the same closed loop).
  bool loqo_mu_oracle = true;
  // Ipopt's mu_min: the adaptive barrier rule may not aim below this.
  // Ipopt's default is min(1e-11, tol / (barrier_tol_factor + 1)) = 1e-11;
  // anything up to tol / 11 = 9e-6 still meets the tolerance. Aiming at
  // 1e-10 from a warm start asks the Newton step to take the inactive slacks
  // (s z ~ 1e-4) 99.9999 % of the way to zero, the fraction-to-the-boundary
  // rule (tau = 0.99) cuts the step to 0.99, 1 % of the residual is left and
  // a second iteration follows. With 1e-6: bench_mpc 1.36 instead of 1.74
  // iterations per solve, the same plans (BM_MpcPlanAgreement).
  double min_barrier = 1e-6;
  // Keep Ipopt's algorithm objects (and its MUMPS instance) from one solve
  // to the next (ReOptimizeTNLP) instead of building them anew per solve.
  bool reuse_solver = true;
  // KKT systems on MUMPS through Ipopt's MA27 interface (ma27_on_mumps.h),
  // which keeps MUMPS' analysis of the (unchanging) sparsity pattern from
  // solve to solve; false: Ipopt's own MUMPS interface, which analyses the
  // pattern again on every solve.
  bool cached_analysis = true;
  // With cached_analysis: the KKT systems on the block-tridiagonal solver
  // (kkt_block_ldl.h, one block per node) instead of MUMPS.
  bool kkt_blocks = true;
  bool cornering_feedforward = true;  // cornering resistance in the pedal force (above)
  // Launch on pure pursuit below this speed, once per reset (0: solve from
  // the start) [m/s]
  double engage_speed_mps = 1.5;
  // Failure policy (consecutive failed solves)
  int reset_warm_start_after = 3;
  int fallback_after = 5;
  int emergency_after = 20;
  int recover_after = 3;  // consecutive successes to leave the fallback
  PurePursuitConfig fallback;
};

enum class MpcStatus : std::uint8_t {
  NotRun,
  Solved,
  Acceptable,    // Ipopt's acceptable level
  IterationCap,  // max_iterations reached
  TimeCap,       // max_cpu_time_s reached
  Infeasible,    // locally infeasible or restoration failed
  Failed,        // any other solver failure, or a non-finite / violating plan
  BadInput,      // no usable path or non-finite state: braking
};
const char* to_string(MpcStatus s);

// One node of the plan, the time relative to when it was made.
struct MpcPlanPoint {
  double t_s = 0.0;
  double x_m = 0.0, y_m = 0.0, yaw_rad = 0.0;
  double vx_mps = 0.0, vy_mps = 0.0, yaw_rate_radps = 0.0;
  double steer_rad = 0.0, ax_mps2 = 0.0;
  double ey_m = 0.0, epsi_rad = 0.0;
  double steer_rate_radps = 0.0, jerk_mps3 = 0.0;
  double slack_corridor_m = 0.0, slack_sideslip_mps = 0.0;
  double s_m = 0.0, kappa_pm = 0.0;       // progress along the path and its curvature
  double ey_max_m = 0.0, ey_min_m = 0.0;  // corridor after d_s
  double v_ref_mps = 0.0;
};

// The bins of MpcDiagnostics::solves_by_iterations: a solve of n iterations
// falls in the first bin whose upper end is >= n (the last takes the rest).
struct IterationBin {
  int upto;           // largest iteration count of the bin
  const char* label;  // as reports print it
};
inline constexpr std::array<IterationBin, 6> kIterationBins = {
    {{1, "0-1"}, {2, "2"}, {3, "3"}, {6, "4-6"}, {15, "7-15"}, {1 << 30, "16+"}}};

struct MpcDiagnostics {
  MpcStatus status = MpcStatus::NotRun;  // of the last solve
  int iterations = 0;                    // of the last solve
  double objective = 0.0;
  double violation = 0.0;  // of the last solve's result
  std::uint64_t solves = 0;
  std::uint64_t failures = 0;  // failed solves in total
  std::uint64_t cap_hits = 0;  // iteration or time cap reached
  std::uint64_t total_iterations = 0;
  double iterations_per_solve() const {
    return solves ? static_cast<double>(total_iterations) / static_cast<double>(solves) : 0.0;
  }
  // Solves by Ipopt iterations, in the bins of kIterationBins.
  std::array<std::uint64_t, 6> solves_by_iterations{};
  int max_iterations_seen = 0;
  std::uint64_t shifted_plan_steps = 0;  // steps driven on a shifted old plan
  std::uint64_t fallback_steps = 0;      // steps driven by pure pursuit after failed solves
  std::uint64_t launch_steps = 0;        // steps driven by pure pursuit before engage_speed_mps
  std::uint64_t warm_resets = 0;
  int consecutive_failures = 0;
  bool used_shifted_plan = false;                // this step
  bool fallen_back = false;                      // pure pursuit in command
  bool request_emergency = false;                // latched
  double ey_m = 0.0, epsi_rad = 0.0, s_m = 0.0;  // the car's projection this step
};

class MpcController {
 public:
  explicit MpcController(const MpcConfig& cfg);  // throws std::invalid_argument on bad config
  ~MpcController();
  MpcController(const MpcController&) = delete;
  // Whether Ipopt reads its clocks through ipopt_clock.h's replacement.
  bool cheap_ipopt_clock() const;
  MpcController& operator=(const MpcController&) = delete;

  // path in the world frame with corridor widths, speeds per point; dt since
  // the last call (the plan is shifted by round(dt / step)).
  ControlCommand control(const VehicleStateEstimate& state, const std::vector<PathPoint>& path,
                         const std::vector<double>& speeds, double dt_s);
  void reset();

  // Changes Ipopt's caps from the next solve on (tests, or a stack that adapts).
  void set_solver_caps(int max_iterations, double max_cpu_time_s);

  const MpcDiagnostics& diagnostics() const { return diag_; }
  bool fallen_back() const { return diag_.fallen_back; }
  bool request_emergency() const { return diag_.request_emergency; }
  // The plan in use (the last good one) and how many steps old it is.
  const std::vector<MpcPlanPoint>& plan() const { return plan_; }
  int plan_age_steps() const { return plan_age_; }
  double last_target_speed_mps() const { return last_target_speed_mps_; }
  const MpcConfig& config() const { return cfg_; }

 private:
  struct Solver;
  bool prepare_path(const std::vector<PathPoint>& path, const std::vector<double>& speeds);
  void project(double x, double y, double& s, double& ey, double& heading) const;
  void fit_start_arc();
  void project_on_start_arc(double x, double y, double& s, double& ey, double& heading) const;
  void sample(double s, double& kappa, double& wl, double& wr, double& v, double& x, double& y,
              double& heading) const;
  void build_guess(const VehicleStateEstimate& st, int shift);
  ControlCommand command_from_plan(const VehicleStateEstimate& st, double t_in_plan) const;

  MpcConfig cfg_;
  MpcTranscription nlp_;
  std::unique_ptr<Solver> solver_;
  PurePursuit pp_;
  // Path buffers (grow, never shrink).
  const std::vector<PathPoint>* path_ = nullptr;
  const std::vector<double>* speeds_ = nullptr;
  std::vector<double> ps_, pheading_, pkappa_;
  // The start arc (fit_start_arc): anchor at arc length arc_s_, its position,
  // heading and curvature.
  bool arc_valid_ = false;
  double arc_s_ = 0.0, arc_x_ = 0.0, arc_y_ = 0.0, arc_heading_ = 0.0, arc_kappa_ = 0.0;
  // Warm start (the last iterate) and the last good plan.
  std::vector<double> w_, zl_, zu_, lam_;
  std::vector<double> w_prev_, zl_prev_, zu_prev_, lam_prev_;
  bool have_prev_ = false;
  bool cold_next_ = true;
  bool launching_ = true;  // engage_speed_mps not reached since the reset
  std::vector<MpcPlanPoint> plan_;
  std::vector<double> pose_;  // x, y, psi of the plan's nodes (integrate_pose)
  bool have_plan_ = false;
  int plan_age_ = 0;
  int consecutive_success_ = 0;
  double last_ax_cmd_ = 0.0;  // acceleration being applied: a_x of node 0
  double last_target_speed_mps_ = 0.0;
  MpcDiagnostics diag_;
};

}  // namespace shark::autonomy
