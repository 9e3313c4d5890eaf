#include "scenarios/compare.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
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
    return r;
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(file + ": " + e.what());
  }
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
  row("average sideslip |beta| (rad)",
      [&](const RunSummary& r) { return num(r.avg_sideslip_rad, 4); });
  row("max lateral acceleration (m/s^2)",
      [&](const RunSummary& r) { return num(r.max_lat_accel_mps2, 3); });
  std::size_t max_laps = 0;
  for (const auto& r : runs) max_laps = std::max(max_laps, r.laps_s.size());
  for (std::size_t i = 0; i < max_laps; ++i)
    row("lap " + std::to_string(i + 1) + " time (s)", [&](const RunSummary& r) {
      return i < r.laps_s.size() ? num(r.laps_s[i], 3) : std::string("-");
    });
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
