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
      real("max_first_step_m", &P::max_first_step_m, 0.1, 50.0, "m",
           "car to the path's first point"),
      real("path_spacing_m", &P::path_spacing_m, 0.05, 10.0, "m"),
      real("memory_s", &P::memory_s, 0.0, 1000.0, "s"),
      real("pair_max_skew_rad", &P::pair_max_skew_rad, 0.0, 1.6, "rad",
           "pair angle from the boundary normal"),
      real("max_turn_rad", &P::max_turn_rad, 0.0, 3.2, "rad", "between successive walk steps"),
      real("max_range_m", &P::max_range_m, 0.5, 500.0, "m"),
      real("merge_radius_m", &P::merge_radius_m, 0.0, 10.0, "m"),
      real("orange_boundary_span_m", &P::orange_boundary_span_m, 0.0, 100.0, "m",
           "boundary gap an orange cone's side is judged across"),
      real("orange_side_votes", &P::orange_side_votes, 1e-6, 1e6, "",
           "an orange cone seen this surely as left or right keeps that side"),
      integer("max_points", &P::max_points, 2, 10000, "midpoints in a walk"),
      integer("min_sightings", &P::min_sightings, 1, 1000,
              "frames that must see a cone before the path uses it"),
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
      real("friction_accel_mps2", &S::friction_accel_mps2, 0.0, 100.0, "m/s^2",
           "friction ellipse: a_x shrinks with the lateral load; 0 = off"),
      real("end_speed_mps", &S::end_speed_mps, 0.0, 100.0, "m/s"),
      real("curvature_stencil_m", &S::curvature_stencil_m, 0.01, 50.0, "m"),
      real("max_steer_rad", &S::max_steer_rad, 0.0, 1.5, "rad",
           "steering headroom: a_lat shrinks in bends that need most of it; 0 = off"),
      real("wheelbase_m", &S::wheelbase_m, 0.1, 10.0, "m"),
      real("steer_reserve", &S::steer_reserve, 0.01, 1.0, "share of max_steer_rad"),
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
      flag("speed_feedforward", &P::speed_feedforward,
           "the profile's acceleration as feed-forward through the stack's vehicle model "
           "(autonomy.mpc.problem.model) instead of the PI speed loop"),
      real("accel_kp_ps", &P::accel_kp_ps, 0.0, 100.0, "1/s",
           "speed_feedforward: m/s^2 per m/s of speed error"),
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

// ---- generic helpers for sub-objects reached through a getter and lists ---

template <class T, class S>
Field<T> sub(const char* key, S& (*get)(T&), const S& (*cget)(const T&),
             const Table<S>& (*table)()) {
  Field<T> f;
  f.key = key;
  f.nested = true;
  f.load = [=](const YAML::Node& n, T& o, const Ctx& c, const std::string& k) {
    load_table(n, get(o), table(), c, k);
  };
  f.write = [=](YAML::Emitter& e, const T& o) { write_table(e, cget(o), table()); };
  return f;
}

// A double that may be infinite: null in YAML ("until the end").
template <class T>
Field<T> real_or_inf(const char* key, double T::*m, double lo, const char* unit, const char* help) {
  Field<T> f;
  f.key = key;
  f.help = std::string(unit) + ", " + help;
  f.load = [=](const YAML::Node& n, T& o, const Ctx& c, const std::string& k) {
    o.*m =
        n.IsNull() ? std::numeric_limits<double>::infinity() : read_double(n, c, k, lo, kBig, unit);
  };
  f.write = [=](YAML::Emitter& e, const T& o) {
    if (std::isinf(o.*m))
      e << YAML::Null;
    else
      e << format_double(o.*m);
  };
  return f;
}

template <class T>
Field<T> real_list(const char* key, std::vector<double> T::*m, double lo, double hi,
                   const char* unit, const char* help) {
  Field<T> f;
  f.key = key;
  f.help = std::string(unit) + ", " + help;
  f.load = [=](const YAML::Node& n, T& o, const Ctx& c, const std::string& k) {
    if (n.IsNull()) {
      (o.*m).clear();
      return;
    }
    if (!n.IsSequence()) fail(c, n, k, "wrong type: expected a list of numbers");
    std::vector<double> v;
    for (std::size_t i = 0; i < n.size(); ++i)
      v.push_back(read_double(n[i], c, k + "[" + std::to_string(i) + "]", lo, hi, unit));
    o.*m = v;
  };
  f.write = [=](YAML::Emitter& e, const T& o) {
    e << YAML::Flow << YAML::BeginSeq;
    for (const double x : o.*m) e << format_double(x);
    e << YAML::EndSeq;
  };
  return f;
}

// A list of table-described items; `check` validates one item (after loading).
template <class T, class I>
Field<T> item_list(
    const char* key, std::vector<I>& (*get)(T&), const std::vector<I>& (*cget)(const T&),
    const Table<I>& (*table)(),
    std::function<void(const YAML::Node&, const I&, const Ctx&, const std::string&)> check = {}) {
  Field<T> f;
  f.key = key;
  f.nested = true;
  f.load = [=](const YAML::Node& n, T& o, const Ctx& c, const std::string& k) {
    if (n.IsNull()) {
      get(o).clear();
      return;
    }
    if (!n.IsSequence()) fail(c, n, k, "wrong type: expected a list of mappings");
    std::vector<I> out;
    for (std::size_t i = 0; i < n.size(); ++i) {
      const std::string ik = k + "[" + std::to_string(i) + "]";
      const YAML::Node item = n[i];
      if (!item.IsMap()) fail(c, item, ik, "wrong type: expected a mapping");
      I v;
      load_table(item, v, table(), c, ik);
      if (check) check(item, v, c, ik);
      out.push_back(v);
    }
    get(o) = out;
  };
  f.write = [=](YAML::Emitter& e, const T& o) {
    e << YAML::BeginSeq;
    for (const auto& v : cget(o)) write_table(e, v, table());
    e << YAML::EndSeq;
  };
  return f;
}

// ---- sensors --------------------------------------------------------------

const Names<sim::FaultKind>& fault_names() {
  static const Names<sim::FaultKind> n = {{"off", sim::FaultKind::Off},
                                          {"frozen", sim::FaultKind::Frozen},
                                          {"noise_scaled", sim::FaultKind::NoiseScaled},
                                          {"delayed", sim::FaultKind::Delayed},
                                          {"rate_reduced", sim::FaultKind::RateReduced},
                                          {"bad_values", sim::FaultKind::BadValues},
                                          {"jump", sim::FaultKind::Jump}};
  return n;
}

const Table<sim::FaultWindow>& fault_table() {
  using F = sim::FaultWindow;
  static const Table<F> t = {
      enumeration("kind", &F::kind, fault_names(),
                  "off | frozen | noise_scaled | delayed | rate_reduced | bad_values | jump"),
      real("start_s", &F::start_s, 0.0, kBig, "s"),
      real_or_inf("end_s", &F::end_s, 0.0, "s", "null: stays until the end"),
      real("factor", &F::factor, 0.0, 1e6, "",
           "noise_scaled: multiplier; rate_reduced: keep 1 in N"),
      real("delay_s", &F::delay_s, 0.0, 1e3, "s", "delayed"),
      real("jump_east_m", &F::jump_east_m, -1e4, 1e4, "m", "jump (GNSS)"),
      real("jump_north_m", &F::jump_north_m, -1e4, 1e4, "m", "jump (GNSS)"),
  };
  return t;
}

void check_fault(const YAML::Node& item, const sim::FaultWindow& w, const Ctx& c,
                 const std::string& k, bool allow_jump) {
  if (!item["kind"]) fail(c, item, k, "a fault needs 'kind'");
  if (w.end_s <= w.start_s) fail(c, item, k + ".end_s", "must be greater than start_s");
  if (w.kind == sim::FaultKind::Jump && !allow_jump)
    fail(c, item["kind"], k + ".kind", "'jump' applies to the GNSS only");
  if (w.kind == sim::FaultKind::RateReduced && w.factor < 1.0)
    fail(c, item, k + ".factor", "rate_reduced needs factor >= 1 (keep 1 message in N)");
}

