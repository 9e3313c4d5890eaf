// The one place scenario YAML is read and written. Each config struct has a
// field table; load, write and --set overrides all walk the same tables.
#include "scenarios/config_io.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <utility>
#include <vector>

#include "tracks/stock.h"

namespace shark::scenarios {

namespace fs = std::filesystem;

const char* to_string(EventKind k) { return k == EventKind::ResStop ? "res_stop" : "res_go"; }

namespace {

struct Ctx {
  std::string file;      // named in errors
  std::string base_dir;  // relative track files
};

[[noreturn]] void fail(const Ctx& ctx, const YAML::Node& node, const std::string& key,
                       const std::string& what) {
  std::ostringstream os;
  os << ctx.file;
  const YAML::Mark m = node.IsDefined() ? node.Mark() : YAML::Mark::null_mark();
  if (m.line >= 0) os << ":" << m.line + 1 << ":" << m.column + 1;
  os << ": " << (key.empty() ? std::string("<top>") : key) << ": " << what;
  throw std::runtime_error(os.str());
}

std::string join(const std::string& prefix, const std::string& key) {
  return prefix.empty() ? key : prefix + "." + key;
}

std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t sub = prev[j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1);
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, sub});
    }
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

std::string nearest(const std::string& word, const std::vector<std::string>& known) {
  std::string best;
  std::size_t best_d = std::numeric_limits<std::size_t>::max();
  for (const auto& k : known) {
    const std::size_t d = edit_distance(word, k);
    if (d < best_d) {
      best_d = d;
      best = k;
    }
  }
  return best;
}

std::string suggestion(const std::string& word, const std::vector<std::string>& known) {
  if (known.empty()) return "";
  return " (did you mean '" + nearest(word, known) + "'?)";
}

// Shortest text that reads back to the same double.
std::string format_double(double v) {
  char buf[64];
  const auto res = std::to_chars(buf, buf + sizeof buf, v);
  std::string s(buf, res.ptr);
  if (s.find_first_of(".e") == std::string::npos && s.find("inf") == std::string::npos &&
      s.find("nan") == std::string::npos)
    s += ".0";
  return s;
}

const YAML::Node& require_scalar(const YAML::Node& n, const Ctx& ctx, const std::string& key,
                                 const char* type) {
  if (!n.IsScalar()) fail(ctx, n, key, std::string("wrong type: expected ") + type);
  return n;
}

double read_double(const YAML::Node& n, const Ctx& ctx, const std::string& key, double lo,
                   double hi, const char* unit) {
  require_scalar(n, ctx, key, "a number");
  double v = 0.0;
  try {
    v = n.as<double>();
  } catch (const YAML::Exception&) {
    fail(ctx, n, key, "wrong type: expected a number, got '" + n.Scalar() + "'");
  }
  if (!std::isfinite(v) || v < lo || v > hi) {
    std::ostringstream os;
    os << "value " << n.Scalar() << " out of range [" << format_double(lo) << ", "
       << format_double(hi) << "]" << (unit[0] ? " " : "") << unit;
    fail(ctx, n, key, os.str());
  }
  return v;
}

long long read_int(const YAML::Node& n, const Ctx& ctx, const std::string& key, long long lo,
                   long long hi) {
  require_scalar(n, ctx, key, "an integer");
  long long v = 0;
  try {
    v = n.as<long long>();
  } catch (const YAML::Exception&) {
    fail(ctx, n, key, "wrong type: expected an integer, got '" + n.Scalar() + "'");
  }
  if (v < lo || v > hi) {
    std::ostringstream os;
    os << "value " << v << " out of range [" << lo << ", " << hi << "]";
    fail(ctx, n, key, os.str());
  }
  return v;
}

bool read_bool(const YAML::Node& n, const Ctx& ctx, const std::string& key) {
  require_scalar(n, ctx, key, "true or false");
  try {
    return n.as<bool>();
  } catch (const YAML::Exception&) {
    fail(ctx, n, key, "wrong type: expected true or false, got '" + n.Scalar() + "'");
  }
}

// ---- field tables --------------------------------------------------------

template <class T>
struct Field {
  std::string key;
  std::string help;  // unit and meaning, written as a comment
  std::function<void(const YAML::Node&, T&, const Ctx&, const std::string& dotted)> load;
  std::function<void(YAML::Emitter&, const T&)> write;
  bool nested = false;
};
template <class T>
using Table = std::vector<Field<T>>;

