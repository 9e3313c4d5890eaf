#include "scenarios/runner/report.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "scenarios/config_io.h"
#include "tracks/formats.h"

namespace shark::scenarios {

namespace fs = std::filesystem;

namespace {

std::string fixed(double v, int digits = 6) {
  if (!std::isfinite(v)) return "null";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  // "-0.000000" and "0.000000" must not differ between runs that differ in the last bit.
  std::string s(buf);
  if (s.find_first_not_of("-0.") == std::string::npos) s = std::string(buf + (buf[0] == '-'));
  return s;
}

std::string quote(const std::string& s) {
  std::string o = "\"";
  for (const char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    if (c == '"' || c == '\\') {
      o += '\\';
      o += ch;
    } else if (c < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\u%04x", c);
      o += buf;
    } else {
      o += ch;
    }
  }
  return o + "\"";
}

void write_file(const fs::path& p, const std::string& text) {
  std::ofstream f(p, std::ios::binary);
  if (!f) throw std::runtime_error("cannot write '" + p.string() + "'");
  f << text;
  if (!f) throw std::runtime_error("error writing '" + p.string() + "'");
}

std::string shell_quote(const std::string& s) {
  std::string o = "'";
  for (const char c : s) o += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return o + "'";
}

bool run_python(const std::string& args, const std::string& what) {
  const std::string script = std::string(SHARK_SOURCE_DIR) + "/plots/run_plots.py";
  const std::string cmd = "/usr/bin/python3 " + shell_quote(script) + " " + args;
  const int rc = std::system(cmd.c_str());
  if (rc != 0) {
    std::fprintf(stderr, "warning: %s failed (exit %d): %s\n", what.c_str(), rc, cmd.c_str());
    return false;
  }
  return true;
}

}  // namespace

std::string hash_hex(std::uint64_t h) {
  char buf[24];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

std::string report_json(const RunOutcome& o) {
  std::ostringstream j;
  j << "{\n";
  j << "  \"result\": " << quote(o.result) << ",\n";
  j << "  \"reason\": " << quote(o.reason) << ",\n";
  j << "  \"scenario\": " << quote(o.scenario_name) << ",\n";
  j << "  \"track\": " << quote(o.track_name) << ",\n";
  j << "  \"seed\": " << o.seed << ",\n";
  j << "  \"mission\": " << quote(o.mission) << ",\n";
  j << "  \"laps_required\": " << o.laps_required << ",\n";
  j << "  \"laps\": [";
  for (std::size_t i = 0; i < o.laps.size(); ++i) {
    j << (i ? ",\n" : "\n") << "    {\"time_s\": " << fixed(o.laps[i].time_s);
    if (!o.laps[i].sectors_s.empty()) {
      j << ", \"sectors_s\": [";
      for (std::size_t k = 0; k < o.laps[i].sectors_s.size(); ++k)
        j << (k ? ", " : "") << fixed(o.laps[i].sectors_s[k]);
      j << "]";
    }
    j << "}";
  }
  j << (o.laps.empty() ? "],\n" : "\n  ],\n");
  j << "  \"penalties\": [";
  for (std::size_t i = 0; i < o.penalties.size(); ++i) {
    const auto& p = o.penalties[i];
    j << (i ? ",\n" : "\n") << "    {\"kind\": " << quote(p.kind)
      << ", \"time_s\": " << fixed(p.time_s) << ", \"x\": " << fixed(p.x_m)
      << ", \"y\": " << fixed(p.y_m) << "}";
  }
  j << (o.penalties.empty() ? "],\n" : "\n  ],\n");
  const Metrics& m = o.metrics;
  j << "  \"metrics\": {\n";
  j << "    \"avg_speed_mps\": " << fixed(m.avg_speed_mps) << ",\n";
  j << "    \"lateral_error_mean_m\": " << fixed(m.lateral_error_mean_m) << ",\n";
  j << "    \"lateral_error_rms_m\": " << fixed(m.lateral_error_rms_m) << ",\n";
  j << "    \"lateral_error_max_m\": " << fixed(m.max_lateral_error_m) << ",\n";
  j << "    \"lat_accel_std_mps2\": " << fixed(m.lat_accel_std_mps2) << ",\n";
  j << "    \"max_lat_accel_mps2\": " << fixed(m.max_lat_accel_mps2) << ",\n";
  j << "    \"avg_sideslip_rad\": " << fixed(m.avg_sideslip_rad) << ",\n";
  j << "    \"avg_rear_slip_rad\": " << fixed(m.avg_rear_slip_rad) << ",\n";
  j << "    \"cones_hit\": " << m.cones_hit << ",\n";
  j << "    \"off_course\": " << m.off_course << ",\n";
  const LocalizationSummary& L = o.localization;
  j << "    \"localization_rmse_m\": " << fixed(L.rmse_m) << ",\n";
  j << "    \"localization_max_error_m\": " << fixed(L.max_error_m) << ",\n";
  j << "    \"heading_rmse_rad\": " << fixed(L.heading_rmse_rad) << "\n";
  j << "  },\n";
  j << "  \"localization\": {\n";
  j << "    \"mode\": " << quote(L.mode) << ",\n";
  j << "    \"driving_samples\": " << L.samples << ",\n";
  j << "    \"nees\": {\"dof\": 3, \"mean\": " << fixed(L.nees.mean)
    << ", \"samples_in_mean\": " << L.nees.samples << ", \"band_95\": [" << fixed(L.nees.band_lo)
    << ", " << fixed(L.nees.band_hi) << "], \"in_band\": " << (L.nees.in_band ? "true" : "false")
    << ", \"all_samples\": " << L.nees.all_samples << ", \"sample_band_95\": ["
    << fixed(L.nees.sample_lo) << ", " << fixed(L.nees.sample_hi)
    << "], \"fraction_in_sample_band\": " << fixed(L.nees.fraction_in_band)
    << ",\n             \"how\": "
    << quote(
           "pose (x, y, theta) NEES; the mean over samples nees_sample_interval_s apart, "
           "K*mean ~ chi2(3K), band = chi2inv([0.025, 0.975], 3K)/K")
    << "},\n";
  auto when = [](double t) { return t < 0.0 ? std::string("null") : fixed(t); };
  j << "    \"channels\": {";
  for (std::size_t i = 0; i < L.channels.size(); ++i) {
    const ChannelReport& c = L.channels[i];
    j << (i ? ",\n" : "\n") << "      " << quote(c.name) << ": {\"accepted\": " << c.accepted
      << ", \"rejected_gate\": " << c.rejected_gate << ", \"rejected_nan\": " << c.rejected_nan
      << ", \"healthy_at_end\": " << (c.healthy_at_end ? "true" : "false")
      << ", \"timed_out\": " << (c.first_timeout_s >= 0.0 ? "true" : "false")
      << ", \"first_timeout_s\": " << when(c.first_timeout_s)
      << ", \"frozen\": " << (c.first_frozen_s >= 0.0 ? "true" : "false")
      << ", \"first_frozen_s\": " << when(c.first_frozen_s) << "}";
  }
  j << (L.channels.empty() ? "},\n" : "\n    },\n");
  j << "    \"checks\": [";
  for (std::size_t i = 0; i < L.checks.size(); ++i) {
    const CheckResult& c = L.checks[i];
    j << (i ? ",\n" : "\n") << "      {\"name\": " << quote(c.check.name)
      << ", \"from_s\": " << fixed(c.check.from_s) << ", \"to_s\": " << fixed(c.check.to_s)
      << ", \"samples\": " << c.samples << ", \"rmse_m\": " << fixed(c.rmse_m)
      << ", \"end_error_m\": " << fixed(c.end_error_m) << ", \"recover_s\": " << when(c.recover_s)
      << ", \"passed\": " << (c.passed ? "true" : "false") << ", \"why\": " << quote(c.why) << "}";
  }
  j << (L.checks.empty() ? "],\n" : "\n    ],\n");
  j << "    \"faults\": [";
  for (std::size_t i = 0; i < L.faults.size(); ++i) {
    const FaultMark& f = L.faults[i];
    j << (i ? ", " : "") << "{\"sensor\": " << quote(f.sensor) << ", \"kind\": " << quote(f.kind)
      << ", \"start_s\": " << fixed(f.start_s) << ", \"end_s\": " << fixed(f.end_s) << "}";
  }
  j << "]\n";
  j << "  },\n";
  const PerceptionSummary& P = o.perception;
  j << "  \"perception\": {\"cones\": " << quote(P.cones) << ", \"frames\": " << P.frames
    << ", \"mean_detections\": " << fixed(P.mean_detections) << ", \"matched\": " << P.matched
    << ", \"false_positives\": " << P.false_positives
    << ", \"position_rmse_m\": " << fixed(P.position_rmse_m)
    << ",\n                 \"coloured\": " << P.coloured
    << ", \"colour_accuracy\": " << fixed(P.colour_accuracy())
    << ", \"coloured_within_10m\": " << P.coloured_10m
    << ", \"colour_accuracy_within_10m\": " << fixed(P.colour_accuracy_10m());
  if (!P.detector_precision.empty())
    j << ", \"detector_precision\": " << quote(P.detector_precision);
  j << "},\n";
  if (o.map.enabled) {
    const auto& M = o.map;
    j << "  \"map\": {\"frames\": " << M.frames << ", \"cones\": " << M.cones.size()
      << ", \"judged_true_cones\": " << M.score.true_cones << ", \"matched\": " << M.score.matched
      << ", \"missed\": " << M.score.missed << ", \"ghosts\": " << M.score.ghosts
      << ",\n          \"position_rmse_m\": " << fixed(M.score.position_rmse_m)
      << ", \"missed_fraction\": " << fixed(M.score.missed_fraction())
      << ", \"ghost_fraction\": " << fixed(M.score.ghost_fraction())
      << ", \"colour_accuracy\": " << fixed(M.score.colour_accuracy())
      << ",\n          \"lap_closed\": " << (M.lap_closed ? "true" : "false")
      << ", \"lap_closed_at_s\": " << fixed(M.lap_closed_at_s)
      << ", \"centerline_m\": " << fixed(M.centerline_m) << ", \"tiles\": " << M.tiles
      << ", \"memory_bytes\": " << M.memory_bytes << "},\n";
  }
  if (o.mpc) {
    const autonomy::MpcDiagnostics& d = *o.mpc;
    j << "  \"mpc\": {\"solves\": " << d.solves
      << ", \"iterations_per_solve\": " << fixed(d.iterations_per_solve())
      << ", \"max_iterations\": " << d.max_iterations_seen
      << ",\n          \"solves_by_iterations\": {";
    for (std::size_t i = 0; i < autonomy::kIterationBins.size(); ++i)
      j << (i ? ", " : "") << quote(autonomy::kIterationBins[i].label) << ": "
        << d.solves_by_iterations[i];
    j << "},\n          \"failures\": " << d.failures << ", \"cap_hits\": " << d.cap_hits
      << ", \"shifted_plan_steps\": " << d.shifted_plan_steps
      << ", \"fallback_steps\": " << d.fallback_steps << ", \"launch_steps\": " << d.launch_steps
      << ", \"warm_resets\": " << d.warm_resets
      << ", \"emergency_requested\": " << (d.request_emergency ? "true" : "false") << "},\n";
  }
  j << "  \"lap_total_s\": " << fixed(o.lap_total_s) << ",\n";
  j << "  \"penalty_s\": " << fixed(o.penalty_s) << ",\n";
  j << "  \"total_time_s\": " << fixed(o.total_time_s) << ",\n";
  j << "  \"final_as_state\": " << quote(o.final_as_state) << ",\n";
  j << "  \"physics_steps\": " << o.physics_steps << ",\n";
  j << "  \"sim_time_s\": " << fixed(o.sim_time_s) << ",\n";
  j << "  \"wall_time_s\": " << fixed(o.wall_time_s) << ",\n";
  j << "  \"realtime_factor\": " << fixed(o.realtime_factor, 1) << ",\n";
  const auto& T = o.timing;
  j << "  \"wall_time_by_part_s\": {\"physics\": " << fixed(T.physics_s)
    << ", \"sensors\": " << fixed(T.sensors_s) << ", \"lidar_cast\": " << fixed(T.lidar_s)
    << ", \"camera_render\": " << fixed(T.camera_s) << ", \"stack\": " << fixed(T.stack_s)
    << ", \"other\": " << fixed(T.other_s)
    << ", \"stack_parts\": {\"localization\": " << fixed(T.stack_parts.localization_s)
    << ", \"lidar_perception\": " << fixed(T.stack_parts.lidar_perception_s)
    << ", \"camera_perception\": " << fixed(T.stack_parts.camera_perception_s)
    << ", \"mapping\": " << fixed(T.stack_parts.mapping_s)
    << ", \"planning\": " << fixed(T.stack_parts.planning_s)
    << ", \"control\": " << fixed(T.stack_parts.control_s) << "}},\n";
  j << "  \"state_hash\": " << quote(hash_hex(o.state_hash)) << "\n";
  j << "}\n";
  return j.str();
}

std::string telemetry_csv(const std::vector<TelemetryRow>& rows) {
  std::string out =
      "time,x,y,yaw,U,V,r,delta,a_x,a_y,e_y,e_psi,sideslip,rear_slip,"
      "steer_cmd,throttle,brake,as_state,s,"
      "est_x,est_y,est_yaw,est_vx,pos_err,yaw_err,gnss_x,gnss_y,lo_x,lo_y,"
      "imu_ok,gnss_ok,wheels_ok,lidar_ok,loc_ok,imu_frozen\n";
  out.reserve(out.size() + rows.size() * 160);
  for (const auto& r : rows) {
    const double vals[] = {r.t_s,
                           r.x_m,
                           r.y_m,
                           r.yaw_rad,
                           r.vx_mps,
                           r.vy_mps,
                           r.yaw_rate_radps,
                           r.steer_rad,
                           r.ax_mps2,
                           r.ay_mps2,
                           r.e_y_m,
                           r.e_psi_rad,
                           r.sideslip_rad,
                           r.rear_slip_rad,
                           r.steer_cmd_rad,
                           r.throttle,
                           r.brake};
    for (const double v : vals) {
      out += fixed(v);
      out += ',';
    }
    out += autonomy::to_string(r.as_state);
    out += ',';
    out += fixed(r.s_m);
    const double loc[] = {r.est_x_m,     r.est_y_m,  r.est_yaw_rad, r.est_vx_mps, r.pos_err_m,
                          r.yaw_err_rad, r.gnss_x_m, r.gnss_y_m,    r.lo_x_m,     r.lo_y_m};
    for (const double v : loc) {
      out += ',';
      if (std::isfinite(v)) out += fixed(v);  // empty: no value yet
    }
    for (int b = 0; b < 6; ++b) {
      out += ',';
      out += (r.health >> b) & 1 ? '1' : '0';
    }
    out += '\n';
  }
  return out;
}

std::string default_out_dir(const Scenario& s) {
  return "runs/" + s.name + "-" + std::to_string(s.seed);
}

bool make_run_plots(const std::string& run_dir) {
  return run_python(shell_quote(run_dir), "plots for " + run_dir);
}

bool make_compare_plots(const std::vector<std::string>& run_dirs, const std::string& out_dir) {
  std::string args = "--compare ";
  args += shell_quote(out_dir);
  for (const auto& d : run_dirs) {
    args += ' ';
    args += shell_quote(d);
  }
  return run_python(args, "compare plots");
}

RunOutcome run_scenario(const Scenario& scenario, const RunOptions& opt) {
  const fs::path dir =
      opt.out_dir.empty() ? fs::path(default_out_dir(scenario)) : fs::path(opt.out_dir);
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec)
    throw std::runtime_error("cannot create output folder '" + dir.string() + "': " + ec.message());
  write_file(dir / "resolved.yaml", write_scenario(scenario));

  RunOutcome out;
  try {
    const tracks::Track track = make_track(scenario);
    write_file(dir / "track.json", tracks::track_to_json(track));
    out = simulate(scenario, track, opt.progress, opt.observe);
  } catch (const std::exception& e) {
    out = RunOutcome{};
    out.result = "error";
    out.reason = e.what();
    out.scenario_name = scenario.name;
    if (scenario.track.kind == TrackSourceKind::Stock) out.track_name = scenario.track.stock;
    out.mission = mission_name(scenario.mission);
    out.seed = scenario.seed;
  }
  write_file(dir / "report.json", report_json(out));
  if (out.result != "error") {
    write_file(dir / "telemetry.csv", telemetry_csv(out.telemetry));
    // The map: its cones as a track file and the grid as the paper's Fig. 9.
    if (out.map.enabled && out.map.grid) {
      const tracks::Track truth = make_track(scenario);
      tracks::save_track(
          map_as_track(out.map.cones, truth, out.track_name + "_map", out.map.centerline),
          (dir / "map.yaml").string(), tracks::TrackFormat::Shark);
      write_map_png(*out.map.grid, truth.scheme, (dir / "map.png").string());
    }
    if (opt.plots && scenario.output.plots) make_run_plots(dir.string());
  }
  return out;
}

}  // namespace shark::scenarios
