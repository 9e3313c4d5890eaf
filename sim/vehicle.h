// The car: parameters, the brush (Fiala) tyre, and the force model of the
// paper's 3-DoF vehicle (U, V, r and pose; slip angles eq. 19-20). The world
// (sim/world.h) integrates these forces on a Box2D body.
#pragma once

#include <array>
#include <cstdint>

namespace shark::sim {

// Defaults describe a typical FS electric car (about 200 kg + driver-less
// ballast, 1.53 m wheelbase, 80 kW limit). Sources are in docs/vehicle.md.
struct VehicleParams {
  double mass_kg = 230.0;           // car without driver, DV kit fitted
  double yaw_inertia_kgm2 = 110.0;  // Izz
  double wheelbase_m = 1.53;
  double cg_to_front_m = 0.80;  // lf; lr = wheelbase - lf
  double cg_height_m = 0.28;
  double track_width_m = 1.22;  // for wheel positions (OC) and the body box
  double body_length_m = 2.9;
  double body_width_m = 1.40;
  double wheel_radius_m = 0.23;

  // Brush tyre (per axle, both tyres together)
  double cornering_stiffness_front_npr = 40000.0;  // N/rad, axle
  double cornering_stiffness_rear_npr = 45000.0;   // N/rad, axle
  double mu = 1.5;                                 // peak friction coefficient
  double mu_slide_ratio = 1.0;                     // sliding/peak friction (1 = classic Fiala)

  // Powertrain and brakes
  double max_drive_force_n = 3200.0;  // at the contact patch, torque limit (rear wheel drive)
  double max_power_w = 80000.0;       // FS rule power limit at the battery
  double drivetrain_efficiency = 0.9;
  double max_brake_force_n = 5500.0;  // all wheels
  double brake_bias_front = 0.6;      // share of the brake force at the front axle

  // Resistances
  double air_density_kgpm3 = 1.2;
  double drag_area_m2 = 1.1;       // Cd * A
  double downforce_area_m2 = 2.6;  // Cl * A
  double aero_balance_front = 0.45;
  double rolling_resistance = 0.015;

  // Steering actuator
  double max_steer_rad = 0.45;          // front wheel angle
  double max_steer_rate_radps = 2.5;    // actuator rate limit
  double steer_time_constant_s = 0.05;  // first-order lag
  double actuation_delay_s = 0.02;      // command -> actuator input

  double lr() const { return wheelbase_m - cg_to_front_m; }
};

// Brush (Fiala) lateral force of one axle for a slip angle alpha, normal load
// Fz and available friction mu*Fz (reduced by longitudinal force, friction
// ellipse). Sign: a positive slip angle gives a negative (restoring) force.
// Reference: Pacejka, Tire and Vehicle Dynamics, 3rd ed., ch. 3.2 (brush model
// with parabolic pressure) and Hindiyeh & Gerdes 2014 eq. 4.
double fiala_lateral_force(double alpha_rad, double cornering_stiffness_npr, double fy_max_n,
                           double mu_slide_ratio = 1.0);

// Friction ellipse: the lateral force an axle can still carry when it already
// transmits fx_n of longitudinal force out of a total mu*Fz.
double lateral_capacity(double mu_fz_n, double fx_n);

struct VehicleInput {  // what the actuators receive after delay
  double steer_rad = 0.0;
  double throttle = 0.0;  // 0..1
  double brake = 0.0;     // 0..1
};

// Everything about the car at one instant, in SI units. Body frame: x forward,
// y left; world: local ENU.
struct VehicleState {
  double x_m = 0.0, y_m = 0.0, yaw_rad = 0.0;  // CoG pose
  double vx_mps = 0.0, vy_mps = 0.0;           // U, V
  double yaw_rate_radps = 0.0;                 // r
  double steer_rad = 0.0;                      // actual front wheel angle
  double ax_mps2 = 0.0, ay_mps2 = 0.0;         // body-frame acceleration (incl. centripetal)
  double alpha_front_rad = 0.0, alpha_rear_rad = 0.0;
  double fx_front_n = 0.0, fx_rear_n = 0.0;
  double fy_front_n = 0.0, fy_rear_n = 0.0;
  double fz_front_n = 0.0, fz_rear_n = 0.0;
  double sideslip_rad() const;  // atan2(V, U), 0 at standstill
  // Contact patch centres in world frame: FL, FR, RL, RR.
  std::array<std::array<double, 2>, 4> wheel_positions(const VehicleParams& p) const;
};

// Body-frame forces and yaw moment from the tyres, aero and resistances for a
// state and input (the right-hand side of the 3-DoF model). Pure function;
// fills the diagnostic fields (alpha, fx, fy, fz) of out_state.
//
// Model (U, V, r body-frame velocities, delta = s.steer_rad the actual wheel
// angle; in.steer_rad is not used here, the actuator lives in the World):
//   alpha_f = atan((V + lf r)/U) - delta, alpha_r = atan((V - lr r)/U)   (paper eq. 19-20)
//     computed from the wheel-frame velocity with |U| floored at 1 m/s, so at
//     standstill the tyres are a bounded damper and a steered car at rest
//     feels no force.
//   Fz_f = m g lr/L - m ax h/L + ab D,  Fz_r = m g lf/L + m ax h/L + (1-ab) D,
//     D = 0.5 rho ClA U^2, ax = s.ax_mps2 (the previous step's).
//   Fx_r = throttle min(F_drive, eta P / max(U, 1)) - (1-bias) F_brake sgn(U),
//   Fx_f = -bias F_brake sgn(U); sgn is linear inside +-0.1 m/s so brakes and
//     rolling resistance never reverse the car.
//   Friction ellipse: |Fx| <= mu Fz, then Fy = fiala(alpha, C, sqrt((mu Fz)^2 - Fx^2)).
//   Body: fx = Fx_f cos d - Fy_f sin d + Fx_r - 0.5 rho CdA U|U| - c_rr (Fz_f + Fz_r) sgn(U)
//         fy = Fx_f sin d + Fy_f cos d + Fy_r,   mz = lf (Fx_f sin d + Fy_f cos d) - lr Fy_r.
// Diagnostics: fx/fy of an axle are in that axle's wheel frame.
struct BodyForces {
  double fx_n = 0.0;
  double fy_n = 0.0;
  double mz_nm = 0.0;
};
BodyForces compute_forces(const VehicleParams& p, const VehicleState& s, const VehicleInput& in,
                          VehicleState* diagnostics = nullptr);

}  // namespace shark::sim