template <class T>
Field<T> real(const char* key, double T::*m, double lo, double hi, const char* unit,
              const char* help = "") {
  Field<T> f;
  f.key = key;
  f.help = std::string(unit) + (help[0] && unit[0] ? ", " : "") + help;
  f.load = [=](const YAML::Node& n, T& o, const Ctx& c, const std::string& k) {
    o.*m = read_double(n, c, k, lo, hi, unit);
  };
  f.write = [=](YAML::Emitter& e, const T& o) { e << format_double(o.*m); };
  return f;
}

template <class T, class I>
Field<T> integer(const char* key, I T::*m, long long lo, long long hi, const char* help = "") {
  Field<T> f;
  f.key = key;
  f.help = help;
  f.load = [=](const YAML::Node& n, T& o, const Ctx& c, const std::string& k) {
    o.*m = static_cast<I>(read_int(n, c, k, lo, hi));
  };
  f.write = [=](YAML::Emitter& e, const T& o) { e << std::to_string(o.*m); };
  return f;
}

template <class T>
Field<T> flag(const char* key, bool T::*m, const char* help = "") {
  Field<T> f;
  f.key = key;
  f.help = help;
  f.load = [=](const YAML::Node& n, T& o, const Ctx& c, const std::string& k) {
    o.*m = read_bool(n, c, k);
  };
  f.write = [=](YAML::Emitter& e, const T& o) { e << (o.*m ? "true" : "false"); };
  return f;
}

template <class E>
using Names = std::vector<std::pair<std::string, E>>;

template <class E>
E read_enum(const YAML::Node& n, const Ctx& c, const std::string& k, const Names<E>& names) {
  require_scalar(n, c, k, "a name");
  std::vector<std::string> known;
  for (const auto& [name, v] : names) {
    if (name == n.Scalar()) return v;
    known.push_back(name);
  }
  std::string list;
  for (const auto& s : known) list += (list.empty() ? "" : ", ") + s;
  fail(c, n, k,
       "unknown value '" + n.Scalar() + "'" + suggestion(n.Scalar(), known) + "; one of: " + list);
}

template <class E>
std::string enum_name(E v, const Names<E>& names) {
  for (const auto& [name, e] : names)
    if (e == v) return name;
  return "?";
}

template <class T, class E>
Field<T> enumeration(const char* key, E T::*m, Names<E> names, const char* help = "") {
  Field<T> f;
  f.key = key;
  f.help = help;
  f.load = [=](const YAML::Node& n, T& o, const Ctx& c, const std::string& k) {
    o.*m = read_enum(n, c, k, names);
  };
  f.write = [=](YAML::Emitter& e, const T& o) { e << enum_name(o.*m, names); };
  return f;
}

template <class T>
void load_table(const YAML::Node& node, T& obj, const Table<T>& table, const Ctx& ctx,
                const std::string& prefix) {
  if (node.IsNull()) return;  // "vehicle:" with nothing under it keeps the defaults
  if (!node.IsMap()) fail(ctx, node, prefix, "wrong type: expected a mapping of keys");
  for (const auto& kv : node) {
    const YAML::Node key_node = kv.first;
    if (!key_node.IsScalar()) fail(ctx, key_node, prefix, "keys must be names");
    const std::string key = key_node.Scalar();
    const auto f =
        std::find_if(table.begin(), table.end(), [&](const Field<T>& x) { return x.key == key; });
    if (f == table.end()) {
      std::vector<std::string> known;
      for (const auto& x : table) known.push_back(x.key);
      fail(ctx, key_node, join(prefix, key), "unknown key" + suggestion(key, known));
    }
    f->load(kv.second, obj, ctx, join(prefix, key));
  }
}

template <class T>
void write_table(YAML::Emitter& e, const T& obj, const Table<T>& table) {
  e << YAML::BeginMap;
  for (const auto& f : table) {
    e << YAML::Key << f.key << YAML::Value;
    f.write(e, obj);
    if (!f.nested && !f.help.empty()) e << YAML::Comment(f.help);
  }
  e << YAML::EndMap;
}

template <class T, class S>
Field<T> nested(const char* key, S T::*m, const Table<S>& (*table)()) {
  Field<T> f;
  f.key = key;
  f.nested = true;
  f.load = [=](const YAML::Node& n, T& o, const Ctx& c, const std::string& k) {
    load_table(n, o.*m, table(), c, k);
  };
  f.write = [=](YAML::Emitter& e, const T& o) { write_table(e, o.*m, table()); };
  return f;
}

