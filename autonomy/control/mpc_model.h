// The MPC's prediction model: the paper's 3-DoF vehicle (eq. 18) with brush
// (Fiala) lateral tyre forces and the slip angles of eq. 19-20, plus the
// rear-tyre sideslip limit of eq. 26. Written once as a template on the scalar
// type so the same code gives values (double), the exact Jacobian (first-order
// Eigen AutoDiff) and the exact Hessian (second-order forward AD, Jet2 below;
// nested AutoDiff gives the same, tests check one against the other).
//
// States xi = [x, y, psi, U, V, r, delta_f, a_x, e_y, e_psi], inputs
// u1 = [steer rate, jerk], auxiliary input u2 = kappa (path curvature):
//   x'     = U cos psi - V sin psi          y' = U sin psi + V cos psi
//   psi'   = r                              U' = a_x
//   V'     = (F_yf cos delta + F_yr) / M - U r
//   r'     = (l_f F_yf cos delta - l_r F_yr) / I_zz
//   delta' = steer rate                     a_x' = jerk
//   e_y'   = U sin e_psi + V cos e_psi      e_psi' = r - U kappa
// The paper writes e_y' = U e_psi + V (small angle) and y' with a sign typo;
// F_yf acts in the wheel frame, hence cos delta (0.9 at full lock).
// Slip angles (eq. 19-20) with U replaced by U_eff = sqrt(U^2 + u0^2) so the
// model stays finite and smooth at standstill (u0 = 0.5 m/s by default: 1 cm/s
// error at 10 m/s):
//   tan alpha_f = tan(atan((V + l_f r)/U_eff) - delta)
//               = (a cos delta - sin delta) / (cos delta + a sin delta),  a = (V + l_f r)/U_eff
//   tan alpha_r = (V - l_r r) / U_eff
// Brush tyre (Pacejka, Tire and Vehicle Dynamics, ch. 3.2; Hindiyeh & Gerdes
// 2014 eq. 4 with mu_s = mu): with t = tan alpha, F = mu F_z,
//   F_y = -C t + C^2/(3F) |t| t - C^3/(27 F^2) t^3   for |t| < 3F/C, else -F sgn t.
// The normal loads are static plus aero downforce 0.5 rho ClA U^2 (split by
// the aero balance); load transfer and the friction ellipse are left out.
// Eq. 26 as two smooth inequalities: |V - l_r r| <= alpha_r,lim U_eff.
// x, y and psi appear only in their own rates (x', y' read psi, U, V; psi'
// reads r): no other rate, no constraint and no cost term reads them. The
// NLP (mpc_transcription.h) therefore optimises the other seven states
// (feedback_function) and gets x, y, psi afterwards (pose_rates), which is
// exact, not an approximation.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <unsupported/Eigen/AutoDiff>

namespace shark::autonomy {

// The stack's own copy of the car's parameters (autonomy never includes sim/).
struct MpcVehicleModel {
  double mass_kg = 230.0;                          // M [kg]
  double yaw_inertia_kgm2 = 110.0;                 // I_zz [kg m^2]
  double wheelbase_m = 1.53;                       // [m]
  double cg_to_rear_m = 0.73;                      // l_r [m]; l_f = wheelbase - l_r = 0.80
  double cornering_stiffness_front_npr = 40000.0;  // C_f, axle [N/rad]
  double cornering_stiffness_rear_npr = 45000.0;   // C_r, axle [N/rad]
  double mu = 1.5;                                 // peak friction coefficient [-]
  double air_density_kgpm3 = 1.2;                  // [kg/m^3]
  double drag_area_m2 = 1.1;                       // Cd A [m^2]
  double downforce_area_m2 = 2.6;                  // Cl A [m^2]
  double aero_balance_front = 0.45;                // share of downforce on the front axle [-]
  double rolling_resistance = 0.015;               // [-]
  double max_drive_force_n = 3200.0;               // at the contact patch [N]
  double max_power_w = 80000.0;                    // [W]
  double drivetrain_efficiency = 0.9;              // [-]
  double max_brake_force_n = 5500.0;               // all wheels [N]
  double slip_speed_floor_mps = 0.5;               // u0 in U_eff = sqrt(U^2 + u0^2) [m/s]

