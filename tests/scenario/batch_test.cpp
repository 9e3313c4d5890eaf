// Batch runs and tuning (scenarios/batch): track sets, the run records and
// their CSV, shards that merge to the same summary as one run, a crashing or
// hanging worker recorded without stopping the batch, a small tuning that
// improves on its start, and interrupt + resume giving the same bytes as an
// uninterrupted tuning. Runs go through the shark binary (SHARK_CLI) as in use.
#include <gtest/gtest.h>
#include <unistd.h>
#include <csignal>

#include <sys/stat.h>

#include <atomic>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "scenarios/batch/batch.h"
#include "scenarios/batch/tuning.h"
#include "scenarios/config_io.h"

namespace fs = std::filesystem;
using namespace shark::scenarios;
using namespace shark::scenarios::batch;

namespace {

const std::string kSrc = SHARK_SOURCE_DIR;
const std::string kAccel = kSrc + "/scenarios/acceleration.yaml";

std::string slurp(const std::string& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

void spit(const std::string& p, const std::string& text) {
  std::ofstream(p, std::ios::binary) << text;
}

class BatchTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("shark_batch_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    if (!HasFailure()) fs::remove_all(dir_);
  }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  PoolOptions pool(int jobs = 2) const {
    PoolOptions p;
    p.worker = SHARK_CLI;
    p.jobs = jobs;
    p.timeout_s = 120.0;
    return p;
  }
  // A worker that crashes (SIGSEGV) on runs with seed=2 and otherwise runs shark.
  std::string crashing_worker() const {
    const std::string w = path("crashing_worker.sh");
    spit(w, "#!/bin/sh\ncase \"$*\" in *seed=2*) kill -SEGV $$ ;; esac\nexec '" +
                std::string(SHARK_CLI) + "' \"$@\"\n");
    fs::permissions(w, fs::perms::owner_all);
    return w;
  }
  // The records' results in order; a crash is SIGSEGV's.
  static void expect_results(const std::vector<RunRecord>& records,
                             const std::vector<std::string>& results) {
    ASSERT_EQ(records.size(), results.size());
    for (std::size_t i = 0; i < results.size(); ++i) {
      EXPECT_EQ(records[i].result, results[i]) << i;
      if (results[i] == "crash") {
        EXPECT_NE(records[i].reason.find("signal 11"), std::string::npos) << records[i].reason;
      }
    }
  }
  // The acceleration scenario on its stock track, these seeds.
  static BatchSpec accel_runs(const std::string& seeds) {
    BatchSpec spec;
    spec.scenarios = {kAccel};
    spec.tracks = "stock:acceleration";
    spec.seeds = seeds;
    return spec;
  }
  // A run of a pool whose worker hangs is killed at a 0.5 s timeout and
  // recorded as such.
  void expect_timeout(PoolOptions p, const std::string& out) const {
    p.timeout_s = 0.5;
    const auto t = run_batch(accel_runs("1"), path(out), p);
    ASSERT_EQ(t.records.size(), 1u);
    EXPECT_EQ(t.records[0].result, "timeout");
  }
  fs::path dir_;
};

TEST(TrackSet, ParsesEveryKindAndRefusesBadItems) {
  const auto stock = parse_track_set("stock", ".");
  ASSERT_EQ(stock.size(), 4u);  // the circuits, not acceleration/skidpad
  EXPECT_EQ(stock[0].label, "test_field");
  EXPECT_EQ(stock[0].override, "track.stock=test_field");
  const auto mixed = parse_track_set("stock:skidpad, gen:3-5", ".");
  ASSERT_EQ(mixed.size(), 4u);
  EXPECT_EQ(mixed[1].label, "gen-3");
  EXPECT_EQ(mixed[3].override, "track.generate.seed=5");
  const auto file = parse_track_set("file:pacsim/FSO20.yaml", SHARK_SHARED_DIR "/tracks");
  ASSERT_EQ(file.size(), 1u);
  EXPECT_EQ(file[0].label, "FSO20");
  EXPECT_EQ(file[0].override.rfind("track.file=/", 0), 0u);
  for (const char* bad : {"", "stock:nowhere", "gen:5-3", "gen:x", "moon:1", "gen:1,gen:1",
                          "file:/no/such/track.yaml", "stock:test_field,"})
    EXPECT_THROW(parse_track_set(bad, "."), std::runtime_error) << bad;
}

TEST(TrackSet, SeedsAndShards) {
  EXPECT_EQ(parse_seed_list("1-3,7"), (std::vector<std::uint64_t>{1, 2, 3, 7}));
  for (const char* bad : {"", "3-1", "a", "1,1", "-2"})
    EXPECT_THROW(parse_seed_list(bad), std::runtime_error) << bad;
  const Shard s = parse_shard("2/3");
  EXPECT_TRUE(s.contains(1));
  EXPECT_TRUE(s.contains(4));
  EXPECT_FALSE(s.contains(0));
  for (const char* bad : {"0/2", "3/2", "1", "a/b", "1/0"})
    EXPECT_THROW(parse_shard(bad), std::runtime_error) << bad;
}

TEST(TrackSet, UnitsOfSeveralScenariosAreTrackMajorPerScenario) {
  BatchSpec spec;
  spec.scenarios = {kAccel, kSrc + "/scenarios/fsac_test_field.yaml"};
  spec.tracks = "gen:1-2";
  spec.seeds = "4-5";
  spec.sets = {"time_limit_s=100"};
  const auto units = batch_units(spec, "out");
  ASSERT_EQ(units.size(), 8u);
  EXPECT_EQ(units[0].scenario, kAccel);
  EXPECT_EQ(units[0].track, "acceleration-gen-1");
  EXPECT_EQ(units[1].run_dir, "out/runs/acceleration-gen-1-s5");
  EXPECT_EQ(units[4].track, "fsac_test_field-gen-1");
  EXPECT_EQ(units[7].sets,
            (std::vector<std::string>{"time_limit_s=100", "track.generate.seed=2", "seed=5"}));
  EXPECT_NE(batch_fingerprint(spec).find("scenarios acceleration.yaml"), std::string::npos);
  spec.scenarios = {kAccel, kAccel};
  EXPECT_THROW(batch_units(spec, "out"), std::runtime_error);
}

TEST(Objective, TimePenaltiesDnfAndFailures) {
  ObjectiveConfig c;
  c.lateral_rms_s_per_m = 10.0;
  c.doo_s = 1.0;
  RunRecord r;
  r.result = "pass";
  r.laps_done = r.laps_required = 2;
  r.total_time_s = 20.0;
  r.doo = 2;
  r.lateral_error_rms_m = 0.1;
  EXPECT_DOUBLE_EQ(run_objective(r, c), 20.0 + 2.0 + 1.0);
  r.result = "fail";
  r.laps_done = 1;
  EXPECT_DOUBLE_EQ(run_objective(r, c), 20.0 + 2.0 + 1.0 + 100.0);
  r.result = "crash";
  EXPECT_DOUBLE_EQ(run_objective(r, c), 1000.0);
}

TEST_F(BatchTest, RunsCsvRoundTripsAndRejectsDamage) {
  RunRecord r;
  r.candidate = "e0001";
  r.track = "gen-4";
  r.seed = 3;
  r.result = "fail";
  r.reason = "off course, \"twice\"";
  r.laps_done = 1;
  r.laps_required = 2;
  r.total_time_s = 31.25;
  r.avg_sideslip_rad = 0.0264;
  r.avg_rear_slip_rad = 0.0215;
  r.objective = 131.25000000000001;
  spit(path("runs.csv"), runs_csv({r, r}));
  const auto back = read_runs_csv(path("runs.csv"));
  ASSERT_EQ(back.size(), 2u);
  EXPECT_EQ(back[1].reason, r.reason);
  EXPECT_EQ(back[1].objective, r.objective);
  EXPECT_EQ(back[1].avg_sideslip_rad, r.avg_sideslip_rad);
  EXPECT_EQ(back[1].avg_rear_slip_rad, r.avg_rear_slip_rad);
  EXPECT_EQ(runs_csv(back), runs_csv({r, r}));
  // A runs.csv from before alpha_r (one column fewer) still reads: alpha_r
  // unknown, everything else as written.
  const std::string v1 =
      "candidate,track,seed,result,laps_done,laps_required,total_time_s,lap_total_s,best_lap_s,"
      "penalty_s,doo,oc,avg_speed_mps,lateral_error_rms_m,lat_accel_std_mps2,avg_sideslip_rad,"
      "objective,reason\n"
      "e0001,gen-4,3,fail,1,2,31.25,0,0,0,0,0,0,0,0,0.0264,131.25000000000001,\"off course\"\n";
  spit(path("v1.csv"), v1);
  const auto old = read_runs_csv(path("v1.csv"));
  ASSERT_EQ(old.size(), 1u);
  EXPECT_TRUE(std::isnan(old[0].avg_rear_slip_rad));
  EXPECT_EQ(old[0].avg_sideslip_rad, 0.0264);
  EXPECT_EQ(old[0].objective, r.objective);
  EXPECT_EQ(old[0].reason, "off course");
  std::string text = slurp(path("runs.csv"));
  spit(path("bad.csv"), text.substr(0, text.rfind(",fail,")) + ",flew,1\n");
  try {
    read_runs_csv(path("bad.csv"));
    FAIL() << "a damaged row was read";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("bad.csv:3"), std::string::npos) << e.what();
  }
}

