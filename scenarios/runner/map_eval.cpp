#include "scenarios/runner/map_eval.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <tuple>

#include "render/image_io.h"
#include "sim/cone_sensor.h"

namespace shark::scenarios {

MapScore score_map(const std::vector<autonomy::MappedCone>& mapped, const tracks::Track& truth,
                   double radius, const std::vector<bool>* in_view) {
  MapScore s;
  const auto& cones = truth.cones;
  if (in_view && in_view->size() != cones.size())
    throw std::invalid_argument("score_map: in_view has " + std::to_string(in_view->size()) +
                                " flags for " + std::to_string(cones.size()) + " cones");
  auto counts = [&](std::size_t j) { return !in_view || (*in_view)[j]; };
  std::vector<std::tuple<double, std::size_t, std::size_t>> pairs;
  for (std::size_t i = 0; i < mapped.size(); ++i)
    for (std::size_t j = 0; j < cones.size(); ++j) {
      const double d = std::hypot(mapped[i].x_m - cones[j].x_m, mapped[i].y_m - cones[j].y_m);
      if (d <= radius) pairs.emplace_back(d, i, j);
    }
  std::sort(pairs.begin(), pairs.end());
  std::vector<int> match_of_mapped(mapped.size(), -1), match_of_true(cones.size(), -1);
  for (const auto& [d, i, j] : pairs) {
    if (match_of_mapped[i] >= 0 || match_of_true[j] >= 0) continue;
    match_of_mapped[i] = static_cast<int>(j);
    match_of_true[j] = static_cast<int>(i);
  }
  double se = 0.0;
  for (std::size_t j = 0; j < cones.size(); ++j) {
    if (!counts(j)) continue;
    ++s.true_cones;
    if (match_of_true[j] < 0) {
      ++s.missed;
      continue;
    }
    const auto& m = mapped[static_cast<std::size_t>(match_of_true[j])];
    ++s.matched;
    se += std::pow(m.x_m - cones[j].x_m, 2) + std::pow(m.y_m - cones[j].y_m, 2);
    if (m.color == sim::observed_color(cones[j].role)) ++s.colour_correct;
  }
  for (std::size_t i = 0; i < mapped.size(); ++i) {
    const int j = match_of_mapped[i];
    if (j >= 0 && !counts(static_cast<std::size_t>(j))) continue;  // a cone not judged
    if (j < 0) {
      // Near a cone that is not judged (out of view): neither matched nor a ghost.
      bool near_unjudged = false;
      for (std::size_t k = 0; k < cones.size() && in_view; ++k)
        if (!counts(k) &&
            std::hypot(mapped[i].x_m - cones[k].x_m, mapped[i].y_m - cones[k].y_m) <= radius)
          near_unjudged = true;
      if (near_unjudged) continue;
      ++s.ghosts;
    }
    ++s.mapped;
  }
  s.position_rmse_m = s.matched ? std::sqrt(se / static_cast<double>(s.matched)) : 0.0;
  return s;
}

tracks::Track map_as_track(const std::vector<autonomy::MappedCone>& mapped,
                           const tracks::Track& truth, const std::string& name,
                           const std::vector<autonomy::PathPoint>& centerline) {
  tracks::Track t;
  t.name = name;
  t.kind = truth.kind;
  t.scheme = truth.scheme;
  t.start = truth.start;
  t.start_finish = truth.start_finish;
  t.sectors = truth.sectors;
  t.centerline = truth.centerline;
  if (!centerline.empty()) {
    t.centerline.clear();
    double s = 0.0;
    for (std::size_t i = 0; i < centerline.size(); ++i) {
      const auto& p = centerline[i];
      const auto& q = centerline[(i + 1) % centerline.size()];
      tracks::CenterlinePoint c;
      c.s_m = s;
      c.x_m = p.x_m;
      c.y_m = p.y_m;
      c.heading_rad = std::atan2(q.y_m - p.y_m, q.x_m - p.x_m);
      c.width_left_m = p.width_left_m;
      c.width_right_m = p.width_right_m;
      t.centerline.push_back(c);
      s += std::hypot(q.x_m - p.x_m, q.y_m - p.y_m);
    }
    t.centerline_closed = true;
  }
  t.centerline_closed = truth.centerline_closed;
  t.stop_zone_m = truth.stop_zone_m;
  t.origin = truth.origin;
  using autonomy::ObservedColor;
  for (const auto& m : mapped) {
    tracks::Cone c;
    c.x_m = m.x_m;
    c.y_m = m.y_m;
    switch (m.color) {
      case ObservedColor::Left:
        c.role = tracks::ConeRole::Left;
        break;
      case ObservedColor::Right:
        c.role = tracks::ConeRole::Right;
        break;
      case ObservedColor::SmallOrange:
        c.role = tracks::ConeRole::SmallOrange;
        break;
      case ObservedColor::BigOrange:
        c.role = tracks::ConeRole::BigOrange;
        break;
      case ObservedColor::Unknown:
        continue;
    }
    t.cones.push_back(c);
  }
  return t;
}

void write_map_png(const autonomy::ConeGridMap& map, tracks::ColorScheme scheme,
                   const std::string& path) {
  const auto r = map.raster();
  autonomy::CameraImage img;
  img.width = std::max(1, r.width);
  img.height = std::max(1, r.height);
  img.rgb.assign(static_cast<std::size_t>(img.width) * img.height * 3, 255);
  const bool fsac = scheme == tracks::ColorScheme::FSAC;
  const std::uint8_t palette[5][3] = {
      {110, 110, 110},  // occupied, no colour
      {static_cast<std::uint8_t>(fsac ? 220 : 30), static_cast<std::uint8_t>(fsac ? 20 : 60),
       static_cast<std::uint8_t>(fsac ? 20 : 220)},  // left: red (FSAC) / blue
      {static_cast<std::uint8_t>(fsac ? 0 : 240), static_cast<std::uint8_t>(fsac ? 0 : 200),
       static_cast<std::uint8_t>(fsac ? 0 : 0)},  // right: black (FSAC, as Fig. 9) / yellow
      {255, 140, 0},                              // small orange
      {230, 90, 0}};                              // big orange
  const double occ = map.config().occupied_log_odds, top = map.config().max_log_odds;
  for (std::size_t i = 0; i < r.log_odds.size(); ++i) {
    const float s = r.log_odds[i];
    if (s < occ) continue;
    const double a = std::clamp(0.35 + 0.65 * (s - occ) / (top - occ), 0.0, 1.0);
    const auto* c = palette[r.color_class[i]];
    for (int k = 0; k < 3; ++k)
      img.rgb[3 * i + k] = static_cast<std::uint8_t>(std::lround(255.0 * (1.0 - a) + c[k] * a));
  }
  render::write_png(path, img);
}

}  // namespace shark::scenarios
