#include "scenarios/render_frame.h"

#include <cmath>
#include <memory>
#include <optional>
#include <stdexcept>

#include "render/renderer.h"
#include "scenarios/runner/runner.h"

namespace shark::scenarios {

std::vector<render::SceneCone> scene_cones(const std::vector<sim::ConeStatus>& cones,
                                           tracks::ColorScheme scheme) {
  std::vector<render::SceneCone> out;
  out.reserve(cones.size());
  for (const sim::ConeStatus& c : cones) {
    render::SceneCone s;
    s.x_m = c.x_m;
    s.y_m = c.y_m;
    s.color = tracks::cone_color(c.role, scheme);
    if (c.down_or_out) {
      const double dx = c.x_m - c.x0_m, dy = c.y_m - c.y0_m;
      s.yaw_rad = dx * dx + dy * dy > 1e-8 ? std::atan2(dy, dx) : 0.0;
      s.tilt_rad = render::lying_tilt_rad(s.color);
    }
    out.push_back(s);
  }
  return out;
}

render::Scene scene_from_world(const sim::World& world, tracks::ColorScheme scheme,
                               const render::Appearance& look) {
  render::Scene s;
  s.cones = scene_cones(world.cones(), scheme);
  s.look = look;
  return s;
}

tracks::Pose2 car_pose(const sim::World& world) {
  const sim::VehicleState& v = world.vehicle();
  return {v.x_m, v.y_m, v.yaw_rad};
}

RenderedFrame render_scenario_at(const Scenario& scenario, const tracks::Track& track, double at_s,
                                 const render::CameraConfig& camera, bool with_labels) {
  if (!(at_s >= 0.0) || !std::isfinite(at_s))
    throw std::invalid_argument("render: the time must be a finite number >= 0");
  render::OsMesaRenderer renderer(camera);  // before the run: a bad camera fails fast
  RenderedFrame f;
  std::optional<render::Scene> grabbed;
  const RunOutcome out = simulate(scenario, track, {}, [&](const StepView& v) {
    const sim::World& w = v.world;
    // Keep the latest world's scene so a run that ends before at_s still
    // gives its last moment.
    f.time_s = w.time_s();
    f.car = car_pose(w);
    grabbed = scene_from_world(w, track.scheme);
    return w.time_s() < at_s;
  });
  f.stop_reason = out.reason;
  if (!grabbed) {
    // No step was taken: the start.
    f.car = track.start;
    f.scene.cones = render::cones_from_track(track);
  } else {
    f.scene = std::move(*grabbed);
  }
  f.scene.look.noise_seed = scenario.seed ^ 0xCA3E7A5EEDull;
  f.image = renderer.render(f.scene, f.car, f.time_s);
  if (with_labels) {
    render::IdImage ids;
    renderer.render_ids(f.scene, f.car, ids);
    f.labels = render::label_cones(f.scene, renderer.camera(), f.car, ids);
  }
  return f;
}

}  // namespace shark::scenarios
