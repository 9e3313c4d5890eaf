// The issue-3 scenario sections (sensors with presets and faults, scene,
// autonomy.localization, localization_checks, expect): strict loading with
// file/line/key errors, presets applied before the fields whatever their
// order, --set, and resolved.yaml reloading to the same scenario.
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <string>

#include "scenarios/config_io.h"

namespace sc = shark::scenarios;
using shark::sim::FaultKind;

namespace {

std::string parse_error(const std::string& yaml) {
  try {
    sc::parse_scenario(yaml, "inline.yaml", ".");
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  ADD_FAILURE() << "parsed without error:\n" << yaml;
  return "";
}

void expect_has(const std::string& msg, const std::string& part) {
  EXPECT_NE(msg.find(part), std::string::npos) << "no '" << part << "' in: " << msg;
}

}  // namespace

TEST(SensorsConfig, FaultsAndPresetsLoad) {
  const auto s = sc::parse_scenario(R"(
sensors:
  lidar:
    channels: 24            # before the preset in the file, applied after it
    preset: hdl32
    mount: {x: 1.2, z: 0.9}
    faults:
      - {kind: off, start_s: 12.0}
      - {kind: noise_scaled, start_s: 1.0, end_s: 2.0, factor: 3.0}
  gnss:
    pos_noise_m: 0.5
    preset: standard
    faults:
      - {kind: jump, start_s: 5.0, end_s: 6.0, jump_east_m: 5.0}
  imu:
    rate_hz: 100.0
    faults: [{kind: frozen, start_s: 3.0, end_s: 4.0}]
scene:
  ground: {slope_x: 0.02, undulation_amplitude_m: 0.05}
  boxes: [{x: 10.0, y: 5.0, length_m: 2.0}]
autonomy:
  localization:
    mode: ground_truth
    lidar_odometry: {method: ndt}
localization_checks:
  - {name: a, from_s: 1.0, to_s: 3.0, max_rmse_m: 0.2}
expect: {gnss_gate_rejections_min: 1, imu_frozen_detected: true}
)",
                                    "inline.yaml", ".");
  const auto& l = s.sensors.lidar;
  EXPECT_EQ(l.preset, "hdl32");
  EXPECT_EQ(l.config.channels, 24);  // the field wins over the preset
  EXPECT_NEAR(l.config.min_elevation_rad, -30.67 * M_PI / 180.0, 1e-3);  // from the preset
  EXPECT_DOUBLE_EQ(l.config.mount.x_m, 1.2);
  EXPECT_DOUBLE_EQ(l.config.mount.z_m, 0.9);
  ASSERT_EQ(l.config.faults.windows.size(), 2u);
  EXPECT_EQ(l.config.faults.windows[0].kind, FaultKind::Off);
  EXPECT_TRUE(std::isinf(l.config.faults.windows[0].end_s));  // stays
  EXPECT_DOUBLE_EQ(l.config.faults.windows[1].factor, 3.0);
  EXPECT_EQ(s.sensors.gnss_preset, "standard");
  EXPECT_DOUBLE_EQ(s.sensors.suite.gnss.pos_noise_m, 0.5);  // field after preset
  EXPECT_FALSE(s.sensors.suite.gnss.dual_antenna_heading);  // from "standard"
  ASSERT_EQ(s.sensors.suite.gnss.faults.windows.size(), 1u);
  EXPECT_DOUBLE_EQ(s.sensors.suite.gnss.faults.windows[0].jump_east_m, 5.0);
  EXPECT_EQ(s.sensors.suite.imu.faults.windows[0].kind, FaultKind::Frozen);
  EXPECT_DOUBLE_EQ(s.scene.ground.slope_x, 0.02);
  ASSERT_EQ(s.scene.boxes.size(), 1u);
  EXPECT_DOUBLE_EQ(s.scene.boxes[0].length_m, 2.0);
  EXPECT_EQ(s.autonomy.localization.mode, shark::autonomy::LocalizationMode::GroundTruth);
  EXPECT_EQ(s.autonomy.localization.lidar_odometry.method,
            shark::autonomy::RegistrationMethod::Ndt);
  ASSERT_EQ(s.localization_checks.size(), 1u);
  EXPECT_EQ(s.localization_checks[0].name, "a");
  EXPECT_EQ(s.expect.gnss_gate_rejections_min, 1);
  EXPECT_TRUE(s.expect.imu_frozen_detected);
}

TEST(SensorsConfig, UnknownFaultKindNamesFileLineKey) {
  const std::string msg = parse_error(R"(sensors:
  gnss:
    faults:
      - {kind: offf, start_s: 1.0}
)");
  expect_has(msg, "inline.yaml:4:");
  expect_has(msg, "sensors.gnss.faults[0].kind");
  expect_has(msg, "unknown value 'offf'");
  expect_has(msg, "did you mean 'off'");
}