TEST_F(BatchTest, ShardsMergeToTheSummaryOfOneRun) {
  BatchSpec spec;
  spec.scenarios = {kAccel};
  spec.tracks = "stock:acceleration";
  spec.seeds = "1-3";
  const auto whole = run_batch(spec, path("whole"), pool());
  ASSERT_TRUE(whole.complete);
  ASSERT_EQ(whole.records.size(), 3u);
  for (const auto& r : whole.records) EXPECT_EQ(r.result, "pass") << r.reason;
  std::vector<std::string> shards;
  for (int i = 1; i <= 2; ++i) {
    BatchSpec s = spec;
    s.shard = {i, 2};
    const auto o = run_batch(s, path("shard" + std::to_string(i)), pool(1));
    EXPECT_EQ(o.records.size(), i == 1 ? 2u : 1u);
    shards.push_back(path("shard" + std::to_string(i)));
  }
  // A rerun of a lost shard gives the same bytes.
  BatchSpec again = spec;
  again.shard = {2, 2};
  run_batch(again, path("shard2_again"), pool(1));
  EXPECT_EQ(slurp(path("shard2") + "/runs.csv"), slurp(path("shard2_again") + "/runs.csv"));

  merge_batches(shards, path("merged"));
  EXPECT_EQ(slurp(path("whole") + "/summary.txt"), slurp(path("merged") + "/summary.txt"));
  EXPECT_EQ(slurp(path("whole") + "/summary.json"), slurp(path("merged") + "/summary.json"));
  EXPECT_EQ(slurp(path("whole") + "/runs.csv"), slurp(path("merged") + "/runs.csv"));
  EXPECT_THROW(merge_batches({shards[0]}, path("m2")), std::runtime_error);  // shard 2 missing
  EXPECT_THROW(merge_batches({shards[0], shards[0]}, path("m3")), std::runtime_error);
  EXPECT_THROW(merge_batches({shards[0], path("whole")}, path("m4")), std::runtime_error);
}

