#include "scenarios/compare.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>

#include <nlohmann/json.hpp>

namespace shark::scenarios {

RunSummary read_report(const std::string& run_dir) {
  const std::string file = (std::filesystem::path(run_dir) / "report.json").string();
  std::ifstream in(file, std::ios::binary);
  if (!in) throw std::runtime_error("cannot open '" + file + "'");
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(file + ": not a report: " + e.what());
  }
  auto field = [&](const nlohmann::json& obj, const char* key) -> const nlohmann::json& {
    if (!obj.contains(key)) throw std::runtime_error(file + ": no field '" + key + "'");
    return obj[key];
  };
  // Numbers may be null (a metric of a run that never drove).
  auto number = [&](const nlohmann::json& obj, const char* key) {
    const nlohmann::json& v = field(obj, key);
    if (v.is_null()) return 0.0;
    if (!v.is_number()) throw std::runtime_error(file + ": field '" + key + "' is not a number");
    return v.get<double>();
  };
  try {
    RunSummary r;
    r.dir = run_dir;
    r.scenario = field(j, "scenario").get<std::string>();
    r.result = field(j, "result").get<std::string>();
    for (const auto& lap : field(j, "laps")) r.laps_s.push_back(number(lap, "time_s"));
    const nlohmann::json& m = field(j, "metrics");
    r.lat_accel_std_mps2 = number(m, "lat_accel_std_mps2");
    r.lateral_error_mean_m = number(m, "lateral_error_mean_m");
    r.lateral_error_rms_m = number(m, "lateral_error_rms_m");
    r.avg_speed_mps = number(m, "avg_speed_mps");
    r.avg_sideslip_rad = number(m, "avg_sideslip_rad");
    r.avg_rear_slip_rad = m.contains("avg_rear_slip_rad")
                              ? number(m, "avg_rear_slip_rad")
                              : std::numeric_limits<double>::quiet_NaN();
    r.max_lat_accel_mps2 = number(m, "max_lat_accel_mps2");
    r.cones_hit = static_cast<int>(number(m, "cones_hit"));
    r.off_course = static_cast<int>(number(m, "off_course"));
    r.total_time_s = number(j, "total_time_s");
    // Reports from before the localization issue have no such fields.
    if (m.contains("localization_rmse_m")) {
      r.localization_rmse_m = number(m, "localization_rmse_m");
      r.localization_max_error_m = number(m, "localization_max_error_m");
      r.heading_rmse_rad = number(m, "heading_rmse_rad");
    }
    read_last_lap(run_dir, r);
    return r;
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(file + ": " + e.what());
  }
}

void read_last_lap(const std::string& run_dir, RunSummary& r) {
  r.has_last_lap = false;
  const std::filesystem::path dir(run_dir);
  std::ifstream tj(dir / "track.json", std::ios::binary);
  std::ifstream tc(dir / "telemetry.csv", std::ios::binary);
  if (!tj || !tc) return;
  double ax = 0, ay = 0, bx = 0, by = 0;
  try {
    const nlohmann::json t = nlohmann::json::parse(tj);
    const nlohmann::json& g = t.at("start_finish");
    if (!g.is_array() || g.size() != 2) return;
    ax = g[0].at(0).get<double>(), ay = g[0].at(1).get<double>();
    bx = g[1].at(0).get<double>(), by = g[1].at(1).get<double>();
  } catch (const nlohmann::json::exception&) {
    return;  // no gate (or an older track.json): no last-lap rows
  }
  // Columns by name.
  std::string line;
  if (!std::getline(tc, line)) return;
  std::vector<std::string> names;
  {
    std::stringstream ss(line);
    std::string c;
    while (std::getline(ss, c, ',')) names.push_back(c);
  }
  auto col = [&](const char* n) {
    const auto it = std::find(names.begin(), names.end(), n);
    return it == names.end() ? -1 : static_cast<int>(it - names.begin());
  };
  const int it = col("time"), ix = col("x"), iy = col("y"), iu = col("U"), iv = col("V"),
            iay = col("a_y"), iey = col("e_y"), ib = col("sideslip"), ias = col("as_state"),
            iar = col("rear_slip");
  if (std::min({it, ix, iy, iu, iv, iay, iey, ib, ias}) < 0) return;
  std::vector<LapSample> rows;
  std::vector<std::string> cells;
  while (std::getline(tc, line)) {
    cells.clear();
    std::stringstream ss(line);
    std::string c;
    while (std::getline(ss, c, ',')) cells.push_back(c);
    if (cells.size() < names.size() || cells[static_cast<std::size_t>(ias)] != "driving") continue;
    auto d = [&](int i) {
      return std::strtod(cells[static_cast<std::size_t>(i)].c_str(), nullptr);
    };
    rows.push_back({d(it), d(ix), d(iy), std::hypot(d(iu), d(iv)), d(iay), d(iey), d(ib),
                    iar < 0 ? std::numeric_limits<double>::quiet_NaN() : d(iar)});
  }
  last_lap_window(rows, ax, ay, bx, by, r);
}

