#include "scenarios/runner/perception_eval.h"

#include <algorithm>
#include <cmath>

namespace shark::scenarios {

PerceptionProbe::PerceptionProbe(const tracks::Track& track, double match_radius_m)
    : track_(track), match_radius_m_(match_radius_m) {}

void PerceptionProbe::on_frame(const autonomy::ConeObservations& frame, double x_m, double y_m,
                               double yaw_rad, const std::vector<sim::ConeStatus>& truth) {
  using autonomy::ObservedColor;
  ++s_.frames;
  detections_ += frame.cones.size();
  const double c = std::cos(yaw_rad), s = std::sin(yaw_rad);
  const double r2 = match_radius_m_ * match_radius_m_;
  pairs_.clear();
  for (std::size_t d = 0; d < frame.cones.size(); ++d) {
    const autonomy::ConeObservation& o = frame.cones[d];
    const double wx = x_m + c * o.x_m - s * o.y_m, wy = y_m + s * o.x_m + c * o.y_m;
    for (std::size_t t = 0; t < truth.size(); ++t) {
      const double e2 =
          (truth[t].x_m - wx) * (truth[t].x_m - wx) + (truth[t].y_m - wy) * (truth[t].y_m - wy);
      if (e2 <= r2) pairs_.push_back({e2, d, t});
    }
  }
  std::sort(pairs_.begin(), pairs_.end(), [](const Pair& a, const Pair& b) {
    if (a.e2 != b.e2) return a.e2 < b.e2;
    return a.d != b.d ? a.d < b.d : a.t < b.t;
  });
  d_used_.assign(frame.cones.size(), 0);
  t_used_.assign(truth.size(), 0);
  last_.assign(frame.cones.size(), DetectionVerdict{});
  for (std::size_t d = 0; d < frame.cones.size(); ++d)
    last_[d].range_m = std::hypot(frame.cones[d].x_m, frame.cones[d].y_m);
  for (const Pair& p : pairs_) {
    if (d_used_[p.d] || t_used_[p.t]) continue;
    d_used_[p.d] = t_used_[p.t] = 1;
    ++s_.matched;
    err2_ += p.e2;
    last_[p.d].truth = static_cast<int>(p.t);
    const autonomy::ConeObservation& o = frame.cones[p.d];
    if (o.color == ObservedColor::Unknown) continue;
    const sim::ConeStatus& tc = truth[p.t];
    bool ok = false;
    if (o.color == ObservedColor::BigOrange || o.color == ObservedColor::SmallOrange) {
      ok = (o.color == ObservedColor::BigOrange) == (tc.role == tracks::ConeRole::BigOrange) &&
           tc.role != tracks::ConeRole::Left && tc.role != tracks::ConeRole::Right;
    } else {
      bool left = tc.role == tracks::ConeRole::Left;
      if (tc.role != tracks::ConeRole::Left && tc.role != tracks::ConeRole::Right)
        left = tracks::project(track_.centerline, track_.centerline_closed,
                               Eigen::Vector2d(tc.x0_m, tc.y0_m))
                   .lateral_m >= 0.0;
      ok = (o.color == ObservedColor::Left) == left;
    }
    ++s_.coloured;
    s_.colour_correct += ok;
    last_[p.d].coloured = true;
    last_[p.d].correct = ok;
    if (last_[p.d].range_m <= 10.0) {
      ++s_.coloured_10m;
      s_.colour_correct_10m += ok;
    }
  }
  for (const char u : d_used_) s_.false_positives += u == 0;
}

PerceptionSummary PerceptionProbe::summary(const std::string& source) const {
  PerceptionSummary out = s_;
  out.cones = source;
  out.mean_detections = s_.frames ? static_cast<double>(detections_) / s_.frames : 0.0;
  out.position_rmse_m = s_.matched ? std::sqrt(err2_ / s_.matched) : 0.0;
  return out;
}

}  // namespace shark::scenarios