TEST_F(BatchTest, CrashAndTimeoutAreRecordedAndTheBatchGoesOn) {
  BatchSpec spec = accel_runs("1-3");
  PoolOptions p = pool();
  p.worker = crashing_worker();
  const auto o = run_batch(spec, path("out"), p);
  expect_results(o.records, {"pass", "crash", "pass"});
  const std::string summary = slurp(path("out") + "/summary.txt");
  EXPECT_NE(summary.find("pass 2"), std::string::npos) << summary;
  EXPECT_NE(summary.find("acceleration seed 2: crash"), std::string::npos) << summary;

  const std::string hang = path("hang.sh");
  spit(hang, "#!/bin/sh\nexec sleep 60\n");
  fs::permissions(hang, fs::perms::owner_all);
  p.worker = hang;
  expect_timeout(p, "hang");
}

TEST_F(BatchTest, ForkedRunsAreIsolatedLikeSpawnedOnes) {
  // Units run in children forked from the batch (PoolOptions::in_process,
  // what `shark batch` uses): the child's output goes to its run.log, a crash
  // or an error is that unit's record, a hang is killed at the timeout, and
  // the batch goes on. (The test binary has no `shark run` of its own, so
  // the child execs the shark binary after writing to its log; the CLI test
  // cluster_recipes.sh compares forked and spawned batches of `shark run`.)
  const BatchSpec spec = accel_runs("1-4");
  PoolOptions p = pool();
  p.worker.clear();
  p.in_process = [](std::vector<std::string>& args) -> int {
    std::string all;
    for (const auto& a : args) all += a + " ";
    if (all.find("seed=2") != std::string::npos) std::raise(SIGSEGV);
    if (all.find("seed=3") != std::string::npos) throw std::runtime_error("no such thing");
    std::printf("in the forked child\n");
    std::fflush(stdout);
    std::vector<std::string> full = {SHARK_CLI, "run"};
    full.insert(full.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (auto& a : full) argv.push_back(a.data());
    argv.push_back(nullptr);
    execv(SHARK_CLI, argv.data());
    return 127;
  };
  const auto o = run_batch(spec, path("out"), p);
  expect_results(o.records, {"pass", "crash", "error", "pass"});
  std::string log1, log3;
  for (const auto& e : fs::recursive_directory_iterator(path("out"))) {
    if (e.path().filename() != "run.log") continue;
    const std::string text = slurp(e.path().string());
    if (text.find("in the forked child") != std::string::npos) log1 += text;
    if (text.find("shark run: error: no such thing") != std::string::npos) log3 += text;
  }
  EXPECT_FALSE(log1.empty());
  EXPECT_FALSE(log3.empty());

  p.in_process = [](std::vector<std::string>&) -> int {
    sleep(60);
    return 0;
  };
  expect_timeout(p, "hang");
}

// Pure-pursuit speed settings from a deliberately slow start, on two short
// tracks (one autocross lap of the test field and of generated track 1).
std::string tuning_yaml(const std::string& optimizer, int evaluations, const std::string& extra) {
  return "name: speed\n"
         "scenario: " +
         kSrc +
         "/scenarios/fsac_test_field.yaml\n"
         "set: {mission: autocross, time_limit_s: 120, autonomy.localization.mode: ground_truth}\n"
         "tracks: stock:test_field,gen:1\n"
         "parameters:\n"
         "  autonomy.speed.max_speed_mps: {min: 5, max: 14, start: 6}\n"
         "  autonomy.speed.max_lat_accel_mps2: {min: 2, max: 10, start: 3}\n"
         "objective: {lateral_rms_s_per_m: 10}\n"
         "budget: {evaluations: " +
         std::to_string(evaluations) +
         "}\n"
         "optimizer: " +
         optimizer + "\n" + extra;
}

TEST_F(BatchTest, ASmallTuningImprovesOnItsStart) {
  spit(path("t.yaml"), tuning_yaml("bobyqa", 4, ""));
  const auto spec = load_tuning(path("t.yaml"));
  TuneOptions opt;
  opt.out_dir = path("out");
  opt.jobs = 2;
  opt.worker = SHARK_CLI;
  opt.plots = false;
  const auto o = run_tuning(spec, opt);
  ASSERT_TRUE(o.complete);
  ASSERT_EQ(o.evaluations.size(), 4u);
  const auto& start = o.evaluations.front();
  const auto& best = o.evaluations[static_cast<std::size_t>(o.best)];
  EXPECT_EQ(start.values, (std::vector<double>{6.0, 3.0}));
  EXPECT_EQ(start.passed, 2);
  EXPECT_LT(best.objective, start.objective - 1.0);  // at least a second faster
  EXPECT_EQ(best.passed, 2);
  // best.yaml applies the best values to the scenario.
  Scenario sc = load_scenario(spec.scenario_paths.front());
  for (const auto& a : read_overlay(path("out") + "/best.yaml")) apply_override(sc, a);
  EXPECT_EQ(sc.autonomy.speed.max_speed_mps, best.values[0]);
  EXPECT_EQ(sc.autonomy.speed.max_lat_accel_mps2, best.values[1]);
  EXPECT_EQ(sc.mission, shark::autonomy::MissionKind::Autocross);
  EXPECT_EQ(read_runs_csv(path("out") + "/runs.csv").size(), 8u);
}

TEST_F(BatchTest, InterruptedTuningResumesToTheSameBytes) {
  spit(path("t.yaml"), "name: accel\nscenario: " + kAccel +
                           "\ntracks: stock:acceleration\nparameters:\n"
                           "  autonomy.speed.max_speed_mps: {min: 8, max: 25, start: 10}\n"
                           "budget: {evaluations: 3}\noptimizer: neldermead\n");
  const auto spec = load_tuning(path("t.yaml"));
  TuneOptions opt;
  opt.jobs = 1;
  opt.worker = SHARK_CLI;
  opt.plots = false;
  opt.out_dir = path("whole");
  const auto whole = run_tuning(spec, opt);
  ASSERT_TRUE(whole.complete);
  ASSERT_EQ(whole.evaluations.size(), 3u);

  std::atomic<bool> stop{false};
  opt.out_dir = path("cut");
  opt.stop = &stop;
  TuneProgress stop_after_one;
  stop_after_one.evaluation = [&](const Evaluation&, double, double) { stop = true; };
  const auto cut = run_tuning(spec, opt, stop_after_one);
  EXPECT_FALSE(cut.complete);
  EXPECT_EQ(cut.evaluations.size(), 1u);
  EXPECT_THROW(run_tuning(spec, opt), std::runtime_error);  // not without --resume
  stop = false;
  opt.resume = true;
  const auto resumed = run_tuning(spec, opt);
  EXPECT_TRUE(resumed.complete);
  for (const char* f : {"evaluations.csv", "runs.csv", "summary.txt", "best.yaml"})
    EXPECT_EQ(slurp(path("whole") + "/" + f), slurp(path("cut") + "/" + f)) << f;
}

TEST_F(BatchTest, ShardedGridSearchMergesAndResumesToOneRun) {
  spit(path("t.yaml"), "name: grid\nscenario: " + kAccel +
                           "\ntracks: stock:acceleration\nparameters:\n"
                           "  autonomy.speed.max_speed_mps: {min: 10, max: 25, start: 12}\n"
                           "budget: {evaluations: 4}\noptimizer: grid\ngrid_points: 3\n");
  const auto spec = load_tuning(path("t.yaml"));
  TuneOptions opt;
  opt.jobs = 2;
  opt.worker = SHARK_CLI;
  opt.plots = false;
  opt.out_dir = path("whole");
  const auto whole = run_tuning(spec, opt);
  ASSERT_EQ(whole.evaluations.size(), 4u);  // the start and 3 grid points
  std::vector<std::string> dirs;
  for (int i = 1; i <= 2; ++i) {
    opt.shard = {i, 2};
    opt.out_dir = path("s" + std::to_string(i));
    run_tuning(spec, opt);
    dirs.push_back(opt.out_dir);
  }
  merge_tunings(dirs, path("merged"));
  opt.shard = {};
  opt.resume = true;
  opt.out_dir = path("merged");
  run_tuning(spec, opt);
  for (const char* f : {"evaluations.csv", "runs.csv", "summary.txt", "best.yaml"})
    EXPECT_EQ(slurp(path("whole") + "/" + f), slurp(path("merged") + "/" + f)) << f;
  opt.resume = false;
  opt.out_dir = path("nl");
  TuningSpec nl = spec;
  nl.optimizer = Optimizer::Cobyla;
  opt.shard = {1, 2};
  EXPECT_THROW(run_tuning(nl, opt), std::runtime_error);  // NLopt cannot be sharded
}

TEST_F(BatchTest, TuningFileErrorsNameTheLineAndKey) {
  auto error_of = [&](const std::string& text) {
    spit(path("bad.yaml"), text);
    try {
      load_tuning(path("bad.yaml"));
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  const std::string head = "name: x\nscenario: " + kAccel + "\ntracks: stock:acceleration\n";
  EXPECT_NE(error_of(head + "parameters:\n  autonomy.speed.max_sped_mps: {min: 1, max: 2}\n")
                .find("bad.yaml:5"),
            std::string::npos);
  EXPECT_NE(error_of(head + "parameters:\n  autonomy.speed.max_speed_mps: {min: 3, max: 2}\n")
                .find("max must be greater"),
            std::string::npos);
  EXPECT_NE(error_of(head + "parameters:\n  autonomy.speed.max_speed_mps: {min: 1, max: 30}\n"
                            "optimizer: bobyqa\n")
                .find("at least 2"),
            std::string::npos);
  EXPECT_NE(error_of(head + "parameters:\n  autonomy.speed.max_speed_mps: {min: 1, max: 30}\n"
                            "budgett: {evaluations: 3}\n")
                .find("budgett: unknown key"),
            std::string::npos);
  EXPECT_NE(error_of(head + "parameters:\n  autonomy.speed.max_speed_mps: {min: 1, max: 200}\n")
                .find("autonomy.speed.max_speed_mps"),
            std::string::npos);  // 200 m/s is outside the field's range
  EXPECT_NE(error_of("name: x\ntracks: stock:acceleration\n").find("scenario: missing"),
            std::string::npos);
}

}  // namespace
