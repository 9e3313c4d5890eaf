// The OSMesa renderer on staged scenes: cone pixels land where the camera
// model projects the cone, same seed gives the same pixels, labels match the
// projected geometry, occlusion removes a hidden cone, the YOLO files round
// trip.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "render/cone_mesh.h"
#include "render/image_io.h"
#include "render/labels.h"
#include "render/renderer.h"
#include "tracks/generator.h"

namespace {

using namespace shark;
using render::CameraConfig;
using render::ConeLabel;
using render::IdImage;
using render::OsMesaRenderer;
using render::Scene;
using render::SceneCone;
using tracks::ConeColor;

const tracks::Pose2 kCar{0.0, 0.0, 0.0};

CameraConfig quiet() {
  CameraConfig c;
  c.noise_sigma_dn = 0.0;
  return c;
}

Scene staged() {
  Scene s;
  s.look.noise_sigma_dn = 0.0;
  SceneCone a;
  a.x_m = 6.0, a.y_m = 0.0, a.color = ConeColor::Blue;
  SceneCone b;
  b.x_m = 9.0, b.y_m = 2.0, b.color = ConeColor::Yellow;
  SceneCone c;
  c.x_m = 12.0, c.y_m = -3.0, c.color = ConeColor::BigOrange;
  s.cones = {a, b, c};
  return s;
}

struct Extent {
  int n = 0, umin = 1 << 30, umax = -1, vmin = 1 << 30, vmax = -1;
};
Extent extent(const IdImage& ids, std::uint32_t id) {
  Extent e;
  for (int v = 0; v < ids.height; ++v)
    for (int u = 0; u < ids.width; ++u)
      if (ids.id[static_cast<std::size_t>(v) * ids.width + u] == id) {
        ++e.n;
        e.umin = std::min(e.umin, u), e.umax = std::max(e.umax, u);
        e.vmin = std::min(e.vmin, v), e.vmax = std::max(e.vmax, v);
      }
  return e;
}

const std::uint8_t* pixel(const autonomy::CameraImage& img, int u, int v) {
  return img.rgb.data() + (static_cast<std::size_t>(v) * img.width + u) * 3;
}

TEST(OsMesaRenderer, ConePixelsLandWhereTheModelProjects) {
  OsMesaRenderer r(quiet());
  const Scene s = staged();
  IdImage ids;
  ASSERT_TRUE(r.render_ids(s, kCar, ids));
  ASSERT_EQ(ids.width, 640);
  ASSERT_EQ(ids.height, 480);
  for (std::size_t i = 0; i < s.cones.size(); ++i) {
    const SceneCone& c = s.cones[i];
    const render::ConeDims& d = render::cone_dims(c.color);
    const Extent e = extent(ids, static_cast<std::uint32_t>(i + 1));
    ASSERT_GT(e.n, 50) << "cone " << i;
    // Apex (cap) and base (front plate corner, nearest the camera) rows.
    const auto apex = r.camera().project_world({c.x_m, c.y_m, d.height_m}, kCar);
    const auto base =
        r.camera().project_world({c.x_m - d.plate_half_m, c.y_m, 0.0}, kCar);  // front edge
    ASSERT_TRUE(apex && base);
    EXPECT_NEAR(e.vmin, apex->y(), 2.0) << "cone " << i;
    EXPECT_NEAR(e.vmax, base->y(), 2.0) << "cone " << i;
    const double u_mid = 0.5 * (e.umin + e.umax);
    EXPECT_NEAR(u_mid, apex->x(), 2.0) << "cone " << i;
    // The projected mesh bounds the visible pixels to within a pixel.
    render::Box pb;
    ASSERT_TRUE(render::projected_box(c, r.camera(), kCar, pb));
    EXPECT_NEAR(e.umin - 0.5, pb.left, 1.0);
    EXPECT_NEAR(e.umax + 0.5, pb.right, 1.0);
    EXPECT_NEAR(e.vmin - 0.5, pb.top, 1.0);
    EXPECT_NEAR(e.vmax + 0.5, pb.bottom, 1.0);
  }
  // The colour frame shows the cone's colour there: blue at the near blue
  // cone's body below the stripe, sky above its apex, ground beside it.
  const autonomy::CameraImage img = r.render(s, kCar, 0.0);
  ASSERT_EQ(img.rgb.size(), 640u * 480u * 3u);
  const SceneCone& blue = s.cones[0];
  const auto body = r.camera().project_world({blue.x_m - 0.09, blue.y_m, 0.08}, kCar);
  ASSERT_TRUE(body);
  const std::uint8_t* p = pixel(img, static_cast<int>(std::lround(body->x())),
                                static_cast<int>(std::lround(body->y())));
  EXPECT_GT(p[2], p[0] + 30) << "not blue: " << int(p[0]) << " " << int(p[1]) << " " << int(p[2]);
  const Extent e = extent(ids, 1);
  const std::uint8_t* beside = pixel(img, e.umax + 8, e.vmax - 2);
  EXPECT_LT(std::abs(int(beside[0]) - int(beside[2])), 25) << "ground should be grey";
}

TEST(OsMesaRenderer, SameSeedSamePixels) {
  Scene s = staged();
  Rng rng1(11), rng2(11), rng3(12);
  const render::AppearanceRanges ranges;
  Scene s1 = s, s2 = s, s3 = s;
  s1.look = render::draw_appearance(ranges, rng1);
  s2.look = render::draw_appearance(ranges, rng2);
  s3.look = render::draw_appearance(ranges, rng3);
  ASSERT_GT(s1.look.noise_sigma_dn, 0.0);
  OsMesaRenderer a{CameraConfig{}}, b{CameraConfig{}};
  const auto i1 = a.render(s1, kCar, 0.5);
  const auto i2 = b.render(s2, kCar, 0.5);
  EXPECT_EQ(i1.rgb, i2.rgb);
  // Rendering again in the same renderer (cached buffers) changes nothing.
  EXPECT_EQ(a.render(s1, kCar, 0.5).rgb, i1.rgb);
  EXPECT_NE(a.render(s3, kCar, 0.5).rgb, i1.rgb);
  // The noise follows the stamp: another frame, other noise.
  EXPECT_NE(a.render(s1, kCar, 0.6).rgb, i1.rgb);
}

// The noise pass has two paths with the same pixels: the first frame at a
// sigma adds lround(k z) computed in fixed point, later frames at that sigma
// add a table scaled once.
TEST(OsMesaRenderer, NoisePathsGiveTheSamePixels) {
  Scene s = staged();
  s.look.noise_sigma_dn = 3.0;
  OsMesaRenderer r{CameraConfig{}};
  const auto first = r.render(s, kCar, 0.3);   // fixed point
  const auto second = r.render(s, kCar, 0.3);  // scales the table
  const auto third = r.render(s, kCar, 0.3);   // the scaled table
  EXPECT_EQ(first.rgb, second.rgb);
  EXPECT_EQ(first.rgb, third.rgb);
  // Against the noise-free frame: the noise is there, with the sigma asked for.
  Scene quiet_scene = s;
  quiet_scene.look.noise_sigma_dn = 0.0;
  OsMesaRenderer q(quiet());
  const auto clean = q.render(quiet_scene, kCar, 0.3);
  ASSERT_EQ(clean.rgb.size(), first.rgb.size());
  double sum2 = 0.0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < clean.rgb.size(); ++i)
    if (clean.rgb[i] > 20 && clean.rgb[i] < 235) {  // no clamping
      const double d = double(first.rgb[i]) - double(clean.rgb[i]);
      sum2 += d * d;
      ++n;
    }
  ASSERT_GT(n, clean.rgb.size() / 2);
  EXPECT_NEAR(std::sqrt(sum2 / double(n)), std::hypot(1.0, 3.0), 0.15);
}