template <class C, bool Jump>
Field<C> faults_field() {
  Field<C> f;
  f.key = "faults";
  f.nested = true;
  f.load = [](const YAML::Node& n, C& o, const Ctx& c, const std::string& k) {
    if (n.IsNull()) {
      o.faults.windows.clear();
      return;
    }
    if (!n.IsSequence()) fail(c, n, k, "wrong type: expected a list of {kind, start_s, ...}");
    std::vector<sim::FaultWindow> out;
    for (std::size_t i = 0; i < n.size(); ++i) {
      const std::string ik = k + "[" + std::to_string(i) + "]";
      const YAML::Node item = n[i];
      if (!item.IsMap()) fail(c, item, ik, "wrong type: expected a mapping {kind, start_s, ...}");
      sim::FaultWindow w;
      load_table(item, w, fault_table(), c, ik);
      check_fault(item, w, c, ik, Jump);
      out.push_back(w);
    }
    o.faults.windows = out;
  };
  f.write = [](YAML::Emitter& e, const C& o) {
    e << YAML::BeginSeq;
    for (const auto& w : o.faults.windows) write_table(e, w, fault_table());
    e << YAML::EndSeq;
  };
  return f;
}

const Table<autonomy::SensorMount>& mount_table() {
  using M = autonomy::SensorMount;
  static const Table<M> t = {
      real("x", &M::x_m, -10.0, 10.0, "m", "forward of the CoG"),
      real("y", &M::y_m, -10.0, 10.0, "m", "left"),
      real("z", &M::z_m, -1.0, 10.0, "m", "above the ground"),
      real("roll", &M::roll_rad, -3.2, 3.2, "rad"),
      real("pitch", &M::pitch_rad, -3.2, 3.2, "rad"),
      real("yaw", &M::yaw_rad, -3.2, 3.2, "rad"),
  };
  return t;
}

const Table<sim::LidarConfig>& lidar_table() {
  using L = sim::LidarConfig;
  static const Table<L> t = {
      integer("channels", &L::channels, 1, 256),
      real_list("elevations", &L::elevations_rad, -1.57, 1.57, "rad",
                "per channel low to high; [] = uniform min..max"),
      real("min_elevation_rad", &L::min_elevation_rad, -1.57, 1.57, "rad"),
      real("max_elevation_rad", &L::max_elevation_rad, -1.57, 1.57, "rad"),
      real("azimuth_resolution_rad", &L::azimuth_resolution_rad, 1e-4, 1.0, "rad"),
      real("rate_hz", &L::rate_hz, 0.5, 100.0, "Hz", "revolutions per second"),
      real("max_range_m", &L::max_range_m, 1.0, 1000.0, "m"),
      real("min_range_m", &L::min_range_m, 0.0, 100.0, "m"),
      nested("mount", &L::mount, &mount_table),
      real("range_noise_m", &L::range_noise_m, 0.0, 10.0, "m", "1-sigma"),
      real("dropout_probability", &L::dropout_probability, 0.0, 1.0, "", "per ray"),
      real("beam_divergence_rad", &L::beam_divergence_rad, 0.0, 0.1, "rad", "full angle"),
      flag("motion_distortion", &L::motion_distortion, "false: whole scan from the start pose"),
      faults_field<L, false>(),
  };
  return t;
}

// `lidar:` = enabled, preset (applied before the other fields, whatever
// their order in the file; it keeps the mount and the faults), the fields.
void load_lidar(const YAML::Node& n, LidarSetup& l, const Ctx& c, const std::string& k) {
  if (n.IsNull()) return;
  if (!n.IsMap()) fail(c, n, k, "wrong type: expected a mapping of keys");
  YAML::Node rest(YAML::NodeType::Map);
  for (const auto& kv : n) {
    const std::string key = kv.first.Scalar();
    if (key == "enabled") {
      l.enabled = read_bool(kv.second, c, join(k, key));
    } else if (key == "preset") {
      require_scalar(kv.second, c, join(k, key), "a preset name");
      sim::LidarConfig p;
      try {
        p = sim::lidar_preset(kv.second.Scalar());
      } catch (const std::exception&) {
        fail(c, kv.second, join(k, key),
             "unknown LiDAR preset '" + kv.second.Scalar() + "'" +
                 suggestion(kv.second.Scalar(), {"vlp16", "hdl32", "os64"}) +
                 "; one of: vlp16, hdl32, os64");
      }
      p.mount = l.config.mount;
      p.faults = l.config.faults;
      l.config = p;
      l.preset = kv.second.Scalar();
    } else {
      rest[kv.first] = kv.second;
    }
  }
  load_table(rest, l.config, lidar_table(), c, k);
}

void write_fields_inline(YAML::Emitter& e, const auto& obj, const auto& table) {
  for (const auto& f : table) {
    e << YAML::Key << f.key << YAML::Value;
    f.write(e, obj);
    if (!f.nested && !f.help.empty()) e << YAML::Comment(f.help);
  }
}

void write_lidar(YAML::Emitter& e, const LidarSetup& l) {
  e << YAML::BeginMap;
  e << YAML::Key << "enabled" << YAML::Value << (l.enabled ? "true" : "false");
  e << YAML::Key << "preset" << YAML::Value << l.preset
    << YAML::Comment("vlp16 | hdl32 | os64, applied before the fields below");
  write_fields_inline(e, l.config, lidar_table());
  e << YAML::EndMap;
}

const Table<sim::GnssConfig>& gnss_table() {
  using G = sim::GnssConfig;
  static const Table<G> t = {
      flag("enabled", &G::enabled),
      real("rate_hz", &G::rate_hz, 0.1, 1000.0, "Hz"),
      real("latency_s", &G::latency_s, 0.0, 10.0, "s", "measurement -> delivery"),
      real("pos_noise_m", &G::pos_noise_m, 0.0, 100.0, "m", "1-sigma horizontal per axis"),
      real("alt_noise_m", &G::alt_noise_m, 0.0, 100.0, "m"),
      real("vel_noise_mps", &G::vel_noise_mps, 0.0, 10.0, "m/s", "per axis"),
      flag("dual_antenna_heading", &G::dual_antenna_heading),
      real("heading_noise_rad", &G::heading_noise_rad, 0.0, 3.2, "rad"),
      real("antenna_x_m", &G::antenna_x_m, -10.0, 10.0, "m", "body frame"),
      real("antenna_y_m", &G::antenna_y_m, -10.0, 10.0, "m", "body frame"),
      faults_field<G, true>(),
  };
  return t;
}

void load_gnss(const YAML::Node& n, SensorsSetup& s, const Ctx& c, const std::string& k) {
  if (n.IsNull()) return;
  if (!n.IsMap()) fail(c, n, k, "wrong type: expected a mapping of keys");
  YAML::Node rest(YAML::NodeType::Map);
  for (const auto& kv : n) {
    const std::string key = kv.first.Scalar();
    if (key == "preset") {
      require_scalar(kv.second, c, join(k, key), "a preset name");
      sim::GnssConfig p;
      try {
        p = sim::gnss_preset(kv.second.Scalar());
      } catch (const std::exception&) {
        fail(c, kv.second, join(k, key),
             "unknown GNSS preset '" + kv.second.Scalar() + "'" +
                 suggestion(kv.second.Scalar(), {"rtk", "standard"}) + "; one of: rtk, standard");
      }
      // The preset is the receiver; where it sits and its faults stay.
      p.enabled = s.suite.gnss.enabled;
      p.antenna_x_m = s.suite.gnss.antenna_x_m;
      p.antenna_y_m = s.suite.gnss.antenna_y_m;
      p.faults = s.suite.gnss.faults;
      s.suite.gnss = p;
      s.gnss_preset = kv.second.Scalar();
    } else {
      rest[kv.first] = kv.second;
    }
  }
  load_table(rest, s.suite.gnss, gnss_table(), c, k);
}

