// The camera's view of a running simulation: the render Scene from the
// world's cones (DOO cones drawn knocked over, falling the way they were
// pushed) and the car's pose, and `shark render SCENARIO --at T`'s frame.
#pragma once

#include <string>
#include <vector>

#include "autonomy/io.h"
#include "render/camera.h"
#include "render/labels.h"
#include "render/scene.h"
#include "scenarios/scenario.h"
#include "sim/world.h"
#include "tracks/track.h"

namespace shark::scenarios {

// Cones where the world has them now, coloured by `scheme`; a DOO cone lies
// on its side (yaw: the direction it was displaced, 0 if it was not moved).
std::vector<render::SceneCone> scene_cones(const std::vector<sim::ConeStatus>& cones,
                                           tracks::ColorScheme scheme);
render::Scene scene_from_world(const sim::World& world, tracks::ColorScheme scheme,
                               const render::Appearance& look = {});
tracks::Pose2 car_pose(const sim::World& world);

struct RenderedFrame {
  double time_s = 0.0;  // simulation time of the frame
  tracks::Pose2 car;
  render::Scene scene;
  autonomy::CameraImage image;
  std::vector<render::ConeLabel> labels;  // empty unless asked for
  std::string stop_reason;                // how the run ended (reached T, or earlier)
};

// Runs the scenario's closed loop until the simulation time reaches at_s (or
// the run ends earlier: then the last step's world is drawn) and renders that
// moment with an OsMesaRenderer. The appearance is the default one with the
// noise seeded from the scenario's seed. Throws std::invalid_argument on
// at_s < 0.
RenderedFrame render_scenario_at(const Scenario& scenario, const tracks::Track& track, double at_s,
                                 const render::CameraConfig& camera, bool with_labels);

}  // namespace shark::scenarios