// Far cones are drawn with the coarse mesh; near ones keep the fine mesh's
// pixels exactly; a far cone covers about the same pixels either way.
TEST(OsMesaRenderer, FarConesUseTheCoarseMesh) {
  Scene s;
  s.look.noise_sigma_dn = 0.0;
  SceneCone near_cone, far_cone;
  near_cone.x_m = 5.0, near_cone.color = ConeColor::Blue;
  far_cone.x_m = 14.0, far_cone.y_m = 1.0, far_cone.color = ConeColor::Yellow;
  s.cones = {near_cone, far_cone};
  CameraConfig lod_cfg = quiet(), fine_cfg = quiet();
  lod_cfg.lod_px = 16.0;
  fine_cfg.lod_px = 0.0;
  OsMesaRenderer lod(lod_cfg), fine(fine_cfg);
  // The counts below compare the meshes: without the pixel cull, which drops
  // more of the fine mesh's thin far triangles than of the coarse one's.
  lod.set_pixel_cull(false);
  fine.set_pixel_cull(false);
  IdImage a, b;
  lod.render_ids(s, kCar, a);
  const std::size_t lod_drawn = lod.drawn_cone_triangles();
  fine.render_ids(s, kCar, b);
  const std::size_t fine_drawn = fine.drawn_cone_triangles();
  // Both cones in view; of the fine meshes at most 3/4 of the triangles
  // face the camera, the far cone's coarse mesh has about half of them.
  EXPECT_LT(fine_drawn, 3 * lod.cone_triangles() / 4);
  EXPECT_LT(lod_drawn, fine_drawn - fine_drawn / 5);
  const Extent na = extent(a, 1), nb = extent(b, 1), fa = extent(a, 2), fb = extent(b, 2);
  EXPECT_EQ(na.n, nb.n);
  EXPECT_EQ(na.umin, nb.umin);
  EXPECT_EQ(na.vmax, nb.vmax);
  ASSERT_GT(fb.n, 20);
  EXPECT_NEAR(fa.n, fb.n, 0.15 * fb.n);
  EXPECT_LE(std::abs(fa.umin - fb.umin), 1);
  EXPECT_LE(std::abs(fa.umax - fb.umax), 1);
  EXPECT_LE(std::abs(fa.vmax - fb.vmax), 1);
  EXPECT_LE(std::abs(fa.vmin - fb.vmin), 1);
  const auto ia = lod.render(s, kCar, 0.0), ib = fine.render(s, kCar, 0.0);
  for (int v = nb.vmin; v <= nb.vmax; ++v)
    for (int u = nb.umin; u <= nb.umax; ++u)
      for (int c = 0; c < 3; ++c)
        ASSERT_EQ(pixel(ia, u, v)[c], pixel(ib, u, v)[c]) << u << " " << v;
}