void write_gnss(YAML::Emitter& e, const SensorsSetup& s) {
  e << YAML::BeginMap;
  e << YAML::Key << "preset" << YAML::Value << s.gnss_preset
    << YAML::Comment("rtk | standard, applied before the fields below");
  write_fields_inline(e, s.suite.gnss, gnss_table());
  e << YAML::EndMap;
}

const Table<sim::ImuConfig>& imu_table() {
  using I = sim::ImuConfig;
  static const Table<I> t = {
      flag("enabled", &I::enabled),
      real("rate_hz", &I::rate_hz, 1.0, 10000.0, "Hz"),
      real("latency_s", &I::latency_s, 0.0, 10.0, "s"),
      real("accel_noise_mps2", &I::accel_noise_mps2, 0.0, 100.0, "m/s^2", "white, per sample"),
      real("gyro_noise_radps", &I::gyro_noise_radps, 0.0, 10.0, "rad/s", "white, per sample"),
      real("accel_bias_mps2", &I::accel_bias_mps2, 0.0, 10.0, "m/s^2", "initial 1-sigma"),
      real("gyro_bias_radps", &I::gyro_bias_radps, 0.0, 1.0, "rad/s", "initial 1-sigma"),
      real("accel_bias_walk_mps2_sqrt_s", &I::accel_bias_walk_mps2_sqrt_s, 0.0, 10.0,
           "m/s^2/sqrt(s)"),
      real("gyro_bias_walk_radps_sqrt_s", &I::gyro_bias_walk_radps_sqrt_s, 0.0, 1.0,
           "rad/s/sqrt(s)"),
      real("gravity_mps2", &I::gravity_mps2, 0.0, 100.0, "m/s^2", "z at rest"),
      faults_field<I, false>(),
  };
  return t;
}

const Table<sim::WheelSpeedConfig>& wheels_table() {
  using W = sim::WheelSpeedConfig;
  static const Table<W> t = {
      flag("enabled", &W::enabled),
      real("rate_hz", &W::rate_hz, 1.0, 10000.0, "Hz"),
      real("latency_s", &W::latency_s, 0.0, 10.0, "s"),
      real("noise_mps", &W::noise_mps, 0.0, 10.0, "m/s", "1-sigma"),
      faults_field<W, false>(),
  };
  return t;
}

const Table<sim::SteeringSensorConfig>& steering_table() {
  using S = sim::SteeringSensorConfig;
  static const Table<S> t = {
      flag("enabled", &S::enabled),
      real("rate_hz", &S::rate_hz, 1.0, 10000.0, "Hz"),
      real("latency_s", &S::latency_s, 0.0, 10.0, "s"),
      real("noise_rad", &S::noise_rad, 0.0, 1.0, "rad", "1-sigma"),
      faults_field<S, false>(),
  };
  return t;
}

const Table<render::CameraConfig>& camera_table() {
  using C = render::CameraConfig;
  static const Table<C> t = {
      integer("width_px", &C::width_px, 16, 8192),
      integer("height_px", &C::height_px, 16, 8192),
      real("hfov_rad", &C::hfov_rad, 0.01, 3.1, "rad",
           "horizontal field of view; used when fx_px = 0"),
      real("fx_px", &C::fx_px, 0.0, 1e5, "px", "focal length; 0 = from hfov_rad"),
      real("fy_px", &C::fy_px, 0.0, 1e5, "px", "0 = fx (square pixels)"),
      real("cx_px", &C::cx_px, -1.0, 1e5, "px", "principal point; < 0 = (width - 1) / 2"),
      real("cy_px", &C::cy_px, -1.0, 1e5, "px", "< 0 = (height - 1) / 2"),
      real("k1", &C::k1, -10.0, 10.0, "", "radial distortion (OpenCV)"),
      real("k2", &C::k2, -10.0, 10.0, "", "radial distortion (OpenCV)"),
      real("p1", &C::p1, -1.0, 1.0, "", "tangential distortion (OpenCV)"),
      real("p2", &C::p2, -1.0, 1.0, "", "tangential distortion (OpenCV)"),
      nested("mount", &C::mount, &mount_table),
      real("rate_hz", &C::rate_hz, 0.1, 1000.0, "Hz", "frames per second"),
      real("near_m", &C::near_m, 0.001, 10.0, "m", "closest rendered depth"),
      real("far_m", &C::far_m, 1.0, 1e6, "m", "farthest rendered depth"),
      real("gain", &C::gain, 0.0, 10.0, "", "sensor exposure gain"),
      real("noise_sigma_dn", &C::noise_sigma_dn, 0.0, 100.0, "DN",
           "read noise 1-sigma per channel"),
      real("lod_px", &C::lod_px, 0.0, 1e4, "px",
           "cones shorter than this on screen drawn with the coarse mesh; 0 = off"),
  };
  return t;
}

// `camera:` = enabled and the camera's fields, side by side.
void load_camera(const YAML::Node& n, CameraSetup& cs, const Ctx& c, const std::string& k) {
  if (n.IsNull()) return;
  if (!n.IsMap()) fail(c, n, k, "wrong type: expected a mapping of keys");
  YAML::Node rest(YAML::NodeType::Map);
  for (const auto& kv : n) {
    if (kv.first.IsScalar() && kv.first.Scalar() == "enabled")
      cs.enabled = read_bool(kv.second, c, join(k, "enabled"));
    else if (kv.first.IsScalar() && kv.first.Scalar() == "label_boxes")
      cs.label_boxes = read_bool(kv.second, c, join(k, "label_boxes"));
    else if (kv.first.IsScalar() && kv.first.Scalar() == "fail_at_s")
      cs.fail_at_s = read_double(kv.second, c, join(k, "fail_at_s"), -1.0, 1e9, "s");
    else
      rest[kv.first] = kv.second;
  }
  load_table(rest, cs.config, camera_table(), c, k);
}

void write_camera(YAML::Emitter& e, const CameraSetup& cs) {
  e << YAML::BeginMap;
  e << YAML::Key << "enabled" << YAML::Value << (cs.enabled ? "true" : "false");
  e << YAML::Key << "label_boxes" << YAML::Value << (cs.label_boxes ? "true" : "false");
  e << YAML::Key << "fail_at_s" << YAML::Value << cs.fail_at_s;
  write_fields_inline(e, cs.config, camera_table());
  e << YAML::EndMap;
}

const Table<SensorsSetup>& sensors_table() {
  using S = SensorsSetup;
  static const Table<S> t = [] {
    Table<S> t;
    Field<S> lidar;
    lidar.key = "lidar";
    lidar.nested = true;
    lidar.load = [](const YAML::Node& n, S& s, const Ctx& c, const std::string& k) {
      load_lidar(n, s.lidar, c, k);
    };
    lidar.write = [](YAML::Emitter& e, const S& s) { write_lidar(e, s.lidar); };
    t.push_back(lidar);
    Field<S> camera;
    camera.key = "camera";
    camera.nested = true;
    camera.load = [](const YAML::Node& n, S& s, const Ctx& c, const std::string& k) {
      load_camera(n, s.camera, c, k);
    };
    camera.write = [](YAML::Emitter& e, const S& s) { write_camera(e, s.camera); };
    t.push_back(camera);
    Field<S> gnss;
    gnss.key = "gnss";
    gnss.nested = true;
    gnss.load = [](const YAML::Node& n, S& s, const Ctx& c, const std::string& k) {
      load_gnss(n, s, c, k);
    };
    gnss.write = [](YAML::Emitter& e, const S& s) { write_gnss(e, s); };
    t.push_back(gnss);
    t.push_back(sub<S, sim::ImuConfig>(
        "imu", +[](S& s) -> sim::ImuConfig& { return s.suite.imu; },
        +[](const S& s) -> const sim::ImuConfig& { return s.suite.imu; }, &imu_table));
    t.push_back(sub<S, sim::WheelSpeedConfig>(
        "wheels", +[](S& s) -> sim::WheelSpeedConfig& { return s.suite.wheels; },
        +[](const S& s) -> const sim::WheelSpeedConfig& { return s.suite.wheels; }, &wheels_table));
    t.push_back(sub<S, sim::SteeringSensorConfig>(
        "steering", +[](S& s) -> sim::SteeringSensorConfig& { return s.suite.steering; },
        +[](const S& s) -> const sim::SteeringSensorConfig& { return s.suite.steering; },
        &steering_table));
    return t;
  }();
  return t;
}

