// Track files: round trips, strict errors, and every real file in ../shared/tracks.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "tracks/formats.h"
#include "tracks/stock.h"

using namespace shark::tracks;
namespace fs = std::filesystem;

namespace {

void expect_same_cones(const Track& a, const Track& b, const std::string& what) {
  for (ConeRole r : {ConeRole::Left, ConeRole::Right, ConeRole::SmallOrange, ConeRole::BigOrange}) {
    const auto pa = a.boundary(r), pb = b.boundary(r);
    ASSERT_EQ(pa.size(), pb.size()) << what << " " << to_string(r);
    for (std::size_t i = 0; i < pa.size(); ++i) EXPECT_LT((pa[i] - pb[i]).norm(), 1e-9) << what;
  }
}

std::string expect_error(const std::string& path) {
  try {
    load_track(path);
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  ADD_FAILURE() << path << " was accepted";
  return "";
}

std::string data(const char* name) { return std::string(SHARK_TEST_DATA) + "/tracks/" + name; }

}  // namespace

TEST(Formats, SharkYamlRoundTripIsExact) {
  for (const auto& n : stock_track_names()) {
    const Track t = stock_track(n, ColorScheme::FSG);
    const std::string text = write_shark_yaml(t);
    const Track u = parse_shark_yaml(text, n + ".yaml");
    expect_same_cones(t, u, n);
    EXPECT_EQ(u.name, t.name);
    EXPECT_EQ(u.kind, t.kind);
    EXPECT_EQ(u.scheme, t.scheme);
    EXPECT_EQ(u.centerline_closed, t.centerline_closed);
    ASSERT_EQ(u.centerline.size(), t.centerline.size());
    for (std::size_t i = 0; i < t.centerline.size(); ++i) {
      EXPECT_EQ(u.centerline[i].x_m, t.centerline[i].x_m);
      EXPECT_EQ(u.centerline[i].curvature_1pm, t.centerline[i].curvature_1pm);
      EXPECT_EQ(u.centerline[i].width_right_m, t.centerline[i].width_right_m);
    }
    EXPECT_EQ(u.start.yaw_rad, t.start.yaw_rad);
    EXPECT_EQ(u.start_finish.a, t.start_finish.a);
    EXPECT_EQ(u.sectors.size(), t.sectors.size());
    EXPECT_EQ(u.stop_zone_m, t.stop_zone_m);
    EXPECT_EQ(u.origin.lon_deg, t.origin.lon_deg);
    EXPECT_EQ(write_shark_yaml(u), text);  // bytes too
  }
}

TEST(Formats, EufsCsvRoundTrip) {
  for (const auto& n : stock_track_names()) {
    const Track t = stock_track(n);
    const Track u = parse_eufs_csv(write_eufs_csv(t), n + ".csv");
    expect_same_cones(t, u, n);
    EXPECT_NEAR(u.start.x_m, t.start.x_m, 1e-9);
    EXPECT_NEAR(u.start.yaw_rad, t.start.yaw_rad, 1e-9);
    EXPECT_EQ(u.kind, t.kind) << n;  // named like the stock track, so kind is inferred
    EXPECT_FALSE(u.centerline.empty());
  }
}

TEST(Formats, PacSimRoundTrip) {
  for (const auto& n : stock_track_names()) {
    const Track t = stock_track(n);
    const Track u = parse_pacsim_yaml(write_pacsim_yaml(t), n + ".yaml");
    expect_same_cones(t, u, n);
    EXPECT_EQ(u.kind, t.kind) << n;
    EXPECT_EQ(u.centerline_closed, t.centerline_closed);
    EXPECT_LT((u.start_finish.a - t.start_finish.a).norm(), 1e-9) << n;
    EXPECT_EQ(u.sectors.size(), t.sectors.size()) << n;
    EXPECT_NEAR(u.start.yaw_rad, t.start.yaw_rad, 1e-12);
  }
}

TEST(Formats, DerivedCenterlineMatchesTheStockOne) {
  // Cones only (EUFS) -> derived centerline close to the analytic one.
  const Track t = stock_track("autocross_b");
  const Track u = parse_eufs_csv(write_eufs_csv(t), "autocross_b.csv");
  EXPECT_NEAR(u.length_m(), t.length_m(), 0.02 * t.length_m());
  double worst = 0.0;
  for (std::size_t i = 0; i < u.centerline.size(); i += 5) {
    const auto& p = u.centerline[i];
    worst = std::max(
        worst, std::abs(project(t.centerline, true, Eigen::Vector2d(p.x_m, p.y_m)).lateral_m));
    EXPECT_NEAR(p.width_left_m + p.width_right_m, 3.5, 0.35);
  }
  EXPECT_LT(worst, 0.15);  // measured 0.10 m; 0.33 m at the 7 m hairpins between the polygons
}

// From cones alone the centerline lies between the boundaries as curves
// through the cones: on every stock loop (cones on smooth boundaries either
// side of an analytic centerline) the derived line stays within a few cm of
// the analytic one on average (measured: test field 0.013 m, worst 0.063;
// autocross A/B/C 0.014/0.019/0.013, worst 0.10). Between the polygons it
// lay 0.167 m inside the test field's circle (each chord a sagitta inside
// its bend) and 0.06-0.09 m off on A-C, worst 0.34 m.
TEST(Formats, DerivedCenterlineFollowsTheBendsOfTheStockLoops) {
  for (const char* n : {"test_field", "autocross_a", "autocross_b", "autocross_c"}) {
    const Track t = stock_track(n);
    const Track u = parse_eufs_csv(write_eufs_csv(t), std::string(n) + ".csv");
    double sum = 0.0, worst = 0.0;
    for (const auto& p : u.centerline) {
      const double e =
          std::abs(project(t.centerline, true, Eigen::Vector2d(p.x_m, p.y_m)).lateral_m);
      sum += e;
      worst = std::max(worst, e);
    }
    const double mean = sum / static_cast<double>(u.centerline.size());
    EXPECT_LT(mean, 0.03) << n;
    EXPECT_LT(worst, 0.15) << n;
  }
}

TEST(Formats, HandWrittenFileWithoutCenterline) {
  const Track t = load_track(data("good_minimal.yaml"));
  EXPECT_EQ(t.name, "circle");
  EXPECT_EQ(t.scheme, ColorScheme::FSG);
  EXPECT_TRUE(t.centerline_closed);
  EXPECT_NEAR(t.length_m(), 2 * M_PI * 25, 2.0);
  const auto pr = project(t.centerline, true, Eigen::Vector2d(0, 25 - 1.75));
  EXPECT_GT(pr.lateral_m, 0.0);  // left cones on the left
}

TEST(Formats, StrictErrorsNameFileLineAndKey) {
  std::string e = expect_error(data("bad_unknown_key.yaml"));
  EXPECT_NE(e.find("bad_unknown_key.yaml:5:"), std::string::npos) << e;
  EXPECT_NE(e.find("'colour'"), std::string::npos) << e;
  e = expect_error(data("bad_wrong_type.yaml"));
  EXPECT_NE(e.find("bad_wrong_type.yaml:3:"), std::string::npos) << e;
  EXPECT_NE(e.find("start.y_m"), std::string::npos) << e;
  e = expect_error(data("bad_role.yaml"));
  EXPECT_NE(e.find(":4:"), std::string::npos) << e;
  EXPECT_NE(e.find("purple"), std::string::npos) << e;
  e = expect_error(data("bad_tag.csv"));
  EXPECT_NE(e.find("bad_tag.csv:3:"), std::string::npos) << e;
  EXPECT_NE(e.find("green"), std::string::npos) << e;
  e = expect_error(data("bad_number.csv"));
  EXPECT_NE(e.find("bad_number.csv:3:"), std::string::npos) << e;
  e = expect_error(data("does_not_exist.yaml"));
  EXPECT_NE(e.find("does_not_exist.yaml"), std::string::npos) << e;
}

TEST(Formats, JsonHasConesAndCenterline) {
  const Track t = stock_track("test_field");
  const YAML::Node j = YAML::Load(track_to_json(t));  // JSON is YAML
  EXPECT_EQ(j["name"].as<std::string>(), "test_field");
  EXPECT_EQ(j["cones"].size(), t.cones.size());
  EXPECT_EQ(j["cones"][0]["color"].as<std::string>(), "red");
  EXPECT_EQ(j["centerline"]["x"].size(), t.centerline.size());
  EXPECT_EQ(j["start_finish"].size(), 2u);
}

// Every real file from the other simulators.
TEST(Formats, ReadsEveryEufsFile) {
  int files = 0;
  for (const auto& e : fs::directory_iterator(std::string(SHARK_SHARED_DIR) + "/tracks/eufs")) {
    if (e.path().extension() != ".csv") continue;
    ++files;
    std::ifstream in(e.path());
    std::string line;
    std::size_t expected = 0;
    while (std::getline(in, line)) {
      const std::string tag = line.substr(0, line.find(','));
      expected += tag == "blue" || tag == "yellow" || tag == "orange" || tag == "big_orange";
    }
    const Track t = load_track(e.path().string());
    const std::string name = e.path().filename().string();
    EXPECT_EQ(t.cones.size(), expected) << name;
    ASSERT_GT(t.centerline.size(), 50u) << name;
    const bool loop = name != "acceleration.csv" && name != "skidpad.csv";
    EXPECT_EQ(t.centerline_closed, loop) << name;
    EXPECT_EQ(t.kind == TrackKind::Loop, loop) << name;
    if (name == "skidpad.csv") {
      EXPECT_EQ(t.kind, TrackKind::Skidpad);
    }
    if (name == "acceleration.csv") {
      EXPECT_EQ(t.kind, TrackKind::Acceleration);
    }
    EXPECT_EQ(t.scheme, ColorScheme::FSG);
    // The car faces along the path (left cones on its left).
    const auto st =
        project(t.centerline, t.centerline_closed, Eigen::Vector2d(t.start.x_m, t.start.y_m));
    EXPECT_GT(std::cos(t.start.yaw_rad - st.heading_rad), 0.5) << name;
    EXPECT_GT(t.length_m(), 60.0) << name;
    EXPECT_LT(t.length_m(), 1000.0) << name;
    for (const auto& p : t.centerline) {
      EXPECT_GT(p.width_left_m, 0.5) << name << " s=" << p.s_m;
      EXPECT_GT(p.width_right_m, 0.5) << name << " s=" << p.s_m;
      EXPECT_LT(p.width_left_m + p.width_right_m, 8.0) << name << " s=" << p.s_m;
    }
  }
  EXPECT_EQ(files, 4);
}

TEST(Formats, ReadsEveryPacSimFile) {
  int files = 0;
  for (const auto& e : fs::directory_iterator(std::string(SHARK_SHARED_DIR) + "/tracks/pacsim")) {
    if (e.path().extension() != ".yaml") continue;
    ++files;
    const YAML::Node tr = YAML::LoadFile(e.path().string())["track"];
    std::size_t expected = 0;
    for (const char* list : {"left", "right", "unknown"})
      for (const auto& c : tr[list]) {
        const std::string cls = c["class"].as<std::string>();
        expected += cls != "invisible" && cls != "timekeeping";
      }
    const Track t = load_track(e.path().string());
    const std::string name = e.path().filename().string();
    EXPECT_EQ(t.cones.size(), expected) << name;
    const bool loop = tr["lanesFirstWithLastConnected"].as<bool>();
    EXPECT_EQ(t.centerline_closed, loop) << name;
    ASSERT_GT(t.centerline.size(), 50u) << name;
    // Gates from time_keeping pairs (invisible ones included).
    EXPECT_EQ(1 + t.sectors.size(), tr["time_keeping"].size() / 2) << name;
    if (name == "FSO20.yaml") {
      EXPECT_EQ(t.kind, TrackKind::Loop);
      EXPECT_GT(t.length_m(), 200.0);
      EXPECT_LT(t.length_m(), 500.0);
    }
    if (name == "skidpad.yaml") {
      EXPECT_EQ(t.kind, TrackKind::Skidpad);
      EXPECT_NEAR(t.length_m(), 4 * 2 * M_PI * 9.125 + 20.0 + 19.68, 3.0);
    }
    if (name == "acceleration.yaml") {
      EXPECT_EQ(t.kind, TrackKind::Acceleration);
      EXPECT_NEAR(t.start_finish.a.x(), 75.0, 1e-9);  // the finish pair
    }
    for (const auto& p : t.centerline) EXPECT_LT(p.width_left_m + p.width_right_m, 8.0) << name;
  }
  EXPECT_EQ(files, 3);
}
