#include "scenarios/batch/batch.h"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "tracks/stock.h"

extern char** environ;

namespace shark::scenarios::batch {

namespace fs = std::filesystem;

namespace {

std::string trim(const std::string& s) {
  const auto a = s.find_first_not_of(" \t");
  if (a == std::string::npos) return "";
  const auto b = s.find_last_not_of(" \t");
  return s.substr(a, b - a + 1);
}

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  for (std::string p; std::getline(ss, p, sep);) out.push_back(trim(p));
  if (!s.empty() && s.back() == sep) out.push_back("");
  return out;
}

std::uint64_t to_u64(const std::string& what, const std::string& v) {
  std::size_t used = 0;
  unsigned long long x = 0;
  try {
    if (!v.empty() && v[0] == '-') throw std::invalid_argument("negative");
    x = std::stoull(v, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (v.empty() || used != v.size())
    throw std::runtime_error(what + ": '" + v + "' is not a non-negative integer");
  return x;
}

// Inclusive range "A-B" or a single "N".
std::pair<std::uint64_t, std::uint64_t> parse_range(const std::string& what, const std::string& v) {
  const auto dash = v.find('-');
  if (dash == std::string::npos) {
    const auto n = to_u64(what, v);
    return {n, n};
  }
  const auto a = to_u64(what, trim(v.substr(0, dash)));
  const auto b = to_u64(what, trim(v.substr(dash + 1)));
  if (b < a) throw std::runtime_error(what + ": range '" + v + "' runs backwards");
  if (b - a >= 100000) throw std::runtime_error(what + ": range '" + v + "' is too long");
  return {a, b};
}

std::string safe_label(const std::string& s) {
  std::string out;
  for (const char c : s)
    out += (std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_') ? c : '_';
  return out;
}

std::string fmt(const char* f, double v) {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

}  // namespace

// ---- files ---------------------------------------------------------------------

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot read");
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void write_file(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
  if (!out) throw std::runtime_error(path + ": cannot write");
}

std::uint64_t fnv1a(const std::string& s) {
  std::uint64_t h = 1469598103934665603ull;
  for (const unsigned char c : s) {
    h ^= c;
    h *= 1099511628211ull;
  }
  return h;
}

// ---- track sets ------------------------------------------------------------

std::vector<TrackItem> parse_track_set(const std::string& spec, const std::string& base_dir) {
  std::vector<TrackItem> out;
  if (trim(spec).empty()) throw std::runtime_error("track set: empty");
  const auto names = tracks::stock_track_names();
  for (const auto& item : split(spec, ',')) {
    const std::string what = "track set item '" + item + "'";
    if (item.empty()) throw std::runtime_error("track set '" + spec + "': empty item");
    const auto colon = item.find(':');
    const std::string kind = item.substr(0, colon);
    const std::string arg = colon == std::string::npos ? "" : trim(item.substr(colon + 1));
    if (kind == "stock" && colon == std::string::npos) {
      for (const auto& n : names)
        if (n != "acceleration" && n != "skidpad") out.push_back({n, "track.stock=" + n});
    } else if (kind == "stock") {
      if (std::find(names.begin(), names.end(), arg) == names.end()) {
        std::string list;
        for (const auto& n : names) list += (list.empty() ? "" : ", ") + n;
        throw std::runtime_error(what + ": unknown stock track (known: " + list + ")");
      }
      out.push_back({arg, "track.stock=" + arg});
    } else if (kind == "gen") {
      const auto [a, b] = parse_range(what, arg);
      for (auto s = a; s <= b; ++s)
        out.push_back({"gen-" + std::to_string(s), "track.generate.seed=" + std::to_string(s)});
    } else if (kind == "file") {
      if (arg.empty()) throw std::runtime_error(what + ": no path");
      fs::path p(arg);
      if (p.is_relative()) p = fs::path(base_dir) / p;
      std::error_code ec;
      if (!fs::is_regular_file(p, ec))
        throw std::runtime_error(what + ": no such file " + p.string());
      const std::string abs = fs::absolute(p, ec).lexically_normal().string();
      out.push_back({safe_label(p.stem().string()), "track.file=" + abs});
    } else {
      throw std::runtime_error(what + ": expected stock, stock:NAME, gen:A-B or file:PATH");
    }
  }
  std::set<std::string> seen;
  for (const auto& t : out)
    if (!seen.insert(t.label).second)
      throw std::runtime_error("track set '" + spec + "': track '" + t.label + "' appears twice");
  return out;
}

std::vector<std::uint64_t> parse_seed_list(const std::string& spec) {
  std::vector<std::uint64_t> out;
  if (trim(spec).empty()) throw std::runtime_error("seeds: empty");
  for (const auto& part : split(spec, ',')) {
    const auto [a, b] = parse_range("seeds '" + spec + "'", part);
    for (auto s = a; s <= b; ++s) out.push_back(s);
  }
  std::set<std::uint64_t> seen;
  for (const auto s : out)
    if (!seen.insert(s).second)
      throw std::runtime_error("seeds '" + spec + "': seed " + std::to_string(s) + " twice");
  return out;
}

Shard parse_shard(const std::string& spec) {
  const auto slash = spec.find('/');
  if (slash == std::string::npos) throw std::runtime_error("--shard: expected i/n, e.g. 2/4");
  const auto i = to_u64("--shard", spec.substr(0, slash));
  const auto n = to_u64("--shard", spec.substr(slash + 1));
  if (n < 1 || n > 100000 || i < 1 || i > n)
    throw std::runtime_error("--shard " + spec + ": need 1 <= i <= n");
  return {static_cast<int>(i), static_cast<int>(n)};
}

// ---- worker processes ---------------------------------------------------------

std::string default_worker() {
  if (const char* w = std::getenv("SHARK_BATCH_WORKER"); w && *w) return w;
  std::error_code ec;
  const auto self = fs::read_symlink("/proc/self/exe", ec);
  if (ec) throw std::runtime_error("cannot find the shark binary (/proc/self/exe)");
  const std::string path = self.string();
  const std::string gone = " (deleted)";
  if (path.size() > gone.size() && path.compare(path.size() - gone.size(), gone.size(), gone) == 0)
    throw std::runtime_error("the shark binary " + path.substr(0, path.size() - gone.size()) +
                             " was rebuilt while this batch ran; start it again");
  return path;
}

RunRecord read_run_record(const WorkUnit& unit, int wait_status) {
  RunRecord r;
  r.candidate = unit.candidate;
  r.track = unit.track;
  r.seed = unit.seed;
  if (WIFSIGNALED(wait_status)) {
    r.result = "crash";
    r.reason = std::string("killed by signal ") + std::to_string(WTERMSIG(wait_status)) + " (" +
               strsignal(WTERMSIG(wait_status)) + "), log in " + unit.run_dir + "/run.log";
    return r;
  }
  const std::string report = unit.run_dir + "/report.json";
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(read_file(report));
  } catch (const std::exception& e) {
    r.result = "error";
    r.reason = "no readable report (exit code " + std::to_string(WEXITSTATUS(wait_status)) +
               "), log in " + unit.run_dir + "/run.log";
    return r;
  }
  try {
    r.result = j.at("result").get<std::string>();
    r.reason = j.at("reason").get<std::string>();
    r.laps_required = j.value("laps_required", 0);
    if (r.seed == 0) r.seed = j.value("seed", std::uint64_t{0});
    if (j.contains("laps"))
      for (const auto& lap : j.at("laps")) {
        const double t = lap.at("time_s").get<double>();
        ++r.laps_done;
        r.best_lap_s = r.laps_done == 1 ? t : std::min(r.best_lap_s, t);
      }
    if (r.result != "error") {
      r.total_time_s = j.at("total_time_s").get<double>();
      r.lap_total_s = j.at("lap_total_s").get<double>();
      r.penalty_s = j.at("penalty_s").get<double>();
      const auto& m = j.at("metrics");
      r.doo = m.at("cones_hit").get<int>();
      r.oc = m.at("off_course").get<int>();
      r.avg_speed_mps = m.at("avg_speed_mps").get<double>();
      r.lateral_error_rms_m = m.at("lateral_error_rms_m").get<double>();
      r.lat_accel_std_mps2 = m.at("lat_accel_std_mps2").get<double>();
      r.avg_sideslip_rad = m.at("avg_sideslip_rad").get<double>();
      // Reports of builds before session 18 have no alpha_r.
      r.avg_rear_slip_rad = m.contains("avg_rear_slip_rad")
                                ? m.at("avg_rear_slip_rad").get<double>()
                                : std::numeric_limits<double>::quiet_NaN();
    }
  } catch (const std::exception& e) {
    r.result = "error";
    r.reason = report + ": unexpected content (" + e.what() + ")";
  }
  return r;
}

namespace {

struct Running {
  std::size_t unit = 0;
  pid_t pid = -1;
  std::chrono::steady_clock::time_point start;
};

// A fresh run folder for the unit, and its `shark run` arguments (after the
// verb): SCENARIO --out DIR --no-plots [--set K=V]...
std::vector<std::string> prepare_unit(const WorkUnit& u, const PoolOptions& o) {
  std::error_code ec;
  fs::remove_all(u.run_dir, ec);
  fs::create_directories(u.run_dir, ec);
  if (ec) throw std::runtime_error(u.run_dir + ": cannot create (" + ec.message() + ")");
  std::vector<std::string> args = {u.scenario.empty() ? o.scenario_path : u.scenario, "--out",
                                   u.run_dir, "--no-plots"};
  for (const auto& s : u.sets) {
    args.push_back("--set");
    args.push_back(s);
  }
  return args;
}

pid_t spawn_unit(const WorkUnit& u, const PoolOptions& o, const std::string& worker) {
  std::vector<std::string> args = {worker, "run"};
  for (auto& a : prepare_unit(u, o)) args.push_back(std::move(a));
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  const std::string log = u.run_dir + "/run.log";
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, STDOUT_FILENO, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC,
                                   0644);
  posix_spawn_file_actions_adddup2(&fa, STDOUT_FILENO, STDERR_FILENO);
  posix_spawn_file_actions_addopen(&fa, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  posix_spawnattr_t at;
  posix_spawnattr_init(&at);
  // Own process group: a terminal Ctrl-C reaches the parent, which stops the children.
  posix_spawnattr_setflags(&at, POSIX_SPAWN_SETPGROUP);
  posix_spawnattr_setpgroup(&at, 0);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, worker.c_str(), &fa, &at, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  posix_spawnattr_destroy(&at);
  if (rc != 0)
    throw std::runtime_error("cannot start worker '" + worker + "': " + std::strerror(rc));
  return pid;
}

// The unit in a child forked from this process, set up as spawn_unit sets
// up a worker (own process group, output to run.log, stdin /dev/null, the
// default signal dispositions), running o.in_process.
pid_t fork_unit(const WorkUnit& u, const PoolOptions& o) {
  std::vector<std::string> args = prepare_unit(u, o);
  const std::string log = u.run_dir + "/run.log";
  // What the parent has buffered must not reach the child's log as well.
  std::fflush(nullptr);
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error(std::string("cannot fork a run: ") + std::strerror(errno));
  if (pid == 0) {
    setpgid(0, 0);
    std::signal(SIGINT, SIG_DFL);
    std::signal(SIGTERM, SIG_DFL);
    const int fd = open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int in = open("/dev/null", O_RDONLY);
    if (fd < 0 || in < 0) _exit(127);
    dup2(fd, STDOUT_FILENO);
    dup2(fd, STDERR_FILENO);
    dup2(in, STDIN_FILENO);
    close(fd);
    close(in);
    int rc = 2;
    try {
      rc = o.in_process(args);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "shark run: error: %s\n", e.what());
    } catch (...) {
      std::fprintf(stderr, "shark run: error: unknown exception\n");
    }
    std::fflush(nullptr);
    // Not exit(): the parent's atexit handlers and static objects are not
    // the child's to run.
    _exit(rc);
  }
  setpgid(pid, pid);  // as the child does (whichever comes first), before any kill(-pid)
  return pid;
}

}  // namespace

bool run_units(const std::vector<WorkUnit>& units, const PoolOptions& o, const UnitDone& done) {
  if (o.jobs < 1) throw std::runtime_error("jobs must be at least 1");
  const char* env_worker = std::getenv("SHARK_BATCH_WORKER");
  const bool forked = o.in_process && o.worker.empty() && !(env_worker && *env_worker);
  const std::string worker = forked             ? std::string()
                             : o.worker.empty() ? default_worker()
                                                : o.worker;
  std::vector<Running> running;
  std::size_t next = 0;
  auto stopped = [&] { return o.stop && o.stop->load(); };
  while (next < units.size() || !running.empty()) {
    while (!stopped() && next < units.size() && static_cast<int>(running.size()) < o.jobs) {
      const pid_t pid = forked ? fork_unit(units[next], o) : spawn_unit(units[next], o, worker);
      running.push_back({next, pid, std::chrono::steady_clock::now()});
      ++next;
    }
    if (stopped()) {
      for (const auto& r : running) kill(-r.pid, SIGTERM);
      for (const auto& r : running) waitpid(r.pid, nullptr, 0);
      return false;
    }
    bool reaped = false;
    for (std::size_t k = 0; k < running.size(); ++k) {
      int status = 0;
      const pid_t w = waitpid(running[k].pid, &status, WNOHANG);
      const double wall =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - running[k].start)
              .count();
      RunRecord rec;
      if (w == running[k].pid) {
        rec = read_run_record(units[running[k].unit], status);
      } else if (w == 0 && o.timeout_s > 0.0 && wall > o.timeout_s) {
        kill(-running[k].pid, SIGKILL);
        waitpid(running[k].pid, &status, 0);
        const WorkUnit& u = units[running[k].unit];
        rec.candidate = u.candidate;
        rec.track = u.track;
        rec.seed = u.seed;
        rec.result = "timeout";
        rec.reason = "killed after " + fmt("%.0f", o.timeout_s) + " s wall, log in " + u.run_dir +
                     "/run.log";
      } else if (w < 0) {
        throw std::runtime_error("waitpid failed: " + std::string(std::strerror(errno)));
      } else {
        continue;
      }
      done(running[k].unit, rec, wall);
      running.erase(running.begin() + static_cast<std::ptrdiff_t>(k));
      --k;
      reaped = true;
    }
    if (!reaped) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return true;
}

// ---- objective ----------------------------------------------------------------

double run_objective(const RunRecord& r, const ObjectiveConfig& c) {
  if (!r.ran()) return c.failed_s;
  double j = c.time_weight * r.total_time_s + c.doo_s * r.doo + c.oc_s * r.oc +
             c.lateral_rms_s_per_m * r.lateral_error_rms_m;
  if (r.laps_done < r.laps_required) j += c.dnf_lap_s * (r.laps_required - r.laps_done);
  return j;
}

// ---- CSV ------------------------------------------------------------------------

namespace {

const char* kCsvHeader =
    "candidate,track,seed,result,laps_done,laps_required,total_time_s,lap_total_s,best_lap_s,"
    "penalty_s,doo,oc,avg_speed_mps,lateral_error_rms_m,lat_accel_std_mps2,avg_sideslip_rad,"
    "avg_rear_slip_rad,objective,reason";
// The header before avg_rear_slip_rad (session 19): still read, alpha_r NaN.
const char* kCsvHeaderV1 =
    "candidate,track,seed,result,laps_done,laps_required,total_time_s,lap_total_s,best_lap_s,"
    "penalty_s,doo,oc,avg_speed_mps,lateral_error_rms_m,lat_accel_std_mps2,avg_sideslip_rad,"
    "objective,reason";

std::string csv_quote(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string out = "\"";
  for (const char c : s) {
    if (c == '"') out += '"';
    out += c == '\n' ? ' ' : c;
  }
  return out + "\"";
}

std::vector<std::string> csv_split(const std::string& line) {
  std::vector<std::string> out;
  std::string cur;
  bool quoted = false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted) {
      if (c == '"' && i + 1 < line.size() && line[i + 1] == '"') {
        cur += '"';
        ++i;
      } else if (c == '"') {
        quoted = false;
      } else {
        cur += c;
      }
    } else if (c == '"') {
      quoted = true;
    } else if (c == ',') {
      out.push_back(cur);
      cur.clear();
    } else {
      cur += c;
    }
  }
  out.push_back(cur);
  return out;
}

}  // namespace