// ---- scene ----------------------------------------------------------------

const Table<sim::GroundConfig>& ground_table() {
  using G = sim::GroundConfig;
  static const Table<G> t = {
      real("slope_x", &G::slope_x, -1.0, 1.0, "", "dz/dx"),
      real("slope_y", &G::slope_y, -1.0, 1.0, "", "dz/dy"),
      real("undulation_amplitude_m", &G::undulation_amplitude_m, 0.0, 5.0, "m"),
      real("undulation_wavelength_m", &G::undulation_wavelength_m, 0.1, 1e4, "m"),
      real("reflectivity", &G::reflectivity, 0.0, 1.0, ""),
  };
  return t;
}

const Table<sim::SceneBox>& box_table() {
  using B = sim::SceneBox;
  static const Table<B> t = {
      real("x", &B::x_m, -1e5, 1e5, "m"),
      real("y", &B::y_m, -1e5, 1e5, "m"),
      real("yaw", &B::yaw_rad, -7.0, 7.0, "rad"),
      real("length_m", &B::length_m, 0.01, 1000.0, "m"),
      real("width_m", &B::width_m, 0.01, 1000.0, "m"),
      real("height_m", &B::height_m, 0.01, 100.0, "m"),
      real("reflectivity", &B::reflectivity, 0.0, 1.0, ""),
  };
  return t;
}

const Table<sim::SceneConfig>& scene_table() {
  using S = sim::SceneConfig;
  static const Table<S> t = {
      nested("ground", &S::ground, &ground_table),
      item_list<S, sim::SceneBox>(
          "boxes", +[](S& s) -> std::vector<sim::SceneBox>& { return s.boxes; },
          +[](const S& s) -> const std::vector<sim::SceneBox>& { return s.boxes; }, &box_table),
      real("cone_reflectivity", &S::cone_reflectivity, 0.0, 1.0, "", "coloured body"),
      real("cone_stripe_reflectivity", &S::cone_stripe_reflectivity, 0.0, 1.0, "", "stripe band"),
  };
  return t;
}

// ---- localization ---------------------------------------------------------

const Table<autonomy::EkfConfig>& ekf_table() {
  using E = autonomy::EkfConfig;
  static const Table<E> t = {
      real("accel_noise_mps2", &E::accel_noise_mps2, 0.0, 100.0, "m/s^2/sqrt(Hz)", "n_v"),
      real("yaw_accel_noise_radps2", &E::yaw_accel_noise_radps2, 0.0, 100.0, "rad/s^2/sqrt(Hz)",
           "n_r"),
      real("gate_probability", &E::gate_probability, 0.5, 0.999999, "", "chi-square gate"),
      real("max_predict_dt_s", &E::max_predict_dt_s, 1e-4, 10.0, "s", "longer gaps are split"),
  };
  return t;
}

const Names<autonomy::RegistrationMethod>& registration_names() {
  static const Names<autonomy::RegistrationMethod> n = {
      {"icp", autonomy::RegistrationMethod::Icp},
      {"gicp", autonomy::RegistrationMethod::Gicp},
      {"ndt", autonomy::RegistrationMethod::Ndt}};
  return n;
}

const Names<Calibration>& calibration_names() {
  static const Names<Calibration> n = {{"truth", Calibration::Truth},
                                       {"as_configured", Calibration::AsConfigured}};
  return n;
}

const Table<autonomy::LidarOdometryConfig>& lidar_odometry_table() {
  using L = autonomy::LidarOdometryConfig;
  static const Table<L> t = {
      enumeration("method", &L::method, registration_names(), "icp | gicp | ndt"),
      nested("mount", &L::mount, &mount_table),
      real("min_range_m", &L::min_range_m, 0.0, 1000.0, "m"),
      real("max_range_m", &L::max_range_m, 0.1, 1000.0, "m"),
      real("ground_clearance_m", &L::ground_clearance_m, 0.0, 5.0, "m"),
      real("ground_cell_m", &L::ground_cell_m, 0.1, 100.0, "m"),
      real("voxel_leaf_m", &L::voxel_leaf_m, 0.001, 10.0, "m"),
      real("max_correspondence_m", &L::max_correspondence_m, 0.01, 100.0, "m"),
      integer("max_iterations", &L::max_iterations, 1, 10000),
      real("min_points", &L::min_points, 1.0, 1e7, "", "non-ground points"),
      real("max_fitness_m2", &L::max_fitness_m2, 0.0, 100.0, "m^2"),
      flag("deskew", &L::deskew, "undo motion distortion"),
      real("base_std_xy_m", &L::base_std_xy_m, 0.0, 10.0, "m", "covariance floor per pair"),
      real("base_std_yaw_rad", &L::base_std_yaw_rad, 0.0, 1.0, "rad"),
      real("ground_tolerance_m", &L::ground_tolerance_m, 0.0, 10.0, "m"),
      real("min_inlier_fraction", &L::min_inlier_fraction, 0.0, 1.0, ""),
      real("covariance_inflation", &L::covariance_inflation, 0.0, 1e6, ""),
      real("ndt_resolution_m", &L::ndt_resolution_m, 0.01, 100.0, "m"),
      real("ndt_step_m", &L::ndt_step_m, 0.001, 10.0, "m"),
  };
  return t;
}

const Names<autonomy::LocalizationMode>& localization_mode_names() {
  static const Names<autonomy::LocalizationMode> n = {
      {"ekf", autonomy::LocalizationMode::Ekf},
      {"ground_truth", autonomy::LocalizationMode::GroundTruth}};
  return n;
}

const Table<autonomy::LocalizationConfig>& localization_table() {
  using L = autonomy::LocalizationConfig;
  static const Table<L> t = {
      enumeration("mode", &L::mode, localization_mode_names(), "ekf | ground_truth"),
      nested("ekf", &L::ekf, &ekf_table),
      nested("lidar_odometry", &L::lidar_odometry, &lidar_odometry_table),
      flag("use_gnss", &L::use_gnss),
      flag("use_gnss_velocity", &L::use_gnss_velocity),
      flag("use_gnss_heading", &L::use_gnss_heading),
      flag("use_wheels", &L::use_wheels),
      flag("use_lidar_odometry", &L::use_lidar_odometry),
      real("datum_lat_deg", &L::datum_lat_deg, -90.0, 90.0, "deg"),
      real("datum_lon_deg", &L::datum_lon_deg, -180.0, 180.0, "deg"),
      real("datum_alt_m", &L::datum_alt_m, -1e4, 1e5, "m"),
      real("gnss_antenna_x_m", &L::gnss_antenna_x_m, -10.0, 10.0, "m", "calibration"),
      real("gnss_antenna_y_m", &L::gnss_antenna_y_m, -10.0, 10.0, "m", "calibration"),
      real("initial_x_m", &L::initial_x_m, -1e6, 1e6, "m"),
      real("initial_y_m", &L::initial_y_m, -1e6, 1e6, "m"),
      real("initial_yaw_rad", &L::initial_yaw_rad, -7.0, 7.0, "rad"),
      real("initial_pos_std_m", &L::initial_pos_std_m, 1e-6, 1e4, "m"),
      real("initial_yaw_std_rad", &L::initial_yaw_std_rad, 1e-6, 10.0, "rad"),
      real("imu_timeout_s", &L::imu_timeout_s, 1e-4, 100.0, "s"),
      real("gnss_timeout_s", &L::gnss_timeout_s, 1e-4, 100.0, "s"),
      real("wheels_timeout_s", &L::wheels_timeout_s, 1e-4, 100.0, "s"),
      real("lidar_timeout_s", &L::lidar_timeout_s, 1e-4, 100.0, "s"),
      integer("imu_frozen_samples", &L::imu_frozen_samples, 2, 100000,
              "bit-identical IMU samples in a row: frozen"),
      real("wheel_speed_std_mps", &L::wheel_speed_std_mps, 1e-6, 100.0, "m/s"),
      real("gyro_std_radps", &L::gyro_std_radps, 1e-6, 10.0, "rad/s"),
      real("steering_timeout_s", &L::steering_timeout_s, 1e-4, 100.0, "s"),
      real("nonholonomic_x_m", &L::nonholonomic_x_m, -10.0, 10.0, "m", "rear axle, body frame"),
      real("lateral_velocity_std_mps", &L::lateral_velocity_std_mps, 1e-6, 100.0, "m/s"),
      real("nonholonomic_max_lat_accel_mps2", &L::nonholonomic_max_lat_accel_mps2, 0.0, 100.0,
           "m/s^2", "above it no zero-lateral-velocity update"),
      real("imu_lost_noise_scale", &L::imu_lost_noise_scale, 1.0, 1e6, ""),
      real("standstill_speed_mps", &L::standstill_speed_mps, 0.0, 10.0, "m/s"),
      real("zupt_yaw_rate_std_radps", &L::zupt_yaw_rate_std_radps, 1e-9, 10.0, "rad/s"),
      flag("estimate_gyro_bias", &L::estimate_gyro_bias, "learned at standstill"),
      real("history_s", &L::history_s, 0.0, 10.0, "s", "late messages replayed this far back"),
      real("gnss_reacquire_s", &L::gnss_reacquire_s, 0.0, 1e4, "s"),
  };
  return t;
}