const double kBig = 1e9;

const Names<tracks::ColorScheme>& scheme_names() {
  static const Names<tracks::ColorScheme> n = {{"fsac", tracks::ColorScheme::FSAC},
                                               {"fsg", tracks::ColorScheme::FSG}};
  return n;
}

const Names<autonomy::MissionKind>& mission_names() {
  static const Names<autonomy::MissionKind> n = {
      {"fsac", autonomy::MissionKind::FSAC},
      {"autocross", autonomy::MissionKind::Autocross},
      {"trackdrive", autonomy::MissionKind::Trackdrive},
      {"acceleration", autonomy::MissionKind::Acceleration},
      {"skidpad", autonomy::MissionKind::Skidpad}};
  return n;
}

const Table<sim::VehicleParams>& vehicle_table() {
  using V = sim::VehicleParams;
  static const Table<V> t = {
      real("mass_kg", &V::mass_kg, 1.0, 10000.0, "kg"),
      real("yaw_inertia_kgm2", &V::yaw_inertia_kgm2, 0.1, 1e5, "kg m^2", "Izz"),
      real("wheelbase_m", &V::wheelbase_m, 0.5, 5.0, "m"),
      real("cg_to_front_m", &V::cg_to_front_m, 0.05, 5.0, "m", "lf"),
      real("cg_height_m", &V::cg_height_m, 0.0, 2.0, "m"),
      real("track_width_m", &V::track_width_m, 0.3, 3.0, "m"),
      real("body_length_m", &V::body_length_m, 0.5, 6.0, "m"),
      real("body_width_m", &V::body_width_m, 0.3, 3.0, "m"),
      real("wheel_radius_m", &V::wheel_radius_m, 0.05, 1.0, "m"),
      real("cornering_stiffness_front_npr", &V::cornering_stiffness_front_npr, 100.0, 1e7, "N/rad",
           "front axle"),
      real("cornering_stiffness_rear_npr", &V::cornering_stiffness_rear_npr, 100.0, 1e7, "N/rad",
           "rear axle"),
      real("mu", &V::mu, 0.05, 3.0, "", "peak friction coefficient"),
      real("mu_slide_ratio", &V::mu_slide_ratio, 0.1, 1.0, "", "sliding/peak friction"),
      real("max_drive_force_n", &V::max_drive_force_n, 0.0, 1e5, "N", "torque limit at contact"),
      real("max_power_w", &V::max_power_w, 0.0, 1e7, "W"),
      real("drivetrain_efficiency", &V::drivetrain_efficiency, 0.01, 1.0, ""),
      real("max_brake_force_n", &V::max_brake_force_n, 0.0, 1e5, "N", "all wheels"),
      real("brake_bias_front", &V::brake_bias_front, 0.0, 1.0, "", "front share"),
      real("air_density_kgpm3", &V::air_density_kgpm3, 0.0, 5.0, "kg/m^3"),
      real("drag_area_m2", &V::drag_area_m2, 0.0, 20.0, "m^2", "Cd*A"),
      real("downforce_area_m2", &V::downforce_area_m2, 0.0, 20.0, "m^2", "Cl*A"),
      real("aero_balance_front", &V::aero_balance_front, 0.0, 1.0, ""),
      real("rolling_resistance", &V::rolling_resistance, 0.0, 0.5, ""),
      real("max_steer_rad", &V::max_steer_rad, 0.01, 1.2, "rad", "front wheel angle"),
      real("max_steer_rate_radps", &V::max_steer_rate_radps, 0.01, 100.0, "rad/s"),
      real("steer_time_constant_s", &V::steer_time_constant_s, 0.0, 5.0, "s", "first-order lag"),
      real("actuation_delay_s", &V::actuation_delay_s, 0.0, 5.0, "s"),
  };
  return t;
}

const Table<sim::WorldConfig>& world_table() {
  using W = sim::WorldConfig;
  static const Table<W> t = {
      real("dt_s", &W::dt_s, 1e-5, 0.05, "s", "physics step"),
      real("cone_mass_kg", &W::cone_mass_kg, 0.01, 100.0, "kg"),
      real("big_cone_mass_kg", &W::big_cone_mass_kg, 0.01, 100.0, "kg"),
      real("cone_ground_friction", &W::cone_ground_friction, 0.0, 5.0, "", "Coulomb coefficient"),
      real("doo_displacement_m", &W::doo_displacement_m, 0.001, 10.0, "m"),
      real("doo_impulse_ns", &W::doo_impulse_ns, 0.0, 1e6, "N s"),
      integer("velocity_iterations", &W::velocity_iterations, 1, 100),
      integer("position_iterations", &W::position_iterations, 1, 100),
  };
  return t;
}

