// The Fig. 15 verb's library (scenarios/fig15.h) on one short closed-loop run
// of a held-out generated track, and the CLI's bad-input exit codes.
#include "scenarios/fig15.h"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "scenarios/config_io.h"

namespace shark::scenarios {
namespace {

namespace fs = std::filesystem;

// The checks of one run (below): the default scenario (whole stack on sensor
// frames) on the first held-out track, 12 s simulated (RES go at 5.5 s, so
// the car stands, then drives ~50 m: ~120 LiDAR scans and camera frames).
// One test, one run: ctest starts each test in its own process.

void check_track_record(const Fig15Config& cfg, const Fig15Result& r) {
  ASSERT_EQ(r.tracks.size(), 1u);
  const Fig15Track& t = r.tracks[0];
  EXPECT_EQ(t.seed, kHeldOutSeed);
  EXPECT_NEAR(t.sim_time_s, cfg.time_limit_s, 0.01);  // the time limit ended it
  // 10 Hz LiDAR and camera for 12 s; the map is judged at every scan.
  EXPECT_GE(t.frames[0], 100u);
  EXPECT_GE(t.frames[1], 100u);
  EXPECT_EQ(t.frames[2], t.frames[0]);
  for (std::size_t s = 0; s < kFig15Sources; ++s) EXPECT_EQ(r.curves[s].frames, t.frames[s]);
}

void check_near_bins(const Fig15Result& r) {
  for (const Fig15Source s : {Fig15Source::Lidar, Fig15Source::Camera, Fig15Source::Map}) {
    const Fig15Curve& c = r.curve(s);
    ASSERT_EQ(c.bins.size(), 10u) << to_string(s);  // 2 m bins to 20 m
    // 4-10 m: in the view of both sensors (the camera's nose hides < 3 m).
    for (std::size_t i = 2; i < 5; ++i) {
      EXPECT_GT(c.bins[i].coloured, 0u) << to_string(s) << " bin " << i;
      EXPECT_GE(c.bins[i].accuracy(), 0.0);
      EXPECT_LE(c.bins[i].accuracy(), 1.0);
    }
    std::size_t matched = 0, coloured = 0, correct = 0, unmatched = 0;
    for (const Fig15Bin& b : c.bins) {
      EXPECT_LE(b.correct, b.coloured);
      EXPECT_LE(b.coloured, b.matched);
      matched += b.matched;
      coloured += b.coloured;
      correct += b.correct;
      unmatched += b.unmatched;
    }
    // The 0-20 m total is the bins' sum; within 10 m is a part of it.
    EXPECT_EQ(c.all.matched, matched) << to_string(s);
    EXPECT_EQ(c.all.coloured, coloured);
    EXPECT_EQ(c.all.correct, correct);
    EXPECT_EQ(c.all.unmatched, unmatched);
    EXPECT_LE(c.near.coloured, c.all.coloured);
    EXPECT_GT(c.near.coloured, 0u);
  }
}

void check_against_run_report(const Fig15Result& r) {
  // The runner judges the LiDAR and camera frames with the same matching
  // (from the true pose of the stack step) in one summary: the two curves'
  // within-10 m counts must add up to it, which they do only when each
  // frame is taken once, at its step, in the right frame.
  const PerceptionSummary& p = r.tracks.at(0).perception;
  const Fig15Curve& l = r.curve(Fig15Source::Lidar);
  const Fig15Curve& c = r.curve(Fig15Source::Camera);
  EXPECT_EQ(l.frames + c.frames, p.frames);
  EXPECT_EQ(l.near.coloured + c.near.coloured, p.coloured_10m);
  EXPECT_EQ(l.near.correct + c.near.correct, p.colour_correct_10m);
  EXPECT_LE(l.all.matched + c.all.matched, p.matched);
}

void check_accuracy_within_10m(const Fig15Result& r) {
  // The CNN scored 99.99 % within 10 m on held-out samples (shark eval
  // colour) and 100 % in the test-field loop; the map fuses it with the
  // camera (100 % on the default scenario). 95 % leaves room for a few
  // dozen wrong detections in these ~1,000 yet fails on a side swap or a
  // mis-transformed frame (which land near 50 %).
  EXPECT_GE(r.curve(Fig15Source::Lidar).near.accuracy(), 0.95);
  EXPECT_GE(r.curve(Fig15Source::Map).near.accuracy(), 0.95);
  // The camera detector (mAP 0.75) is coloured better than chance.
  EXPECT_GE(r.curve(Fig15Source::Camera).near.accuracy(), 0.6);
}

void check_files(const Fig15Config& cfg, const Fig15Result& r) {
  const fs::path dir = fs::temp_directory_path() / ("fig15_test_" + std::to_string(getpid()));
  ASSERT_TRUE(write_fig15(dir.string(), r, cfg, /*plot=*/false));
  std::ifstream f(dir / "fig15.csv");
  ASSERT_TRUE(f);
  std::string line;
  std::getline(f, line);
  EXPECT_EQ(line,
            "source,bin,range_lo_m,range_hi_m,matched,coloured,correct,uncoloured,unmatched,"
            "accuracy");
  std::size_t rows = 0;
  while (std::getline(f, line)) {
    std::vector<std::string> cells;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) cells.push_back(cell);
    if (line.back() == ',') cells.push_back("");
    ASSERT_EQ(cells.size(), 10u) << line;
    const std::size_t s = cells[0] == "lidar" ? 0 : cells[0] == "camera" ? 1 : 2;
    ASSERT_TRUE(cells[0] == to_string(static_cast<Fig15Source>(s))) << line;
    const Fig15Curve& c = r.curves[s];
    const std::size_t i = rows % (c.bins.size() + 2);
    const Fig15Bin& b = cells[1] == "range" ? c.bins.at(i) : (cells[1] == "near" ? c.near : c.all);
    EXPECT_EQ(cells[1], i < c.bins.size() ? "range" : (i == c.bins.size() ? "near" : "all"));
    EXPECT_DOUBLE_EQ(std::stod(cells[2]), b.lo_m);
    EXPECT_DOUBLE_EQ(std::stod(cells[3]), b.hi_m);
    EXPECT_EQ(std::stoul(cells[4]), b.matched);
    EXPECT_EQ(std::stoul(cells[5]), b.coloured);
    EXPECT_EQ(std::stoul(cells[6]), b.correct);
    EXPECT_EQ(std::stoul(cells[7]), b.uncoloured());
    EXPECT_EQ(std::stoul(cells[8]), b.unmatched);
    if (b.coloured)
      EXPECT_NEAR(std::stod(cells[9]), b.accuracy(), 1e-6);
    else
      EXPECT_EQ(cells[9], "");
    ++rows;
  }
  EXPECT_EQ(rows, kFig15Sources * (r.curves[0].bins.size() + 2));
  EXPECT_TRUE(fs::exists(dir / "fig15.json"));
  EXPECT_GT(fs::file_size(dir / "fig15.json"), 500u);
  fs::remove_all(dir);
}

// The default scenario (the whole stack on the test field's sensors) on
// `tracks` generated tracks, each run cut at time_limit_s.
Fig15Config full_stack(int tracks, double time_limit_s) {
  Fig15Config cfg;
  cfg.scenario =
      load_scenario(std::string(SHARK_SOURCE_DIR) + "/scenarios/full_stack_test_field.yaml");
  cfg.tracks = tracks;
  cfg.time_limit_s = time_limit_s;
  return cfg;
}

TEST(Fig15, ShortRunOfTheWholeStack) {
  Fig15Config cfg = full_stack(1, 12.0);
  const Fig15Result r = run_fig15(cfg);
  {
    SCOPED_TRACE("track record");
    check_track_record(cfg, r);
  }
  {
    SCOPED_TRACE("near bins");
    check_near_bins(r);
  }
  {
    SCOPED_TRACE("against the run report");
    check_against_run_report(r);
  }
  {
    SCOPED_TRACE("accuracy within 10 m");
    check_accuracy_within_10m(r);
  }
  {
    SCOPED_TRACE("files");
    check_files(cfg, r);
  }
}

TEST(Fig15, SameSeedsSameCsvBytes) {
  Fig15Config cfg = full_stack(1, 6.5);  // 65 scans and frames, 1 s of driving
  const std::string a = fig15_csv(run_fig15(cfg));
  const std::string b = fig15_csv(run_fig15(cfg));
  EXPECT_EQ(a, b);
  EXPECT_GT(a.size(), 1000u);
}

// Worker processes (--jobs) give the same figures, track records and files
// as one process.
TEST(Fig15, WorkersGiveTheSameFigures) {
  Fig15Config cfg = full_stack(3, 6.5);
  const Fig15Result one = run_fig15(cfg);
  cfg.jobs = 2;
  std::vector<int> order;
  const Fig15Result two =
      run_fig15(cfg, [&order](int done, int, const Fig15Track&) { order.push_back(done); });
  EXPECT_EQ(order, (std::vector<int>{1, 2, 3}));
  EXPECT_EQ(fig15_csv(one), fig15_csv(two));
  cfg.jobs = 1;
  EXPECT_EQ(fig15_json(one, cfg), fig15_json(two, cfg));
  ASSERT_EQ(two.tracks.size(), 3u);
  EXPECT_GT(two.tracks[2].perception.frames, 0u);
  cfg.jobs = 0;
  EXPECT_THROW(run_fig15(cfg), std::runtime_error);
}

TEST(Fig15, BinsAndBadConfig) {
  Fig15Config cfg;
  cfg.bin_m = 1.0;
  const Fig15Result r = make_fig15_result(cfg);
  ASSERT_EQ(r.curve(Fig15Source::Map).bins.size(), 20u);
  EXPECT_DOUBLE_EQ(r.curve(Fig15Source::Map).bins[19].lo_m, 19.0);
  EXPECT_DOUBLE_EQ(r.curve(Fig15Source::Map).bins[19].hi_m, 20.0);
  cfg.bin_m = 3.0;  // 20 m is no multiple: the last bin is short
  EXPECT_DOUBLE_EQ(make_fig15_result(cfg).curves[0].bins.back().hi_m, 20.0);
  cfg.bin_m = 0.0;
  EXPECT_THROW(make_fig15_result(cfg), std::invalid_argument);
  cfg.bin_m = 2.0;
  cfg.tracks = 0;
  EXPECT_THROW(run_fig15(cfg), std::runtime_error);
}

// The shark binary sits next to this test binary (<build>/bin/).
std::string shark_binary() {
  std::error_code ec;
  const fs::path self = fs::read_symlink("/proc/self/exe", ec);
  return (self.parent_path() / "shark").string();
}

int run_cli(const std::string& args, std::string& err) {
  const fs::path log = fs::temp_directory_path() / ("fig15_cli_" + std::to_string(getpid()));
  const std::string cmd =
      "'" + shark_binary() + "' " + args + " > /dev/null 2> '" + log.string() + "'";
  const int rc = std::system(cmd.c_str());
  std::ifstream f(log);
  std::stringstream ss;
  ss << f.rdbuf();
  err = ss.str();
  fs::remove(log);
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

TEST(Fig15Cli, BadInputExitsTwoWithAMessage) {
  if (!fs::exists(shark_binary())) GTEST_SKIP() << "no shark binary at " << shark_binary();
  std::string err;
  EXPECT_EQ(run_cli("eval fig15 --tracks 0", err), 2);
  EXPECT_NE(err.find("--tracks"), std::string::npos) << err;
  EXPECT_EQ(run_cli("eval fig15 --tracks 1 --frobnicate 3", err), 2);
  EXPECT_NE(err.find("unknown option --frobnicate"), std::string::npos) << err;
  EXPECT_EQ(run_cli("eval fig15 --tracks 1 --bin-m 3", err), 2);
  EXPECT_NE(err.find("--bin-m"), std::string::npos) << err;
  EXPECT_EQ(run_cli("eval fig15 --help", err), 0);
}

}  // namespace
}  // namespace shark::scenarios