// ---- localization checks and health expectations --------------------------

const Table<LocalizationCheck>& check_table() {
  using L = LocalizationCheck;
  static const Table<L> t = [] {
    Table<L> t;
    Field<L> name;
    name.key = "name";
    name.help = "named in the verdict";
    name.load = [](const YAML::Node& n, L& l, const Ctx& c, const std::string& k) {
      require_scalar(n, c, k, "a name");
      if (n.Scalar().empty()) fail(c, n, k, "empty name");
      l.name = n.Scalar();
    };
    name.write = [](YAML::Emitter& e, const L& l) { e << l.name; };
    t.push_back(name);
    t.push_back(real("from_s", &L::from_s, 0.0, kBig, "s"));
    t.push_back(real_or_inf("to_s", &L::to_s, 0.0, "s", "null: end of run"));
    t.push_back(real("max_rmse_m", &L::max_rmse_m, 0.0, kBig, "m", "0 = not checked"));
    t.push_back(real("max_end_error_m", &L::max_end_error_m, 0.0, kBig, "m", "0 = not checked"));
    t.push_back(real("recover_within_s", &L::recover_within_s, 0.0, kBig, "s", "0 = not checked"));
    t.push_back(real("recover_error_m", &L::recover_error_m, 0.0, kBig, "m"));
    return t;
  }();
  return t;
}

void check_check(const YAML::Node& item, const LocalizationCheck& l, const Ctx& c,
                 const std::string& k) {
  if (!item["name"]) fail(c, item, k, "a localization check needs 'name'");
  if (l.to_s <= l.from_s) fail(c, item, k + ".to_s", "must be greater than from_s");
  if (l.recover_within_s > 0.0 && std::isinf(l.to_s))
    fail(c, item, k + ".recover_within_s", "needs a finite to_s (recovery is timed from it)");
}

const Table<HealthExpectations>& expect_table() {
  using H = HealthExpectations;
  static const Table<H> t = {
      integer("gnss_gate_rejections_min", &H::gnss_gate_rejections_min, 0, 100000000),
      integer("gnss_gate_rejections_max", &H::gnss_gate_rejections_max, -1, 100000000,
              "-1 = no limit"),
      integer("nan_rejections_min", &H::nan_rejections_min, 0, 100000000, "all channels"),
      flag("imu_frozen_detected", &H::imu_frozen_detected),
      flag("imu_timeout_detected", &H::imu_timeout_detected),
      flag("gnss_timeout_detected", &H::gnss_timeout_detected),
      flag("lidar_timeout_detected", &H::lidar_timeout_detected),
      flag("wheels_timeout_detected", &H::wheels_timeout_detected),
      real("max_detection_delay_s", &H::max_detection_delay_s, 0.0, kBig, "s",
           "flag after the sensor's first fault window starts; 0 = no limit"),
  };
  return t;
}

// A file path: relative paths are taken from the scenario file's folder; it
// must exist. "" keeps the default (e.g. the shipped model).
template <class T>
Field<T> path(const char* key, std::string T::*m, const char* help = "") {
  Field<T> f;
  f.key = key;
  f.help = help;
  f.load = [=](const YAML::Node& n, T& o, const Ctx& c, const std::string& k) {
    require_scalar(n, c, k, "a file path");
    if (n.Scalar().empty()) {
      (o.*m).clear();
      return;
    }
    fs::path p(n.Scalar());
    if (p.is_relative()) p = fs::path(c.base_dir) / p;
    std::error_code ec;
    if (!fs::is_regular_file(p, ec))
      fail(c, n, k, "file '" + n.Scalar() + "' not found (looked at " + p.string() + ")");
    o.*m = fs::absolute(p, ec).string();
  };
  f.write = [=](YAML::Emitter& e, const T& o) { e << YAML::DoubleQuoted << o.*m; };
  return f;
}

const Table<autonomy::GroundRemovalConfig>& ground_removal_table() {
  using G = autonomy::GroundRemovalConfig;
  static const Table<G> t = {
      integer("sectors", &G::sectors, 8, 3600, "polar sectors over 360 deg"),
      real("bin_m", &G::bin_m, 0.05, 10.0, "m", "range bin length"),
      real("max_range_m", &G::max_range_m, 1.0, 1000.0, "m"),
      real("max_slope", &G::max_slope, 0.0, 2.0, "", "rise/run of a ground line"),
      real("max_fit_error_m", &G::max_fit_error_m, 0.0, 10.0, "m"),
      real("ground_threshold_m", &G::ground_threshold_m, 0.0, 10.0, "m"),
      real("max_line_gap_m", &G::max_line_gap_m, 0.0, 100.0, "m"),
      real("sensor_height_m", &G::sensor_height_m, 0.0, 10.0, "m", "prior for the first line"),
      real("max_slope_change", &G::max_slope_change, 0.0, 10.0, "1/m"),
      real("min_line_span_m", &G::min_line_span_m, 0.0, 100.0, "m",
           "shorter lines take the plane's slope"),
      real("max_new_line_slope_change", &G::max_new_line_slope_change, 0.0, 2.0, "",
           "rise/run: a line's first two bins against the previous line"),
      real("plane_fit_range_m", &G::plane_fit_range_m, 0.5, 1000.0, "m", "near-ground plane fit"),
      real("plane_band_slope", &G::plane_band_slope, 0.0, 2.0, "", "rise/run"),
      integer("plane_min_bins", &G::plane_min_bins, 3, 100000),
      real("prior_slope_tolerance", &G::prior_slope_tolerance, 0.0, 2.0, "", "rise/run"),
  };
  return t;
}

const Table<autonomy::ClusterConfig>& cluster_table() {
  using K = autonomy::ClusterConfig;
  static const Table<K> t = {
      real("tolerance_m", &K::tolerance_m, 0.01, 10.0, "m"),
      integer("min_points", &K::min_points, 1, 1000000),
      integer("max_points", &K::max_points, 1, 10000000),
      real("max_width_m", &K::max_width_m, 0.01, 10.0, "m"),
      real("max_height_m", &K::max_height_m, 0.01, 10.0, "m"),
      real("min_height_m", &K::min_height_m, 0.0, 10.0, "m"),
  };
  return t;
}