TEST(Labels, MatchProjectedGeometry) {
  OsMesaRenderer r(quiet());
  const Scene s = staged();
  IdImage ids;
  ASSERT_TRUE(r.render_ids(s, kCar, ids));
  const auto labels = render::label_cones(s, r.camera(), kCar, ids);
  ASSERT_EQ(labels.size(), 3u);
  for (const ConeLabel& l : labels) {
    EXPECT_EQ(l.cls, static_cast<int>(s.cones[l.cone].color));
    EXPECT_FALSE(l.truncated);
    // The visible pixels land where the camera model projects the mesh.
    EXPECT_NEAR(l.visible.left, l.projected.left, 1.0);
    EXPECT_NEAR(l.visible.right, l.projected.right, 1.0);
    EXPECT_NEAR(l.visible.top, l.projected.top, 1.0);
    EXPECT_NEAR(l.visible.bottom, l.projected.bottom, 1.0);
    // No cone hides another: the label box is the projected one (the default rule).
    EXPECT_FALSE(l.hidden_by_cone);
    EXPECT_EQ(l.box.left, l.projected.left);
    EXPECT_EQ(l.box.right, l.projected.right);
    EXPECT_EQ(l.box.top, l.projected.top);
    EXPECT_EQ(l.box.bottom, l.projected.bottom);
    EXPECT_DOUBLE_EQ(l.contact_px.x(), 0.5 * (l.box.left + l.box.right));
    EXPECT_DOUBLE_EQ(l.contact_px.y(), l.box.bottom);
    // The contact point lies a little below the base centre's pixel (the
    // plate's front edge is nearer the camera) and within the box.
    EXPECT_GE(l.contact_px.y(), l.ground_px.y());
    EXPECT_LT(l.contact_px.y() - l.ground_px.y(), 0.25 * l.box.height());
    EXPECT_NEAR(l.contact_px.x(), l.ground_px.x(), 1.5);
    EXPECT_NEAR(l.range_m,
                std::hypot(s.cones[l.cone].x_m + 0.2, s.cones[l.cone].y_m),  // camera 0.2 m back
                1e-9);
  }
  EXPECT_EQ(labels[2].cls, 4);  // big orange
  // Scale: the box is about f h / range tall (the view from above adds a little).
  for (const ConeLabel& l : labels) {
    const double h = render::cone_dims(s.cones[l.cone].color).height_m;
    EXPECT_NEAR(l.box.height(), r.camera().fy() * h / l.range_m, 0.25 * l.box.height());
  }
}

