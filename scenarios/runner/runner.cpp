#include "scenarios/runner/runner.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

#include "autonomy/stack.h"
#include "common/math.h"
#include "common/rng.h"
#include "scenarios/config_io.h"
#include "sim/cone_sensor.h"
#include "sim/world.h"
#include "tracks/formats.h"
#include "tracks/generator.h"
#include "tracks/stock.h"

namespace shark::scenarios {

namespace {

// Steps between two runs of a module at rate_hz (at least every step).
std::uint64_t every(double rate_hz, double dt_s) {
  return std::max<std::uint64_t>(1,
                                 static_cast<std::uint64_t>(std::llround(1.0 / (rate_hz * dt_s))));
}

std::vector<autonomy::PathPoint> known_route(const tracks::Track& t) {
  std::vector<autonomy::PathPoint> path;
  path.reserve(t.centerline.size());
  for (const auto& c : t.centerline)
    path.push_back({c.x_m, c.y_m, c.width_left_m, c.width_right_m});
  return path;
}

double wheel_reach(const sim::VehicleParams& p) {
  const double lon = std::max(p.cg_to_front_m, p.lr());
  return norm2d(lon, 0.5 * p.track_width_m);
}

}  // namespace

tracks::Track make_track(const Scenario& s) {
  tracks::Track t;
  switch (s.track.kind) {
    case TrackSourceKind::Stock:
      t = tracks::stock_track(s.track.stock, s.scheme);
      break;
    case TrackSourceKind::File:
      t = tracks::load_track(s.track.file);
      break;
    case TrackSourceKind::Generate: {
      tracks::GeneratorConfig g = s.track.generator;
      g.scheme = s.scheme;
      t = tracks::generate_track(s.track.generate_seed, g);
      break;
    }
  }
  t.scheme = s.scheme;
  const bool open_route = s.mission == autonomy::MissionKind::Acceleration ||
                          s.mission == autonomy::MissionKind::Skidpad;
  const bool open_track = t.kind != tracks::TrackKind::Loop;
  if (open_route != open_track)
    throw std::runtime_error("scenario '" + s.name + "': mission '" + mission_name(s.mission) +
                             "' does not fit track '" + t.name + "' (a " +
                             tracks::to_string(t.kind) + " layout)");
  return t;
}

RunOutcome simulate(const Scenario& sc, const tracks::Track& track, const Progress& progress) {
  RunOutcome out;
  out.scenario_name = sc.name;
  out.track_name = track.name;
  out.mission = mission_name(sc.mission);
  out.seed = sc.seed;

  autonomy::StackConfig stack_cfg = sc.autonomy;
  stack_cfg.mission.kind = sc.mission;
  const bool route_known = sc.mission == autonomy::MissionKind::Acceleration ||
                           sc.mission == autonomy::MissionKind::Skidpad;

  sim::World world(track, sc.vehicle, sc.world);
  autonomy::Stack stack(stack_cfg,
                        route_known ? known_route(track) : std::vector<autonomy::PathPoint>{});
  Rng rng(sc.seed);
  Rng sensor_rng = rng.fork();
  const int laps = autonomy::mission_laps(sc.mission);
  Scorer scorer(track, sc.scoring, laps, wheel_reach(sc.vehicle));
  out.laps_required =
      track.kind == tracks::TrackKind::Loop
          ? laps
          : std::max(1, scorer.crossings_needed() - (scorer.crossings_needed() > 1));

  const double dt = sc.world.dt_s;
  const std::uint64_t sensor_every = every(sc.sensor.rate_hz, dt);
  const std::uint64_t stack_every = every(sc.autonomy.rate_hz, dt);
  const std::uint64_t sample_every = every(sc.scoring.sample_rate_hz, dt);
  const std::uint64_t log_every = every(sc.output.telemetry_rate_hz, dt);
  const std::uint64_t progress_every = every(1.0, dt);
  const std::uint64_t max_steps = static_cast<std::uint64_t>(std::ceil(sc.time_limit_s / dt));
  out.telemetry.reserve(static_cast<std::size_t>(sc.time_limit_s * sc.output.telemetry_rate_hz) +
                        2);

  autonomy::AsSignals signals;
  autonomy::ConeObservations frame;
  bool fresh_frame = false;
  autonomy::ControlCommand cmd;
  std::size_t next_event = 0;
  bool driving_started = false;
  std::string dnf;

  const double standstill2 = sc.scoring.standstill_speed_mps * sc.scoring.standstill_speed_mps;
  const auto wall0 = std::chrono::steady_clock::now();
  Eigen::Vector2d pos(world.vehicle().x_m, world.vehicle().y_m);
  for (std::uint64_t k = 0;; ++k) {
    const double t = world.time_s();
    // Events and RES: latched signals from their times on.
    if (sc.res_go_time_s >= 0.0 && t + 0.5 * dt >= sc.res_go_time_s) signals.res_go = true;
    while (next_event < sc.events.size() && t + 0.5 * dt >= sc.events[next_event].t_s) {
      if (sc.events[next_event].kind == EventKind::ResStop) {
        signals.res_emergency = true;
        scorer.on_res_stop();
      } else {
        signals.res_go = true;
      }
      ++next_event;
    }
    // sense -> autonomy -> step -> score/log
    if (k % sensor_every == 0) {
      frame = sim::sense_cones(world, sc.sensor, sensor_rng);
      fresh_frame = true;
    }
    if (k % stack_every == 0) {
      cmd = stack.step(t, sim::true_state(world), fresh_frame ? &frame : nullptr, signals);
      fresh_frame = false;
      world.command(cmd);
      if (!driving_started && stack.state() == autonomy::AsState::Driving) {
        driving_started = true;
        scorer.on_go(t);
      }
    }
    world.step();
    const double t1 = world.time_s();
    const sim::VehicleState& v = world.vehicle();
    const Eigen::Vector2d pos1(v.x_m, v.y_m);
    scorer.on_step(t, pos, t1, pos1);
    pos = pos1;
    for (const std::size_t i : world.new_doo()) {
      const auto& c = world.cones()[i];
      scorer.on_doo(c.doo_time_s >= 0.0 ? c.doo_time_s : t1, c.x_m, c.y_m);
    }
    const autonomy::AsState as = stack.state();
    const std::uint64_t k1 = k + 1;
    if (k1 % sample_every == 0) scorer.on_sample({t1, v, v.wheel_positions(sc.vehicle), as});
    if (k1 % log_every == 0) {
      out.telemetry.push_back({t1, v.x_m, v.y_m, v.yaw_rad, v.vx_mps, v.vy_mps, v.yaw_rate_radps,
                               v.steer_rad, v.ax_mps2, v.ay_mps2, scorer.last_e_y(),
                               scorer.last_e_psi(), v.sideslip_rad(), cmd.steer_rad, cmd.throttle,
                               cmd.brake, as, scorer.last_progress_m()});
    }
    if (progress && k1 % progress_every == 0) progress(t1, sc.time_limit_s);

    const bool standstill = v.vx_mps * v.vx_mps + v.vy_mps * v.vy_mps < standstill2;
    if (as == autonomy::AsState::Finished) break;
    if (as == autonomy::AsState::Emergency && standstill) {
      dnf = scorer.res_stop() ? "res_stop" : "ebs";
      break;
    }
    if (!scorer.dnf().empty()) {
      dnf = scorer.dnf();
      break;
    }
    if (scorer.overran_stop()) break;
    if (k1 >= max_steps) {
      dnf = "timeout";
      break;
    }
  }
  const auto wall1 = std::chrono::steady_clock::now();

  const Verdict verdict = judge(scorer, sc.criteria, dnf);
  out.result = verdict.result;
  out.reason = verdict.reason;
  out.laps = scorer.laps();
  out.penalties = scorer.penalties();
  out.metrics = scorer.metrics();
  for (const auto& l : out.laps) out.lap_total_s += l.time_s;
  out.penalty_s = scorer.penalty_time_s();
  out.total_time_s = out.lap_total_s + out.penalty_s;
  out.sim_time_s = world.time_s();
  out.physics_steps = world.steps();
  out.wall_time_s = std::chrono::duration<double>(wall1 - wall0).count();
  out.realtime_factor = out.wall_time_s > 0.0 ? out.sim_time_s / out.wall_time_s : 0.0;
  out.state_hash = world.state_hash();
  out.final_as_state = autonomy::to_string(stack.state());
  return out;
}

}  // namespace shark::scenarios
