// The ground homography (paper eq. 10-11) on a pinhole camera built here by
// hand: four pairs give the exact map, more give a least-squares fit, the
// lens distortion is undone first, the file round-trips and the strict
// reader refuses what it should.
#include "autonomy/perception/vision/ground_homography.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>

#include "common/rng.h"

namespace a = shark::autonomy;

namespace {

// The default camera of render/camera.h: 640 x 480, fx = fy = 457 px, 0.2 m
// behind the CoG, 1.15 m up, pitched 4 deg down.
struct Pinhole {
  a::HomographyCamera cam;
  double pitch = 0.06981317007977318;
  Pinhole() {
    cam.fx_px = cam.fy_px = 457.0;
    cam.cx_px = 319.5;
    cam.cy_px = 239.5;
  }
  // Body point -> pixel (with the distortion of cam).
  Eigen::Vector2d project(const Eigen::Vector3d& pb) const {
    const Eigen::Matrix3d r = (Eigen::AngleAxisd(cam.yaw_rad, Eigen::Vector3d::UnitZ()) *
                               Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()))
                                  .toRotationMatrix();
    const Eigen::Vector3d ps = r.transpose() * (pb - Eigen::Vector3d(cam.x_m, cam.y_m, cam.z_m));
    const double x = -ps.y() / ps.x(), y = -ps.z() / ps.x();  // optical x right, y down
    const double r2 = x * x + y * y, rad = 1.0 + cam.k1 * r2 + cam.k2 * r2 * r2;
    const double xd = x * rad + 2.0 * cam.p1 * x * y + cam.p2 * (r2 + 2.0 * x * x);
    const double yd = y * rad + cam.p1 * (r2 + 2.0 * y * y) + 2.0 * cam.p2 * x * y;
    return {cam.fx_px * xd + cam.cx_px, cam.fy_px * yd + cam.cy_px};
  }
  a::GroundPointPair pair(double x, double y) const {
    const Eigen::Vector2d uv = project({x, y, 0.0});
    return {uv.x(), uv.y(), x, y};
  }
};

std::vector<a::GroundPointPair> four(const Pinhole& p) {
  return {p.pair(5.0, 2.0), p.pair(5.0, -2.0), p.pair(15.0, 2.0), p.pair(15.0, -2.0)};
}

std::string tmp_path(const std::string& name) { return ::testing::TempDir() + "/" + name; }

void write_file(const std::string& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
}

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

std::string load_error(const std::string& text) {
  const std::string p = tmp_path("bad_homography.yaml");
  write_file(p, text);
  try {
    a::GroundHomography::load(p);
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  ADD_FAILURE() << "loaded without error:\n" << text;
  return "";
}

void replace(std::string& s, const std::string& from, const std::string& to) {
  const auto at = s.find(from);
  ASSERT_NE(at, std::string::npos) << from;
  s.replace(at, from.size(), to);
}

}  // namespace

TEST(GroundHomography, FourPointsMapOtherGroundPointsBack) {
  const Pinhole p;
  const a::GroundHomography h = a::GroundHomography::fit(four(p), p.cam);
  for (double x : {3.0, 6.5, 10.0, 14.0, 20.0, 30.0})
    for (double y : {-4.0, -1.0, 0.0, 2.5, 5.0}) {
      const Eigen::Vector2d uv = p.project({x, y, 0.0});
      const auto g = h.image_to_ground(uv.x(), uv.y());
      ASSERT_TRUE(g);
      // Float inputs to cv::getPerspectiveTransform: ~1e-5 px.
      EXPECT_NEAR(g->x(), x, 2e-4 * x) << x << ", " << y;
      EXPECT_NEAR(g->y(), y, 2e-4 * x) << x << ", " << y;
      const auto back = h.ground_to_image(x, y);
      ASSERT_TRUE(back);
      EXPECT_NEAR(back->x(), uv.x(), 1e-3);
      EXPECT_NEAR(back->y(), uv.y(), 1e-3);
    }
  // The paper's A (row vectors, eq. 10) is H transposed.
  const Eigen::Vector2d uv = p.project({8.0, 1.0, 0.0});
  const Eigen::RowVector3d xw = Eigen::RowVector3d(uv.x(), uv.y(), 1.0) * h.paper_matrix();
  EXPECT_NEAR(xw.x() / xw.z(), 8.0, 2e-3);
  EXPECT_NEAR(xw.y() / xw.z(), 1.0, 2e-3);
}