TEST(Labels, OcclusionRemovesAHiddenCone) {
  OsMesaRenderer r(quiet());
  Scene s;
  s.look.noise_sigma_dn = 0.0;
  SceneCone front, hidden;
  front.x_m = 10.0, front.color = ConeColor::BigOrange;
  hidden.x_m = 11.0, hidden.color = ConeColor::Blue;
  s.cones = {front, hidden};
  IdImage ids;
  r.render_ids(s, kCar, ids);
  auto labels = render::label_cones(s, r.camera(), kCar, ids);
  ASSERT_EQ(labels.size(), 1u);
  EXPECT_EQ(labels[0].cone, 0u);
  EXPECT_EQ(extent(ids, 2).n, 0);
  // Without the front cone the other one is seen and labelled.
  s.cones = {hidden};
  r.render_ids(s, kCar, ids);
  labels = render::label_cones(s, r.camera(), kCar, ids);
  ASSERT_EQ(labels.size(), 1u);
  EXPECT_GT(labels[0].visible_px, 50);
  // Half hidden: the box covers the visible part only, smaller than the mesh.
  hidden.y_m = 0.12;
  s.cones = {front, hidden};
  r.render_ids(s, kCar, ids);
  labels = render::label_cones(s, r.camera(), kCar, ids);
  ASSERT_EQ(labels.size(), 2u);
  // The rear cone is hidden by a nearer one, so its label keeps the box of
  // what shows; the front cone, with farther pixels inside its box, is not.
  EXPECT_FALSE(labels[0].hidden_by_cone);
  EXPECT_TRUE(labels[1].hidden_by_cone);
  EXPECT_LT(labels[1].box.width(), labels[1].projected.width() - 1.0);
  EXPECT_EQ(labels[1].box.left, labels[1].visible.left);
  EXPECT_EQ(labels[1].box.right, labels[1].visible.right);
  // The amodal rule gives it the whole mesh's box, and its contact point is
  // the projected base's: under the cone's centre, not under the visible part.
  render::LabelConfig amodal;
  amodal.boxes = render::LabelBoxRule::Amodal;
  const auto am = render::label_cones(s, r.camera(), kCar, ids, amodal);
  ASSERT_EQ(am.size(), 2u);
  EXPECT_EQ(am[1].box.left, am[1].projected.left);
  EXPECT_EQ(am[1].box.right, am[1].projected.right);
  EXPECT_EQ(am[1].box.bottom, am[1].projected.bottom);
  EXPECT_NEAR(am[1].contact_px.x(), am[1].ground_px.x(), 0.5);
  EXPECT_GT(std::abs(labels[1].contact_px.x() - labels[1].ground_px.x()), 1.0);
  EXPECT_EQ(am[0].box.left, labels[0].box.left);  // an unhidden cone: as the whole rule
  EXPECT_EQ(am[0].box.right, labels[0].box.right);
  // A minimum pixel count above what is left drops it.
  render::LabelConfig strict;
  strict.min_visible_px = labels[1].visible_px + 1;
  EXPECT_EQ(render::label_cones(s, r.camera(), kCar, ids, strict).size(), 1u);
}

