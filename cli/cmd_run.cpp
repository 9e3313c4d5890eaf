// shark run SCENARIO [--out DIR] [--params FILE]... [--set k=v]... [--seed N] [--no-plots]
//           [--video [--video-fps N] [--video-codec C]]
#include <unistd.h>

#include <cctype>
#include <cstdio>
#include <cstring>
#include <exception>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "cli/args.h"
#include "cli/commands.h"
#include "scenarios/batch/tuning.h"
#include "scenarios/config_io.h"
#include "scenarios/runner/report.h"
#include "scenarios/video.h"

namespace shark::cli {

namespace {

void run_usage(std::FILE* out) {
  std::fprintf(
      out,
      "usage: shark run SCENARIO [--out DIR] [--params FILE] [--set KEY=VALUE]... [--seed N]\n"
      "                 [--no-plots] [--video [--video-fps N] [--video-codec mp4v|avc1|mjpg]]\n"
      "\n"
      "Runs a scenario file (e.g. scenarios/fsac_test_field.yaml) in closed loop and\n"
      "writes report.json, telemetry.csv, resolved.yaml, track.json and PNG plots.\n"
      "\n"
      "  --out DIR        output folder (default runs/<scenario-name>-<seed>)\n"
      "  --set KEY=VALUE  override any scenario field, e.g. --set vehicle.mass_kg=250\n"
      "                   or --set track.stock=autocross_a (repeatable, applied in order)\n"
      "  --params FILE    a YAML overlay of scenario fields (e.g. the best.yaml of shark tune),\n"
      "                   applied in order with the --set options\n"
      "  --seed N         the run's seed (same as --set seed=N)\n"
      "  --no-plots       skip the PNG plots\n"
      "  --video          also write video_topdown.mp4 (a view following the car: true and\n"
      "                   mapped cones, planned path, MPC prediction, true and estimated pose,\n"
      "                   overlay, track overview) and, with a camera, video_camera.mp4 (every\n"
      "                   frame with the detector's boxes); see docs/video.md\n"
      "  --video-fps N    top-down frames per second of simulation time (default 20)\n"
      "  --video-codec C  mp4v (default, fast), avc1 (H.264: small, plays in browsers, ~5x\n"
      "                   the encoding time) or mjpg (.avi)\n"
      "\n"
      "exit code: 0 pass, 1 criteria failed, 2 bad input or error\n");
}

void print_summary(const scenarios::RunOutcome& o, const std::string& dir) {
  std::printf("scenario %s: track %s, mission %s, seed %llu\n", o.scenario_name.c_str(),
              o.track_name.c_str(), o.mission.c_str(), static_cast<unsigned long long>(o.seed));
  for (std::size_t i = 0; i < o.laps.size(); ++i) {
    std::printf("  lap %zu: %8.3f s", i + 1, o.laps[i].time_s);
    for (const double s : o.laps[i].sectors_s) std::printf("  [%.3f]", s);
    std::printf("\n");
  }
  if (o.laps.empty()) std::printf("  no lap completed\n");
  if (o.penalties.empty()) std::printf("  penalties: none\n");
  for (const auto& p : o.penalties)
    std::printf("  penalty %s at t=%.3f s, (%.2f, %.2f)\n", p.kind.c_str(), p.time_s, p.x_m, p.y_m);
  if (o.result != "error") {
    std::printf("  total %.3f s (laps %.3f s + penalties %.1f s)\n", o.total_time_s, o.lap_total_s,
                o.penalty_s);
    const auto& m = o.metrics;
    std::printf(
        "  avg speed %.2f m/s, lateral error mean %.3f m rms %.3f m, a_y std %.2f m/s^2 max %.2f "
        "m/s^2, sideslip alpha_r %.4f rad (body beta %.4f)\n",
        m.avg_speed_mps, m.lateral_error_mean_m, m.lateral_error_rms_m, m.lat_accel_std_mps2,
        m.max_lat_accel_mps2, m.avg_rear_slip_rad, m.avg_sideslip_rad);
    const auto& L = o.localization;
    std::printf(
        "  localization %s: rmse %.4f m, max %.4f m, heading rmse %.5f rad, NEES mean %.2f "
        "(95%% band %.2f..%.2f)\n",
        L.mode.c_str(), L.rmse_m, L.max_error_m, L.heading_rmse_rad, L.nees.mean, L.nees.band_lo,
        L.nees.band_hi);
    for (const auto& c : L.checks)
      std::printf("    check %s: %s\n", c.check.name.c_str(), c.passed ? "ok" : c.why.c_str());
    const auto& P = o.perception;
    if (P.cones != "ground_truth")
      std::printf(
          "  perception %s: %zu frames, %.1f cones/frame, %zu false positives, position rmse "
          "%.3f m, colour %.2f %% (%.2f %% within 10 m)\n",
          P.cones.c_str(), P.frames, P.mean_detections, P.false_positives, P.position_rmse_m,
          100.0 * P.colour_accuracy(), 100.0 * P.colour_accuracy_10m());
    if (o.map.enabled) {
      const auto& M = o.map.score;
      std::printf("  map: %zu cones, rmse %.3f m, missed %.1f %%, ghosts %.1f %%, colour %.1f %%; ",
                  o.map.cones.size(), M.position_rmse_m, 100.0 * M.missed_fraction(),
                  100.0 * M.ghost_fraction(), 100.0 * M.colour_accuracy());
      if (o.map.lap_closed)
        std::printf("lap closed at %.2f s, centerline %.2f m\n", o.map.lap_closed_at_s,
                    o.map.centerline_m);
      else
        std::printf("lap not closed\n");
    }
    if (o.mpc) {
      const autonomy::MpcDiagnostics& d = *o.mpc;
      std::printf("  mpc: %llu solves, %.2f iterations/solve (",
                  static_cast<unsigned long long>(d.solves), d.iterations_per_solve());
      for (std::size_t i = 0; i < autonomy::kIterationBins.size(); ++i)
        std::printf("%s%s: %llu", i ? ", " : "", autonomy::kIterationBins[i].label,
                    static_cast<unsigned long long>(d.solves_by_iterations[i]));
      std::printf(
          "), %llu failed, %llu at the cap; steps on a shifted plan %llu, on pure pursuit %llu "
          "(launch %llu)\n",
          static_cast<unsigned long long>(d.failures), static_cast<unsigned long long>(d.cap_hits),
          static_cast<unsigned long long>(d.shifted_plan_steps),
          static_cast<unsigned long long>(d.fallback_steps + d.launch_steps),
          static_cast<unsigned long long>(d.launch_steps));
    }
    const auto& T = o.timing;
    std::printf(
        "  wall time: physics %.2f s, sensors %.2f s, LiDAR cast %.2f s, camera render %.2f s, "
        "stack %.2f s, other %.2f s\n",
        T.physics_s, T.sensors_s, T.lidar_s, T.camera_s, T.stack_s, T.other_s);
    const autonomy::StackTiming& S = T.stack_parts;
    std::printf(
        "  stack: localization %.2f s, LiDAR perception %.2f s, camera perception %.2f s, "
        "map %.2f s, planning %.2f s, control %.2f s\n",
        S.localization_s, S.lidar_perception_s, S.camera_perception_s, S.mapping_s, S.planning_s,
        S.control_s);
    std::printf("  sim %.2f s in %.3f s wall (%.0fx real time), state hash %s\n", o.sim_time_s,
                o.wall_time_s, o.realtime_factor, scenarios::hash_hex(o.state_hash).c_str());
  }
  std::string verdict = o.result;
  for (auto& c : verdict) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  std::printf("result: %s (%s)\n", verdict.c_str(), o.reason.c_str());
  std::printf("output: %s\n", dir.c_str());
}

}  // namespace

int cmd_run(int argc, char** argv) {
  std::string path, out_dir;
  std::vector<std::string> sets;
  bool plots = true;
  bool video = false;
  scenarios::VideoConfig video_cfg;
  for (int i = 0; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](const char* opt) -> std::string {
      if (i + 1 >= argc) throw std::runtime_error(std::string(opt) + " needs a value");
      return argv[++i];
    };
    if (a == "--help" || a == "-h") {
      run_usage(stdout);
      return 0;
    } else if (a == "--out") {
      out_dir = value("--out");
    } else if (a == "--set") {
      sets.push_back(value("--set"));
    } else if (a.rfind("--set=", 0) == 0) {
      sets.push_back(a.substr(6));
    } else if (a == "--params") {
      std::string file = value("--params");
      file.insert(0, 1, '@');  // marks an overlay file among the --set assignments
      sets.push_back(file);
    } else if (a == "--seed") {
      sets.push_back("seed=" + value("--seed"));
    } else if (a == "--no-plots") {
      plots = false;
    } else if (a == "--video") {
      video = true;
    } else if (a == "--video-fps") {
      try {
        video_cfg.fps = to_double("--video-fps", value("--video-fps"));
        scenarios::validate(video_cfg);
      } catch (const std::exception& e) {
        std::fprintf(stderr, "shark run: %s\n", e.what());
        return 2;
      }
    } else if (a == "--video-codec") {
      try {
        video_cfg.codec = scenarios::parse_video_codec(value("--video-codec"));
      } catch (const std::exception& e) {
        std::fprintf(stderr, "shark run: %s\n", e.what());
        return 2;
      }
    } else if (!a.empty() && a[0] == '-') {
      std::fprintf(stderr, "shark run: unknown option '%s'\n", a.c_str());
      run_usage(stderr);
      return 2;
    } else if (path.empty()) {
      path = a;
    } else {
      std::fprintf(stderr, "shark run: more than one scenario given ('%s')\n", a.c_str());
      return 2;
    }
  }
  if (path.empty()) {
    run_usage(stderr);
    return 2;
  }
  scenarios::Scenario scenario;
  try {
    scenario = scenarios::load_scenario(path);
    for (const auto& s : sets) {
      if (s.rfind('@', 0) == 0) {
        for (const auto& o : scenarios::batch::read_overlay(s.substr(1))) {
          try {
            scenarios::apply_override(scenario, o);
          } catch (const std::exception& e) {
            throw std::runtime_error(s.substr(1) + ": " + e.what());
          }
        }
      } else {
        scenarios::apply_override(scenario, s);
      }
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "shark run: %s\n", e.what());
    return 2;
  }
  scenarios::RunOptions opt;
  opt.out_dir = out_dir.empty() ? scenarios::default_out_dir(scenario) : out_dir;
  opt.plots = plots;
  // The video writers open before the run (a folder that cannot take them
  // is an error now, not after the run).
  std::unique_ptr<scenarios::VideoRecorder> recorder;
  if (video) {
    try {
      std::filesystem::create_directories(opt.out_dir);
      recorder = std::make_unique<scenarios::VideoRecorder>(
          video_cfg, scenario, scenarios::make_track(scenario), opt.out_dir);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "shark run: --video: %s\n", e.what());
      return 2;
    }
    opt.observe = recorder->observer();
  }
  const bool tty = isatty(STDERR_FILENO) != 0;
  if (tty)
    opt.progress = [](double t, double limit) {
      std::fprintf(stderr, "\r  sim time %7.1f s / %.0f s", t, limit);
      std::fflush(stderr);
    };
  const scenarios::RunOutcome o = scenarios::run_scenario(scenario, opt);
  if (tty) std::fprintf(stderr, "\r%60s\r", "");
  if (recorder) recorder->finish();
  print_summary(o, opt.out_dir);
  if (recorder) {
    std::printf("video: %s (%zu frames at %g fps of sim time)\n", recorder->topdown_path().c_str(),
                recorder->topdown_frames(), video_cfg.fps);
    if (!recorder->camera_path().empty())
      std::printf("video: %s (%zu camera frames)\n", recorder->camera_path().c_str(),
                  recorder->camera_frames());
    std::printf("video: drawing and encoding took %.2f s wall, %.2f s CPU\n",
                recorder->wall_time_s(), recorder->cpu_time_s());
    if (!recorder->error().empty()) std::printf("video: stopped: %s\n", recorder->error().c_str());
  }
  if (o.result == "pass") return 0;
  if (o.result == "fail") return 1;
  return 2;
}

}  // namespace shark::cli