std::string runs_csv(const std::vector<RunRecord>& records) {
  std::string out = std::string(kCsvHeader) + "\n";
  char b[512];
  for (const auto& r : records) {
    std::snprintf(b, sizeof b, "%d,%d,%.9g,%.9g,%.9g,%.9g,%d,%d,%.9g,%.9g,%.9g,%.9g,%.9g,%.17g,",
                  r.laps_done, r.laps_required, r.total_time_s, r.lap_total_s, r.best_lap_s,
                  r.penalty_s, r.doo, r.oc, r.avg_speed_mps, r.lateral_error_rms_m,
                  r.lat_accel_std_mps2, r.avg_sideslip_rad, r.avg_rear_slip_rad, r.objective);
    out += csv_quote(r.candidate) + "," + csv_quote(r.track) + "," + std::to_string(r.seed) + "," +
           r.result + "," + b + csv_quote(r.reason) + "\n";
  }
  return out;
}

std::vector<RunRecord> read_runs_csv(const std::string& path) {
  std::istringstream in(read_file(path));
  std::string line;
  if (!std::getline(in, line) || (line != kCsvHeader && line != kCsvHeaderV1))
    throw std::runtime_error(path + ":1: not a shark runs.csv (header differs)");
  const bool v1 = line == kCsvHeaderV1;
  const std::size_t fields = v1 ? 18 : 19;
  std::vector<RunRecord> out;
  int ln = 1;
  while (std::getline(in, line)) {
    ++ln;
    if (line.empty()) continue;
    const auto f = csv_split(line);
    const std::string where = path + ":" + std::to_string(ln);
    if (f.size() != fields)
      throw std::runtime_error(where + ": expected " + std::to_string(fields) + " fields, found " +
                               std::to_string(f.size()));
    auto num = [&](std::size_t i) {
      std::size_t used = 0;
      double v = 0.0;
      try {
        v = std::stod(f[i], &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (f[i].empty() || used != f[i].size())
        throw std::runtime_error(where + ": field " + std::to_string(i + 1) + " '" + f[i] +
                                 "' is not a number");
      return v;
    };
    RunRecord r;
    r.candidate = f[0];
    r.track = f[1];
    r.seed = to_u64(where + ": seed", f[2]);
    r.result = f[3];
    static const std::set<std::string> results = {"pass", "fail", "error", "crash", "timeout"};
    if (!results.count(r.result))
      throw std::runtime_error(where + ": unknown result '" + r.result + "'");
    r.laps_done = static_cast<int>(num(4));
    r.laps_required = static_cast<int>(num(5));
    r.total_time_s = num(6);
    r.lap_total_s = num(7);
    r.best_lap_s = num(8);
    r.penalty_s = num(9);
    r.doo = static_cast<int>(num(10));
    r.oc = static_cast<int>(num(11));
    r.avg_speed_mps = num(12);
    r.lateral_error_rms_m = num(13);
    r.lat_accel_std_mps2 = num(14);
    r.avg_sideslip_rad = num(15);
    const std::size_t k = v1 ? 16 : 17;  // objective's field
    r.avg_rear_slip_rad = v1 ? std::numeric_limits<double>::quiet_NaN() : num(16);
    r.objective = num(k);
    r.reason = f[k + 1];
    out.push_back(r);
  }
  return out;
}

// ---- summary --------------------------------------------------------------------

namespace {

struct Stat {
  std::size_t n = 0;
  double mean = 0.0, sd = 0.0, min = 0.0, max = 0.0;
};

Stat stat_of(const std::vector<double>& v) {
  Stat s;
  s.n = v.size();
  if (v.empty()) return s;
  double sum = 0.0;
  for (const double x : v) sum += x;
  s.mean = sum / static_cast<double>(v.size());
  double ss = 0.0;
  for (const double x : v) ss += (x - s.mean) * (x - s.mean);
  s.sd = v.size() > 1 ? std::sqrt(ss / static_cast<double>(v.size() - 1)) : 0.0;
  s.min = *std::min_element(v.begin(), v.end());
  s.max = *std::max_element(v.begin(), v.end());
  return s;
}

struct Summary {
  std::size_t runs = 0, passed = 0, failed = 0, not_run = 0, finished = 0;
  int doo = 0, oc = 0;
  std::vector<std::pair<std::string, Stat>> stats;
  std::vector<const RunRecord*> failing;
};

Summary summarise(const std::vector<RunRecord>& rs) {
  Summary s;
  s.runs = rs.size();
  std::vector<double> best, total, speed, lat, ay, slip, rear_slip, pen;
  for (const auto& r : rs) {
    if (r.result == "pass") ++s.passed;
    if (r.result == "fail") ++s.failed;
    if (!r.ran()) ++s.not_run;
    if (r.result != "pass") s.failing.push_back(&r);
    if (!r.ran()) continue;
    if (r.finished()) {
      ++s.finished;
      total.push_back(r.total_time_s);
    }
    if (r.laps_done > 0) best.push_back(r.best_lap_s);
    s.doo += r.doo;
    s.oc += r.oc;
    pen.push_back(r.penalty_s);
    speed.push_back(r.avg_speed_mps);
    lat.push_back(r.lateral_error_rms_m);
    ay.push_back(r.lat_accel_std_mps2);
    slip.push_back(r.avg_sideslip_rad);
    if (std::isfinite(r.avg_rear_slip_rad)) rear_slip.push_back(r.avg_rear_slip_rad);
  }
  s.stats = {{"best lap [s]", stat_of(best)},
             {"total time, finished runs [s]", stat_of(total)},
             {"penalties [s]", stat_of(pen)},
             {"avg speed [m/s]", stat_of(speed)},
             {"lateral error rms [m]", stat_of(lat)},
             {"lateral accel std [m/s^2]", stat_of(ay)},
             {"rear sideslip alpha_r [rad]", stat_of(rear_slip)},
             {"body sideslip |beta| [rad]", stat_of(slip)}};
  return s;
}

}  // namespace

std::string summary_text(const std::string& title, const std::vector<RunRecord>& rs) {
  const Summary s = summarise(rs);
  std::ostringstream o;
  char b[256];
  o << title << "\n";
  std::snprintf(b, sizeof b,
                "runs %zu: pass %zu (%.1f %%), fail %zu, did not run %zu; finished %zu; DOO %d, "
                "OC %d\n",
                s.runs, s.passed, s.runs ? 100.0 * s.passed / s.runs : 0.0, s.failed, s.not_run,
                s.finished, s.doo, s.oc);
  o << b;
  std::snprintf(b, sizeof b, "%-32s %5s %10s %10s %10s %10s\n", "", "n", "mean", "sd", "min",
                "max");
  o << b;
  for (const auto& [name, st] : s.stats) {
    std::snprintf(b, sizeof b, "%-32s %5zu %10.4f %10.4f %10.4f %10.4f\n", name.c_str(), st.n,
                  st.mean, st.sd, st.min, st.max);
    o << b;
  }
  if (s.failing.empty()) {
    o << "failing runs: none\n";
  } else {
    o << "failing runs (" << s.failing.size() << "):\n";
    for (const auto* r : s.failing) {
      o << "  " << (r->candidate.empty() ? "" : r->candidate + " ") << r->track << " seed "
        << r->seed << ": " << r->result << " (" << r->reason << ")\n";
    }
  }
  return o.str();
}

std::string summary_json(const std::string& title, const std::vector<RunRecord>& rs) {
  const Summary s = summarise(rs);
  nlohmann::ordered_json j;
  j["title"] = title;
  j["runs"] = s.runs;
  j["passed"] = s.passed;
  j["failed"] = s.failed;
  j["not_run"] = s.not_run;
  j["finished"] = s.finished;
  j["pass_rate"] = s.runs ? static_cast<double>(s.passed) / static_cast<double>(s.runs) : 0.0;
  j["doo"] = s.doo;
  j["oc"] = s.oc;
  for (const auto& [name, st] : s.stats)
    j["stats"][name] = {
        {"n", st.n}, {"mean", st.mean}, {"sd", st.sd}, {"min", st.min}, {"max", st.max}};
  j["failing"] = nlohmann::ordered_json::array();
  for (const auto* r : s.failing)
    j["failing"].push_back({{"candidate", r->candidate},
                            {"track", r->track},
                            {"seed", r->seed},
                            {"result", r->result},
                            {"reason", r->reason}});
  return j.dump(2) + "\n";
}

// ---- plain batch ------------------------------------------------------------------

std::vector<WorkUnit> batch_units(const BatchSpec& spec, const std::string& out_dir) {
  const auto tracks = parse_track_set(spec.tracks, fs::current_path().string());
  std::vector<std::uint64_t> seeds;
  if (!spec.seeds.empty()) seeds = parse_seed_list(spec.seeds);
  std::set<std::string> stems;
  for (const auto& p : spec.scenarios)
    if (!stems.insert(fs::path(p).stem().string()).second)
      throw std::runtime_error("batch: two scenarios named " + fs::path(p).stem().string());
  std::vector<WorkUnit> units;
  for (const auto& sc : spec.scenarios) {
    const std::string prefix =
        spec.scenarios.size() > 1 ? safe_label(fs::path(sc).stem().string()) + "-" : "";
    for (const auto& t : tracks) {
      const std::size_t n = seeds.empty() ? 1 : seeds.size();
      for (std::size_t k = 0; k < n; ++k) {
        WorkUnit u;
        u.scenario = sc;
        u.track = prefix + t.label;
        u.sets = spec.sets;
        u.sets.push_back(t.override);
        if (!seeds.empty()) {
          u.seed = seeds[k];
          u.sets.push_back("seed=" + std::to_string(u.seed));
        }
        u.run_dir =
            out_dir + "/runs/" + u.track + (seeds.empty() ? "" : "-s" + std::to_string(u.seed));
        units.push_back(u);
      }
    }
  }
  return units;
}

std::string batch_fingerprint(const BatchSpec& spec) {
  std::ostringstream o;
  o << (spec.scenarios.size() == 1 ? "scenario" : "scenarios");
  for (const auto& p : spec.scenarios)
    o << " " << fs::path(p).filename().string() << " " << std::hex << fnv1a(read_file(p))
      << std::dec;
  o << "; tracks " << spec.tracks << "; seeds " << (spec.seeds.empty() ? "scenario" : spec.seeds)
    << "; sets";
  for (const auto& s : spec.sets) o << " " << s;
  return o.str();
}

namespace {

void write_batch_outputs(const std::string& out_dir, const std::string& title,
                         const std::vector<RunRecord>& rs) {
  write_file(out_dir + "/runs.csv", runs_csv(rs));
  write_file(out_dir + "/summary.txt", summary_text(title, rs));
  write_file(out_dir + "/summary.json", summary_json(title, rs));
}

}  // namespace

BatchOutcome run_batch(const BatchSpec& spec, const std::string& out_dir, const PoolOptions& pool,
                       const BatchProgress& progress) {
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (ec) throw std::runtime_error(out_dir + ": cannot create (" + ec.message() + ")");
  const auto all = batch_units(spec, out_dir);
  std::vector<WorkUnit> mine;
  std::vector<std::size_t> index;
  for (std::size_t i = 0; i < all.size(); ++i)
    if (spec.shard.contains(i)) {
      mine.push_back(all[i]);
      index.push_back(i);
    }
  BatchOutcome out;
  out.units_total = all.size();
  std::vector<RunRecord> recs(mine.size());
  std::vector<bool> have(mine.size(), false);
  std::size_t done = 0;
  const auto t0 = std::chrono::steady_clock::now();
  PoolOptions po = pool;
  if (spec.scenarios.empty()) throw std::runtime_error("batch: no scenario");
  out.complete = run_units(mine, po, [&](std::size_t i, const RunRecord& r, double wall) {
    recs[i] = r;
    recs[i].objective = run_objective(r, ObjectiveConfig{});
    have[i] = true;
    ++done;
    if (progress.unit) progress.unit(done, mine.size(), recs[i], wall);
  });
  out.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  for (std::size_t i = 0; i < mine.size(); ++i)
    if (have[i]) out.records.push_back(recs[i]);
  const std::string title = "batch " + batch_fingerprint(spec) +
                            (spec.shard.count > 1 ? "; shard " + std::to_string(spec.shard.index) +
                                                        "/" + std::to_string(spec.shard.count)
                                                  : "");
  write_batch_outputs(out_dir, title, out.records);
  nlohmann::ordered_json meta;
  meta["kind"] = "batch";
  meta["fingerprint"] = batch_fingerprint(spec);
  meta["shard"] = {spec.shard.index, spec.shard.count};
  meta["units_total"] = all.size();
  meta["units"] = index;
  meta["complete"] = out.complete;
  write_file(out_dir + "/batch.json", meta.dump(2) + "\n");
  return out;
}

std::vector<RunRecord> merge_batches(const std::vector<std::string>& dirs,
                                     const std::string& out_dir) {
  if (dirs.empty()) throw std::runtime_error("merge: no shard folders given");
  std::string fingerprint;
  std::size_t total = 0;
  int count = 0;
  std::map<int, std::string> shard_dir;
  std::map<std::size_t, RunRecord> by_unit;
  for (const auto& d : dirs) {
    nlohmann::json meta;
    try {
      meta = nlohmann::json::parse(read_file(d + "/batch.json"));
    } catch (const std::exception& e) {
      throw std::runtime_error(d + ": not a batch folder (no readable batch.json)");
    }
    const std::string fp = meta.at("fingerprint").get<std::string>();
    const int idx = meta.at("shard").at(0).get<int>();
    const int n = meta.at("shard").at(1).get<int>();
    if (fingerprint.empty()) {
      fingerprint = fp;
      total = meta.at("units_total").get<std::size_t>();
      count = n;
    } else if (fp != fingerprint || n != count) {
      throw std::runtime_error(d + ": a shard of another batch (" + fp + ", " + std::to_string(n) +
                               " shards) than " + dirs.front() + " (" + fingerprint + ", " +
                               std::to_string(count) + " shards)");
    }
    if (!meta.at("complete").get<bool>())
      throw std::runtime_error(d + ": shard " + std::to_string(idx) + " was interrupted; rerun it");
    if (!shard_dir.emplace(idx, d).second)
      throw std::runtime_error(d + ": shard " + std::to_string(idx) + " given twice (also " +
                               shard_dir[idx] + ")");
    const auto units = meta.at("units").get<std::vector<std::size_t>>();
    const auto recs = read_runs_csv(d + "/runs.csv");
    if (recs.size() != units.size())
      throw std::runtime_error(d + ": runs.csv has " + std::to_string(recs.size()) + " rows for " +
                               std::to_string(units.size()) + " units");
    for (std::size_t k = 0; k < units.size(); ++k) by_unit[units[k]] = recs[k];
  }
  std::string missing;
  for (int i = 1; i <= count; ++i)
    if (!shard_dir.count(i)) missing += (missing.empty() ? "" : ", ") + std::to_string(i);
  if (!missing.empty())
    throw std::runtime_error("merge: shard(s) " + missing + " of " + std::to_string(count) +
                             " missing");
  if (by_unit.size() != total)
    throw std::runtime_error("merge: " + std::to_string(by_unit.size()) + " units of " +
                             std::to_string(total));
  std::vector<RunRecord> rs;
  for (auto& [i, r] : by_unit) rs.push_back(r);
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  write_batch_outputs(out_dir, "batch " + fingerprint, rs);
  return rs;
}

bool make_batch_plots(const std::string& dir) {
  const bool tune = fs::exists(fs::path(dir) / "evaluations.csv");
  const std::string script =
      std::string(SHARK_SOURCE_DIR) + (tune ? "/plots/tune_plots.py" : "/plots/batch_plots.py");
  const std::string cmd =
      "/usr/bin/python3 '" + script + "' '" + dir + "' > '" + dir + "/plots.log' 2>&1";
  if (std::system(cmd.c_str()) != 0) {
    std::fprintf(stderr, "warning: plots failed, see %s/plots.log\n", dir.c_str());
    return false;
  }
  return true;
}

}  // namespace shark::scenarios::batch