TEST(Labels, BoxRules) {
  // Cones from 8 to 28 m: by the visible pixels, a far cone's box shrinks
  // where its base plate (under a pixel tall out there) falls between pixel
  // centres; the whole rule gives every unhidden cone its projected box.
  OsMesaRenderer r(quiet());
  Scene s;
  s.look.noise_sigma_dn = 0.0;
  for (int i = 0; i < 6; ++i) {
    SceneCone c;
    c.x_m = 8.0 + 4.0 * i;
    c.y_m = (i % 2 ? 1.0 : -1.0) * (1.5 + 0.1 * i);
    c.color = i % 3 == 0 ? ConeColor::BigOrange : ConeColor::Blue;
    s.cones.push_back(c);
  }
  IdImage ids;
  ASSERT_TRUE(r.render_ids(s, kCar, ids));
  render::LabelConfig visible;
  visible.boxes = render::LabelBoxRule::Visible;
  const auto whole = render::label_cones(s, r.camera(), kCar, ids);
  const auto vis = render::label_cones(s, r.camera(), kCar, ids, visible);
  ASSERT_EQ(whole.size(), s.cones.size());
  ASSERT_EQ(vis.size(), whole.size());
  double worst = 0.0;  // the visible box's largest shortfall in width [px]
  for (std::size_t i = 0; i < whole.size(); ++i) {
    EXPECT_FALSE(whole[i].hidden_by_cone);
    EXPECT_EQ(whole[i].box.left, whole[i].projected.left);
    EXPECT_EQ(whole[i].box.right, whole[i].projected.right);
    EXPECT_EQ(vis[i].box.left, vis[i].visible.left);
    EXPECT_EQ(vis[i].box.bottom, vis[i].visible.bottom);
    EXPECT_DOUBLE_EQ(whole[i].contact_px.y(), whole[i].projected.bottom);
    EXPECT_DOUBLE_EQ(vis[i].contact_px.y(), vis[i].visible.bottom);
    worst = std::max(worst, whole[i].projected.width() - vis[i].visible.width());
  }
  EXPECT_GT(worst, 1.0);
  EXPECT_EQ(render::parse_label_box_rule("visible"), render::LabelBoxRule::Visible);
  EXPECT_EQ(render::parse_label_box_rule("whole"), render::LabelBoxRule::Whole);
  EXPECT_EQ(render::parse_label_box_rule("amodal"), render::LabelBoxRule::Amodal);
  EXPECT_STREQ(render::label_box_rule_name(render::LabelBoxRule::Amodal), "amodal");
  EXPECT_THROW(render::parse_label_box_rule("mesh"), std::invalid_argument);
}

TEST(Labels, KnockedOverConeLiesOnTheGround) {
  SceneCone c;
  c.x_m = 6.0, c.color = ConeColor::Yellow, c.yaw_rad = 1.0;
  c.tilt_rad = render::lying_tilt_rad(c.color);
  double zmin = 1e9, zmax = -1e9;
  for (const auto& p : render::cone_mesh_points(c))
    zmin = std::min(zmin, p.z()), zmax = std::max(zmax, p.z());
  EXPECT_NEAR(zmin, 0.0, 1e-9);
  EXPECT_LT(zmax, 0.25);  // lying: lower than the 325 mm it stands
  OsMesaRenderer r(quiet());
  Scene s;
  s.cones = {c};
  IdImage ids;
  r.render_ids(s, kCar, ids);
  const auto labels = render::label_cones(s, r.camera(), kCar, ids);
  ASSERT_EQ(labels.size(), 1u);
  EXPECT_GT(labels[0].box.width(), labels[0].box.height());
  render::LabelConfig no_knocked;
  no_knocked.label_knocked = false;
  EXPECT_TRUE(render::label_cones(s, r.camera(), kCar, ids, no_knocked).empty());
}

TEST(OsMesaRenderer, DistortedCameraAgreesWithTheModel) {
  CameraConfig c = quiet();
  c.k1 = -0.1;
  c.k2 = 0.01;
  OsMesaRenderer r(c);
  Scene s = staged();
  s.cones[1].y_m = 5.5;  // towards the edge, where distortion shows
  IdImage ids;
  r.render_ids(s, kCar, ids);
  const auto labels = render::label_cones(s, r.camera(), kCar, ids);
  ASSERT_EQ(labels.size(), 3u);
  // As tight as the undistorted camera: the id pass samples the warp with
  // float maps (nearest rounds; OpenCV's fixed-point maps would floor).
  for (const ConeLabel& l : labels) {
    EXPECT_NEAR(l.box.left, l.projected.left, 1.0);
    EXPECT_NEAR(l.box.right, l.projected.right, 1.0);
    EXPECT_NEAR(l.box.top, l.projected.top, 1.0);
    EXPECT_NEAR(l.box.bottom, l.projected.bottom, 1.0);
  }
}