const Table<autonomy::LidarConeDetectorConfig>& lidar_cone_detector_table() {
  using D = autonomy::LidarConeDetectorConfig;
  static const Table<D> t = {
      nested("mount", &D::mount, &mount_table),
      nested("ground", &D::ground, &ground_removal_table),
      nested("cluster", &D::cluster, &cluster_table),
      real("max_range_m", &D::max_range_m, 0.1, 1000.0, "m", "cones reported up to this range"),
      real("near_side_correction_m", &D::near_side_correction_m, 0.0, 1.0, "m"),
      real("big_cone_min_top_m", &D::big_cone_min_top_m, 0.0, 10.0, "m",
           "a cluster this tall is a big (orange) cone"),
      real("big_cone_max_range_m", &D::big_cone_max_range_m, 0.0, 1000.0, "m"),
      real("base_std_m", &D::base_std_m, 0.0, 10.0, "m"),
      real("std_per_m", &D::std_per_m, 0.0, 1.0, "m/m"),
  };
  return t;
}

const Table<autonomy::LidarPerceptionConfig>& lidar_perception_table() {
  using L = autonomy::LidarPerceptionConfig;
  static const Table<L> t = {
      nested("detector", &L::detector, &lidar_cone_detector_table),
      path("colour_model", &L::colour_model, "colour CNN weights; \"\" = the shipped model"),
      real("colour_max_range_m", &L::colour_max_range_m, 0.1, 1000.0, "m"),
      real("colour_min_forward_m", &L::colour_min_forward_m, -100.0, 100.0, "m"),
      real("min_colour_probability", &L::min_colour_probability, 0.0, 1.0, ""),
  };
  return t;
}

const Names<autonomy::ConeSource>& cone_source_names() {
  static const Names<autonomy::ConeSource> n = {
      {"ground_truth", autonomy::ConeSource::GroundTruth},
      {"lidar", autonomy::ConeSource::Lidar},
      {"camera", autonomy::ConeSource::Camera},
      {"lidar_camera", autonomy::ConeSource::LidarCamera}};
  return n;
}

const Table<autonomy::ConeMapConfig>& cone_grid_table() {
  using G = autonomy::ConeMapConfig;
  static const Table<G> t = {
      real("cell_m", &G::cell_m, 0.01, 2.0, "m", "the paper: 0.1 m"),
      integer("tile_cells", &G::tile_cells, 4, 1024, "cells per tile side"),
      real("hit_log_odds", &G::hit_log_odds, 0.01, 100.0, "", "lomeas of a detection (eq. 17)"),
      real("miss_log_odds", &G::miss_log_odds, -100.0, 0.0, "", "lomeas of a miss in view"),
      real("min_log_odds", &G::min_log_odds, -1000.0, 0.0, ""),
      real("max_log_odds", &G::max_log_odds, 0.0, 1000.0, ""),
      real("occupied_log_odds", &G::occupied_log_odds, 0.0, 1000.0, ""),
      real("min_blob_log_odds", &G::min_blob_log_odds, 0.0, 1e6, ""),
      real("footprint_sigma_min_m", &G::footprint_sigma_min_m, 0.001, 10.0, "m"),
      real("footprint_sigma_max_m", &G::footprint_sigma_max_m, 0.001, 10.0, "m"),
      real("footprint_cutoff_sigma", &G::footprint_cutoff_sigma, 0.5, 10.0, ""),
      real("miss_clear_radius_m", &G::miss_clear_radius_m, 0.0, 10.0, "m"),
      real("split_extent_m", &G::split_extent_m, 0.0, 10.0, "m"),
      real("min_cone_separation_m", &G::min_cone_separation_m, 0.0, 10.0, "m"),
  };
  return t;
}

const Table<autonomy::MapCenterlineConfig>& map_centerline_table() {
  using C = autonomy::MapCenterlineConfig;
  static const Table<C> t = {
      real("min_pair_distance_m", &C::min_pair_distance_m, 0.1, 100.0, "m"),
      real("max_pair_distance_m", &C::max_pair_distance_m, 0.1, 100.0, "m"),
      real("max_step_m", &C::max_step_m, 0.1, 100.0, "m"),
      real("bridge_step_m", &C::bridge_step_m, 0.1, 1000.0, "m",
           "no gate within max_step_m: look this far (the start line's gap)"),
      real("first_step_max_m", &C::first_step_max_m, 0.1, 1000.0, "m"),
      real("max_turn_rad", &C::max_turn_rad, 0.01, 3.2, "rad"),
      real("pair_max_skew_rad", &C::pair_max_skew_rad, 0.01, 1.6, "rad"),
      real("closure_distance_m", &C::closure_distance_m, 0.1, 100.0, "m"),
      real("min_lap_m", &C::min_lap_m, 1.0, 1e5, "m"),
      real("spacing_m", &C::spacing_m, 0.05, 10.0, "m"),
      real("smooth_m", &C::smooth_m, 0.0, 50.0, "m", "Savitzky-Golay half window"),
  };
  return t;
}

const Table<autonomy::MappingConfig>& mapping_table() {
  using M = autonomy::MappingConfig;
  static const Table<M> t = {
      flag("enabled", &M::enabled),
      nested("grid", &M::grid, &cone_grid_table),
      real("lidar_min_range_m", &M::lidar_min_range_m, 0.0, 1000.0, "m"),
      real("lidar_max_range_m", &M::lidar_max_range_m, 0.0, 1000.0, "m"),
      real("camera_min_range_m", &M::camera_min_range_m, 0.0, 1000.0, "m"),
      real("camera_max_range_m", &M::camera_max_range_m, 0.0, 1000.0, "m"),
      real("camera_half_fov_rad", &M::camera_half_fov_rad, 0.0, 3.2, "rad"),
      real("camera_weight", &M::camera_weight, 0.0, 10.0, "", "evidence relative to the LiDAR's"),
      real("camera_keyframe_m", &M::camera_keyframe_m, 0.0, 100.0, "m",
           "a camera frame is mapped once the car moved this far (0: every frame)"),
      real("camera_keyframe_rad", &M::camera_keyframe_rad, 0.0, 3.2, "rad",
           "... or turned this much since the last mapped one"),
      real("planner_range_m", &M::planner_range_m, 1.0, 1000.0, "m"),
      nested("centerline", &M::centerline, &map_centerline_table),
      real("closure_every_m", &M::closure_every_m, 0.1, 1000.0, "m"),
  };
  return t;
}

const Names<autonomy::ConeColourScheme>& colour_scheme_names() {
  static const Names<autonomy::ConeColourScheme> n = {{"fsac", autonomy::ConeColourScheme::Fsac},
                                                      {"fsg", autonomy::ConeColourScheme::Fsg}};
  return n;
}

const Names<autonomy::DetectorPrecision>& detector_precision_names() {
  static const Names<autonomy::DetectorPrecision> n = {{"auto", autonomy::DetectorPrecision::Auto},
                                                       {"f32", autonomy::DetectorPrecision::F32},
                                                       {"bf16", autonomy::DetectorPrecision::Bf16}};
  return n;
}