TEST(GroundHomography, AboveTheHorizonIsNothing) {
  const Pinhole p;
  const a::GroundHomography h = a::GroundHomography::fit(four(p), p.cam);
  // The horizon row: v = cy - fy tan(pitch) = 207.6 px.
  const double horizon = 239.5 - 457.0 * std::tan(p.pitch);
  EXPECT_FALSE(h.image_to_ground(320.0, horizon - 2.0));
  EXPECT_FALSE(h.image_to_ground(100.0, 0.0));
  EXPECT_TRUE(h.image_to_ground(320.0, horizon + 2.0));
  EXPECT_FALSE(h.image_to_ground(std::nan(""), 400.0));
  EXPECT_FALSE(h.ground_to_image(-5.0, 0.0));  // behind the camera
}

TEST(GroundHomography, JacobianMatchesTheMap) {
  const Pinhole p;
  const a::GroundHomography h = a::GroundHomography::fit(four(p), p.cam);
  const Eigen::Vector2d uv = p.project({10.0, 1.5, 0.0});
  const auto j = h.jacobian(uv.x(), uv.y());
  ASSERT_TRUE(j);
  // One pixel down at 10 m moves the point ~ d^2 / (fy h) = 0.19 m nearer.
  EXPECT_NEAR((*j)(0, 1), -100.0 / (457.0 * 1.15), 0.03);
  const auto g0 = h.image_to_ground(uv.x(), uv.y());
  const auto g1 = h.image_to_ground(uv.x() + 0.1, uv.y() - 0.1);
  ASSERT_TRUE(g0 && g1);
  const Eigen::Vector2d lin = *g0 + *j * Eigen::Vector2d(0.1, -0.1);
  EXPECT_NEAR((lin - *g1).norm(), 0.0, 1e-4);
}

TEST(GroundHomography, LeastSquaresFromManyNoisyPoints) {
  const Pinhole p;
  shark::Rng rng(7);
  std::vector<a::GroundPointPair> pairs;
  for (double x : {4.0, 7.0, 10.0, 13.0, 16.0})
    for (double y : {-3.0, 0.0, 3.0}) {
      a::GroundPointPair q = p.pair(x, y);
      q.u_px += 0.1 * rng.normal();
      q.v_px += 0.1 * rng.normal();
      pairs.push_back(q);
    }
  const a::GroundHomography h = a::GroundHomography::fit(pairs, p.cam);
  const Eigen::Vector2d uv = p.project({10.0, -1.0, 0.0});
  const auto g = h.image_to_ground(uv.x(), uv.y());
  ASSERT_TRUE(g);
  // 0.1 px noise at 10 m is ~2 cm per point; 15 points average it down.
  EXPECT_NEAR(g->x(), 10.0, 0.05);
  EXPECT_NEAR(g->y(), -1.0, 0.02);
}

TEST(GroundHomography, DistortedPixelsAreUndistortedFirst) {
  Pinhole p;
  p.cam.k1 = -0.12;
  p.cam.k2 = 0.02;
  p.cam.p1 = 0.001;
  p.cam.p2 = -0.0005;
  const a::GroundHomography h = a::GroundHomography::fit(four(p), p.cam);
  for (const auto& [x, y] : {std::pair{4.0, 3.0}, {9.0, -2.5}, {12.0, 4.0}, {20.0, 0.0}}) {
    const Eigen::Vector2d uv = p.project({x, y, 0.0});
    const auto g = h.image_to_ground(uv.x(), uv.y());
    ASSERT_TRUE(g);
    EXPECT_NEAR(g->x(), x, 1e-3 * x);
    EXPECT_NEAR(g->y(), y, 1e-3 * x);
    const auto back = h.ground_to_image(x, y);
    ASSERT_TRUE(back);
    EXPECT_NEAR((*back - uv).norm(), 0.0, 1e-2);
  }
  // The same pixels through a homography that ignores the lens land elsewhere.
  a::HomographyCamera plain = p.cam;
  plain.k1 = plain.k2 = plain.p1 = plain.p2 = 0.0;
  const a::GroundHomography wrong = a::GroundHomography::fit(four(p), plain);
  const Eigen::Vector2d uv = p.project({4.0, 3.0, 0.0});
  EXPECT_GT((*wrong.image_to_ground(uv.x(), uv.y()) - Eigen::Vector2d(4.0, 3.0)).norm(), 0.05);
}