const Table<sim::ConeSensorConfig>& sensor_table() {
  using S = sim::ConeSensorConfig;
  static const Table<S> t = {
      real("rate_hz", &S::rate_hz, 0.1, 1000.0, "Hz"),
      real("range_m", &S::range_m, 0.5, 500.0, "m"),
      real("fov_rad", &S::fov_rad, 0.01, 6.2831853071795862, "rad", "full horizontal"),
      real("position_noise_m", &S::position_noise_m, 0.0, 10.0, "m", "std dev per axis"),
      real("miss_probability", &S::miss_probability, 0.0, 1.0, "", "per cone per frame"),
      flag("report_color", &S::report_color, "false: every cone Unknown"),
  };
  return t;
}

const Table<autonomy::PlannerConfig>& planner_table() {
  using P = autonomy::PlannerConfig;
  static const Table<P> t = {
      real("max_pair_distance_m", &P::max_pair_distance_m, 0.1, 50.0, "m"),
      real("min_pair_distance_m", &P::min_pair_distance_m, 0.0, 50.0, "m"),
      real("single_side_offset_m", &P::single_side_offset_m, 0.0, 10.0, "m"),
      real("max_step_m", &P::max_step_m, 0.1, 50.0, "m"),
      real("path_spacing_m", &P::path_spacing_m, 0.05, 10.0, "m"),
      real("memory_s", &P::memory_s, 0.0, 1000.0, "s"),
      real("pair_max_skew_rad", &P::pair_max_skew_rad, 0.0, 1.6, "rad",
           "pair angle from the boundary normal"),
      real("max_turn_rad", &P::max_turn_rad, 0.0, 3.2, "rad", "between successive walk steps"),
      real("max_range_m", &P::max_range_m, 0.5, 500.0, "m"),
      real("merge_radius_m", &P::merge_radius_m, 0.0, 10.0, "m"),
      integer("max_points", &P::max_points, 2, 10000, "midpoints in a walk"),
  };
  return t;
}

const Table<autonomy::SpeedProfileConfig>& speed_table() {
  using S = autonomy::SpeedProfileConfig;
  static const Table<S> t = {
      real("max_speed_mps", &S::max_speed_mps, 0.1, 100.0, "m/s"),
      real("max_lat_accel_mps2", &S::max_lat_accel_mps2, 0.1, 50.0, "m/s^2"),
      real("max_accel_mps2", &S::max_accel_mps2, 0.1, 50.0, "m/s^2"),
      real("max_decel_mps2", &S::max_decel_mps2, 0.1, 50.0, "m/s^2"),
      real("end_speed_mps", &S::end_speed_mps, 0.0, 100.0, "m/s"),
      real("curvature_stencil_m", &S::curvature_stencil_m, 0.01, 50.0, "m"),
  };
  return t;
}

const Table<autonomy::PurePursuitConfig>& pure_pursuit_table() {
  using P = autonomy::PurePursuitConfig;
  static const Table<P> t = {
      real("lookahead_min_m", &P::lookahead_min_m, 0.1, 100.0, "m"),
      real("lookahead_gain_s", &P::lookahead_gain_s, 0.0, 10.0, "s"),
      real("lookahead_max_m", &P::lookahead_max_m, 0.1, 100.0, "m"),
      real("wheelbase_m", &P::wheelbase_m, 0.5, 5.0, "m", "the stack's model"),
      real("cg_to_rear_m", &P::cg_to_rear_m, 0.0, 5.0, "m"),
      real("max_steer_rad", &P::max_steer_rad, 0.01, 1.2, "rad"),
      real("speed_kp", &P::speed_kp, 0.0, 100.0, "1/(m/s)"),
      real("speed_ki", &P::speed_ki, 0.0, 100.0, "1/m"),
      real("brake_kp", &P::brake_kp, 0.0, 100.0, "1/(m/s)"),
      real("brake_deadband_mps", &P::brake_deadband_mps, 0.0, 10.0, "m/s"),
      real("speed_preview_m", &P::speed_preview_m, 0.0, 100.0, "m"),
  };
  return t;
}

