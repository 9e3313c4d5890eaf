// Strict scenario loading: broken files are rejected naming file, line and
// key; --set overrides go through the same checks; resolved.yaml reloads to
// the same scenario.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

#include "scenarios/config_io.h"

namespace sc = shark::scenarios;

namespace {

const std::string kDir = std::string(SHARK_TEST_DATA) + "/scenarios/";

// The error message of loading `file`, or a test failure when it loads.
std::string load_error(const std::string& file) {
  try {
    sc::load_scenario(kDir + file);
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  ADD_FAILURE() << file << " loaded without error";
  return "";
}

void expect_parts(const std::string& msg, const std::string& file, int line, const std::string& key,
                  const std::string& what) {
  EXPECT_NE(msg.find(file + ":" + std::to_string(line) + ":"), std::string::npos)
      << "no " << file << ":" << line << " in: " << msg;
  EXPECT_NE(msg.find(key), std::string::npos) << "no key " << key << " in: " << msg;
  EXPECT_NE(msg.find(what), std::string::npos) << "no '" << what << "' in: " << msg;
}

std::string override_error(sc::Scenario& s, const std::string& assignment) {
  try {
    sc::apply_override(s, assignment);
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  ADD_FAILURE() << assignment << " accepted";
  return "";
}

}  // namespace

TEST(ScenarioConfig, UnknownKeySuggestsNearest) {
  const auto msg = load_error("unknown_key.yaml");
  expect_parts(msg, "unknown_key.yaml", 4, "time_limt_s", "unknown key");
  EXPECT_NE(msg.find("did you mean 'time_limit_s'"), std::string::npos) << msg;
}

TEST(ScenarioConfig, WrongType) {
  expect_parts(load_error("wrong_type.yaml"), "wrong_type.yaml", 4, "vehicle.mass_kg",
               "wrong type");
  expect_parts(load_error("wrong_type_int.yaml"), "wrong_type_int.yaml", 4, "criteria.max_doo",
               "expected an integer");
}

TEST(ScenarioConfig, OutOfRange) {
  expect_parts(load_error("out_of_range.yaml"), "out_of_range.yaml", 5, "sensor.miss_probability",
               "out of range [0.0, 1.0]");
}

TEST(ScenarioConfig, MissingTrackFile) {
  expect_parts(load_error("missing_track_file.yaml"), "missing_track_file.yaml", 4, "track.file",
               "no_such_track.yaml' not found");
}

TEST(ScenarioConfig, UnknownStockTrack) {
  const auto msg = load_error("unknown_stock.yaml");
  expect_parts(msg, "unknown_stock.yaml", 2, "track.stock", "unknown stock track 'test_feild'");
  EXPECT_NE(msg.find("did you mean 'test_field'"), std::string::npos) << msg;
}

TEST(ScenarioConfig, BadMission) {
  const auto msg = load_error("bad_mission.yaml");
  expect_parts(msg, "bad_mission.yaml", 3, "mission", "unknown value 'endurance'");
  EXPECT_NE(msg.find("trackdrive"), std::string::npos) << "lists the choices: " << msg;
}

TEST(ScenarioConfig, UnknownNestedKey) {
  const auto msg = load_error("unknown_nested_key.yaml");
  expect_parts(msg, "unknown_nested_key.yaml", 7, "autonomy.pure_pursuit.lookahead_gian_s",
               "unknown key");
  EXPECT_NE(msg.find("did you mean 'lookahead_gain_s'"), std::string::npos) << msg;
}

TEST(ScenarioConfig, BadEventKindNamesTheListEntry) {
  expect_parts(load_error("bad_event.yaml"), "bad_event.yaml", 5, "events[1].kind",
               "unknown value 'explode'");
}

TEST(ScenarioConfig, TwoTrackSources) {
  expect_parts(load_error("two_track_sources.yaml"), "two_track_sources.yaml", 3, "track",
               "exactly one of");
}

TEST(ScenarioConfig, SyntaxErrorNamesLine) {
  try {
    sc::parse_scenario("name: x\nvehicle: {mass_kg: 3\n", "inline.yaml", ".");
    FAIL() << "accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("inline.yaml:"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("syntax"), std::string::npos) << e.what();
  }
}

TEST(ScenarioConfig, LoadsLibraryScenarios) {
  for (const char* f :
       {"fsac_test_field", "acceleration", "skidpad", "autocross_a", "trackdrive_b", "autocross_c",
        "autocross_generated", "res_stop_test_field", "lidar_failure_test_field",
        "gnss_outage_test_field", "gnss_jump_test_field", "imu_frozen_test_field",
        "ekf_consistency_test_field"}) {
    SCOPED_TRACE(f);
    const auto s = sc::load_scenario(std::string(SHARK_SOURCE_DIR) + "/scenarios/" + f + ".yaml");
    EXPECT_EQ(s.name, f);
  }
  const auto d =
      sc::load_scenario(std::string(SHARK_SOURCE_DIR) + "/scenarios/fsac_test_field.yaml");
  EXPECT_EQ(d.track.kind, sc::TrackSourceKind::Stock);
  EXPECT_EQ(d.track.stock, "test_field");
  EXPECT_EQ(d.mission, shark::autonomy::MissionKind::FSAC);
  EXPECT_EQ(d.criteria.max_doo, 0);
  EXPECT_TRUE(d.criteria.must_finish);
  const auto r =
      sc::load_scenario(std::string(SHARK_SOURCE_DIR) + "/scenarios/res_stop_test_field.yaml");
  ASSERT_EQ(r.events.size(), 1u);
  EXPECT_EQ(r.events[0].kind, sc::EventKind::ResStop);
  EXPECT_DOUBLE_EQ(r.events[0].t_s, 10.0);
}

TEST(ScenarioConfig, InlineDefaultsAndValues) {
  const auto s = sc::parse_scenario(
      "name: inline\ntrack: {generate: {seed: 9, width_m: 4.0}}\nmission: autocross\n"
      "vehicle: {mass_kg: 250}\nautonomy: {speed: {max_speed_mps: 9.5}}\nseed: 42\n",
      "inline.yaml", ".");
  EXPECT_EQ(s.track.kind, sc::TrackSourceKind::Generate);
  EXPECT_EQ(s.track.generate_seed, 9u);
  EXPECT_DOUBLE_EQ(s.track.generator.width_m, 4.0);
  EXPECT_DOUBLE_EQ(s.track.generator.min_length_m, shark::tracks::GeneratorConfig{}.min_length_m);
  EXPECT_DOUBLE_EQ(s.vehicle.mass_kg, 250.0);
  EXPECT_DOUBLE_EQ(s.vehicle.wheelbase_m, shark::sim::VehicleParams{}.wheelbase_m);
  EXPECT_DOUBLE_EQ(s.autonomy.speed.max_speed_mps, 9.5);
  EXPECT_EQ(s.seed, 42u);
  EXPECT_EQ(s.mission, shark::autonomy::MissionKind::Autocross);
}

TEST(ScenarioConfig, CrossFieldCheck) {
  try {
    sc::parse_scenario("vehicle: {wheelbase_m: 1.5, cg_to_front_m: 1.6}\n", "x.yaml", ".");
    FAIL() << "accepted lf > wheelbase";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("vehicle.cg_to_front_m"), std::string::npos);
  }
}

TEST(ScenarioConfig, SetOverrideWorks) {
  sc::Scenario s;
  sc::apply_override(s, "vehicle.mass_kg=250.5");
  EXPECT_DOUBLE_EQ(s.vehicle.mass_kg, 250.5);
  sc::apply_override(s, "autonomy.pure_pursuit.lookahead_gain_s=0.5");
  EXPECT_DOUBLE_EQ(s.autonomy.pure_pursuit.lookahead_gain_s, 0.5);
  sc::apply_override(s, "mission=trackdrive");
  EXPECT_EQ(s.mission, shark::autonomy::MissionKind::Trackdrive);
  sc::apply_override(s, "track.stock=autocross_a");
  EXPECT_EQ(s.track.stock, "autocross_a");
  sc::apply_override(s, "track.generate.seed=5");
  EXPECT_EQ(s.track.kind, sc::TrackSourceKind::Generate);
  EXPECT_EQ(s.track.generate_seed, 5u);
  sc::apply_override(s, "output.plots=false");
  EXPECT_FALSE(s.output.plots);
  sc::apply_override(s, "seed=77");
  EXPECT_EQ(s.seed, 77u);
  sc::apply_override(s, "events=[{t_s: 3, kind: res_stop}]");
  ASSERT_EQ(s.events.size(), 1u);
  EXPECT_DOUBLE_EQ(s.events[0].t_s, 3.0);
}

TEST(ScenarioConfig, SetOverrideIsStrict) {
  sc::Scenario s;
  const double mass = s.vehicle.mass_kg;
  auto msg = override_error(s, "vehicle.mas_kg=250");
  EXPECT_NE(msg.find("vehicle.mas_kg"), std::string::npos) << msg;
  EXPECT_NE(msg.find("did you mean 'mass_kg'"), std::string::npos) << msg;
  msg = override_error(s, "vehicle.mass_kg=heavy");
  EXPECT_NE(msg.find("wrong type"), std::string::npos) << msg;
  msg = override_error(s, "vehicle.mass_kg=-5");
  EXPECT_NE(msg.find("out of range"), std::string::npos) << msg;
  EXPECT_NE(msg.find("--set vehicle.mass_kg=-5"), std::string::npos) << msg;
  msg = override_error(s, "vehicle.mass_kg");
  EXPECT_NE(msg.find("KEY=VALUE"), std::string::npos) << msg;
  msg = override_error(s, "vehicle=3");
  EXPECT_NE(msg.find("expected a mapping"), std::string::npos) << msg;
  msg = override_error(s, "seed=-1");
  EXPECT_NE(msg.find("out of range"), std::string::npos) << msg;
  msg = override_error(s, "track.file=/no/such/file.yaml");
  EXPECT_NE(msg.find("not found"), std::string::npos) << msg;
  // A failed override leaves the scenario as it was.
  EXPECT_DOUBLE_EQ(s.vehicle.mass_kg, mass);
  EXPECT_EQ(s.track.kind, sc::TrackSourceKind::Stock);
}

TEST(ScenarioConfig, ResolvedYamlReloadsToTheSameScenario) {
  sc::Scenario s = sc::load_scenario(kDir + "../../../scenarios/res_stop_test_field.yaml");
  // Values that do not print short, to catch any precision loss.
  sc::apply_override(s, "vehicle.mass_kg=231.123456789012345");
  sc::apply_override(s, "world.dt_s=0.0005");
  sc::apply_override(s, "sensor.position_noise_m=0.1");
  sc::apply_override(s, "autonomy.mission.ready_wait_s=4.9");
  s.vehicle.yaw_inertia_kgm2 = 1.0 / 3.0 * 330.0;
  const std::string text = sc::write_scenario(s);
  const sc::Scenario back = sc::parse_scenario(text, "resolved.yaml", ".");
  EXPECT_EQ(sc::write_scenario(back), text);
  EXPECT_EQ(back.name, s.name);
  EXPECT_EQ(back.vehicle.mass_kg, s.vehicle.mass_kg);
  EXPECT_EQ(back.vehicle.yaw_inertia_kgm2, s.vehicle.yaw_inertia_kgm2);
  EXPECT_EQ(back.world.dt_s, s.world.dt_s);
  EXPECT_EQ(back.sensor.position_noise_m, s.sensor.position_noise_m);
  EXPECT_EQ(back.autonomy.mission.ready_wait_s, s.autonomy.mission.ready_wait_s);
  EXPECT_EQ(back.mission, s.mission);
  ASSERT_EQ(back.events.size(), s.events.size());
  EXPECT_EQ(back.events[0].t_s, s.events[0].t_s);
  EXPECT_EQ(back.track.stock, s.track.stock);
  // Every key of every table is written (spot checks of each section).
  for (const char* key : {"vehicle:", "mass_kg:", "world:", "dt_s:", "sensor:", "fov_rad:",
                          "autonomy:", "pure_pursuit:", "speed:", "planner:", "criteria:",
                          "scoring:", "output:", "events:", "res_go_time_s:"})
    EXPECT_NE(text.find(key), std::string::npos) << key;
}

TEST(ScenarioConfig, GeneratedAndFileSourcesRoundTrip) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / "shark_scen_config_test";
  fs::create_directories(dir);
  { std::ofstream(dir / "loop.yaml") << "placeholder: the loader only checks it exists\n"; }
  {
    std::ofstream(dir / "scen.yaml") << "name: rel\nmission: autocross\ntrack: {file: loop.yaml}\n";
  }
  const auto s = sc::load_scenario((dir / "scen.yaml").string());
  EXPECT_EQ(s.track.kind, sc::TrackSourceKind::File);
  EXPECT_EQ(fs::path(s.track.file), fs::absolute(dir / "loop.yaml").lexically_normal());
  // The resolved file path is absolute, so resolved.yaml loads from anywhere.
  const auto back = sc::parse_scenario(sc::write_scenario(s), "resolved.yaml", "/");
  EXPECT_EQ(back.track.file, s.track.file);

  sc::Scenario g;
  sc::apply_override(g, "track.generate.seed=123");
  sc::apply_override(g, "track.generate.rules.max_straight_m=70");
  const auto gb = sc::parse_scenario(sc::write_scenario(g), "resolved.yaml", ".");
  EXPECT_EQ(gb.track.kind, sc::TrackSourceKind::Generate);
  EXPECT_EQ(gb.track.generate_seed, 123u);
  EXPECT_EQ(gb.track.generator.rules.max_straight_m, 70.0);
  fs::remove_all(dir);
}