const Table<autonomy::CameraPerceptionConfig>& camera_perception_table() {
  using C = autonomy::CameraPerceptionConfig;
  static const Table<C> t = {
      path("calibration", &C::calibration,
           "ground homography file; \"\" = autonomy/models/camera_default_calibration.yaml"),
      path("detector_model", &C::detector_model,
           "cone detector weights; \"\" = autonomy/models/cone_detector.pt"),
      enumeration("detector_precision", &C::detector_precision, detector_precision_names(),
                  "auto (bf16 where the CPU has AVX-512 BF16) | f32 | bf16"),
      enumeration("scheme", &C::scheme, colour_scheme_names(),
                  "class -> side: fsac (left red, right blue) | fsg (left blue, right yellow)"),
      real("min_score", &C::min_score, 0.0, 1.0, "", "detections below are dropped"),
      real("max_range_m", &C::max_range_m, 0.1, 1000.0, "m", "from the camera"),
      real("min_forward_m", &C::min_forward_m, -100.0, 100.0, "m", "body x at least this"),
      real("pixel_sigma_px", &C::pixel_sigma_px, 0.0, 100.0, "px", "contact pixel 1-sigma"),
      real("box_sigma_fraction", &C::box_sigma_fraction, 0.0, 1.0, "",
           "plus this fraction of the box height"),
      real("min_std_m", &C::min_std_m, 1e-4, 10.0, "m", "position 1-sigma floor per axis"),
      real("small_base_offset_m", &C::small_base_offset_m, 0.0, 0.99, "m",
           "contact point -> base centre, small cones"),
      real("big_base_offset_m", &C::big_base_offset_m, 0.0, 0.99, "m", "big cones"),
      real("min_colour_probability", &C::min_colour_probability, 0.0, 1.0, ""),
      real("cross_class_iou", &C::cross_class_iou, 1e-6, 1.0, "",
           "a box on a better box of another class by more is the same cone (1: off)"),
      flag("detector_roi", &C::detector_roi, "detector only on the rows below the horizon"),
      flag("detector_flip_tta", &C::detector_flip_tta,
           "the detector also on the mirror image, boxes fused (2x its CPU)"),
      integer("detector_far_band_rows", &C::detector_far_band_rows, 0, 480,
              "far band pass for contacts this many px below the first row (0: off)"),
      real("detector_far_band_zoom", &C::detector_far_band_zoom, 1.0, 4.0, "",
           "the band upsampled this many times (a network at the frame's size: > 1)"),
      integer("detector_far_band_context_px", &C::detector_far_band_context_px, 0, 480,
              "frame rows (px) the band pass also sees above and below"),
      real("detector_far_band_blur_px", &C::detector_far_band_blur_px, 0.0, 10.0, "px",
           "Gaussian blur of the band (sigma)"),
      real("detector_far_band_score_scale", &C::detector_far_band_score_scale, 1e-6, 1.0, "",
           "the band pass's scores times this"),
      real("roi_margin_px", &C::roi_margin_px, 0.0, 10000.0, "px", "above the horizon row"),
  };
  return t;
}

const Table<autonomy::PerceptionConfig>& perception_table() {
  using P = autonomy::PerceptionConfig;
  static const Table<P> t = {
      enumeration("cones", &P::cones, cone_source_names(),
                  "ground_truth | lidar | camera | lidar_camera (fused in the map)"),
      nested("lidar", &P::lidar, &lidar_perception_table),
      nested("camera", &P::camera, &camera_perception_table),
  };
  return t;
}

const Table<autonomy::MpcVehicleModel>& mpc_model_table() {
  using M = autonomy::MpcVehicleModel;
  static const Table<M> t = {
      real("mass_kg", &M::mass_kg, 1.0, 1e5, "kg"),
      real("yaw_inertia_kgm2", &M::yaw_inertia_kgm2, 0.1, 1e6, "kg m^2"),
      real("wheelbase_m", &M::wheelbase_m, 0.3, 10.0, "m"),
      real("cg_to_rear_m", &M::cg_to_rear_m, 0.05, 10.0, "m"),
      real("cornering_stiffness_front_npr", &M::cornering_stiffness_front_npr, 1.0, 1e7, "N/rad"),
      real("cornering_stiffness_rear_npr", &M::cornering_stiffness_rear_npr, 1.0, 1e7, "N/rad"),
      real("mu", &M::mu, 0.05, 5.0, ""),
      real("air_density_kgpm3", &M::air_density_kgpm3, 0.0, 10.0, "kg/m^3"),
      real("drag_area_m2", &M::drag_area_m2, 0.0, 100.0, "m^2"),
      real("downforce_area_m2", &M::downforce_area_m2, 0.0, 100.0, "m^2"),
      real("aero_balance_front", &M::aero_balance_front, 0.0, 1.0, ""),
      real("rolling_resistance", &M::rolling_resistance, 0.0, 1.0, ""),
      real("max_drive_force_n", &M::max_drive_force_n, 1.0, 1e6, "N"),
      real("max_power_w", &M::max_power_w, 1.0, 1e8, "W"),
      real("drivetrain_efficiency", &M::drivetrain_efficiency, 0.01, 1.0, ""),
      real("max_brake_force_n", &M::max_brake_force_n, 1.0, 1e6, "N"),
      real("slip_speed_floor_mps", &M::slip_speed_floor_mps, 0.01, 10.0, "m/s"),
  };
  return t;
}

const Table<autonomy::MpcProblemSettings>& mpc_problem_table() {
  using P = autonomy::MpcProblemSettings;
  static const Table<P> t = {
      integer("horizon_steps", &P::horizon_steps, 2, 1000, "N"),
      real("step_s", &P::step_s, 0.001, 1.0, "s"),
      nested("model", &P::model, &mpc_model_table),
      real("max_steer_rad", &P::max_steer_rad, 0.01, 1.5, "rad", "eq. 21"),
      real("min_speed_mps", &P::min_speed_mps, 0.0, 100.0, "m/s", "eq. 22"),
      real("max_speed_mps", &P::max_speed_mps, 0.1, 100.0, "m/s", "eq. 22"),
      real("min_accel_mps2", &P::min_accel_mps2, -100.0, 0.0, "m/s^2", "eq. 23"),
      real("max_accel_mps2", &P::max_accel_mps2, 0.0, 100.0, "m/s^2", "eq. 23"),
      real("max_steer_rate_radps", &P::max_steer_rate_radps, 0.01, 100.0, "rad/s", "eq. 24"),
      real("max_jerk_mps3", &P::max_jerk_mps3, 0.01, 1e4, "m/s^3", "eq. 25"),
      real("alpha_rear_limit_rad", &P::alpha_rear_limit_rad, 0.001, 1.0, "rad", "eq. 26"),
      real("comfort_distance_m", &P::comfort_distance_m, 0.0, 10.0, "m", "d_s of eq. 27"),
      real("weight_steer_change", &P::weight_steer_change, 0.0, 1e9, "1/rad^2", "eq. 28"),
      real("weight_jerk", &P::weight_jerk, 0.0, 1e9, "s^6/m^2"),
      real("weight_lateral_error", &P::weight_lateral_error, 0.0, 1e9, "1/m^2"),
      real("weight_heading_error", &P::weight_heading_error, 0.0, 1e9, "1/rad^2"),
      real("weight_speed", &P::weight_speed, 0.0, 1e9, "s^2/m^2"),
      real("weight_accel", &P::weight_accel, 0.0, 1e9, "s^4/m^2"),
      real("weight_slack_linear", &P::weight_slack_linear, 0.0, 1e12, "1/m"),
      real("weight_slack_quadratic", &P::weight_slack_quadratic, 0.0, 1e12, "1/m^2"),
  };
  return t;
}

const Table<autonomy::MpcConfig>& mpc_table() {
  using M = autonomy::MpcConfig;
  static const Table<M> t = {
      nested("problem", &M::problem, &mpc_problem_table),
      real("curvature_stencil_m", &M::curvature_stencil_m, 0.05, 50.0, "m"),
      real("steer_lead_s", &M::steer_lead_s, 0.0, 1.0, "s"),
      real("start_arc_offset_m", &M::start_arc_offset_m, 0.0, 50.0, "m",
           "behind this arc length the path is the circle through its points ahead"),
      real("start_arc_span_m", &M::start_arc_span_m, 0.0, 50.0, "m", "0: no start arc"),
      real("speed_preview_m", &M::speed_preview_m, 0.0, 100.0, "m"),
      real("preview_below_mps", &M::preview_below_mps, 0.0, 100.0, "m/s"),
      integer("max_iterations", &M::max_iterations, 1, 10000, "Ipopt iteration cap per solve"),
      real("max_cpu_time_s", &M::max_cpu_time_s, 0.001, 100.0, "s",
           "Ipopt's own safety cap (machine-dependent: keep it well above the solve time)"),
      real("tolerance", &M::tolerance, 1e-12, 1.0, ""),
      real("acceptable_tolerance", &M::acceptable_tolerance, 1e-12, 1.0, ""),
      real("max_violation", &M::max_violation, 0.0, 10.0, ""),
      flag("warm_start", &M::warm_start),
      flag("adaptive_mu", &M::adaptive_mu),
      flag("loqo_mu_oracle", &M::loqo_mu_oracle),
      real("min_barrier", &M::min_barrier, 1e-14, 1.0, "", "Ipopt mu_min, <= tolerance"),
      flag("reuse_solver", &M::reuse_solver),
      flag("cached_analysis", &M::cached_analysis),
      flag("kkt_blocks", &M::kkt_blocks),
      flag("cornering_feedforward", &M::cornering_feedforward),
      real("engage_speed_mps", &M::engage_speed_mps, 0.0, 100.0, "m/s",
           "launch on pure pursuit until this speed (once per run)"),
      integer("reset_warm_start_after", &M::reset_warm_start_after, 1, 100000),
      integer("fallback_after", &M::fallback_after, 1, 100000),
      integer("emergency_after", &M::emergency_after, 1, 100000),
      integer("recover_after", &M::recover_after, 1, 100000),
  };
  return t;
}