// Leaving out the cone triangles that cover no pixel centre changes no
// pixel, colour or id: generated tracks (tilted and knocked-over cones among
// them) from poses along the centerline, with and without lens distortion
// (a canvas larger than the image).
// The ground and the sky worked out on the CPU (the default) against GL's
// programs drawing them: the same bytes with and without AVX2; the sky within
// 1 DN (the same formula in float; llvmpipe's arithmetic differs by an ulp
// now and then); the ground and the cones the same but for ~1 % of the
// ground's pixels, whose sampling point lies within llvmpipe's interpolation
// error of a texel edge (or of the ground plane, for a cone's clipped foot;
// the figures below). Over generated-track frames from
// the default mount, a rolled camera, one looking up, one below the cone
// tops and one with a distorting lens; a band of 3 px around the horizon,
// where the far ground meets the sky, is left out.
TEST(OsMesaRenderer, CpuBackgroundMatchesGl) {
  struct Case {
    const char* what;
    CameraConfig cam;
  };
  std::vector<Case> cases;
  cases.push_back({"default mount", quiet()});
  CameraConfig rolled = quiet();
  rolled.mount.roll_rad = 0.15;
  rolled.mount.pitch_rad = 0.02;
  cases.push_back({"rolled", rolled});
  CameraConfig up = quiet();
  up.mount.pitch_rad = -0.6;  // looking 34 deg up
  cases.push_back({"looking up", up});
  CameraConfig low = quiet();
  low.mount.z_m = 0.4;  // below a big cone's top (0.505 m)
  cases.push_back({"below the cone tops", low});
  CameraConfig lens = quiet();
  lens.k1 = -0.1;
  cases.push_back({"distorted", lens});
  const render::AppearanceRanges ranges;
  Rng rng(21);
  for (const Case& c : cases) {
    OsMesaRenderer cpu(c.cam), base(c.cam), gl(c.cam);
    base.set_background_fill(OsMesaRenderer::BackgroundFill::CpuBaseline);
    gl.set_background_fill(OsMesaRenderer::BackgroundFill::Gl);
    const tracks::Track track = tracks::generate_track(4);
    Scene s;
    s.cones = render::cones_from_track(track);
    render::vary_cones(s.cones, ranges, rng);  // tilted and knocked-over ones among them
    std::size_t sky_values = 0, sky_differ = 0, ground_px = 0, ground_differ = 0;
    for (int k = 0; k < 6; ++k) {
      s.look = render::draw_appearance(ranges, rng);
      s.look.noise_sigma_dn = 0.0;
      // Half the frames look into the sun (low, ahead): the glow varies
      // fastest there.
      const auto& p = track.centerline[static_cast<std::size_t>(k) * track.centerline.size() / 6];
      if (k % 2 == 0) {
        s.look.sun_azimuth_rad = p.heading_rad + 0.1;
        s.look.sun_elevation_rad = 0.2;
      }
      const tracks::Pose2 car{p.x_m, p.y_m, p.heading_rad};
      const auto a = cpu.render(s, car, 0.0);
      const auto b = base.render(s, car, 0.0);
      const auto g = gl.render(s, car, 0.0);
      ASSERT_EQ(a.rgb, b.rgb) << c.what << " frame " << k;
      const render::CameraModel& model = cpu.camera();
      const double band = 3.0 / model.fx();  // [rad] of elevation around the horizon
      for (int v = 0; v < a.height; ++v)
        for (int u = 0; u < a.width; ++u) {
          const Eigen::Vector3d d = model.world_ray(u, v, car).dir;
          if (std::abs(d.z()) < band) continue;
          const std::size_t i = (static_cast<std::size_t>(v) * a.width + u) * 3;
          int worst = 0;
          for (std::size_t ch = 0; ch < 3; ++ch) {
            const int e = std::abs(int(a.rgb[i + ch]) - int(g.rgb[i + ch]));
            worst = std::max(worst, e);
            if (d.z() > 0.0) sky_values += 1, sky_differ += e != 0;
          }
          if (d.z() > 0.0) {
            ASSERT_LE(worst, 1) << c.what << " frame " << k << " sky pixel " << u << "," << v;
          } else {
            ++ground_px;
            ground_differ += worst != 0;
          }
        }
    }
    std::printf("%s: sky %zu of %zu values differ, ground %zu of %zu pixels\n", c.what, sky_differ,
                sky_values, ground_differ, ground_px);
    EXPECT_GT(sky_values, 0u) << c.what;
    // Measured: the sky 23-65 values in 2.4-5.5 M (<= 1.2e-5); allowed 1e-4.
    EXPECT_LE(static_cast<double>(sky_differ), 1e-4 * static_cast<double>(sky_values)) << c.what;
    // Measured: 0.9 % of the ground's pixels (1.7 % rolled, 2.2 % through
    // the lens's bilinear warp), as often near as far: llvmpipe interpolates
    // the texture coordinate over a ground square whose corners are 900 m
    // away, so its sampling point is off by ~1e-2 texel. A texture half a
    // texel off, or colours rounded otherwise, would differ on ~50-100 %.
    EXPECT_LE(static_cast<double>(ground_differ), 0.04 * static_cast<double>(ground_px)) << c.what;
    if (std::string(c.what) != "looking up") {
      EXPECT_GT(ground_px, 0u) << c.what;
    }
  }
}