const Table<autonomy::MissionConfig>& mission_table() {
  using M = autonomy::MissionConfig;
  // kind is the scenario's top-level `mission`.
  static const Table<M> t = {
      real("ready_wait_s", &M::ready_wait_s, 0.0, 100.0, "s"),
      real("standstill_speed_mps", &M::standstill_speed_mps, 0.0, 10.0, "m/s"),
      real("finish_decel_mps2", &M::finish_decel_mps2, 0.1, 50.0, "m/s^2"),
      real("finish_brake", &M::finish_brake, 0.0, 1.0, ""),
      real("ebs_brake", &M::ebs_brake, 0.0, 1.0, ""),
      real("lap_min_distance_m", &M::lap_min_distance_m, 0.0, 1e5, "m"),
      real("lap_gate_radius_m", &M::lap_gate_radius_m, 0.1, 100.0, "m"),
      real("acceleration_length_m", &M::acceleration_length_m, 1.0, 1e4, "m"),
      real("acceleration_run_out_m", &M::acceleration_run_out_m, 0.0, 100.0, "m"),
      real("finish_run_out_m", &M::finish_run_out_m, 0.0, 100.0, "m"),
      real("skidpad_stop_m", &M::skidpad_stop_m, 0.0, 100.0, "m"),
  };
  return t;
}

const Table<autonomy::StackConfig>& stack_table() {
  using S = autonomy::StackConfig;
  static const Table<S> t = {
      real("rate_hz", &S::rate_hz, 1.0, 10000.0, "Hz", "control loop"),
      real("no_path_fault_s", &S::no_path_fault_s, 0.0, 100.0, "s"),
      real("known_path_window_m", &S::known_path_window_m, 1.0, 1e4, "m"),
      nested("planner", &S::planner, &planner_table),
      nested("speed", &S::speed, &speed_table),
      nested("pure_pursuit", &S::pure_pursuit, &pure_pursuit_table),
      nested("mission", &S::mission, &mission_table),
  };
  return t;
}

const Table<tracks::RulesConfig>& rules_table() {
  using R = tracks::RulesConfig;
  static const Table<R> t = {
      real("min_width_m", &R::min_width_m, 0.0, 100.0, "m"),
      real("max_cone_gap_m", &R::max_cone_gap_m, 0.1, 100.0, "m"),
      real("min_hairpin_outer_diameter_m", &R::min_hairpin_outer_diameter_m, 0.0, 1000.0, "m"),
      real("max_straight_m", &R::max_straight_m, 1.0, 1e5, "m"),
      real("min_lap_length_m", &R::min_lap_length_m, 0.0, 1e5, "m"),
      real("max_lap_length_m", &R::max_lap_length_m, 0.0, 1e5, "m"),
      real("straight_curvature_1pm", &R::straight_curvature_1pm, 0.0, 10.0, "1/m"),
      flag("check_lap_length", &R::check_lap_length),
  };
  return t;
}

const Table<tracks::GeneratorConfig>& generator_table() {
  using G = tracks::GeneratorConfig;
  static const Table<G> t = {
      real("min_length_m", &G::min_length_m, 10.0, 1e5, "m"),
      real("max_length_m", &G::max_length_m, 10.0, 1e5, "m"),
      real("width_m", &G::width_m, 1.0, 50.0, "m"),
      real("min_corner_radius_m", &G::min_corner_radius_m, 0.5, 1000.0, "m", "centerline"),
      real("cone_spacing_m", &G::cone_spacing_m, 0.5, 50.0, "m"),
      enumeration("scheme", &G::scheme, scheme_names()),
      nested("rules", &G::rules, &rules_table),
      integer("max_attempts", &G::max_attempts, 1, 1000000),
  };
  return t;
}

const Table<Criteria>& criteria_table() {
  using C = Criteria;
  static const Table<C> t = {
      flag("must_finish", &C::must_finish, "all laps of the mission"),
      real("max_lap_time_s", &C::max_lap_time_s, 0.0, kBig, "s", "0 = no limit"),
      integer("max_doo", &C::max_doo, 0, 100000, "cones down or out"),
      integer("max_oc", &C::max_oc, 0, 100000, "off-course excursions"),
      real("max_lateral_error_m", &C::max_lateral_error_m, 0.0, kBig, "m", "0 = no limit"),
      flag("must_stop", &C::must_stop, "standstill within scoring.stop_distance_m"),
  };
  return t;
}