void last_lap_window(const std::vector<LapSample>& rows, double ax, double ay, double bx, double by,
                     RunSummary& r) {
  r.has_last_lap = false;
  // Forward crossings of the gate a-b: the side of the line changes and the
  // crossing point lies between a and b. Forward = the first crossing's way.
  const double gx = bx - ax, gy = by - ay, g2 = gx * gx + gy * gy;
  if (!(g2 > 0.0)) return;
  std::vector<std::size_t> cross;  // index of the first row past the gate
  double forward = 0.0;
  for (std::size_t i = 1; i < rows.size(); ++i) {
    const double s0 = gx * (rows[i - 1].y_m - ay) - gy * (rows[i - 1].x_m - ax);
    const double s1 = gx * (rows[i].y_m - ay) - gy * (rows[i].x_m - ax);
    if ((s0 < 0.0) == (s1 < 0.0)) continue;
    const double f = s0 / (s0 - s1);
    const double px = rows[i - 1].x_m + f * (rows[i].x_m - rows[i - 1].x_m);
    const double py = rows[i - 1].y_m + f * (rows[i].y_m - rows[i - 1].y_m);
    const double u = ((px - ax) * gx + (py - ay) * gy) / g2;
    if (u < 0.0 || u > 1.0) continue;
    const double dir = s1 > s0 ? 1.0 : -1.0;
    if (forward == 0.0) forward = dir;
    if (dir == forward) cross.push_back(i);
  }
  if (cross.size() < 2) return;
  const std::size_t from = cross[cross.size() - 2], to = cross.back();
  double n = 0, mean_ay = 0, m2_ay = 0, ey2 = 0, speed = 0, beta = 0, alpha_r = 0;
  for (std::size_t i = from; i < to; ++i) {
    const LapSample& q = rows[i];
    n += 1.0;
    const double d = q.ay_mps2 - mean_ay;
    mean_ay += d / n;
    m2_ay += d * (q.ay_mps2 - mean_ay);
    ey2 += q.ey_m * q.ey_m;
    speed += q.speed_mps;
    beta += std::abs(q.sideslip_rad);
    alpha_r += std::abs(q.rear_slip_rad);  // NaN stays NaN: not recorded
  }
  if (n < 1.0) return;
  r.has_last_lap = true;
  r.last_lap_time_s = rows[to].t_s - rows[from].t_s;
  r.last_lap_lat_accel_std_mps2 = std::sqrt(m2_ay / n);
  r.last_lap_lateral_error_rms_m = std::sqrt(ey2 / n);
  r.last_lap_avg_speed_mps = speed / n;
  r.last_lap_avg_sideslip_rad = beta / n;
  r.last_lap_avg_rear_slip_rad = alpha_r / n;
}

