#include "scenarios/fig15.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <sstream>
#include <stdexcept>

#include "scenarios/batch/batch.h"
#include "scenarios/config_io.h"
#include "scenarios/runner/runner.h"
#include "scenarios/track_workers.h"
#include "sim/cone_sensor.h"

namespace shark::scenarios {

namespace fs = std::filesystem;

namespace {

// The paper's CNN figure within 10 m (§III-B).
constexpr double kPaperLidarWithin10m = 0.767573;

std::string num(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

std::string fixed6(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.6f", v);
  return buf;
}

std::string json_string(const std::string& s) {
  std::string o = "\"";
  for (const char ch : s) {
    if (ch == '"' || ch == '\\') {
      o += '\\';
      o += ch;
    } else if (static_cast<unsigned char>(ch) < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\u%04x", static_cast<unsigned>(ch));
      o += buf;
    } else {
      o += ch;
    }
  }
  return o + "\"";
}

void count(Fig15Bin& b, const DetectionVerdict& v) {
  if (v.truth < 0) {
    ++b.unmatched;
    return;
  }
  ++b.matched;
  b.coloured += v.coloured;
  b.correct += v.correct;
}

}  // namespace

const char* to_string(Fig15Source s) {
  switch (s) {
    case Fig15Source::Lidar:
      return "lidar";
    case Fig15Source::Camera:
      return "camera";
    case Fig15Source::Map:
      return "map";
  }
  return "?";
}

Fig15Result make_fig15_result(const Fig15Config& cfg) {
  if (!(cfg.max_range_m > 0.0) || !std::isfinite(cfg.max_range_m))
    throw std::invalid_argument("fig15: max_range_m must be > 0");
  if (!(cfg.bin_m > 0.0) || cfg.bin_m > cfg.max_range_m)
    throw std::invalid_argument("fig15: the bin width must be in (0, " + num(cfg.max_range_m) +
                                "] m, got " + num(cfg.bin_m));
  if (!(cfg.match_radius_m > 0.0) || !(cfg.map_radius_m > 0.0) || !(cfg.near_m > 0.0))
    throw std::invalid_argument("fig15: match, map and near radii must be > 0");
  Fig15Result r;
  // Bin edges as multiples of the width (no drift from repeated sums); the
  // last bin ends at max_range_m.
  const int n = static_cast<int>(std::ceil(cfg.max_range_m / cfg.bin_m - 1e-9));
  for (std::size_t s = 0; s < kFig15Sources; ++s) {
    Fig15Curve& c = r.curves[s];
    c.source = static_cast<Fig15Source>(s);
    for (int i = 0; i < n; ++i) {
      Fig15Bin b;
      b.lo_m = i * cfg.bin_m;
      b.hi_m = std::min((i + 1) * cfg.bin_m, cfg.max_range_m);
      c.bins.push_back(b);
    }
    c.near.hi_m = cfg.near_m;
    c.all.hi_m = cfg.max_range_m;
  }
  return r;
}

Fig15Probe::Fig15Probe(const Fig15Config& cfg, const tracks::Track& track, Fig15Result& into)
    : cfg_(cfg),
      out_(into),
      probes_{
          {track, cfg.match_radius_m}, {track, cfg.match_radius_m}, {track, cfg.match_radius_m}} {}

void Fig15Probe::add(Fig15Source s, const autonomy::ConeObservations& frame,
                     const std::vector<sim::ConeStatus>& truth) {
  PerceptionProbe& p = probes_[static_cast<std::size_t>(s)];
  p.on_frame(frame, prev_.x_m, prev_.y_m, prev_.yaw_rad, truth);
  Fig15Curve& c = out_.curves[static_cast<std::size_t>(s)];
  ++c.frames;
  for (const DetectionVerdict& v : p.last_frame()) {
    if (!(v.range_m < cfg_.max_range_m)) continue;  // also drops non-finite positions
    const auto i = static_cast<std::size_t>(v.range_m / cfg_.bin_m);
    count(c.bins[std::min(i, c.bins.size() - 1)], v);
    count(c.all, v);
    if (v.range_m <= cfg_.near_m) count(c.near, v);
  }
}

void Fig15Probe::observe(const sim::World& world, const autonomy::Stack& stack) {
  const autonomy::VehicleStateEstimate now = sim::true_state(world);
  if (!have_prev_) {
    prev_ = now;
    have_prev_ = true;
  }
  const autonomy::StackDiagnostics& d = stack.diagnostics();
  if (d.lidar_scans != lidar_scans_) {
    lidar_scans_ = d.lidar_scans;
    add(Fig15Source::Lidar, stack.lidar_cones(), world.cones());
    if (const autonomy::ConeMapper* mp = stack.mapper()) {
      // The map's cones near the car, in the car's true body frame (the
      // probe takes them back to the world with the same pose).
      const double c = std::cos(prev_.yaw_rad), s = std::sin(prev_.yaw_rad);
      map_frame_.stamp_s = prev_.stamp_s;
      map_frame_.cones.clear();
      for (const autonomy::MappedCone& m :
           mp->grid().cones(prev_.x_m, prev_.y_m, cfg_.map_radius_m)) {
        const double dx = m.x_m - prev_.x_m, dy = m.y_m - prev_.y_m;
        autonomy::ConeObservation o;
        o.x_m = c * dx + s * dy;
        o.y_m = -s * dx + c * dy;
        o.color = m.color;
        o.p_left = m.p_left;
        o.p_right = m.p_right;
        map_frame_.cones.push_back(o);
      }
      add(Fig15Source::Map, map_frame_, world.cones());
    }
  }
  if (d.camera_frames != camera_frames_) {
    camera_frames_ = d.camera_frames;
    add(Fig15Source::Camera, stack.camera_cones(), world.cones());
  }
  prev_ = now;
}

namespace {

// A track's record and its own curves, as a worker's result: one field list
// for writing (Io = ResultWriter, const Track and Result) and reading back.
template <class Io, class Track, class Result>
void track_fields(Io& io, Track& t, Result& r) {
  io.io(t.seed);
  io.io(t.track);
  io.io(t.result);
  io.io(t.reason);
  io.io(t.laps);
  io.io(t.sim_time_s);
  io.io(t.frames);
  auto& p = t.perception;
  io.io(p.cones);
  io.io(p.frames);
  io.io(p.mean_detections);
  io.io(p.matched);
  io.io(p.false_positives);
  io.io(p.coloured);
  io.io(p.colour_correct);
  io.io(p.coloured_10m);
  io.io(p.colour_correct_10m);
  io.io(p.position_rmse_m);
  io.io(p.detector_precision);
  auto counts = [&io](auto& b) {
    io.io(b.matched);
    io.io(b.coloured);
    io.io(b.correct);
    io.io(b.unmatched);
  };
  for (auto& c : r.curves) {
    io.io(c.frames);
    for (auto& b : c.bins) counts(b);
    counts(c.near);
    counts(c.all);
  }
}

// Adds one track's curves (the same bins) into the run's.
void add_curves(const Fig15Result& from, Fig15Result& into) {
  auto add = [](const Fig15Bin& a, Fig15Bin& b) {
    b.matched += a.matched;
    b.coloured += a.coloured;
    b.correct += a.correct;
    b.unmatched += a.unmatched;
  };
  for (std::size_t s = 0; s < kFig15Sources; ++s) {
    const Fig15Curve& a = from.curves[s];
    Fig15Curve& b = into.curves[s];
    b.frames += a.frames;
    for (std::size_t i = 0; i < a.bins.size(); ++i) add(a.bins[i], b.bins[i]);
    add(a.near, b.near);
    add(a.all, b.all);
  }
}

}  // namespace

Fig15Result run_fig15(const Fig15Config& cfg, const Fig15Progress& progress) {
  if (cfg.tracks < 1) throw std::runtime_error("fig15: tracks must be >= 1");
  if (!(cfg.time_limit_s > 0.0)) throw std::runtime_error("fig15: time_limit_s must be > 0");
  if (cfg.jobs < 1) throw std::runtime_error("fig15: jobs must be >= 1");
  Fig15Result r = make_fig15_result(cfg);
  const int n = cfg.replace_track ? cfg.tracks : 1;
  // One track's run into a result of its own (the counts are sums, so the
  // tracks' results add up to one run after another).
  auto one_track = [&cfg](int i) {
    Fig15Result mine = make_fig15_result(cfg);
    Scenario sc = cfg.scenario;
    sc.time_limit_s = cfg.time_limit_s;
    Fig15Track rec;
    if (cfg.replace_track) {
      sc.track = TrackSource{};
      sc.track.kind = TrackSourceKind::Generate;
      sc.track.generate_seed = cfg.seed + static_cast<std::uint64_t>(i);
      sc.track.generator = cfg.scenario.track.generator;
      rec.seed = sc.track.generate_seed;
    }
    const tracks::Track track = make_track(sc);
    Fig15Probe probe(cfg, track, mine);
    const RunOutcome o = simulate(sc, track, {}, [&](const StepView& v) {
      probe.observe(v.world, v.stack);
      return true;
    });
    rec.track = track.name;
    rec.result = o.result;
    rec.reason = o.reason;
    rec.laps = o.laps.size();
    rec.sim_time_s = o.sim_time_s;
    rec.perception = o.perception;
    for (std::size_t s = 0; s < kFig15Sources; ++s) rec.frames[s] = mine.curves[s].frames;
    ResultWriter out;
    track_fields(out, rec, mine);
    return out.take();
  };
  run_track_workers(n, cfg.jobs, one_track, [&](int i, std::string&& bytes) {
    Fig15Track rec;
    Fig15Result mine = make_fig15_result(cfg);
    ResultReader in(bytes, "fig15");
    track_fields(in, rec, mine);
    in.done();
    add_curves(mine, r);
    r.tracks.push_back(std::move(rec));
    if (progress) progress(i + 1, n, r.tracks.back());
  });
  return r;
}

std::string fig15_csv(const Fig15Result& r) {
  std::ostringstream o;
  o << "source,bin,range_lo_m,range_hi_m,matched,coloured,correct,uncoloured,unmatched,accuracy\n";
  auto row = [&](const Fig15Curve& c, const char* kind, const Fig15Bin& b) {
    o << to_string(c.source) << ',' << kind << ',' << num(b.lo_m) << ',' << num(b.hi_m) << ','
      << b.matched << ',' << b.coloured << ',' << b.correct << ',' << b.uncoloured() << ','
      << b.unmatched << ',' << (b.coloured ? fixed6(b.accuracy()) : std::string()) << '\n';
  };
  for (const Fig15Curve& c : r.curves) {
    for (const Fig15Bin& b : c.bins) row(c, "range", b);
    row(c, "near", c.near);
    row(c, "all", c.all);
  }
  return o.str();
}

std::string fig15_json(const Fig15Result& r, const Fig15Config& cfg) {
  std::ostringstream j;
  auto bin = [&](const Fig15Bin& b) {
    j << "{\"lo_m\": " << num(b.lo_m) << ", \"hi_m\": " << num(b.hi_m)
      << ", \"matched\": " << b.matched << ", \"coloured\": " << b.coloured
      << ", \"correct\": " << b.correct << ", \"uncoloured\": " << b.uncoloured()
      << ", \"unmatched\": " << b.unmatched
      << ", \"accuracy\": " << (b.coloured ? fixed6(b.accuracy()) : std::string("null")) << "}";
  };
  j << "{\n";
  j << "  \"figure\": \"fig15\",\n";
  j << "  \"scenario\": " << json_string(cfg.scenario.name) << ",\n";
  j << "  \"run_seed\": " << cfg.scenario.seed << ",\n";
  j << "  \"generated_tracks\": " << (cfg.replace_track ? "true" : "false") << ",\n";
  j << "  \"first_track_seed\": " << cfg.seed << ",\n";
  j << "  \"time_limit_s\": " << num(cfg.time_limit_s) << ",\n";
  j << "  \"bin_m\": " << num(cfg.bin_m) << ",\n";
  j << "  \"max_range_m\": " << num(cfg.max_range_m) << ",\n";
  j << "  \"match_radius_m\": " << num(cfg.match_radius_m) << ",\n";
  j << "  \"map_radius_m\": " << num(cfg.map_radius_m) << ",\n";
  j << "  \"near_m\": " << num(cfg.near_m) << ",\n";
  j << "  \"paper_lidar_within_10m\": " << fixed6(kPaperLidarWithin10m) << ",\n";
  j << "  \"tracks\": [";
  for (std::size_t i = 0; i < r.tracks.size(); ++i) {
    const Fig15Track& t = r.tracks[i];
    j << (i ? ",\n" : "\n") << "    {\"seed\": " << t.seed
      << ", \"track\": " << json_string(t.track) << ", \"result\": " << json_string(t.result)
      << ", \"reason\": " << json_string(t.reason) << ", \"laps\": " << t.laps
      << ", \"sim_time_s\": " << fixed6(t.sim_time_s) << ", \"lidar_frames\": " << t.frames[0]
      << ", \"camera_frames\": " << t.frames[1] << ", \"map_frames\": " << t.frames[2] << "}";
  }
  j << "\n  ],\n  \"curves\": {";
  for (std::size_t s = 0; s < kFig15Sources; ++s) {
    const Fig15Curve& c = r.curves[s];
    j << (s ? ",\n" : "\n") << "    " << json_string(to_string(c.source))
      << ": {\n      \"frames\": " << c.frames << ",\n      \"near\": ";
    bin(c.near);
    j << ",\n      \"all\": ";
    bin(c.all);
    j << ",\n      \"bins\": [";
    for (std::size_t i = 0; i < c.bins.size(); ++i) {
      j << (i ? ",\n        " : "\n        ");
      bin(c.bins[i]);
    }
    j << "\n      ]\n    }";
  }
  j << "\n  }\n}\n";
  return j.str();
}

bool write_fig15(const std::string& dir, const Fig15Result& r, const Fig15Config& cfg, bool plot) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw std::runtime_error("fig15: cannot create '" + dir + "': " + ec.message());
  batch::write_file((fs::path(dir) / "fig15.csv").string(), fig15_csv(r));
  batch::write_file((fs::path(dir) / "fig15.json").string(), fig15_json(r, cfg));
  // The scenario as run (before its track was replaced), to run it again.
  batch::write_file((fs::path(dir) / "resolved.yaml").string(), write_scenario(cfg.scenario));
  if (!plot) return true;
  auto quote = [](const std::string& s) {
    std::string o = "'";
    for (const char c : s) o += c == '\'' ? std::string("'\\''") : std::string(1, c);
    return o + "'";
  };
  const std::string script = std::string(SHARK_SOURCE_DIR) + "/plots/fig15_plot.py";
  const std::string cmd = "/usr/bin/python3 " + quote(script) + " " + quote(dir);
  const int rc = std::system(cmd.c_str());
  if (rc != 0) {
    std::fprintf(stderr, "warning: the Fig. 15 plot failed (exit %d): %s\n", rc, cmd.c_str());
    return false;
  }
  return true;
}

}  // namespace shark::scenarios