TEST(GroundHomography, BadPointsAreRefused) {
  const Pinhole p;
  auto pairs = four(p);
  EXPECT_THROW(a::GroundHomography::fit({pairs[0], pairs[1], pairs[2]}, p.cam),
               std::invalid_argument);
  // Three ground points on one line (x = 5, 10, 15 on y = 2).
  const std::vector<a::GroundPointPair> line = {p.pair(5.0, 2.0), p.pair(10.0, 2.0),
                                                p.pair(15.0, 2.0), p.pair(15.0, -2.0)};
  EXPECT_THROW(a::GroundHomography::fit(line, p.cam), std::invalid_argument);
  pairs[2].u_px = std::nan("");
  EXPECT_THROW(a::GroundHomography::fit(pairs, p.cam), std::invalid_argument);
  EXPECT_THROW(a::GroundHomography(Eigen::Matrix3d::Zero(), p.cam), std::invalid_argument);
}

TEST(GroundHomography, FileRoundTrip) {
  Pinhole p;
  p.cam.k1 = -0.05;
  const a::GroundHomography h = a::GroundHomography::fit(four(p), p.cam, "test: 4 points");
  const std::string path = tmp_path("homography.yaml");
  h.save(path);
  const a::GroundHomography r = a::GroundHomography::load(path);
  EXPECT_EQ(r.matrix(), h.matrix());  // %.17g: bit for bit
  EXPECT_EQ(r.camera().width_px, 640);
  EXPECT_EQ(r.camera().k1, -0.05);
  EXPECT_EQ(r.camera().z_m, 1.15);
  EXPECT_EQ(r.source(), "test: 4 points");
  ASSERT_EQ(r.pairs().size(), 4u);
  EXPECT_EQ(r.pairs()[3].u_px, h.pairs()[3].u_px);
  EXPECT_EQ(r.pairs()[3].y_m, -2.0);
  // Saved again: the same bytes.
  const std::string path2 = tmp_path("homography2.yaml");
  r.save(path2);
  EXPECT_EQ(read_file(path), read_file(path2));
}

TEST(GroundHomography, StrictReader) {
  const Pinhole p;
  const std::string path = tmp_path("good.yaml");
  a::GroundHomography::fit(four(p), p.cam).save(path);
  const std::string good = read_file(path);

  EXPECT_NE(load_error("homography: [1, 2]\n").find("%YAML:1.0"), std::string::npos);
  {
    std::string s = good;
    replace(s, "fx_px:", "fx_pix:");
    const std::string e = load_error(s);
    EXPECT_NE(e.find("fx_pix: unknown key"), std::string::npos) << e;
  }
  {
    std::string s = good;
    replace(s, "k2: ", "k2: 0.0\nk1: ");
    const std::string e = load_error(s);
    EXPECT_NE(e.find("k1: given twice"), std::string::npos) << e;
  }
  {
    std::string s = good;
    replace(s, "cy_px: ", "cy: ");
    const std::string e = load_error(s);
    EXPECT_NE(e.find("cy"), std::string::npos) << e;
  }
  {
    std::string s = good;
    replace(s, "image_width_px: 640", "image_width_px: 640.5");
    const std::string e = load_error(s);
    EXPECT_NE(e.find("image_width_px: wrong type: expected an integer"), std::string::npos) << e;
  }
  {
    std::string s = good;
    replace(s, "fx_px: 457.0", "fx_px: \"abc\"");
    const std::string e = load_error(s);
    EXPECT_NE(e.find("fx_px: wrong type: expected a number"), std::string::npos) << e;
  }
  {
    std::string s = good;
    replace(s, "homography: [", "homography: [1.0, ");
    const std::string e = load_error(s);
    EXPECT_NE(e.find("homography: expected a list of 9 numbers"), std::string::npos) << e;
  }
  {
    // A typo in one coefficient: the stored points no longer map back.
    std::string s = good;
    const auto at = s.find("homography: [") + 13;
    s.replace(at, s.find(',', at) - at, "0.5");
    const std::string e = load_error(s);
    EXPECT_NE(e.find("points[0]: the homography maps this pixel"), std::string::npos) << e;
  }
  {
    std::string s = good;
    replace(s, "x_m: 5.0, y_m: 2.0 }", "x_m: 5.0 }");
    const std::string e = load_error(s);
    EXPECT_NE(e.find("points[0].y_m: missing"), std::string::npos) << e;
  }
  {
    std::string s = good;
    replace(s, "homography: [", "homography: [[");
    const std::string e = load_error(s);
    EXPECT_NE(e.find("bad_homography.yaml"), std::string::npos) << e;  // names the file
    EXPECT_NE(e.find("syntax error"), std::string::npos) << e;
  }
  EXPECT_THROW(a::GroundHomography::load(tmp_path("does_not_exist.yaml")), std::runtime_error);
}