const Table<ScoringConfig>& scoring_table() {
  using S = ScoringConfig;
  static const Table<S> t = {
      real("doo_penalty_s", &S::doo_penalty_s, 0.0, 1000.0, "s"),
      real("oc_penalty_s", &S::oc_penalty_s, 0.0, 1000.0, "s"),
      real("stuck_speed_mps", &S::stuck_speed_mps, 0.0, 10.0, "m/s"),
      real("stuck_time_s", &S::stuck_time_s, 0.1, 1e5, "s"),
      real("wrong_direction_m", &S::wrong_direction_m, 0.1, 1e5, "m"),
      real("stop_distance_m", &S::stop_distance_m, 0.0, 1e5, "m"),
      real("standstill_speed_mps", &S::standstill_speed_mps, 0.0, 10.0, "m/s"),
      real("sample_rate_hz", &S::sample_rate_hz, 1.0, 10000.0, "Hz"),
  };
  return t;
}

const Table<OutputConfig>& output_table() {
  using O = OutputConfig;
  static const Table<O> t = {
      flag("plots", &O::plots, "PNG plots"),
      real("telemetry_rate_hz", &O::telemetry_rate_hz, 0.1, 10000.0, "Hz"),
  };
  return t;
}

// ---- the track source: exactly one of stock / file / generate ------------

void load_track_source(const YAML::Node& n, TrackSource& t, const Ctx& c, const std::string& k) {
  if (!n.IsMap())
    fail(c, n, k,
         "wrong type: expected a mapping {stock: NAME} | {file: PATH} | {generate: {...}}");
  if (n.size() != 1) fail(c, n, k, "expected exactly one of 'stock', 'file', 'generate'");
  const auto only = *n.begin();
  const YAML::Node key_node = only.first;
  const std::string key = key_node.Scalar();
  const YAML::Node v = only.second;
  const std::string dk = join(k, key);
  if (key == "stock") {
    require_scalar(v, c, dk, "a stock track name");
    const auto names = tracks::stock_track_names();
    if (std::find(names.begin(), names.end(), v.Scalar()) == names.end()) {
      std::string list;
      for (const auto& s : names) list += (list.empty() ? "" : ", ") + s;
      fail(c, v, dk,
           "unknown stock track '" + v.Scalar() + "'" + suggestion(v.Scalar(), names) +
               "; one of: " + list);
    }
    t.kind = TrackSourceKind::Stock;
    t.stock = v.Scalar();
  } else if (key == "file") {
    require_scalar(v, c, dk, "a file path");
    fs::path p(v.Scalar());
    if (p.is_relative()) p = fs::path(c.base_dir) / p;
    p = p.lexically_normal();
    std::error_code ec;
    if (!fs::is_regular_file(p, ec))
      fail(c, v, dk, "track file '" + v.Scalar() + "' not found (looked at " + p.string() + ")");
    t.kind = TrackSourceKind::File;
    t.file = fs::absolute(p, ec).string();
  } else if (key == "generate") {
    if (!v.IsNull() && !v.IsMap()) fail(c, v, dk, "wrong type: expected a mapping");
    // seed is not a GeneratorConfig field: take it out, the rest goes to the table.
    YAML::Node rest(YAML::NodeType::Map);
    if (v.IsMap()) {
      for (const auto& kv : v) {
        if (kv.first.Scalar() == "seed")
          t.generate_seed = static_cast<std::uint64_t>(
              read_int(kv.second, c, join(dk, "seed"), 0, std::numeric_limits<long long>::max()));
        else
          rest[kv.first] = kv.second;
      }
    }
    load_table(rest, t.generator, generator_table(), c, dk);
    t.kind = TrackSourceKind::Generate;
  } else {
    fail(c, key_node, dk,
         "unknown key" + suggestion(key, {"stock", "file", "generate"}) +
             "; the track is one of 'stock', 'file', 'generate'");
  }
}

void write_track_source(YAML::Emitter& e, const TrackSource& t) {
  e << YAML::BeginMap;
  switch (t.kind) {
    case TrackSourceKind::Stock:
      e << YAML::Key << "stock" << YAML::Value << t.stock;
      break;
    case TrackSourceKind::File:
      e << YAML::Key << "file" << YAML::Value << t.file;
      break;
    case TrackSourceKind::Generate: {
      e << YAML::Key << "generate" << YAML::Value << YAML::BeginMap;
      e << YAML::Key << "seed" << YAML::Value << std::to_string(t.generate_seed);
      for (const auto& f : generator_table()) {
        e << YAML::Key << f.key << YAML::Value;
        f.write(e, t.generator);
        if (!f.nested && !f.help.empty()) e << YAML::Comment(f.help);
      }
      e << YAML::EndMap;
      break;
    }
  }
  e << YAML::EndMap;
}

