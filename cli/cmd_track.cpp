// shark track generate|check|render|convert: thin wrappers over shark::tracks.
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "cli/args.h"
#include "cli/commands.h"
#include "tracks/formats.h"
#include "tracks/generator.h"
#include "tracks/rules.h"
#include "tracks/stock.h"

namespace shark::cli {

namespace {

using namespace shark::tracks;

const char* kUsage =
    "usage: shark track <generate|check|render|convert> ...\n"
    "  generate --seed N [--count K] [--min-length M] [--max-length M] [--width W]\n"
    "           [--min-radius R] [--cone-spacing D] [--scheme fsac|fsg]\n"
    "           [--format shark|eufs|pacsim] --out PATH\n"
    "  check FILE [--min-width W] [--max-gap G] [--min-hairpin D] [--max-straight L]\n"
    "             [--min-length M] [--max-length M] [--no-lap-length]\n"
    "  render FILE --out map.png\n"
    "  convert IN OUT [--format shark|eufs|pacsim]\n"
    "FILE may be a track file (.yaml shark or PacSim, .csv EUFS) or stock:NAME\n"
    "(stock: test_field, acceleration, skidpad, autocross_a, autocross_b, autocross_c).\n";

struct Args {
  std::vector<std::string> positional;
  std::vector<std::pair<std::string, std::string>> options;  // --key value ("" for flags)
  bool help = false;
};

Args parse(int argc, char** argv, const std::vector<std::string>& flags) {
  Args a;
  for (int i = 0; i < argc; ++i) {
    const std::string s = argv[i];
    if (s == "--help" || s == "-h") {
      a.help = true;
    } else if (s.rfind("--", 0) == 0) {
      bool is_flag = false;
      for (const auto& f : flags) is_flag = is_flag || f == s;
      if (is_flag) {
        a.options.emplace_back(s, "");
      } else {
        if (i + 1 >= argc) throw std::runtime_error("option " + s + " needs a value");
        a.options.emplace_back(s, argv[++i]);
      }
    } else {
      a.positional.push_back(s);
    }
  }
  return a;
}

Track load(const std::string& spec) {
  if (spec.rfind("stock:", 0) == 0) return stock_track(spec.substr(6));
  return load_track(spec);
}

TrackFormat format_from(const std::string& f) {
  if (f == "shark") return TrackFormat::Shark;
  if (f == "eufs") return TrackFormat::EufsCsv;
  if (f == "pacsim") return TrackFormat::PacSim;
  throw std::runtime_error("--format must be shark, eufs or pacsim, got '" + f + "'");
}

void unknown(const std::string& opt, const char* verb) {
  throw std::runtime_error(std::string("track ") + verb + ": unknown option " + opt +
                           " (see shark track " + verb + " --help)");
}

int cmd_generate(int argc, char** argv) {
  const Args a = parse(argc, argv, {});
  if (a.help) {
    std::printf(
        "usage: shark track generate --seed N [options] --out PATH\n"
        "Random smooth closed tracks that pass 'shark track check'. Same seed, same bytes.\n"
        "  --seed N            first seed (required)\n"
        "  --count K           number of tracks (default 1); K > 1: PATH is a directory,\n"
        "                      files track_<seed>.<ext> for seeds N..N+K-1\n"
        "  --min-length M      shortest lap [m] (default 200)\n"
        "  --max-length M      longest lap [m] (default 400)\n"
        "  --width W           track width [m] (default 3.5)\n"
        "  --min-radius R      tightest centerline corner radius [m] (default 5)\n"
        "  --cone-spacing D    cone spacing along each boundary [m] (default 4.5)\n"
        "  --scheme fsac|fsg   cone colours (default fsac)\n"
        "  --format shark|eufs|pacsim   file format (default shark)\n");
    return 0;
  }
  GeneratorConfig cfg;
  long long seed = -1, count = 1;
  bool have_seed = false;
  std::string out;
  TrackFormat fmt = TrackFormat::Shark;
  for (const auto& [k, v] : a.options) {
    if (k == "--seed")
      seed = to_int(k, v), have_seed = true;
    else if (k == "--count")
      count = to_int(k, v);
    else if (k == "--min-length")
      cfg.min_length_m = to_double(k, v);
    else if (k == "--max-length")
      cfg.max_length_m = to_double(k, v);
    else if (k == "--width")
      cfg.width_m = to_double(k, v);
    else if (k == "--min-radius")
      cfg.min_corner_radius_m = to_double(k, v);
    else if (k == "--cone-spacing")
      cfg.cone_spacing_m = to_double(k, v);
    else if (k == "--scheme") {
      if (v == "fsac")
        cfg.scheme = ColorScheme::FSAC;
      else if (v == "fsg")
        cfg.scheme = ColorScheme::FSG;
      else
        throw std::runtime_error("--scheme must be fsac or fsg, got '" + v + "'");
    } else if (k == "--format")
      fmt = format_from(v);
    else if (k == "--out")
      out = v;
    else
      unknown(k, "generate");
  }
  if (!a.positional.empty())
    throw std::runtime_error("track generate: unexpected argument '" + a.positional[0] + "'");
  if (!have_seed || seed < 0)
    throw std::runtime_error("track generate: --seed N (N >= 0) is required");
  if (count < 1) throw std::runtime_error("track generate: --count must be >= 1");
  if (out.empty()) throw std::runtime_error("track generate: --out PATH is required");
  const char* ext = fmt == TrackFormat::EufsCsv ? ".csv" : ".yaml";
  const bool tty = isatty(STDERR_FILENO) != 0;
  if (count > 1) std::filesystem::create_directories(out);
  for (long long i = 0; i < count; ++i) {
    const auto s = static_cast<std::uint64_t>(seed + i);
    const Track t = generate_track(s, cfg);
    const std::string path =
        count > 1 ? (std::filesystem::path(out) / ("track_" + std::to_string(s) + ext)).string()
                  : out;
    save_track(t, path, fmt);
    if (tty && count > 1) std::fprintf(stderr, "\rgenerated %lld/%lld", i + 1, count);
    if (count == 1) std::printf("%s: %s, %.1f m\n", path.c_str(), t.name.c_str(), t.length_m());
  }
  if (tty && count > 1) std::fprintf(stderr, "\n");
  if (count > 1) std::printf("%lld tracks in %s\n", count, out.c_str());
  return 0;
}

int cmd_check(int argc, char** argv) {
  const Args a = parse(argc, argv, {"--no-lap-length"});
  if (a.help) {
    std::printf(
        "usage: shark track check FILE [options]\n"
        "Checks the FS track rules; prints each violation with where (s, x, y) and by how much.\n"
        "Exit 0: none, 1: violated, 2: bad input.\n"
        "  --min-width W       minimum track width [m] (default 3)\n"
        "  --max-gap G         maximum gap between cones of a boundary [m] (default 5)\n"
        "  --min-hairpin D     minimum hairpin outer diameter [m] (default 9)\n"
        "  --max-straight L    longest straight [m] (default 80)\n"
        "  --min-length M      shortest lap [m] (default 200)\n"
        "  --max-length M      longest lap [m] (default 500)\n"
        "  --no-lap-length     do not check the lap length\n");
    return 0;
  }
  RulesConfig rc;
  for (const auto& [k, v] : a.options) {
    if (k == "--min-width")
      rc.min_width_m = to_double(k, v);
    else if (k == "--max-gap")
      rc.max_cone_gap_m = to_double(k, v);
    else if (k == "--min-hairpin")
      rc.min_hairpin_outer_diameter_m = to_double(k, v);
    else if (k == "--max-straight")
      rc.max_straight_m = to_double(k, v);
    else if (k == "--min-length")
      rc.min_lap_length_m = to_double(k, v);
    else if (k == "--max-length")
      rc.max_lap_length_m = to_double(k, v);
    else if (k == "--no-lap-length")
      rc.check_lap_length = false;
    else
      unknown(k, "check");
  }
  if (a.positional.size() != 1)
    throw std::runtime_error("track check: expected one FILE (see --help)");
  const Track t = load(a.positional[0]);
  const auto v = check_rules(t, rc);
  for (const auto& x : v)
    std::printf("%s: %s at s=%.1f m (x=%.2f, y=%.2f): %s\n", a.positional[0].c_str(),
                x.rule.c_str(), x.s_m, x.x_m, x.y_m, x.message.c_str());
  std::printf("%s: %s, %s, %.1f m, %zu cones: %zu violation%s\n", a.positional[0].c_str(),
              t.name.c_str(), to_string(t.kind), t.length_m(), t.cones.size(), v.size(),
              v.size() == 1 ? "" : "s");
  return v.empty() ? 0 : 1;
}

int cmd_render(int argc, char** argv) {
  const Args a = parse(argc, argv, {});
  if (a.help) {
    std::printf(
        "usage: shark track render FILE --out map.png\n"
        "Draws a top-down map (cones, centerline, start, start/finish gate) with matplotlib.\n");
    return 0;
  }
  std::string out;
  for (const auto& [k, v] : a.options) {
    if (k == "--out")
      out = v;
    else
      unknown(k, "render");
  }
  if (a.positional.size() != 1)
    throw std::runtime_error("track render: expected one FILE (see --help)");
  if (out.empty()) throw std::runtime_error("track render: --out map.png is required");
  const Track t = load(a.positional[0]);
  const std::filesystem::path png = std::filesystem::absolute(out);
  if (png.has_parent_path()) std::filesystem::create_directories(png.parent_path());
  const std::filesystem::path json = png.string() + ".track.json";
  {
    std::ofstream f(json);
    if (!f) throw std::runtime_error("cannot write " + json.string());
    f << track_to_json(t);
  }
  const std::string script = std::string(SHARK_SOURCE_DIR) + "/plots/track_plot.py";
  const std::string cmd =
      "/usr/bin/python3 '" + script + "' '" + json.string() + "' '" + png.string() + "'";
  const int rc = std::system(cmd.c_str());
  std::filesystem::remove(json);
  if (rc != 0) throw std::runtime_error("plotting failed (" + cmd + ")");
  std::printf("%s\n", png.string().c_str());
  return 0;
}

int cmd_convert(int argc, char** argv) {
  const Args a = parse(argc, argv, {});
  if (a.help) {
    std::printf(
        "usage: shark track convert IN OUT [--format shark|eufs|pacsim]\n"
        "Format from OUT's extension: .csv -> EUFS CSV, .yaml -> shark YAML (PacSim with\n"
        "--format pacsim).\n");
    return 0;
  }
  std::string fmt;
  for (const auto& [k, v] : a.options) {
    if (k == "--format")
      fmt = v;
    else
      unknown(k, "convert");
  }
  if (a.positional.size() != 2)
    throw std::runtime_error("track convert: expected IN OUT (see --help)");
  const Track t = load(a.positional[0]);
  const std::string& out = a.positional[1];
  TrackFormat f;
  if (!fmt.empty())
    f = format_from(fmt);
  else {
    const std::string ext = std::filesystem::path(out).extension().string();
    if (ext == ".csv")
      f = TrackFormat::EufsCsv;
    else if (ext == ".yaml" || ext == ".yml")
      f = TrackFormat::Shark;
    else
      throw std::runtime_error("track convert: cannot tell the format of '" + out +
                               "' (use .csv, .yaml or --format)");
  }
  save_track(t, out, f);
  std::printf("%s -> %s\n", a.positional[0].c_str(), out.c_str());
  return 0;
}

}  // namespace

int cmd_track(int argc, char** argv) {
  if (argc < 1) {
    std::fputs(kUsage, stderr);
    return 2;
  }
  const std::string sub = argv[0];
  if (sub == "--help" || sub == "-h" || sub == "help") {
    std::fputs(kUsage, stdout);
    return 0;
  }
  try {
    if (sub == "generate") return cmd_generate(argc - 1, argv + 1);
    if (sub == "check") return cmd_check(argc - 1, argv + 1);
    if (sub == "render") return cmd_render(argc - 1, argv + 1);
    if (sub == "convert") return cmd_convert(argc - 1, argv + 1);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "shark track %s: error: %s\n", sub.c_str(), e.what());
    return 2;
  }
  std::fprintf(stderr, "shark track: unknown sub-verb '%s'\n%s", sub.c_str(), kUsage);
  return 2;
}

}  // namespace shark::cli