TEST(OsMesaRenderer, PixelCullKeepsEveryPixel) {
  for (const bool distorted : {false, true}) {
    CameraConfig c;
    if (distorted) c.k1 = -0.1, c.k2 = 0.01;
    OsMesaRenderer culled(c), full(c);
    full.set_pixel_cull(false);
    std::size_t drawn_culled = 0, drawn_full = 0;
    Rng rng(5);
    const render::AppearanceRanges ranges;
    for (const std::uint64_t seed : {3u, 8u}) {
      const tracks::Track track = tracks::generate_track(seed);
      Scene s;
      s.cones = render::cones_from_track(track);
      render::vary_cones(s.cones, ranges, rng);
      s.look = render::draw_appearance(ranges, rng);
      for (std::size_t i = 0; i < track.centerline.size(); i += track.centerline.size() / 12) {
        const auto& p = track.centerline[i];
        const tracks::Pose2 car{p.x_m, p.y_m, p.heading_rad};
        const auto a = culled.render(s, car, 0.1 * static_cast<double>(i));
        drawn_culled += culled.drawn_cone_triangles();
        const auto b = full.render(s, car, 0.1 * static_cast<double>(i));
        drawn_full += full.drawn_cone_triangles();
        ASSERT_EQ(a.rgb, b.rgb) << "track " << seed << " point " << i << " distorted " << distorted;
        IdImage ia, ib;
        culled.render_ids(s, car, ia);
        full.render_ids(s, car, ib);
        ASSERT_EQ(ia.id, ib.id) << "track " << seed << " point " << i;
      }
    }
    // The cull is at work: far cones' bands fall between pixel centres.
    EXPECT_LT(drawn_culled, drawn_full - drawn_full / 10) << "distorted " << distorted;
  }
}