const Names<EventKind>& event_names() {
  static const Names<EventKind> n = {{"res_stop", EventKind::ResStop},
                                     {"res_go", EventKind::ResGo}};
  return n;
}

const Table<Event>& event_table() {
  static const Table<Event> t = {
      real("t_s", &Event::t_s, 0.0, kBig, "s"),
      enumeration("kind", &Event::kind, event_names(), "res_stop | res_go"),
  };
  return t;
}

void load_events(const YAML::Node& n, std::vector<Event>& events, const Ctx& c,
                 const std::string& k) {
  if (n.IsNull()) {
    events.clear();
    return;
  }
  if (!n.IsSequence()) fail(c, n, k, "wrong type: expected a list of {t_s, kind}");
  std::vector<Event> out;
  for (std::size_t i = 0; i < n.size(); ++i) {
    const std::string ek = k + "[" + std::to_string(i) + "]";
    const YAML::Node item = n[i];
    if (!item.IsMap()) fail(c, item, ek, "wrong type: expected a mapping {t_s, kind}");
    if (!item["t_s"] || !item["kind"]) fail(c, item, ek, "an event needs 't_s' and 'kind'");
    Event ev;
    load_table(item, ev, event_table(), c, ek);
    out.push_back(ev);
  }
  std::stable_sort(out.begin(), out.end(),
                   [](const Event& a, const Event& b) { return a.t_s < b.t_s; });
  events = out;
}

const Table<Scenario>& scenario_table() {
  using S = Scenario;
  static const Table<S> t = [] {
    Table<S> t;
    Field<S> name;
    name.key = "name";
    name.help = "names the run folder";
    name.load = [](const YAML::Node& n, S& s, const Ctx& c, const std::string& k) {
      require_scalar(n, c, k, "a name");
      if (n.Scalar().empty()) fail(c, n, k, "empty name");
      s.name = n.Scalar();
    };
    name.write = [](YAML::Emitter& e, const S& s) { e << s.name; };
    t.push_back(name);

    Field<S> track;
    track.key = "track";
    track.nested = true;
    track.load = [](const YAML::Node& n, S& s, const Ctx& c, const std::string& k) {
      load_track_source(n, s.track, c, k);
    };
    track.write = [](YAML::Emitter& e, const S& s) { write_track_source(e, s.track); };
    t.push_back(track);

    t.push_back(enumeration("scheme", &S::scheme, scheme_names(), "cone colours: fsac | fsg"));
    t.push_back(enumeration("mission", &S::mission, mission_names(),
                            "fsac | autocross | trackdrive | acceleration | skidpad"));
    t.push_back(nested("vehicle", &S::vehicle, &vehicle_table));
    t.push_back(nested("world", &S::world, &world_table));
    t.push_back(nested("sensor", &S::sensor, &sensor_table));
    t.push_back(nested("autonomy", &S::autonomy, &stack_table));

    Field<S> events;
    events.key = "events";
    events.nested = true;
    events.load = [](const YAML::Node& n, S& s, const Ctx& c, const std::string& k) {
      load_events(n, s.events, c, k);
    };
    events.write = [](YAML::Emitter& e, const S& s) {
      e << YAML::BeginSeq;
      for (const auto& ev : s.events) write_table(e, ev, event_table());
      e << YAML::EndSeq;
    };
    t.push_back(events);

    t.push_back(integer("seed", &S::seed, 0, std::numeric_limits<long long>::max(),
                        "the run's one RNG seed"));
    t.push_back(real("time_limit_s", &S::time_limit_s, 0.1, 1e6, "s", "simulation time"));
    t.push_back(real("res_go_time_s", &S::res_go_time_s, -1.0, 1e6, "s", "< 0: only by event"));
    t.push_back(nested("criteria", &S::criteria, &criteria_table));
    t.push_back(nested("scoring", &S::scoring, &scoring_table));
    t.push_back(nested("output", &S::output, &output_table));
    return t;
  }();
  return t;
}

std::string base_dir_of(const std::string& path) {
  const fs::path p = fs::path(path).parent_path();
  return p.empty() ? std::string(".") : p.string();
}