const Names<autonomy::ControllerKind>& controller_names() {
  static const Names<autonomy::ControllerKind> n = {
      {"pure_pursuit", autonomy::ControllerKind::PurePursuit},
      {"mpc", autonomy::ControllerKind::Mpc}};
  return n;
}

const Table<autonomy::StackConfig>& stack_table() {
  using S = autonomy::StackConfig;
  static const Table<S> t = {
      real("rate_hz", &S::rate_hz, 1.0, 10000.0, "Hz", "control loop"),
      real("no_path_fault_s", &S::no_path_fault_s, 0.0, 100.0, "s"),
      real("known_path_window_m", &S::known_path_window_m, 1.0, 1e4, "m"),
      real("localization_fault_s", &S::localization_fault_s, 0.0, 100.0, "s",
           "Driving with localization not ok this long -> EBS"),
      nested("planner", &S::planner, &planner_table),
      nested("speed", &S::speed, &speed_table),
      nested("pure_pursuit", &S::pure_pursuit, &pure_pursuit_table),
      enumeration("controller", &S::controller, controller_names(), "pure_pursuit | mpc"),
      nested("mpc", &S::mpc, &mpc_table),
      nested("mission", &S::mission, &mission_table),
      nested("localization", &S::localization, &localization_table),
      nested("perception", &S::perception, &perception_table),
      nested("mapping", &S::mapping, &mapping_table),
      flag("use_map_centerline", &S::use_map_centerline,
           "after the first lap follow the map's centerline"),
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
      real("max_localization_rmse_m", &C::max_localization_rmse_m, 0.0, kBig, "m",
           "driving part; 0 = no limit"),
      real("max_localization_error_m", &C::max_localization_error_m, 0.0, kBig, "m",
           "0 = no limit"),
      real("max_heading_rmse_rad", &C::max_heading_rmse_rad, 0.0, kBig, "rad", "0 = no limit"),
      flag("nees_in_band", &C::nees_in_band, "mean pose NEES inside its 95 % band"),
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
      real("nees_sample_interval_s", &S::nees_sample_interval_s, 0.001, 1000.0, "s",
           "NEES samples this far apart enter the mean"),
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
    t.push_back(nested("sensors", &S::sensors, &sensors_table));
    t.push_back(nested("scene", &S::scene, &scene_table));
    t.push_back(nested("autonomy", &S::autonomy, &stack_table));
    t.push_back(enumeration("calibration", &S::calibration, calibration_names(),
                            "truth: the stack's calibration copied from the car | as_configured"));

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
    t.push_back(item_list<S, LocalizationCheck>(
        "localization_checks",
        +[](S& s) -> std::vector<LocalizationCheck>& { return s.localization_checks; },
        +[](const S& s) -> const std::vector<LocalizationCheck>& { return s.localization_checks; },
        &check_table, &check_check));
    t.push_back(nested("expect", &S::expect, &expect_table));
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
  const sim::LidarConfig& l = s.sensors.lidar.config;
  if (!l.elevations_rad.empty() && static_cast<int>(l.elevations_rad.size()) != l.channels)
    bad("sensors.lidar.elevations", "needs one angle per channel (" + std::to_string(l.channels) +
                                        "), got " + std::to_string(l.elevations_rad.size()));
  for (std::size_t i = 1; i < l.elevations_rad.size(); ++i)
    if (l.elevations_rad[i] < l.elevations_rad[i - 1])
      bad("sensors.lidar.elevations", "must go from low to high");
  if (l.min_elevation_rad > l.max_elevation_rad)
    bad("sensors.lidar.min_elevation_rad", "must not exceed max_elevation_rad");
  if (l.min_range_m >= l.max_range_m)
    bad("sensors.lidar.min_range_m", "must be less than max_range_m");
  const auto& sui = s.sensors.suite;
  const std::pair<const char*, double> rates[] = {
      {"sensors.gnss.rate_hz", sui.gnss.rate_hz},
      {"sensors.imu.rate_hz", sui.imu.rate_hz},
      {"sensors.wheels.rate_hz", sui.wheels.rate_hz},
      {"sensors.steering.rate_hz", sui.steering.rate_hz}};
  for (const auto& [key, hz] : rates)
    if (hz > physics_hz + 1e-9) bad(key, "must not exceed the physics rate 1/world.dt_s");
  const auto& lo = s.autonomy.localization.lidar_odometry;
  if (lo.min_range_m >= lo.max_range_m)
    bad("autonomy.localization.lidar_odometry.min_range_m", "must be less than max_range_m");
  try {
    render::validate(s.sensors.camera.config);
  } catch (const std::invalid_argument& e) {
    bad("sensors.camera", e.what());
  }
  if (s.sensors.camera.config.rate_hz > physics_hz + 1e-9)
    bad("sensors.camera.rate_hz", "must not exceed the physics rate 1/world.dt_s");
  if (s.autonomy.perception.cones == autonomy::ConeSource::Lidar && !s.sensors.lidar.enabled)
    bad("autonomy.perception.cones", "'lidar' needs sensors.lidar.enabled: true");
  if (s.autonomy.perception.cones == autonomy::ConeSource::Camera && !s.sensors.camera.enabled)
    bad("autonomy.perception.cones", "'camera' needs sensors.camera.enabled: true");
  if (s.autonomy.perception.cones == autonomy::ConeSource::LidarCamera) {
    if (!s.sensors.lidar.enabled || !s.sensors.camera.enabled)
      bad("autonomy.perception.cones",
          "'lidar_camera' needs sensors.lidar.enabled and sensors.camera.enabled: true");
    if (!s.autonomy.mapping.enabled)
      bad("autonomy.perception.cones", "'lidar_camera' needs autonomy.mapping.enabled: true");
  }
  if (s.sensors.camera.label_boxes && s.autonomy.perception.cones != autonomy::ConeSource::Camera &&
      s.autonomy.perception.cones != autonomy::ConeSource::LidarCamera)
    bad("sensors.camera.label_boxes", "needs autonomy.perception.cones: camera or lidar_camera");
  if (s.expect.gnss_gate_rejections_max >= 0 &&
      s.expect.gnss_gate_rejections_max < s.expect.gnss_gate_rejections_min)
    bad("expect.gnss_gate_rejections_max", "must not be below gnss_gate_rejections_min");
  for (std::size_t i = 0; i < s.localization_checks.size(); ++i)
    for (std::size_t j = 0; j < i; ++j)
      if (s.localization_checks[i].name == s.localization_checks[j].name)
        bad("localization_checks[" + std::to_string(i) + "].name",
            "duplicate name '" + s.localization_checks[i].name + "'");
  if (s.track.kind == TrackSourceKind::Generate &&
      s.track.generator.min_length_m > s.track.generator.max_length_m)
    bad("track.generate.min_length_m", "must not exceed max_length_m");
}

}  // namespace shark::scenarios
