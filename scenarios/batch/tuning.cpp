#include "scenarios/batch/tuning.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <nlopt.hpp>
#include <set>
#include <sstream>
#include <stdexcept>

#include "common/rng.h"
#include "scenarios/config_io.h"

namespace shark::scenarios::batch {

namespace fs = std::filesystem;

const char* to_string(Optimizer o) {
  switch (o) {
    case Optimizer::Bobyqa:
      return "bobyqa";
    case Optimizer::Cobyla:
      return "cobyla";
    case Optimizer::NelderMead:
      return "neldermead";
    case Optimizer::Sbplx:
      return "sbplx";
    case Optimizer::Crs2:
      return "crs2";
    case Optimizer::Isres:
      return "isres";
    case Optimizer::Random:
      return "random";
    case Optimizer::Grid:
      return "grid";
  }
  return "?";
}

namespace {

// The YAML of a file, a parse error naming its line.
YAML::Node load_yaml_file(const std::string& path) {
  try {
    return YAML::Load(read_file(path));
  } catch (const YAML::ParserException& e) {
    throw std::runtime_error(path + ":" + std::to_string(e.mark.line + 1) +
                             ": not valid YAML: " + e.msg);
  }
}

// ---- strict YAML ------------------------------------------------------------

struct Reader {
  std::string file;
  [[noreturn]] void fail(const YAML::Node& n, const std::string& key,
                         const std::string& what) const {
    const auto m = n.Mark();
    throw std::runtime_error(file + ":" + std::to_string(m.line + 1) + ":" +
                             std::to_string(m.column + 1) + ": " + key + ": " + what);
  }
  std::string scalar(const YAML::Node& n, const std::string& key) const {
    if (!n.IsScalar()) fail(n, key, "expected a value");
    return n.Scalar();
  }
  double real(const YAML::Node& n, const std::string& key, double lo, double hi) const {
    const std::string s = scalar(n, key);
    std::size_t used = 0;
    double v = 0.0;
    try {
      v = std::stod(s, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (s.empty() || used != s.size() || !std::isfinite(v))
      fail(n, key, "'" + s + "' is not a number");
    if (v < lo || v > hi)
      fail(n, key, "out of range [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
    return v;
  }
  long long integer(const YAML::Node& n, const std::string& key, long long lo, long long hi) const {
    const double v = real(n, key, static_cast<double>(lo), static_cast<double>(hi));
    if (v != std::floor(v)) fail(n, key, "expected an integer");
    return static_cast<long long>(v);
  }
  bool flag(const YAML::Node& n, const std::string& key) const {
    const std::string s = scalar(n, key);
    if (s == "true") return true;
    if (s == "false") return false;
    fail(n, key, "expected true or false");
  }
  // Calls f(key, node) per entry of a mapping, refusing keys not in `known`.
  template <class F>
  void map(const YAML::Node& n, const std::string& key, const std::set<std::string>& known,
           F f) const {
    if (!n.IsMap()) fail(n, key, "expected a mapping");
    for (const auto& kv : n) {
      const std::string k = kv.first.Scalar();
      const std::string dk = key.empty() ? k : key + "." + k;
      if (!known.empty() && !known.count(k)) {
        std::string list;
        for (const auto& s : known) list += (list.empty() ? "" : ", ") + s;
        fail(kv.first, dk, "unknown key (known: " + list + ")");
      }
      f(k, kv.second, dk);
    }
  }
};

// A scalar, sequence or mapping as flow YAML text, for "key=value".
std::string flow(const YAML::Node& n) {
  YAML::Emitter e;
  e.SetMapFormat(YAML::Flow);
  e.SetSeqFormat(YAML::Flow);
  e << n;
  return e.c_str();
}

// The scenario's current value of a dotted key, from its resolved YAML.
std::optional<double> scenario_value(const Scenario& sc, const std::string& key) {
  YAML::Node n = YAML::Load(write_scenario(sc));
  std::stringstream ks(key);
  for (std::string p; std::getline(ks, p, '.');) {
    if (!n.IsMap() || !n[p]) return std::nullopt;
    n.reset(n[p]);  // rebind (operator= would overwrite the node it refers to)
  }
  if (!n.IsScalar()) return std::nullopt;
  try {
    std::size_t used = 0;
    const double v = std::stod(n.Scalar(), &used);
    if (used != n.Scalar().size()) return std::nullopt;
    return v;
  } catch (const std::exception&) {
    return std::nullopt;
  }
}

Scenario base_scenario(const std::string& scenario_path, const TuningSpec& spec) {
  Scenario sc = load_scenario(scenario_path);
  for (const auto& s : spec.sets) apply_override(sc, s);
  return sc;
}

}  // namespace

// ---- the tuning file -------------------------------------------------------------

TuningSpec load_tuning(const std::string& path) {
  TuningSpec spec;
  spec.source_file = path;
  const Reader r{path};
  const YAML::Node root = load_yaml_file(path);
  if (!root.IsMap()) throw std::runtime_error(path + ": expected a mapping at the top");
  const fs::path base = fs::absolute(fs::path(path)).parent_path();
  bool have_scenario = false, have_tracks = false, have_params = false;
  std::vector<std::pair<YAML::Node, TuneParameter>> params;
  r.map(
      root, "",
      {"name", "scenario", "set", "tracks", "holdout", "seeds", "parameters", "objective", "budget",
       "optimizer", "grid_points", "initial_step", "seed", "run_timeout_s", "keep_runs"},
      [&](const std::string& k, const YAML::Node& v, const std::string& dk) {
        if (k == "name") {
          spec.name = r.scalar(v, dk);
        } else if (k == "scenario") {
          auto add = [&](const YAML::Node& n) {
            fs::path p(r.scalar(n, dk));
            if (p.is_relative()) p = base / p;
            std::error_code ec;
            if (!fs::is_regular_file(p, ec)) r.fail(n, dk, "no such file " + p.string());
            for (const auto& q : spec.scenario_paths)
              if (fs::path(q).stem() == p.stem())
                r.fail(n, dk, "two scenarios named " + p.stem().string());
            spec.scenario_paths.push_back(p.lexically_normal().string());
          };
          if (v.IsSequence()) {
            if (v.size() == 0) r.fail(v, dk, "empty list");
            for (const auto& n : v) add(n);
          } else {
            add(v);
          }
          have_scenario = true;
        } else if (k == "set") {
          r.map(v, dk, {}, [&](const std::string& sk, const YAML::Node& sv, const std::string&) {
            spec.sets.push_back(sk + "=" + flow(sv));
          });
        } else if (k == "tracks" || k == "holdout") {
          const std::string s = r.scalar(v, dk);
          // Relative file: items are taken against the tuning file's folder.
          std::string resolved;
          std::stringstream ss(s);
          for (std::string item; std::getline(ss, item, ',');) {
            const auto a = item.find_first_not_of(' ');
            item = a == std::string::npos ? "" : item.substr(a);
            if (item.rfind("file:", 0) == 0) {
              fs::path p(item.substr(5));
              if (p.is_relative()) p = base / p;
              item = "file:" + p.lexically_normal().string();
            }
            resolved += (resolved.empty() ? "" : ",") + item;
          }
          try {
            parse_track_set(resolved, base.string());
          } catch (const std::exception& e) {
            r.fail(v, dk, e.what());
          }
          (k == "tracks" ? spec.tracks : spec.holdout) = resolved;
          if (k == "tracks") have_tracks = true;
        } else if (k == "seeds") {
          spec.seeds = r.scalar(v, dk);
          try {
            parse_seed_list(spec.seeds);
          } catch (const std::exception& e) {
            r.fail(v, dk, e.what());
          }
        } else if (k == "parameters") {
          if (!v.IsMap() || v.size() == 0)
            r.fail(v, dk, "expected a non-empty mapping KEY: {min, max, ...}");
          r.map(v, dk, {},
                [&](const std::string& pk, const YAML::Node& pv, const std::string& pdk) {
                  TuneParameter p;
                  p.key = pk;
                  bool have_min = false, have_max = false;
                  r.map(pv, pdk, {"min", "max", "scale", "integer", "start"},
                        [&](const std::string& f, const YAML::Node& fv, const std::string& fdk) {
                          if (f == "min") {
                            p.min = r.real(fv, fdk, -1e12, 1e12);
                            have_min = true;
                          } else if (f == "max") {
                            p.max = r.real(fv, fdk, -1e12, 1e12);
                            have_max = true;
                          } else if (f == "scale") {
                            const std::string s = r.scalar(fv, fdk);
                            if (s != "linear" && s != "log")
                              r.fail(fv, fdk, "expected linear or log");
                            p.log_scale = s == "log";
                          } else if (f == "integer") {
                            p.integer = r.flag(fv, fdk);
                          } else {
                            p.start = r.real(fv, fdk, -1e12, 1e12);
                          }
                        });
                  if (!have_min || !have_max) r.fail(pv, pdk, "needs min and max");
                  if (!(p.max > p.min)) r.fail(pv, pdk, "max must be greater than min");
                  if (p.log_scale && p.min <= 0.0) r.fail(pv, pdk, "scale log needs min > 0");
                  if (p.start && (*p.start < p.min || *p.start > p.max))
                    r.fail(pv, pdk, "start outside [min, max]");
                  params.push_back({pv, p});
                });
          have_params = true;
        } else if (k == "objective") {
          auto& o = spec.objective;
          r.map(v, dk,
                {"time_weight", "doo_s", "oc_s", "dnf_lap_s", "failed_s", "lateral_rms_s_per_m"},
                [&](const std::string& f, const YAML::Node& fv, const std::string& fdk) {
                  const double x = r.real(fv, fdk, 0.0, 1e9);
                  if (f == "time_weight") o.time_weight = x;
                  if (f == "doo_s") o.doo_s = x;
                  if (f == "oc_s") o.oc_s = x;
                  if (f == "dnf_lap_s") o.dnf_lap_s = x;
                  if (f == "failed_s") o.failed_s = x;
                  if (f == "lateral_rms_s_per_m") o.lateral_rms_s_per_m = x;
                });
        } else if (k == "budget") {
          r.map(v, dk, {"evaluations", "wall_time_s"},
                [&](const std::string& f, const YAML::Node& fv, const std::string& fdk) {
                  if (f == "evaluations")
                    spec.max_evaluations = static_cast<int>(r.integer(fv, fdk, 1, 1000000));
                  else
                    spec.max_wall_s = r.real(fv, fdk, 0.0, 1e9);
                });
        } else if (k == "optimizer") {
          const std::string s = r.scalar(v, dk);
          static const std::map<std::string, Optimizer> names = {
              {"bobyqa", Optimizer::Bobyqa},
              {"cobyla", Optimizer::Cobyla},
              {"neldermead", Optimizer::NelderMead},
              {"sbplx", Optimizer::Sbplx},
              {"crs2", Optimizer::Crs2},
              {"isres", Optimizer::Isres},
              {"random", Optimizer::Random},
              {"grid", Optimizer::Grid}};
          const auto it = names.find(s);
          if (it == names.end())
            r.fail(v, dk,
                   "unknown optimizer '" + s +
                       "' (bobyqa, cobyla, neldermead, sbplx, crs2, isres, random, grid)");
          spec.optimizer = it->second;
        } else if (k == "grid_points") {
          spec.grid_points = static_cast<int>(r.integer(v, dk, 2, 1000));
        } else if (k == "initial_step") {
          spec.initial_step = r.real(v, dk, 1e-4, 1.0);
        } else if (k == "seed") {
          spec.seed = static_cast<std::uint64_t>(r.integer(v, dk, 0, 1LL << 53));
        } else if (k == "run_timeout_s") {
          spec.run_timeout_s = r.real(v, dk, 1.0, 1e7);
        } else {
          spec.keep_runs = r.flag(v, dk);
        }
      });
  if (!have_scenario) throw std::runtime_error(path + ": scenario: missing");
  if (!have_tracks) throw std::runtime_error(path + ": tracks: missing");
  if (!have_params) throw std::runtime_error(path + ": parameters: missing");
  // Every parameter must be a field of every scenario that takes both ends of
  // its range; the start defaults to the first scenario's value.
  std::vector<Scenario> scs;
  for (const auto& sp : spec.scenario_paths) {
    try {
      scs.push_back(base_scenario(sp, spec));
    } catch (const std::exception& e) {
      throw std::runtime_error(path + ": scenario/set: " + e.what());
    }
  }
  const Scenario& sc = scs.front();
  for (auto& [node, p] : params) {
    for (const Scenario& each : scs)
      for (const double v : {p.min, p.max}) {
        Scenario t = each;
        try {
          apply_override(t, p.key + "=" + format_value(p, v));
        } catch (const std::exception& e) {
          r.fail(node, "parameters." + p.key, e.what());
        }
      }
    if (!p.start) {
      const auto cur = scenario_value(sc, p.key);
      if (!cur) r.fail(node, "parameters." + p.key, "not a numeric scenario field");
      if (*cur < p.min || *cur > p.max)
        r.fail(
            node, "parameters." + p.key,
            "the scenario's value " + std::to_string(*cur) + " is outside [min, max]; give start:");
      p.start = *cur;
    }
    spec.parameters.push_back(p);
  }
  if (spec.optimizer == Optimizer::Bobyqa && spec.parameters.size() < 2)
    throw std::runtime_error(path +
                             ": optimizer: bobyqa needs at least 2 parameters (use "
                             "cobyla, neldermead, random or grid for one)");
  return spec;
}

// ---- parameter mapping -------------------------------------------------------------

double to_unit(const TuneParameter& p, double v) {
  if (p.log_scale) return (std::log(v) - std::log(p.min)) / (std::log(p.max) - std::log(p.min));
  return (v - p.min) / (p.max - p.min);
}

double from_unit(const TuneParameter& p, double u) {
  u = std::clamp(u, 0.0, 1.0);
  double v = p.log_scale ? std::exp(std::log(p.min) + u * (std::log(p.max) - std::log(p.min)))
                         : p.min + u * (p.max - p.min);
  v = std::clamp(v, p.min, p.max);
  if (p.integer) v = std::round(v);
  return v;
}

std::string format_value(const TuneParameter& p, double v) {
  char b[64];
  if (p.integer)
    std::snprintf(b, sizeof b, "%.0f", std::round(v));
  else
    std::snprintf(b, sizeof b, "%.10g", v);
  return b;
}

// ---- overlays --------------------------------------------------------------------------

std::string overlay_yaml(const std::vector<std::string>& keys,
                         const std::vector<std::string>& values,
                         const std::vector<std::string>& fixed_sets, const std::string& comment) {
  YAML::Node root(YAML::NodeType::Map);
  auto put = [&](const std::string& key, const YAML::Node& value) {
    std::vector<std::string> parts;
    std::stringstream ks(key);
    for (std::string p; std::getline(ks, p, '.');) parts.push_back(p);
    YAML::Node n;
    n.reset(root);
    for (std::size_t i = 0; i + 1 < parts.size(); ++i) {
      if (!n[parts[i]]) n[parts[i]] = YAML::Node(YAML::NodeType::Map);
      n.reset(n[parts[i]]);  // rebind (operator= would overwrite the node it refers to)
    }
    n[parts.back()] = value;
  };
  for (const auto& s : fixed_sets) {
    const auto eq = s.find('=');
    put(s.substr(0, eq), YAML::Load(s.substr(eq + 1)));
  }
  for (std::size_t i = 0; i < keys.size(); ++i) put(keys[i], YAML::Load(values[i]));
  YAML::Emitter e;
  e.SetIndent(2);
  std::stringstream cs(comment);
  for (std::string line; std::getline(cs, line);) {
    e << YAML::Comment(line);
    e << YAML::Newline;
  }
  e << root;
  return std::string(e.c_str()) + "\n";
}

std::vector<std::string> read_overlay(const std::string& path) {
  const YAML::Node root = load_yaml_file(path);
  if (root.IsNull()) return {};
  if (!root.IsMap()) throw std::runtime_error(path + ": expected a mapping of scenario fields");
  std::vector<std::string> out;
  std::function<void(const YAML::Node&, const std::string&)> walk = [&](const YAML::Node& n,
                                                                        const std::string& key) {
    // A mapping under `track` selects a track source as a whole ({stock: x}).
    if (n.IsMap() && key != "track") {
      for (const auto& kv : n)
        walk(kv.second, key.empty() ? kv.first.Scalar() : key + "." + kv.first.Scalar());
    } else {
      out.push_back(key + "=" + flow(n));
    }
  };
  walk(root, "");
  return out;
}

// ---- the tuning run ------------------------------------------------------------------

namespace {

struct Candidate {
  std::vector<double> values;
  std::vector<std::string> texts;
  std::string key;  // texts joined: identifies a candidate
};

Candidate make_candidate(const TuningSpec& spec, const std::vector<double>& unit) {
  Candidate c;
  for (std::size_t i = 0; i < spec.parameters.size(); ++i) {
    const auto& p = spec.parameters[i];
    const std::string t = format_value(p, from_unit(p, unit[i]));
    c.texts.push_back(t);
    c.values.push_back(std::stod(t));
    c.key += (i ? "," : "") + t;
  }
  return c;
}

std::string eval_id(int index) {
  char b[16];
  std::snprintf(b, sizeof b, "e%04d", index);
  return b;
}

std::string tuning_fingerprint(const TuningSpec& spec) {
  std::string bytes = read_file(spec.source_file);
  for (const auto& p : spec.scenario_paths) bytes += read_file(p);
  const std::uint64_t h = fnv1a(bytes);
  char b[64];
  std::snprintf(b, sizeof b, "%016llx", static_cast<unsigned long long>(h));
  return spec.name + " " + b;
}

// evaluations.csv: eval, the parameters, objective (17 digits), runs, passed, failed_to_run.
std::string evaluations_header(const TuningSpec& spec) {
  std::string h = "eval";
  for (const auto& p : spec.parameters) h += "," + p.key;
  return h + ",objective,runs,passed,failed_to_run";
}

std::string evaluation_row(const TuningSpec& spec, const Evaluation& e) {
  std::string row = std::to_string(e.index);
  for (std::size_t i = 0; i < e.values.size(); ++i) {
    row += ',';
    row += format_value(spec.parameters[i], e.values[i]);
  }
  char b[96];
  std::snprintf(b, sizeof b, ",%.17g,%d,%d,%d", e.objective, e.runs, e.passed, e.failed_to_run);
  return row + b;
}

std::vector<Evaluation> read_evaluations(const TuningSpec& spec, const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot read (nothing to resume)");
  std::string line;
  if (!std::getline(in, line) || line != evaluations_header(spec))
    throw std::runtime_error(path + ":1: header does not match the tuning file's parameters");
  std::vector<Evaluation> out;
  int ln = 1;
  while (std::getline(in, line)) {
    ++ln;
    if (line.empty()) continue;
    std::vector<std::string> f;
    std::stringstream ss(line);
    for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
    const std::size_t d = spec.parameters.size();
    if (f.size() != d + 5)
      throw std::runtime_error(path + ":" + std::to_string(ln) + ": expected " +
                               std::to_string(d + 5) + " fields");
    try {
      Evaluation e;
      e.index = std::stoi(f[0]);
      for (std::size_t i = 0; i < d; ++i) e.values.push_back(std::stod(f[1 + i]));
      e.objective = std::stod(f[d + 1]);
      e.runs = std::stoi(f[d + 2]);
      e.passed = std::stoi(f[d + 3]);
      e.failed_to_run = std::stoi(f[d + 4]);
      out.push_back(e);
    } catch (const std::exception&) {
      throw std::runtime_error(path + ":" + std::to_string(ln) + ": not a number");
    }
  }
  return out;
}

std::string key_of(const TuningSpec& spec, const std::vector<double>& values) {
  std::string k;
  for (std::size_t i = 0; i < values.size(); ++i)
    k += (i ? "," : "") + format_value(spec.parameters[i], values[i]);
  return k;
}

struct Tuner {
  Tuner(const TuningSpec& s, const TuneOptions& o, const TuneProgress& p)
      : spec(s), opt(o), progress(p), tracks(parse_track_set(s.tracks, ".")) {
    if (!s.seeds.empty()) seeds = parse_seed_list(s.seeds);
  }
  const TuningSpec& spec;
  const TuneOptions& opt;
  const TuneProgress& progress;
  std::vector<TrackItem> tracks;
  std::vector<std::uint64_t> seeds;  // empty: the scenario's seed
  std::map<std::string, Evaluation> cache;
  std::vector<Evaluation> evals;  // distinct, by index
  std::vector<RunRecord> runs;    // of evaluations run in this process
  std::chrono::steady_clock::time_point t0 = std::chrono::steady_clock::now();
  bool interrupted = false;
  std::string stop_reason;
  std::ofstream csv;

  double wall() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  double best() const {
    double b = std::numeric_limits<double>::infinity();
    for (const auto& e : evals) b = std::min(b, e.objective);
    return b;
  }

  std::vector<WorkUnit> units_for(const std::string& id, const Candidate& c,
                                  const std::vector<TrackItem>& set) const {
    std::vector<WorkUnit> us;
    const bool many = spec.scenario_paths.size() > 1;
    for (const auto& sp : spec.scenario_paths)
      for (const auto& t : set) {
        const std::size_t n = seeds.empty() ? 1 : seeds.size();
        for (std::size_t k = 0; k < n; ++k) {
          WorkUnit u;
          u.scenario = sp;
          u.candidate = id;
          u.track = (many ? fs::path(sp).stem().string() + "-" : std::string()) + t.label;
          u.sets = spec.sets;
          u.sets.push_back(t.override);
          if (!seeds.empty()) {
            u.seed = seeds[k];
            u.sets.push_back("seed=" + std::to_string(u.seed));
          }
          for (std::size_t i = 0; i < c.texts.size(); ++i)
            u.sets.push_back(spec.parameters[i].key + "=" + c.texts[i]);
          u.run_dir = opt.out_dir + "/runs/" + id + "/" + u.track +
                      (seeds.empty() ? "" : "-s" + std::to_string(u.seed));
          us.push_back(u);
        }
      }
    return us;
  }

  // Runs a group of candidates' units together; returns the records per
  // candidate (empty optional where interrupted).
  std::vector<std::optional<std::vector<RunRecord>>> run_group(
      const std::vector<std::pair<std::string, Candidate>>& group,
      const std::vector<TrackItem>& set) {
    std::vector<WorkUnit> units;
    std::vector<std::size_t> owner;
    for (std::size_t g = 0; g < group.size(); ++g)
      for (auto& u : units_for(group[g].first, group[g].second, set)) {
        units.push_back(u);
        owner.push_back(g);
      }
    std::vector<RunRecord> recs(units.size());
    std::vector<int> left(group.size(), 0);
    for (const auto o : owner) ++left[o];
    std::vector<std::optional<std::vector<RunRecord>>> out(group.size());
    PoolOptions po;
    po.worker = opt.worker;
    po.in_process = opt.in_process;
    po.jobs = opt.jobs;
    po.timeout_s = spec.run_timeout_s;
    po.stop = opt.stop;
    const bool all = run_units(units, po, [&](std::size_t i, const RunRecord& r, double) {
      recs[i] = r;
      recs[i].objective = run_objective(r, spec.objective);
      if (!spec.keep_runs && r.result == "pass") {
        std::error_code ec;
        fs::remove_all(units[i].run_dir, ec);
      }
      if (--left[owner[i]] == 0) {
        std::vector<RunRecord> mine;
        for (std::size_t k = 0; k < units.size(); ++k)
          if (owner[k] == owner[i]) mine.push_back(recs[k]);
        out[owner[i]] = mine;
        on_group_member_done(group[owner[i]], mine);
      }
    });
    if (!all) interrupted = true;
    return out;
  }

  // Set by evaluate_group so a finished candidate is recorded at once.
  std::function<void(const std::pair<std::string, Candidate>&, const std::vector<RunRecord>&)>
      member_done;
  void on_group_member_done(const std::pair<std::string, Candidate>& c,
                            const std::vector<RunRecord>& rs) {
    if (member_done) member_done(c, rs);
  }

  Evaluation record(int index, const Candidate& c, const std::vector<RunRecord>& rs) {
    Evaluation e;
    e.index = index;
    e.values = c.values;
    e.records = rs;
    double sum = 0.0;
    for (const auto& r : rs) {
      sum += r.objective;
      ++e.runs;
      if (r.result == "pass") ++e.passed;
      if (!r.ran()) ++e.failed_to_run;
    }
    e.objective = rs.empty() ? spec.objective.failed_s : sum / static_cast<double>(rs.size());
    return e;
  }

  void append(const Evaluation& e) {
    csv << evaluation_row(spec, e) << "\n";
    csv.flush();
    if (progress.evaluation) progress.evaluation(e, best(), wall());
  }

  bool budget_left() {
    if (static_cast<int>(evals.size()) >= spec.max_evaluations) {
      stop_reason = "evaluation budget (" + std::to_string(spec.max_evaluations) + ") used";
      return false;
    }
    if (spec.max_wall_s > 0.0 && wall() > spec.max_wall_s) {
      stop_reason = "wall-time budget reached";
      return false;
    }
    if (opt.stop && opt.stop->load()) {
      interrupted = true;
      return false;
    }
    return true;
  }

  // Evaluates candidates (already deduplicated, not in the cache) as one
  // parallel group, recording each as it completes; indices are given.
  void evaluate_group(const std::vector<std::pair<int, Candidate>>& cands) {
    std::vector<std::pair<std::string, Candidate>> group;
    std::map<std::string, int> index_of;
    for (const auto& [i, c] : cands) {
      group.push_back({eval_id(i), c});
      index_of[eval_id(i)] = i;
    }
    member_done = [&](const std::pair<std::string, Candidate>& g,
                      const std::vector<RunRecord>& rs) {
      Evaluation e = record(index_of[g.first], g.second, rs);
      cache[g.second.key] = e;
      evals.push_back(e);
      for (const auto& r : rs) runs.push_back(r);
      append(e);
    };
    run_group(group, tracks);
    member_done = nullptr;
  }

  // The objective of one candidate: from the cache, or run now.
  std::optional<double> objective(const Candidate& c) {
    if (const auto it = cache.find(c.key); it != cache.end()) return it->second.objective;
    if (!budget_left()) return std::nullopt;
    const int index = static_cast<int>(evals.size());
    evaluate_group({{index, c}});
    if (interrupted) return std::nullopt;
    return cache.at(c.key).objective;
  }
};

std::vector<double> start_unit(const TuningSpec& spec) {
  std::vector<double> u;
  for (const auto& p : spec.parameters) u.push_back(to_unit(p, *p.start));
  return u;
}

nlopt::algorithm nlopt_algorithm(Optimizer o) {
  switch (o) {
    case Optimizer::Bobyqa:
      return nlopt::LN_BOBYQA;
    case Optimizer::Cobyla:
      return nlopt::LN_COBYLA;
    case Optimizer::NelderMead:
      return nlopt::LN_NELDERMEAD;
    case Optimizer::Sbplx:
      return nlopt::LN_SBPLX;
    case Optimizer::Crs2:
      return nlopt::GN_CRS2_LM;
    case Optimizer::Isres:
      return nlopt::GN_ISRES;
    default:
      throw std::logic_error("not an NLopt optimizer");
  }
}

// The fixed candidate list of random and grid search (the start first).
std::vector<Candidate> search_candidates(const TuningSpec& spec) {
  std::vector<Candidate> out;
  std::set<std::string> seen;
  auto add = [&](const std::vector<double>& u) {
    Candidate c = make_candidate(spec, u);
    if (seen.insert(c.key).second) out.push_back(c);
  };
  add(start_unit(spec));
  const std::size_t d = spec.parameters.size();
  if (spec.optimizer == Optimizer::Random) {
    Rng rng(spec.seed);
    for (int tries = 0;
         static_cast<int>(out.size()) < spec.max_evaluations && tries < 100 * spec.max_evaluations;
         ++tries) {
      std::vector<double> u(d);
      for (auto& x : u) x = rng.uniform();
      add(u);
    }
  } else {
    std::vector<int> idx(d, 0);
    const int g = spec.grid_points;
    while (static_cast<int>(out.size()) < spec.max_evaluations) {
      std::vector<double> u(d);
      for (std::size_t i = 0; i < d; ++i) u[i] = static_cast<double>(idx[i]) / (g - 1);
      add(u);
      std::size_t k = 0;
      while (k < d && ++idx[k] == g) idx[k++] = 0;
      if (k == d) break;
    }
  }
  if (static_cast<int>(out.size()) > spec.max_evaluations) out.resize(spec.max_evaluations);
  return out;
}

std::string summary_of(const TuningSpec& spec, const TuneOutcome& o) {
  std::ostringstream s;
  char b[512];
  s << "tuning " << spec.name << ": " << to_string(spec.optimizer) << ", " << o.evaluations.size()
    << " evaluations on " << spec.tracks << (spec.seeds.empty() ? "" : " seeds " + spec.seeds)
    << "\n";
  s << "stopped: " << (o.complete ? o.stop_reason : "interrupted") << "\n";
  if (o.evaluations.empty()) return s.str();
  const Evaluation& st = o.evaluations.front();
  const Evaluation& be = o.evaluations[static_cast<std::size_t>(o.best)];
  std::snprintf(b, sizeof b, "%-48s %14s %14s\n", "parameter", "start", "best");
  s << b;
  for (std::size_t i = 0; i < spec.parameters.size(); ++i) {
    std::snprintf(b, sizeof b, "%-48s %14s %14s\n", spec.parameters[i].key.c_str(),
                  format_value(spec.parameters[i], st.values[i]).c_str(),
                  format_value(spec.parameters[i], be.values[i]).c_str());
    s << b;
  }
  std::snprintf(b, sizeof b, "%-48s %14.4f %14.4f   (eval %d; %d/%d runs pass)\n",
                "objective, tuning tracks", st.objective, be.objective, be.index, be.passed,
                be.runs);
  s << b;
  if (o.holdout_ran) {
    std::snprintf(b, sizeof b, "%-48s %14.4f %14.4f   (%+.2f %%)\n",
                  ("objective, held-out " + spec.holdout).c_str(), o.holdout_start, o.holdout_best,
                  o.holdout_start != 0.0
                      ? 100.0 * (o.holdout_best - o.holdout_start) / o.holdout_start
                      : 0.0);
    s << b;
    auto passes = [](const std::vector<RunRecord>& rs) {
      int n = 0;
      for (const auto& r : rs) n += r.result == "pass";
      return n;
    };
    std::snprintf(b, sizeof b, "%-48s %11d/%-2zu %11d/%-2zu\n", "held-out runs passed",
                  passes(o.holdout_start_runs), o.holdout_start_runs.size(),
                  passes(o.holdout_best_runs), o.holdout_best_runs.size());
    s << b;
    s << "held-out per run (objective start -> best):\n";
    for (std::size_t i = 0; i < o.holdout_start_runs.size() && i < o.holdout_best_runs.size();
         ++i) {
      const auto& a = o.holdout_start_runs[i];
      const auto& c = o.holdout_best_runs[i];
      std::snprintf(b, sizeof b, "  %-24s seed %-4llu %10.3f (%s) -> %10.3f (%s)\n",
                    a.track.c_str(), static_cast<unsigned long long>(a.seed), a.objective,
                    a.result.c_str(), c.objective, c.result.c_str());
      s << b;
    }
  } else if (!spec.holdout.empty()) {
    s << "held-out runs: not run (" << (o.complete ? "sharded" : "interrupted") << ")\n";
  }
  return s.str();
}

void write_outputs(const TuningSpec& spec, const TuneOptions& opt, const TuneOutcome& o,
                   const std::vector<RunRecord>& train_runs) {
  // Final files in index order, so interrupted-and-resumed runs give the same bytes.
  std::string csv = evaluations_header(spec) + "\n";
  for (const auto& e : o.evaluations) csv += evaluation_row(spec, e) + "\n";
  write_file(opt.out_dir + "/evaluations.csv", csv);
  if (!train_runs.empty()) {
    std::vector<RunRecord> sorted = train_runs;
    std::stable_sort(sorted.begin(), sorted.end(), [](const RunRecord& a, const RunRecord& b) {
      return a.candidate < b.candidate;
    });
    // Merge with rows of earlier sessions (resume): keep their records.
    const std::string path = opt.out_dir + "/runs.csv";
    std::map<std::string, std::vector<RunRecord>> by_cand;
    std::error_code ec;
    if (fs::exists(path, ec))
      for (const auto& r : read_runs_csv(path)) by_cand[r.candidate].push_back(r);
    std::map<std::string, std::vector<RunRecord>> fresh;
    for (const auto& r : sorted) fresh[r.candidate].push_back(r);
    for (auto& [c, rs] : fresh) by_cand[c] = rs;
    std::vector<RunRecord> all;
    for (auto& [c, rs] : by_cand) all.insert(all.end(), rs.begin(), rs.end());
    write_file(path, runs_csv(all));
  }
  if (o.best >= 0) {
    const Evaluation& be = o.evaluations[static_cast<std::size_t>(o.best)];
    std::vector<std::string> keys, vals;
    for (std::size_t i = 0; i < spec.parameters.size(); ++i) {
      keys.push_back(spec.parameters[i].key);
      vals.push_back(format_value(spec.parameters[i], be.values[i]));
    }
    char b[256];
    std::snprintf(b, sizeof b,
                  "shark tune %s: best of %zu evaluations (eval %d), objective %.6f on %s\n"
                  "apply with: shark run %s --params best.yaml",
                  spec.name.c_str(), o.evaluations.size(), be.index, be.objective,
                  spec.tracks.c_str(), fs::path(spec.scenario_paths.front()).filename().c_str());
    write_file(opt.out_dir + "/best.yaml", overlay_yaml(keys, vals, spec.sets, b));
  }
  const std::string summary = summary_of(spec, o);
  write_file(opt.out_dir + "/summary.txt", summary);
  nlohmann::ordered_json j;
  j["name"] = spec.name;
  j["fingerprint"] = tuning_fingerprint(spec);
  j["optimizer"] = to_string(spec.optimizer);
  j["evaluations"] = o.evaluations.size();
  j["complete"] = o.complete;
  j["stop_reason"] = o.stop_reason;
  if (o.best >= 0) {
    const Evaluation& be = o.evaluations[static_cast<std::size_t>(o.best)];
    j["best"]["eval"] = be.index;
    j["best"]["objective"] = be.objective;
    j["start"]["objective"] = o.evaluations.front().objective;
    for (std::size_t i = 0; i < spec.parameters.size(); ++i) {
      j["best"]["parameters"][spec.parameters[i].key] = be.values[i];
      j["start"]["parameters"][spec.parameters[i].key] = o.evaluations.front().values[i];
    }
  }
  if (o.holdout_ran) {
    j["holdout"] = {{"tracks", spec.holdout},
                    {"start_objective", o.holdout_start},
                    {"best_objective", o.holdout_best}};
    std::vector<RunRecord> h = o.holdout_start_runs;
    h.insert(h.end(), o.holdout_best_runs.begin(), o.holdout_best_runs.end());
    write_file(opt.out_dir + "/holdout_runs.csv", runs_csv(h));
  }
  j["parameters"] = nlohmann::ordered_json::array();
  for (const auto& p : spec.parameters)
    j["parameters"].push_back({{"key", p.key},
                               {"min", p.min},
                               {"max", p.max},
                               {"scale", p.log_scale ? "log" : "linear"},
                               {"integer", p.integer}});
  write_file(opt.out_dir + "/summary.json", j.dump(2) + "\n");
}

}  // namespace

TuneOutcome run_tuning(const TuningSpec& spec, const TuneOptions& opt,
                       const TuneProgress& progress) {
  const bool search = spec.optimizer == Optimizer::Random || spec.optimizer == Optimizer::Grid;
  if (opt.shard.count > 1 && !search)
    throw std::runtime_error(
        "--shard needs a random or grid search: " + std::string(to_string(spec.optimizer)) +
        " proposes one candidate at a time");
  std::error_code ec;
  fs::create_directories(opt.out_dir, ec);
  if (ec) throw std::runtime_error(opt.out_dir + ": cannot create (" + ec.message() + ")");
  Tuner t(spec, opt, progress);
  const std::string csv_path = opt.out_dir + "/evaluations.csv";
  if (opt.resume) {
    const std::string meta_path = opt.out_dir + "/tune.json";
    if (fs::exists(meta_path, ec)) {
      const auto meta = nlohmann::json::parse(read_file(meta_path));
      if (meta.at("fingerprint").get<std::string>() != tuning_fingerprint(spec))
        throw std::runtime_error(opt.out_dir + ": made by another tuning file or scenario (" +
                                 meta.at("fingerprint").get<std::string>() + "); not resuming");
    }
    for (const auto& e : read_evaluations(spec, csv_path)) {
      t.cache[key_of(spec, e.values)] = e;
      t.evals.push_back(e);
    }
    if (progress.note)
      progress.note("resuming: " + std::to_string(t.evals.size()) + " evaluations from " +
                    csv_path);
  } else if (fs::exists(csv_path, ec)) {
    throw std::runtime_error(csv_path + " exists: pass --resume to go on, or choose another --out");
  }
  {
    nlohmann::ordered_json meta;
    meta["kind"] = "tune";
    meta["fingerprint"] = tuning_fingerprint(spec);
    meta["shard"] = {opt.shard.index, opt.shard.count};
    write_file(opt.out_dir + "/tune.json", meta.dump(2) + "\n");
  }
  // Rewrite what is known, then append as evaluations complete.
  {
    std::string csv = evaluations_header(spec) + "\n";
    for (const auto& e : t.evals) csv += evaluation_row(spec, e) + "\n";
    write_file(csv_path, csv);
  }
  t.csv.open(csv_path, std::ios::app);

  TuneOutcome o;
  if (search) {
    const auto cands = search_candidates(spec);
    std::vector<std::pair<int, Candidate>> todo;
    for (std::size_t i = 0; i < cands.size(); ++i)
      if (opt.shard.contains(i) && !t.cache.count(cands[i].key))
        todo.push_back({static_cast<int>(i), cands[i]});
    t.evaluate_group(todo);
    t.stop_reason = spec.optimizer == Optimizer::Grid ? "grid done" : "random candidates done";
  } else {
    const Candidate start = make_candidate(spec, start_unit(spec));
    t.objective(start);
    if (!t.interrupted) {
      nlopt::opt nl(nlopt_algorithm(spec.optimizer), static_cast<unsigned>(spec.parameters.size()));
      nlopt::srand(spec.seed);
      nl.set_lower_bounds(0.0);
      nl.set_upper_bounds(1.0);
      nl.set_initial_step(spec.initial_step);
      nl.set_xtol_abs(1e-4);
      // NLopt counts cache hits too; the distinct-evaluation budget is ours.
      nl.set_maxeval(std::max(50, 20 * spec.max_evaluations));
      if (spec.optimizer == Optimizer::Crs2 || spec.optimizer == Optimizer::Isres)
        nl.set_population(
            static_cast<unsigned>(std::max<std::size_t>(10, 4 * spec.parameters.size())));
      struct Ctx {
        Tuner* t;
        const TuningSpec* spec;
        nlopt::opt* nl;
      } ctx{&t, &spec, &nl};
      nl.set_min_objective(
          [](unsigned n, const double* x, double*, void* data) -> double {
            auto* c = static_cast<Ctx*>(data);
            const auto j = c->t->objective(make_candidate(*c->spec, std::vector<double>(x, x + n)));
            if (!j) {
              c->nl->force_stop();
              return 0.0;
            }
            return *j;
          },
          &ctx);
      std::vector<double> x = start_unit(spec);
      double f = 0.0;
      try {
        const nlopt::result res = nl.optimize(x, f);
        if (t.stop_reason.empty())
          t.stop_reason =
              res == nlopt::XTOL_REACHED   ? "converged (parameter tolerance)"
              : res == nlopt::FTOL_REACHED ? "converged (objective tolerance)"
              : res == nlopt::MAXEVAL_REACHED
                  ? "NLopt evaluation cap"
                  : "NLopt finished (code " + std::to_string(static_cast<int>(res)) + ")";
      } catch (const nlopt::forced_stop&) {
      } catch (const nlopt::roundoff_limited&) {
        if (t.stop_reason.empty()) t.stop_reason = "NLopt: roundoff limited";
      }
    }
  }
  t.csv.close();
  std::sort(t.evals.begin(), t.evals.end(),
            [](const Evaluation& a, const Evaluation& b) { return a.index < b.index; });
  o.evaluations = t.evals;
  o.complete = !t.interrupted;
  o.stop_reason = t.stop_reason;
  for (std::size_t i = 0; i < o.evaluations.size(); ++i)
    if (o.best < 0 ||
        o.evaluations[i].objective < o.evaluations[static_cast<std::size_t>(o.best)].objective)
      o.best = static_cast<int>(i);
  for (const auto& p : spec.parameters) o.start_values.push_back(*p.start);

  // Held-out: the start and the best on tracks the optimiser never saw.
  const bool have_start = !o.evaluations.empty() && o.evaluations.front().index == 0;
  if (o.complete && opt.shard.count == 1 && !spec.holdout.empty() && have_start) {
    const auto hold = parse_track_set(spec.holdout, ".");
    const Candidate cs = make_candidate(spec, start_unit(spec));
    std::vector<double> bu;
    const Evaluation& be = o.evaluations[static_cast<std::size_t>(o.best)];
    for (std::size_t i = 0; i < spec.parameters.size(); ++i)
      bu.push_back(to_unit(spec.parameters[i], be.values[i]));
    const Candidate cb = make_candidate(spec, bu);
    if (progress.note) progress.note("held-out runs: start and best on " + spec.holdout);
    const auto res = t.run_group({{"holdout-start", cs}, {"holdout-best", cb}}, hold);
    if (res[0] && res[1]) {
      o.holdout_ran = true;
      o.holdout_start_runs = *res[0];
      o.holdout_best_runs = *res[1];
      auto mean = [&](const std::vector<RunRecord>& rs) {
        double s = 0.0;
        for (const auto& r : rs) s += r.objective;
        return rs.empty() ? 0.0 : s / static_cast<double>(rs.size());
      };
      o.holdout_start = mean(o.holdout_start_runs);
      o.holdout_best = mean(o.holdout_best_runs);
    } else {
      o.complete = false;
    }
  }
  o.wall_s = t.wall();
  write_outputs(spec, opt, o, t.runs);
  if (opt.plots && !o.evaluations.empty()) make_batch_plots(opt.out_dir);
  return o;
}

void merge_tunings(const std::vector<std::string>& dirs, const std::string& out_dir) {
  if (dirs.empty()) throw std::runtime_error("merge: no shard folders given");
  std::string fingerprint, header;
  int count = 0;
  std::set<int> shards;
  std::map<int, std::string> rows;
  std::vector<RunRecord> runs;
  for (const auto& d : dirs) {
    nlohmann::json meta;
    try {
      meta = nlohmann::json::parse(read_file(d + "/tune.json"));
    } catch (const std::exception&) {
      throw std::runtime_error(d + ": not a tuning folder (no readable tune.json)");
    }
    const std::string fp = meta.at("fingerprint").get<std::string>();
    const int idx = meta.at("shard").at(0).get<int>();
    const int n = meta.at("shard").at(1).get<int>();
    if (fingerprint.empty()) {
      fingerprint = fp;
      count = n;
    } else if (fp != fingerprint || n != count) {
      throw std::runtime_error(d + ": a shard of another tuning (" + fp + ") than " + dirs.front());
    }
    if (!shards.insert(idx).second)
      throw std::runtime_error(d + ": shard " + std::to_string(idx) + " given twice");
    std::ifstream in(d + "/evaluations.csv");
    std::string line;
    if (!std::getline(in, line)) throw std::runtime_error(d + "/evaluations.csv: empty");
    if (header.empty()) header = line;
    if (line != header) throw std::runtime_error(d + "/evaluations.csv: header differs");
    while (std::getline(in, line))
      if (!line.empty()) rows[std::stoi(line.substr(0, line.find(',')))] = line;
    std::error_code ec;
    if (fs::exists(d + "/runs.csv", ec))
      for (const auto& r : read_runs_csv(d + "/runs.csv")) runs.push_back(r);
  }
  std::string missing;
  for (int i = 1; i <= count; ++i)
    if (!shards.count(i)) missing += (missing.empty() ? "" : ", ") + std::to_string(i);
  if (!missing.empty())
    throw std::runtime_error("merge: shard(s) " + missing + " of " + std::to_string(count) +
                             " missing");
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  std::string csv = header + "\n";
  for (const auto& [i, row] : rows) csv += row + "\n";
  write_file(out_dir + "/evaluations.csv", csv);
  std::stable_sort(runs.begin(), runs.end(), [](const RunRecord& a, const RunRecord& b) {
    return a.candidate < b.candidate;
  });
  write_file(out_dir + "/runs.csv", runs_csv(runs));
  nlohmann::ordered_json meta;
  meta["kind"] = "tune";
  meta["fingerprint"] = fingerprint;
  meta["shard"] = {1, 1};
  meta["merged_from"] = dirs;
  write_file(out_dir + "/tune.json", meta.dump(2) + "\n");
}

}  // namespace shark::scenarios::batch