  double lf() const { return wheelbase_m - cg_to_rear_m; }
};

namespace mpc {

// The model's states and inputs (w of node_function, kNw entries) and its
// outputs (state rates, then the two sideslip margins).
enum : int {
  kX = 0,
  kY,
  kPsi,
  kU,
  kV,
  kR,
  kDelta,
  kAx,
  kEy,
  kEpsi,
  kSteerRate,
  kJerk,
};
constexpr int kNx = 10;  // states
constexpr int kNw = 12;  // model inputs: states + controls
constexpr int kNf = 12;  // node function outputs: 10 state rates + 2 sideslip margins
// deps[i][j]: output i of the node function depends on model input j.
constexpr bool kDeps[kNf][kNw] = {
    //  x  y  psi U  V  r  del ax ey eps sr jk
    {0, 0, 1, 1, 1, 0, 0, 0, 0, 0, 0, 0},  // x'
    {0, 0, 1, 1, 1, 0, 0, 0, 0, 0, 0, 0},  // y'
    {0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0},  // psi'
    {0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0},  // U'
    {0, 0, 0, 1, 1, 1, 1, 0, 0, 0, 0, 0},  // V'
    {0, 0, 0, 1, 1, 1, 1, 0, 0, 0, 0, 0},  // r'
    {0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 0},  // delta'
    {0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1},  // a_x'
    {0, 0, 0, 1, 1, 0, 0, 0, 0, 1, 0, 0},  // e_y'
    {0, 0, 0, 1, 0, 1, 0, 0, 0, 0, 0, 0},  // e_psi'
    {0, 0, 0, 1, 1, 1, 0, 0, 0, 0, 0, 0},  // sideslip upper margin
    {0, 0, 0, 1, 1, 1, 0, 0, 0, 0, 0, 0},  // sideslip lower margin
};

// Second-order forward-mode AD over n variables (Griewank & Walther,
// Evaluating Derivatives, 2nd ed., 2008, ch. 13): the value, the gradient and
// the lower triangle of the Hessian, carried through every operation by the
// chain rule, exactly. Same results as nested first-order AutoDiff
// (AutoDiffScalar of AutoDiffScalar) at a fraction of the work: it keeps the
// n (n + 1) / 2 distinct second derivatives once instead of n^2 inner
// derivative vectors, and no expression temporaries.
//   (a b)_ij = a b_ij + b a_ij + a_i b_j + a_j b_i,
//   f(a)_ij = f'(a) a_ij + f''(a) a_i a_j.
template <int N>
struct Jet2 {
  static constexpr int kH = N * (N + 1) / 2;  // H(p, q), p >= q, at p (p + 1) / 2 + q
  double v = 0.0;
  double g[N] = {};
  double h[kH] = {};
  Jet2() = default;
  Jet2(double value) : v(value) {}  // NOLINT: a constant, as T(x) in the model
  static Jet2 variable(double value, int i) {
    Jet2 j(value);
    j.g[i] = 1.0;
    return j;
  }
};

template <int N>
Jet2<N> jet_unary(const Jet2<N>& a, double f, double f1, double f2) {
  Jet2<N> r(f);
  for (int i = 0; i < N; ++i) r.g[i] = f1 * a.g[i];
  for (int p = 0, k = 0; p < N; ++p)
    for (int q = 0; q <= p; ++q, ++k) r.h[k] = f1 * a.h[k] + f2 * a.g[p] * a.g[q];
  return r;
}
template <int N>
Jet2<N> operator+(const Jet2<N>& a, const Jet2<N>& b) {
  Jet2<N> r(a.v + b.v);
  for (int i = 0; i < N; ++i) r.g[i] = a.g[i] + b.g[i];
  for (int k = 0; k < Jet2<N>::kH; ++k) r.h[k] = a.h[k] + b.h[k];
  return r;
}
template <int N>
Jet2<N> operator-(const Jet2<N>& a, const Jet2<N>& b) {
  Jet2<N> r(a.v - b.v);
  for (int i = 0; i < N; ++i) r.g[i] = a.g[i] - b.g[i];
  for (int k = 0; k < Jet2<N>::kH; ++k) r.h[k] = a.h[k] - b.h[k];
  return r;
}
template <int N>
Jet2<N> operator-(const Jet2<N>& a) {
  return jet_unary(a, -a.v, -1.0, 0.0);
}
template <int N>
Jet2<N> operator*(double c, const Jet2<N>& a) {
  return jet_unary(a, c * a.v, c, 0.0);
}
template <int N>
Jet2<N> operator*(const Jet2<N>& a, double c) {
  return c * a;
}
template <int N>
Jet2<N> operator*(const Jet2<N>& a, const Jet2<N>& b) {
  Jet2<N> r(a.v * b.v);
  for (int i = 0; i < N; ++i) r.g[i] = a.v * b.g[i] + b.v * a.g[i];
  for (int p = 0, k = 0; p < N; ++p)
    for (int q = 0; q <= p; ++q, ++k)
      r.h[k] = a.v * b.h[k] + b.v * a.h[k] + a.g[p] * b.g[q] + a.g[q] * b.g[p];
  return r;
}
template <int N>
Jet2<N> operator/(const Jet2<N>& a, double c) {
  return (1.0 / c) * a;
}
template <int N>
Jet2<N> operator/(const Jet2<N>& a, const Jet2<N>& b) {
  const double inv = 1.0 / b.v;
  return a * jet_unary(b, inv, -inv * inv, 2.0 * inv * inv * inv);
}
template <int N>
Jet2<N> operator+(const Jet2<N>& a, double c) {
  Jet2<N> r = a;
  r.v += c;
  return r;
}
template <int N>
Jet2<N> operator+(double c, const Jet2<N>& a) {
  return a + c;
}
template <int N>
Jet2<N> operator-(const Jet2<N>& a, double c) {
  return a + (-c);
}
template <int N>
Jet2<N> operator-(double c, const Jet2<N>& a) {
  return (-a) + c;
}
template <int N>
Jet2<N> sin(const Jet2<N>& a) {
  const double s = std::sin(a.v), c = std::cos(a.v);
  return jet_unary(a, s, c, -s);
}
template <int N>
Jet2<N> cos(const Jet2<N>& a) {
  const double s = std::sin(a.v), c = std::cos(a.v);
  return jet_unary(a, c, -s, -c);
}
template <int N>
Jet2<N> sqrt(const Jet2<N>& a) {
  const double r = std::sqrt(a.v);
  return jet_unary(a, r, 0.5 / r, -0.25 / (r * a.v));
}

inline double value_of(double v) { return v; }
template <class D>
double value_of(const Eigen::AutoDiffScalar<D>& v) {
  return value_of(v.value());
}
template <int N>
double value_of(const Jet2<N>& v) {
  return v.v;
}

// Brush lateral force of an axle, t = tan(alpha), f_max = mu F_z.
template <class T>
T fiala_force(const T& t, double c, const T& f_max) {
  const double tv = value_of(t);
  if (std::abs(tv) >= 3.0 * value_of(f_max) / c) return tv > 0.0 ? T(-f_max) : T(f_max);
  const T abs_t = tv >= 0.0 ? T(t) : T(-t);
  const T inv_f = T(1.0) / f_max;
  return T(-c * t + (c * c / 3.0) * abs_t * t * inv_f -
           (c * c * c / 27.0) * t * t * t * inv_f * inv_f);
}

// Lateral forces of the front (wheel frame) and rear axle (eq. 19-20, brush
// tyre) at speed u (ueff = sqrt(u^2 + u0^2)) and steering cos/sin cd, sd.
template <class T>
void axle_forces(const MpcVehicleModel& p, const T& u, const T& ueff, const T& v, const T& r,
                 const T& cd, const T& sd, T& fyf, T& fyr) {
  constexpr double g = 9.81;
  const double lf = p.lf(), lr = p.cg_to_rear_m, L = p.wheelbase_m;
  const T a = T(v + lf * r) / ueff;
  const T tf = T(a * cd - sd) / T(cd + a * sd);
  const T tr = T(v - lr * r) / ueff;
  const T down = T(0.5 * p.air_density_kgpm3 * p.downforce_area_m2) * u * u;
  const T fzf = T(p.mass_kg * g * lr / L) + p.aero_balance_front * down;
  const T fzr = T(p.mass_kg * g * lf / L) + (1.0 - p.aero_balance_front) * down;
  fyf = fiala_force(tf, p.cornering_stiffness_front_npr, T(p.mu * fzf));
  fyr = fiala_force(tr, p.cornering_stiffness_rear_npr, T(p.mu * fzr));
}

// The resistance to the longitudinal motion that cornering adds (body x):
// the front tyre's lateral force leans back with the wheel (F_yf sin delta)
// and the body-frame rate of U carries + V r, so with U' = a_x in the model
// the drive force has to supply M a_x + F_yf sin delta - M V r more than the
// straight-line resistances (mpc.h, actuation).
inline double cornering_resistance_n(const MpcVehicleModel& p, double u, double v, double r,
                                     double delta) {
  const double ueff = std::sqrt(u * u + p.slip_speed_floor_mps * p.slip_speed_floor_mps);
  double fyf = 0.0, fyr = 0.0;
  axle_forces(p, u, ueff, v, r, std::cos(delta), std::sin(delta), fyf, fyr);
  return fyf * std::sin(delta) - p.mass_kg * v * r;
}

// The throttle/brake that give the net acceleration a at speed u, by force
// balance on the straight-line resistances (+ extra_force_n, e.g. the
// cornering resistance above):
//   F = M a + 0.5 rho CdA U|U| + c_rr (M g + 0.5 rho ClA U^2) + extra
//   throttle = F / min(F_drive, eta P / max(|U|, 1)) for F >= 0, else brake = -F / F_brake
// (both clamped to 0..1). Shared by the MPC and pure pursuit's feed-forward.
inline void accel_to_pedals(const MpcVehicleModel& m, double a_mps2, double u_mps, double& throttle,
                            double& brake, double extra_force_n = 0.0) {
  constexpr double g = 9.81;
  const double q = 0.5 * m.air_density_kgpm3 * u_mps * u_mps;
  const double moving = std::clamp(u_mps / 0.1, -1.0, 1.0);  // resistances fade at rest
  const double force = m.mass_kg * a_mps2 + q * m.drag_area_m2 * (u_mps >= 0.0 ? 1.0 : -1.0) +
                       m.rolling_resistance * (m.mass_kg * g + q * m.downforce_area_m2) * moving +
                       extra_force_n;
  throttle = brake = 0.0;
  if (force >= 0.0) {
    const double drive = std::min(m.max_drive_force_n, m.drivetrain_efficiency * m.max_power_w /
                                                           std::max(std::abs(u_mps), 1.0));
    throttle = std::clamp(force / drive, 0.0, 1.0);
  } else {
    brake = std::clamp(-force / m.max_brake_force_n, 0.0, 1.0);
  }
}

// The rates of the states that feed back (U, V, r, delta_f, a_x, e_y, e_psi)
// and the two sideslip margins: out[kU..kEpsi], out[10], out[11]; w has kNw
// entries, of which x, y, psi are not read (no other rate depends on them).
template <class T>
void feedback_function(const MpcVehicleModel& p, double alpha_rear_limit_rad, const T* w,
                       double kappa, T* out) {
  using std::cos;
  using std::sin;
  using std::sqrt;
  const double lf = p.lf(), lr = p.cg_to_rear_m;
  const T& u = w[kU];
  const T& v = w[kV];
  const T& r = w[kR];
  const T& delta = w[kDelta];
  const T& epsi = w[kEpsi];
  const T cd = cos(delta), sd = sin(delta);
  const double u0 = p.slip_speed_floor_mps;
  const T ueff = sqrt(T(u * u + u0 * u0));
  T fyf, fyr;
  axle_forces(p, u, ueff, v, r, cd, sd, fyf, fyr);
  const T fyf_body = fyf * cd;
  out[kU] = w[kAx];
  out[kV] = T(fyf_body + fyr) / p.mass_kg - u * r;
  out[kR] = T(lf * fyf_body - lr * fyr) / p.yaw_inertia_kgm2;
  out[kDelta] = w[kSteerRate];
  out[kAx] = w[kJerk];
  out[kEy] = u * sin(epsi) + v * cos(epsi);
  out[kEpsi] = r - kappa * u;
  const T rear = v - lr * r;
  out[10] = rear - alpha_rear_limit_rad * ueff;
  out[11] = rear + alpha_rear_limit_rad * ueff;
}

// The pose rates x', y', psi' (out[kX], out[kY], out[kPsi]).
template <class T>
void pose_rates(const T* w, T* out) {
  using std::cos;
  using std::sin;
  const T cpsi = cos(w[kPsi]), spsi = sin(w[kPsi]);
  out[kX] = w[kU] * cpsi - w[kV] * spsi;
  out[kY] = w[kU] * spsi + w[kV] * cpsi;
  out[kPsi] = w[kR];
}

// The whole of eq. 18: out[0..9] = state rates, out[10] = V - l_r r - lim
// U_eff (<= 0), out[11] = V - l_r r + lim U_eff (>= 0); w has kNw entries.
template <class T>
void node_function(const MpcVehicleModel& p, double alpha_rear_limit_rad, const T* w, double kappa,
                   T* out) {
  feedback_function(p, alpha_rear_limit_rad, w, kappa, out);
  pose_rates(w, out);
}

}  // namespace mpc
}  // namespace shark::autonomy