void load_into(Scenario& s, const std::string& text, const Ctx& ctx) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::ParserException& e) {
    std::ostringstream os;
    os << ctx.file << ":" << e.mark.line + 1 << ":" << e.mark.column + 1
       << ": YAML syntax error: " << e.msg;
    throw std::runtime_error(os.str());
  }
  if (root.IsNull()) return;
  load_table(root, s, scenario_table(), ctx, "");
}

}  // namespace

const char* mission_name(autonomy::MissionKind m) {
  for (const auto& [name, v] : mission_names())
    if (v == m) return name.c_str();
  return "?";
}

Scenario parse_scenario(const std::string& yaml_text, const std::string& origin_name,
                        const std::string& base_dir) {
  Scenario s;
  s.source_file = origin_name;
  load_into(s, yaml_text, Ctx{origin_name, base_dir});
  validate(s);
  return s;
}

Scenario load_scenario(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot open scenario file '" + path + "'");
  std::ostringstream buf;
  buf << in.rdbuf();
  Scenario s = parse_scenario(buf.str(), path, base_dir_of(path));
  if (s.name == Scenario{}.name) s.name = fs::path(path).stem().string();
  return s;
}

void apply_override(Scenario& scenario, const std::string& assignment) {
  const Ctx ctx{"--set " + assignment, "."};
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0)
    throw std::runtime_error(ctx.file + ": expected KEY=VALUE, e.g. vehicle.mass_kg=250");
  const std::string key = assignment.substr(0, eq);
  const std::string value = assignment.substr(eq + 1);
  std::vector<std::string> parts;
  std::stringstream ks(key);
  for (std::string p; std::getline(ks, p, '.');) {
    if (p.empty()) throw std::runtime_error(ctx.file + ": empty part in key '" + key + "'");
    parts.push_back(p);
  }
  YAML::Node v;
  try {
    v = YAML::Load(value);
  } catch (const YAML::ParserException& e) {
    throw std::runtime_error(ctx.file + ": " + key + ": value is not valid YAML: " + e.msg);
  }
  if (v.IsNull() && value.empty())
    throw std::runtime_error(ctx.file + ": " + key + ": empty value");
  // An override is a one-field document laid over the scenario: {a: {b: v}}.
  YAML::Node doc = v;
  for (auto it = parts.rbegin(); it != parts.rend(); ++it) {
    YAML::Node m(YAML::NodeType::Map);
    m[*it] = doc;
    doc = m;
  }
  Scenario next = scenario;
  load_table(doc, next, scenario_table(), ctx, "");
  validate(next);
  scenario = next;
}

std::string write_scenario(const Scenario& scenario) {
  YAML::Emitter e;
  e.SetIndent(2);
  e << YAML::Comment("shark scenario, fully resolved (every field; units in comments)");
  e << YAML::Newline;
  write_table(e, scenario, scenario_table());
  if (!e.good()) throw std::runtime_error("cannot write scenario: " + e.GetLastError());
  return std::string(e.c_str()) + "\n";
}

void validate(const Scenario& s) {
  auto bad = [&](const std::string& keys, const std::string& what) {
    throw std::runtime_error((s.source_file.empty() ? std::string("scenario") : s.source_file) +
                             ": " + keys + ": " + what);
  };
  if (s.vehicle.cg_to_front_m >= s.vehicle.wheelbase_m)
    bad("vehicle.cg_to_front_m", "must be less than vehicle.wheelbase_m");
  if (s.autonomy.pure_pursuit.lookahead_min_m > s.autonomy.pure_pursuit.lookahead_max_m)
    bad("autonomy.pure_pursuit.lookahead_min_m", "must not exceed lookahead_max_m");
  if (s.autonomy.planner.min_pair_distance_m > s.autonomy.planner.max_pair_distance_m)
    bad("autonomy.planner.min_pair_distance_m", "must not exceed max_pair_distance_m");
  const double physics_hz = 1.0 / s.world.dt_s;
  if (s.autonomy.rate_hz > physics_hz + 1e-9)
    bad("autonomy.rate_hz", "must not exceed the physics rate 1/world.dt_s");
  if (s.sensor.rate_hz > physics_hz + 1e-9)
    bad("sensor.rate_hz", "must not exceed the physics rate 1/world.dt_s");
  if (s.track.kind == TrackSourceKind::Generate &&
      s.track.generator.min_length_m > s.track.generator.max_length_m)
    bad("track.generate.min_length_m", "must not exceed max_length_m");
}

}  // namespace shark::scenarios