TEST(SensorsConfig, StrictFaultChecks) {
  expect_has(parse_error("sensors: {imu: {faults: [{kind: jump, start_s: 1.0}]}}"),
             "'jump' applies to the GNSS only");
  expect_has(parse_error("sensors: {gnss: {faults: [{kind: off, start_s: 5.0, end_s: 2.0}]}}"),
             "sensors.gnss.faults[0].end_s: must be greater than start_s");
  expect_has(parse_error("sensors: {gnss: {faults: [{start_s: 5.0}]}}"), "a fault needs 'kind'");
  expect_has(parse_error("sensors: {gnss: {faults: [{kind: off, strat_s: 5.0}]}}"),
             "did you mean 'start_s'");
  expect_has(parse_error("sensors: {wheels: {faults: [{kind: rate_reduced, start_s: 0.0, "
                         "factor: 0.5}]}}"),
             "rate_reduced needs factor >= 1");
  expect_has(parse_error("sensors: {lidar: {preset: vlp17}}"), "unknown LiDAR preset 'vlp17'");
  expect_has(parse_error("sensors: {gnss: {preset: rtkk}}"), "did you mean 'rtk'");
  expect_has(parse_error("sensors: {lidar: {channels: 4, elevations: [0.1, 0.2]}}"),
             "sensors.lidar.elevations: needs one angle per channel");
  expect_has(parse_error("autonomy: {localization: {mode: kalman}}"), "autonomy.localization.mode");
  expect_has(parse_error("autonomy: {localization: {lidar_odometry: {method: loam}}}"),
             "one of: icp, gicp, ndt");
  expect_has(parse_error("localization_checks: [{from_s: 1.0}]"), "needs 'name'");
  expect_has(parse_error("localization_checks: [{name: a, from_s: 3.0, to_s: 1.0}]"),
             "must be greater than from_s");
  expect_has(parse_error("expect: {imu_frozen_detectd: true}"),
             "did you mean 'imu_frozen_detected'");
  expect_has(parse_error("scene: {boxes: [{x: 1.0, hight_m: 2.0}]}"), "scene.boxes[0].hight_m");
}

TEST(SensorsConfig, SetWorksOnTheNewSections) {
  sc::Scenario s = sc::parse_scenario("name: x\n", "inline.yaml", ".");
  sc::apply_override(s, "sensors.lidar.enabled=false");
  sc::apply_override(s, "sensors.gnss.faults=[{kind: off, start_s: 10.0, end_s: 20.0}]");
  sc::apply_override(s, "autonomy.localization.mode=ground_truth");
  sc::apply_override(s, "autonomy.localization.ekf.gate_probability=0.99");
  sc::apply_override(s, "sensors.lidar.mount.yaw=0.1");
  EXPECT_FALSE(s.sensors.lidar.enabled);
  ASSERT_EQ(s.sensors.suite.gnss.faults.windows.size(), 1u);
  EXPECT_DOUBLE_EQ(s.sensors.suite.gnss.faults.windows[0].end_s, 20.0);
  EXPECT_EQ(s.autonomy.localization.mode, shark::autonomy::LocalizationMode::GroundTruth);
  EXPECT_DOUBLE_EQ(s.autonomy.localization.ekf.gate_probability, 0.99);
  EXPECT_DOUBLE_EQ(s.sensors.lidar.config.mount.yaw_rad, 0.1);
  EXPECT_THROW(sc::apply_override(s, "sensors.gnss.faults=[{kind: bogus, start_s: 1.0}]"),
               std::runtime_error);
  EXPECT_EQ(s.sensors.suite.gnss.faults.windows.size(), 1u);  // a failed --set changes nothing
}

TEST(SensorsConfig, ResolvedYamlRoundTripsEveryNewField) {
  sc::Scenario s = sc::parse_scenario(R"(
sensors:
  lidar: {preset: os64, elevations: [], faults: [{kind: delayed, start_s: 1.0, delay_s: 0.25}]}
  gnss: {preset: rtk, faults: [{kind: jump, start_s: 5.0, end_s: 6.0, jump_north_m: -2.5}]}
  steering: {noise_rad: 0.002}
scene: {boxes: [{x: 1.0, y: 2.0, yaw: 0.3}], cone_reflectivity: 0.55}
localization_checks: [{name: w, from_s: 2.0, to_s: null, max_rmse_m: 0.15}]
expect: {gnss_gate_rejections_max: 4, lidar_timeout_detected: true}
calibration: as_configured
)",
                                      "inline.yaml", ".");
  const std::string text = sc::write_scenario(s);
  const sc::Scenario back = sc::parse_scenario(text, "resolved.yaml", ".");
  EXPECT_EQ(sc::write_scenario(back), text);
  EXPECT_EQ(back.sensors.lidar.preset, "os64");
  EXPECT_EQ(back.sensors.lidar.config.channels, s.sensors.lidar.config.channels);
  EXPECT_EQ(back.sensors.lidar.config.faults.windows[0].delay_s, 0.25);
  EXPECT_TRUE(std::isinf(back.sensors.lidar.config.faults.windows[0].end_s));
  EXPECT_EQ(back.sensors.suite.gnss.faults.windows[0].jump_north_m, -2.5);
  EXPECT_TRUE(std::isinf(back.localization_checks[0].to_s));
  EXPECT_EQ(back.calibration, sc::Calibration::AsConfigured);
  EXPECT_EQ(back.expect.gnss_gate_rejections_max, 4);
  for (const char* key :
       {"sensors:", "lidar:", "azimuth_resolution_rad:", "gnss:", "imu:", "wheels:", "steering:",
        "scene:", "ground:", "localization:", "lidar_odometry:", "use_gnss:", "datum_lat_deg:",
        "localization_checks:", "expect:", "calibration:", "nees_sample_interval_s:"})
    EXPECT_NE(text.find(key), std::string::npos) << key;
}
