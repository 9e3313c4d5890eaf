// The planar world: a Box2D 2.4 world with zero gravity. The car is a dynamic
// body that receives the tyre forces each step; cones are dynamic bodies held
// by ground friction (b2FrictionJoint to a static ground body), so a hit cone
// slides. Fixed step; the same inputs give the same state hash.
//
// Step: commands due after the actuation delay reach the actuators (EBS =
// full brake, no throttle); the steering follows a first-order lag, then the
// rate limit, then the end stops; compute_forces() on the state; the force is
// applied at the CoG with the yaw moment; Box2D integrates (semi-implicit
// Euler). VehicleState ax/ay are the applied force per mass in the body frame,
// what an accelerometer at the CoG reads (cone impacts excluded).
// Cones only get a Box2D body while the car or a sliding cone is near them
// (Box2D walks all its bodies each step); cones() always holds every cone.
// Box2D stores positions in float: about 1e-5 m resolution at 100 m.
#pragma once

#include <cstdint>
#include <deque>
#include <memory>
#include <vector>

#include "autonomy/io.h"
#include "sim/vehicle.h"
#include "tracks/track.h"

namespace shark::sim {

struct WorldConfig {
  double dt_s = 0.001;        // physics step
  double cone_mass_kg = 0.6;  // FS small cone (~0.6 kg); big cone below
  double big_cone_mass_kg = 1.6;
  double cone_ground_friction = 0.6;  // cone base on asphalt (Coulomb coefficient)
  double doo_displacement_m = 0.15;   // base leaves its box: moved farther than this
  double doo_impulse_ns = 2.0;        // a hit harder than this counts as DOO
  int velocity_iterations = 4;
  int position_iterations = 2;
};

struct ConeStatus {
  double x_m = 0.0, y_m = 0.0;    // current position
  double x0_m = 0.0, y0_m = 0.0;  // where it was placed
  tracks::ConeRole role = tracks::ConeRole::Left;
  double max_impulse_ns = 0.0;  // hardest hit so far
  bool down_or_out = false;     // DOO: latched once displaced or hit too hard
  double doo_time_s = -1.0;     // when it became DOO
};

class World {
 public:
  World(const tracks::Track& track, const VehicleParams& vehicle, const WorldConfig& cfg);
  ~World();
  World(const World&) = delete;
  World& operator=(const World&) = delete;

  // The command reaches the actuators after vehicle.actuation_delay_s.
  void command(const autonomy::ControlCommand& cmd);
  void step();  // advance by cfg.dt_s

  double time_s() const { return time_s_; }
  std::uint64_t steps() const { return steps_; }
  const VehicleState& vehicle() const { return state_; }
  const VehicleInput& actuator_input() const { return input_; }
  const std::vector<ConeStatus>& cones() const { return cones_; }
  // Indices of cones that became DOO during the last step().
  const std::vector<std::size_t>& new_doo() const { return new_doo_; }
  // FNV-1a over the bit patterns of the car's and cones' state and the time.
  std::uint64_t state_hash() const;

  const VehicleParams& params() const { return params_; }
  const WorldConfig& config() const { return cfg_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  VehicleParams params_;
  WorldConfig cfg_;
  VehicleState state_;
  VehicleInput input_;
  std::deque<std::pair<double, autonomy::ControlCommand>> pending_;  // (apply time, command)
  autonomy::ControlCommand active_{};
  std::vector<ConeStatus> cones_;
  std::vector<std::size_t> new_doo_;
  double time_s_ = 0.0;
  std::uint64_t steps_ = 0;
};

}  // namespace shark::sim