std::string comparison_table(const std::vector<RunSummary>& runs) {
  std::ostringstream os;
  char buf[128];
  const int label_w = 36, col_w = 18;
  auto row = [&](const std::string& label, auto cell) {
    std::snprintf(buf, sizeof buf, "%-*s", label_w, label.c_str());
    os << buf;
    for (const auto& r : runs) {
      std::snprintf(buf, sizeof buf, "%*s", col_w, cell(r).c_str());
      os << buf;
    }
    os << "\n";
  };
  auto num = [](double v, int d) {
    char b[64];
    std::snprintf(b, sizeof b, "%.*f", d, v);
    return std::string(b);
  };
  auto name = [](const RunSummary& r) {
    std::string n = std::filesystem::path(r.dir).filename().string();
    if (n.empty()) n = std::filesystem::path(r.dir).parent_path().filename().string();
    return n.size() > 17 ? n.substr(n.size() - 17) : n;
  };
  row("run", name);
  row("result", [](const RunSummary& r) { return r.result; });
  row("std dev of lateral acceleration (m/s^2)",
      [&](const RunSummary& r) { return num(r.lat_accel_std_mps2, 3); });
  row("lateral error mean |e_y| (m)",
      [&](const RunSummary& r) { return num(r.lateral_error_mean_m, 3); });
  row("lateral error RMS (m)", [&](const RunSummary& r) { return num(r.lateral_error_rms_m, 3); });
  row("average speed (m/s)", [&](const RunSummary& r) { return num(r.avg_speed_mps, 3); });
  // The paper's "sideslip angle" is the rear tyre's (eq. 20, limited by
  // eq. 26); the body's |beta| is kept beside it.
  auto maybe = [&](double v, int d) { return std::isnan(v) ? std::string("-") : num(v, d); };
  row("average sideslip angle |alpha_r| (rad)",
      [&](const RunSummary& r) { return maybe(r.avg_rear_slip_rad, 4); });
  row("average body sideslip |beta| (rad)",
      [&](const RunSummary& r) { return num(r.avg_sideslip_rad, 4); });
  row("max lateral acceleration (m/s^2)",
      [&](const RunSummary& r) { return num(r.max_lat_accel_mps2, 3); });
  std::size_t max_laps = 0;
  for (const auto& r : runs) max_laps = std::max(max_laps, r.laps_s.size());
  for (std::size_t i = 0; i < max_laps; ++i)
    row("lap " + std::to_string(i + 1) + " time (s)", [&](const RunSummary& r) {
      return i < r.laps_s.size() ? num(r.laps_s[i], 3) : std::string("-");
    });
  auto last = [&](double RunSummary::*f, int d) {
    return [&, f, d](const RunSummary& r) { return r.has_last_lap ? num(r.*f, d) : "-"; };
  };
  row("last lap: std dev of lat. accel (m/s^2)", last(&RunSummary::last_lap_lat_accel_std_mps2, 3));
  row("last lap: lateral error RMS (m)", last(&RunSummary::last_lap_lateral_error_rms_m, 3));
  row("last lap: average speed (m/s)", last(&RunSummary::last_lap_avg_speed_mps, 3));
  row("last lap: sideslip angle |alpha_r| (rad)", [&](const RunSummary& r) {
    return r.has_last_lap ? maybe(r.last_lap_avg_rear_slip_rad, 4) : std::string("-");
  });
  row("last lap: body sideslip |beta| (rad)", last(&RunSummary::last_lap_avg_sideslip_rad, 4));
  row("last lap: time, telemetry (s)", last(&RunSummary::last_lap_time_s, 2));
  row("localization RMSE (m)", [&](const RunSummary& r) { return num(r.localization_rmse_m, 4); });
  row("localization max error (m)",
      [&](const RunSummary& r) { return num(r.localization_max_error_m, 4); });
  row("heading RMSE (rad)", [&](const RunSummary& r) { return num(r.heading_rmse_rad, 5); });
  row("DOO (cones hit)", [](const RunSummary& r) { return std::to_string(r.cones_hit); });
  row("OC (off course)", [](const RunSummary& r) { return std::to_string(r.off_course); });
  row("total time incl. penalties (s)",
      [&](const RunSummary& r) { return num(r.total_time_s, 3); });
  return os.str();
}

}  // namespace shark::scenarios