TEST(Yolo, RoundTrip) {
  OsMesaRenderer r(quiet());
  const Scene s = staged();
  IdImage ids;
  r.render_ids(s, kCar, ids);
  const auto labels = render::label_cones(s, r.camera(), kCar, ids);
  const auto dir = std::filesystem::temp_directory_path() / "shark_render_yolo_test";
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "frame.txt").string();
  render::write_yolo(path, labels, 640, 480);
  const auto back = render::read_yolo(path);
  ASSERT_EQ(back.size(), labels.size());
  for (std::size_t i = 0; i < back.size(); ++i) {
    const render::YoloBox y = render::to_yolo(labels[i], 640, 480);
    EXPECT_EQ(back[i].cls, y.cls);
    EXPECT_NEAR(back[i].cx, y.cx, 1e-6);
    EXPECT_NEAR(back[i].cy, y.cy, 1e-6);
    EXPECT_NEAR(back[i].w, y.w, 1e-6);
    EXPECT_NEAR(back[i].h, y.h, 1e-6);
    // Normalised box edges are the pixel edges over the image size.
    EXPECT_NEAR((y.cx - 0.5 * y.w) * 640.0, labels[i].box.left + 0.5, 1e-9);
    EXPECT_NEAR((y.cy + 0.5 * y.h) * 480.0, labels[i].box.bottom + 0.5, 1e-9);
  }
  render::write_class_list((dir / "classes.txt").string());
  std::ifstream cls(dir / "classes.txt");
  std::string line;
  int n = 0;
  while (std::getline(cls, line)) ++n;
  EXPECT_EQ(n, 5);
  std::ofstream(dir / "bad.txt") << "0 0.5 0.5 0.1\n";
  EXPECT_THROW(render::read_yolo((dir / "bad.txt").string()), std::runtime_error);
  std::ofstream(dir / "bad2.txt") << "9 0.5 0.5 0.1 0.1\n";
  EXPECT_THROW(render::read_yolo((dir / "bad2.txt").string()), std::runtime_error);
  // PNG round trip keeps the pixels, at every level and strategy the verbs
  // use (stored, fast, the dataset's Huffman-only, the frames' level 6).
  const auto img = r.render(s, kCar, 0.0);
  for (const int level : {0, 1, 6})
    for (const bool huffman : {false, true}) {
      render::write_png((dir / "frame.png").string(), img, level, huffman);
      const auto png = render::read_png((dir / "frame.png").string());
      EXPECT_EQ(png.width, img.width) << level << " " << huffman;
      EXPECT_EQ(png.height, img.height) << level << " " << huffman;
      EXPECT_EQ(png.rgb, img.rgb) << level << " " << huffman;
    }
  EXPECT_THROW(render::encode_png(img, 10), std::invalid_argument);
  EXPECT_THROW(render::encode_png(autonomy::CameraImage{}), std::runtime_error);
  std::filesystem::remove_all(dir);
}

TEST(NullRenderer, DrawsNothing) {
  render::NullRenderer r{CameraConfig{}};
  const auto img = r.render(staged(), kCar, 1.5);
  EXPECT_EQ(img.width, 0);
  EXPECT_TRUE(img.rgb.empty());
  EXPECT_DOUBLE_EQ(img.stamp_s, 1.5);
  IdImage ids;
  EXPECT_FALSE(r.render_ids(staged(), kCar, ids));
  EXPECT_THROW(render::make_renderer("vulkan", CameraConfig{}), std::invalid_argument);
}

TEST(Appearance, DrawnFromTheSeed) {
  const render::AppearanceRanges ranges;
  Rng a(5), b(5);
  const render::Appearance x = render::draw_appearance(ranges, a);
  const render::Appearance y = render::draw_appearance(ranges, b);
  EXPECT_EQ(x.ground_seed, y.ground_seed);
  EXPECT_DOUBLE_EQ(x.sun_elevation_rad, y.sun_elevation_rad);
  EXPECT_GE(x.exposure, ranges.exposure_min);
  EXPECT_LE(x.exposure, ranges.exposure_max);
  // Every cone knocked over / none moved, as the probabilities say.
  render::AppearanceRanges all = ranges;
  all.knocked_probability = 1.0;
  auto cones = staged().cones;
  render::vary_cones(cones, all, a);
  for (const auto& c : cones) EXPECT_TRUE(c.knocked_over());
  render::AppearanceRanges none = ranges;
  none.knocked_probability = 0.0;
  none.moved_probability = 0.0;
  cones = staged().cones;
  render::vary_cones(cones, none, a);
  for (std::size_t i = 0; i < cones.size(); ++i) {
    EXPECT_FALSE(cones[i].knocked_over());
    EXPECT_DOUBLE_EQ(cones[i].x_m, staged().cones[i].x_m);
  }
  render::Appearance bad;
  bad.exposure = 0.0;
  EXPECT_THROW(render::validate(bad), std::invalid_argument);
}

}  // namespace
