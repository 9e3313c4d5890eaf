#include "autonomy/perception/lidar/lidar_cone_perception.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "autonomy/perception/lidar/colour_net.h"

namespace shark::autonomy {

std::vector<std::size_t> colour_slots(const std::vector<ConeObservation>& cones, double max_range_m,
                                      double min_forward_m) {
  struct Cand {
    double r, x, y;
    std::size_t i;
  };
  std::vector<Cand> cand;
  cand.reserve(cones.size());
  for (std::size_t i = 0; i < cones.size(); ++i) {
    const ConeObservation& c = cones[i];
    if (!std::isfinite(c.x_m) || !std::isfinite(c.y_m)) continue;
    if (c.color == ObservedColor::BigOrange) continue;  // known by its size
    const double r = std::sqrt(c.x_m * c.x_m + c.y_m * c.y_m);
    if (c.x_m > min_forward_m && r <= max_range_m) cand.push_back({r, c.x_m, c.y_m, i});
  }
  std::sort(cand.begin(), cand.end(), [](const Cand& a, const Cand& b) {
    if (a.r != b.r) return a.r < b.r;
    if (a.x != b.x) return a.x < b.x;
    return a.y != b.y ? a.y < b.y : a.i < b.i;
  });
  std::vector<std::size_t> out;
  const std::size_t n = std::min<std::size_t>(cand.size(), kColourSlots);
  out.reserve(n);
  for (std::size_t k = 0; k < n; ++k) out.push_back(cand[k].i);
  return out;
}

LidarConePerception::LidarConePerception(const LidarPerceptionConfig& cfg)
    : cfg_(cfg), detector_(cfg.detector) {
  if (cfg.colour_model.empty())
    throw std::runtime_error("LiDAR cone perception: no colour model given");
  net_ = std::make_unique<ColourNet>(cfg.colour_model);
  input_.reserve(kColourSlots);
}

LidarConePerception::~LidarConePerception() = default;

ConeObservations LidarConePerception::process(const LidarScan& scan,
                                              const Eigen::Vector3d& body_velocity) {
  ConeObservations obs = detector_.detect(scan, body_velocity, &debug_);
  const std::vector<std::size_t> slots =
      colour_slots(obs.cones, cfg_.colour_max_range_m, cfg_.colour_min_forward_m);
  input_.clear();
  for (const std::size_t i : slots)
    input_.push_back({static_cast<float>(obs.cones[i].x_m), static_cast<float>(obs.cones[i].y_m)});
  const std::vector<std::array<float, 3>> p = net_->classify(input_);
  for (std::size_t k = 0; k < slots.size() && k < p.size(); ++k) {
    ConeObservation& c = obs.cones[slots[k]];
    c.p_left = p[k][1];
    c.p_right = p[k][2];
    const double best = std::max(c.p_left, c.p_right);
    if (best >= cfg_.min_colour_probability)
      c.color = c.p_left >= c.p_right ? ObservedColor::Left : ObservedColor::Right;
  }
  return obs;
}

}  // namespace shark::autonomy
