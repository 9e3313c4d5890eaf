#include "scenarios/compare.h"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace shark::scenarios {

namespace {

// report.json is ours: every key used here occurs once, so a key lookup and
// a number or string read after it is all the parsing needed.
std::size_t value_pos(const std::string& text, const std::string& key, const std::string& file,
                      std::size_t from = 0) {
  const std::string k = "\"" + key + "\":";
  const auto p = text.find(k, from);
  if (p == std::string::npos) throw std::runtime_error(file + ": no field '" + key + "'");
  auto v = p + k.size();
  while (v < text.size() && text[v] == ' ') ++v;
  return v;
}

double number_at(const std::string& text, std::size_t pos, const std::string& file,
                 const std::string& key) {
  const char* begin = text.c_str() + pos;
  char* end = nullptr;
  const double v = std::strtod(begin, &end);
  if (end == begin) {
    if (text.compare(pos, 4, "null") == 0) return 0.0;
    throw std::runtime_error(file + ": field '" + key + "' is not a number");
  }
  return v;
}

double number(const std::string& text, const std::string& key, const std::string& file) {
  return number_at(text, value_pos(text, key, file), file, key);
}

std::string string_field(const std::string& text, const std::string& key, const std::string& file) {
  auto p = value_pos(text, key, file);
  if (p >= text.size() || text[p] != '"')
    throw std::runtime_error(file + ": field '" + key + "' is not a string");
  std::string out;
  for (++p; p < text.size() && text[p] != '"'; ++p) {
    if (text[p] == '\\' && p + 1 < text.size()) ++p;
    out += text[p];
  }
  return out;
}

}  // namespace

RunSummary read_report(const std::string& run_dir) {
  const std::string file = (std::filesystem::path(run_dir) / "report.json").string();
  std::ifstream in(file, std::ios::binary);
  if (!in) throw std::runtime_error("cannot open '" + file + "'");
  std::ostringstream buf;
  buf << in.rdbuf();
  const std::string t = buf.str();
  RunSummary r;
  r.dir = run_dir;
  r.scenario = string_field(t, "scenario", file);
  r.result = string_field(t, "result", file);
  // laps: the "time_s" values between "laps": [ and the matching ].
  const auto lb = value_pos(t, "laps", file);
  int depth = 0;
  std::size_t le = lb;
  for (; le < t.size(); ++le) {
    if (t[le] == '[') ++depth;
    if (t[le] == ']' && --depth == 0) break;
  }
  for (auto p = t.find("\"time_s\":", lb); p != std::string::npos && p < le;
       p = t.find("\"time_s\":", p + 1))
    r.laps_s.push_back(number_at(t, p + 9, file, "laps.time_s"));
  r.lat_accel_std_mps2 = number(t, "lat_accel_std_mps2", file);
  r.lateral_error_mean_m = number(t, "lateral_error_mean_m", file);
  r.lateral_error_rms_m = number(t, "lateral_error_rms_m", file);
  r.avg_speed_mps = number(t, "avg_speed_mps", file);
  r.avg_sideslip_rad = number(t, "avg_sideslip_rad", file);
  r.max_lat_accel_mps2 = number(t, "max_lat_accel_mps2", file);
  r.cones_hit = static_cast<int>(number(t, "cones_hit", file));
  r.off_course = static_cast<int>(number(t, "off_course", file));
  r.total_time_s = number(t, "total_time_s", file);
  // Reports from before the localization issue have no such fields.
  auto optional_number = [&](const std::string& key) {
    return t.find("\"" + key + "\":") == std::string::npos ? 0.0 : number(t, key, file);
  };
  r.localization_rmse_m = optional_number("localization_rmse_m");
  r.localization_max_error_m = optional_number("localization_max_error_m");
  r.heading_rmse_rad = optional_number("heading_rmse_rad");
  return r;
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
