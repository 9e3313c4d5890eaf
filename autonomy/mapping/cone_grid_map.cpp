#include "autonomy/mapping/cone_grid_map.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "common/math.h"

namespace shark::autonomy {

namespace {

// Raster::color_class of a map colour: 0 none, 1 left, 2 right, 3 small
// orange, 4 big orange, the order of ObservedColor.
static_assert(static_cast<int>(ObservedColor::Unknown) == 0 &&
              static_cast<int>(ObservedColor::Left) == 1 &&
              static_cast<int>(ObservedColor::Right) == 2 &&
              static_cast<int>(ObservedColor::SmallOrange) == 3 &&
              static_cast<int>(ObservedColor::BigOrange) == 4);
std::uint8_t raster_class(ObservedColor c) { return static_cast<std::uint8_t>(c); }

std::int32_t floor_div(std::int32_t a, std::int32_t b) {
  return a >= 0 ? a / b : -((-a + b - 1) / b);
}

std::int32_t unpack_x(std::int64_t k) { return static_cast<std::int32_t>(k >> 32); }
std::int32_t unpack_y(std::int64_t k) {
  return static_cast<std::int32_t>(static_cast<std::uint32_t>(k & 0xffffffffll));
}

}  // namespace

ConeGridMap::ConeGridMap(const ConeMapConfig& cfg) : cfg_(cfg) {}

std::int32_t ConeGridMap::cell_index(double v) const {
  return static_cast<std::int32_t>(std::floor(v / cfg_.cell_m));
}

ConeGridMap::Tile& ConeGridMap::tile(std::int32_t tx, std::int32_t ty) {
  auto [it, made] = tiles_.try_emplace(key(tx, ty));
  if (made) {
    const std::size_t n = static_cast<std::size_t>(cfg_.tile_cells) * cfg_.tile_cells;
    it->second.s.assign(n, 0.0f);
    it->second.colour.assign(n, std::array<float, kClasses>{});
  }
  return it->second;
}

const ConeGridMap::Tile* ConeGridMap::find_tile(std::int32_t tx, std::int32_t ty) const {
  const auto it = tiles_.find(key(tx, ty));
  return it == tiles_.end() ? nullptr : &it->second;
}

float* ConeGridMap::cell(std::int32_t cx, std::int32_t cy, std::array<float, kClasses>** colour) {
  const std::int32_t n = cfg_.tile_cells;
  const std::int32_t tx = floor_div(cx, n), ty = floor_div(cy, n);
  Tile& t = tile(tx, ty);
  const std::size_t i = static_cast<std::size_t>(cy - ty * n) * n + (cx - tx * n);
  if (colour) *colour = &t.colour[i];
  return &t.s[i];
}

const float* ConeGridMap::cell(std::int32_t cx, std::int32_t cy,
                               const std::array<float, kClasses>** colour) const {
  const std::int32_t n = cfg_.tile_cells;
  const std::int32_t tx = floor_div(cx, n), ty = floor_div(cy, n);
  const Tile* t = find_tile(tx, ty);
  if (!t) return nullptr;
  const std::size_t i = static_cast<std::size_t>(cy - ty * n) * n + (cx - tx * n);
  if (colour) *colour = &t->colour[i];
  return &t->s[i];
}

double ConeGridMap::log_odds(double x_m, double y_m) const {
  const float* s = cell(cell_index(x_m), cell_index(y_m), nullptr);
  return s ? *s : 0.0;
}

void ConeGridMap::integrate(const std::vector<ConeObservation>& world, const MapView& view) {
  const double lo = cfg_.min_log_odds, hi = cfg_.max_log_odds;
  // Each detection's footprint: its covariance, floored and capped per axis,
  // and the height of its evidence (eq. 17's lomeas at its centre).
  const double smin2 = cfg_.footprint_sigma_min_m * cfg_.footprint_sigma_min_m;
  const double smax2 = cfg_.footprint_sigma_max_m * cfg_.footprint_sigma_max_m;
  const double cut2 = cfg_.footprint_cutoff_sigma * cfg_.footprint_cutoff_sigma;
  footprints_.clear();
  for (const auto& c : world) {
    if (!std::isfinite(c.x_m) || !std::isfinite(c.y_m)) continue;
    Footprint f;
    f.x = c.x_m;
    f.y = c.y_m;
    double a = std::clamp(c.var_x_m2, smin2, smax2), d = std::clamp(c.var_y_m2, smin2, smax2);
    double b = c.cov_xy_m2;
    const double lim = 0.95 * std::sqrt(a * d);
    b = std::clamp(b, -lim, lim);
    const double det = a * d - b * b;
    f.ia = d / det;
    f.ib = -b / det;
    f.id = a / det;
    f.radius = cfg_.footprint_cutoff_sigma * std::sqrt(std::max(a, d));
    // A principal axis wider than the cap: the footprint is cut to the cap,
    // its height scaled by cap / sigma (a vague detection is less sure of
    // each cell it covers than a sharp one).
    double thin = 1.0;
    if (std::isfinite(c.var_x_m2) && std::isfinite(c.var_y_m2) && std::isfinite(c.cov_xy_m2)) {
      const double mean = 0.5 * (c.var_x_m2 + c.var_y_m2);
      const double half = std::hypot(0.5 * (c.var_x_m2 - c.var_y_m2), c.cov_xy_m2);
      for (const double l : {mean + half, mean - half})
        if (l > smax2) thin *= cfg_.footprint_sigma_max_m / std::sqrt(l);
    }
    f.height = std::clamp(c.confidence, 0.0, 1.0) * cfg_.hit_log_odds * thin;
    // Colour evidence of the detection.
    switch (c.color) {
      case ObservedColor::SmallOrange:
        f.colour[2] = 1.0f;
        break;
      case ObservedColor::BigOrange:
        f.colour[3] = 1.0f;
        break;
      default: {
        // Layout evidence from where the size could not be told says
        // nothing about orange against not (ConeGridMap::make_cone).
        const int o = view.side_from_layout && !c.size_known ? 4 : 0;
        if (c.p_left > 0.0 || c.p_right > 0.0) {
          f.colour[o] = static_cast<float>(c.p_left);
          f.colour[o + 1] = static_cast<float>(c.p_right);
        } else if (c.color == ObservedColor::Left) {
          f.colour[o] = 1.0f;
        } else if (c.color == ObservedColor::Right) {
          f.colour[o + 1] = 1.0f;
        }
      }
    }
    footprints_.push_back(f);
  }
  // Negative evidence first, against this frame's detections: occupied cells
  // in view that no detection explains (none within the clearing radius, none
  // whose footprint covers them).
  scratch_.clear();
  const double clear2 = cfg_.miss_clear_radius_m * cfg_.miss_clear_radius_m;
  for (const Key k : active_) {
    const double x = (unpack_x(k) + 0.5) * cfg_.cell_m, y = (unpack_y(k) + 0.5) * cfg_.cell_m;
    const double dx = x - view.x_m, dy = y - view.y_m;
    const double r = std::hypot(dx, dy);
    if (r < view.min_range_m || r > view.max_range_m) continue;
    if (std::abs(wrap_angle(std::atan2(dy, dx) - view.yaw_rad)) > view.half_fov_rad) continue;
    bool explained = false;
    for (const Footprint& f : footprints_) {
      const double ex = x - f.x, ey = y - f.y;
      if (ex * ex + ey * ey <= clear2 ||
          f.ia * ex * ex + 2.0 * f.ib * ex * ey + f.id * ey * ey <= cut2) {
        explained = true;
        break;
      }
    }
    if (!explained) scratch_.push_back(k);
  }
  for (const Key k : scratch_) {
    float* s = cell(unpack_x(k), unpack_y(k), nullptr);
    *s = static_cast<float>(std::clamp(*s + cfg_.miss_log_odds, lo, hi));
    if (*s <= 0.0f) active_.erase(k);
  }
  // Positive evidence: each detection's Gaussian footprint (eq. 17).
  for (const Footprint& f : footprints_) {
    const std::int32_t x0 = cell_index(f.x - f.radius), x1 = cell_index(f.x + f.radius);
    const std::int32_t y0 = cell_index(f.y - f.radius), y1 = cell_index(f.y + f.radius);
    for (std::int32_t cy = y0; cy <= y1; ++cy) {
      for (std::int32_t cx = x0; cx <= x1; ++cx) {
        const double ex = (cx + 0.5) * cfg_.cell_m - f.x, ey = (cy + 0.5) * cfg_.cell_m - f.y;
        const double m = f.ia * ex * ex + 2.0 * f.ib * ex * ey + f.id * ey * ey;
        if (m > cut2) continue;
        const double g = std::exp(-0.5 * m);
        std::array<float, kClasses>* col = nullptr;
        float* s = cell(cx, cy, &col);
        *s = static_cast<float>(std::clamp(*s + f.height * g, lo, hi));
        for (int k = 0; k < kClasses; ++k) (*col)[k] += static_cast<float>(g) * f.colour[k];
        if (*s > 0.0f) active_.insert(key(cx, cy));
      }
    }
  }
}

ObservedColor ConeGridMap::colour_of(const std::array<double, kClasses>& col, double* p_left,
                                     double* p_right) {
  // Orange against a boundary colour by the evidence that can tell them
  // apart: the camera's classes, the LiDAR's height test and its colour CNN
  // where the height test would have found a big cone. Farther, a big cone
  // looks small to the LiDAR and its CNN votes only for the side: at a start
  // gate ~20 m of such votes came in per lap (a big orange cone of
  // autocross_c, 10 laps: 797.7 big orange, 782.5 + 157.3 from the CNN beyond
  // 10 m, 0.7 from the camera), and outvoted the height test. The side
  // itself comes from all the evidence.
  const double left = col[0] + col[4], right = col[1] + col[5];
  const double lr = left + right;
  if (col[2] + col[3] > col[0] + col[1])
    return col[3] >= col[2] ? ObservedColor::BigOrange : ObservedColor::SmallOrange;
  if (!(lr > 0.0)) return ObservedColor::Unknown;
  if (p_left) *p_left = left / lr;
  if (p_right) *p_right = right / lr;
  return left >= right ? ObservedColor::Left : ObservedColor::Right;
}

MappedCone ConeGridMap::make_cone(const std::vector<Key>& cells) const {
  double sw = 0.0, sx = 0.0, sy = 0.0, sxx = 0.0, syy = 0.0, sxy = 0.0, peak = 0.0;
  std::array<double, kClasses> col{};
  for (const Key k : cells) {
    const std::int32_t cx = unpack_x(k), cy = unpack_y(k);
    const std::array<float, kClasses>* c = nullptr;
    const double w = *cell(cx, cy, &c);
    const double x = (cx + 0.5) * cfg_.cell_m, y = (cy + 0.5) * cfg_.cell_m;
    sw += w;
    sx += w * x;
    sy += w * y;
    sxx += w * x * x;
    syy += w * y * y;
    sxy += w * x * y;
    peak = std::max(peak, w);
    for (int i = 0; i < kClasses; ++i) col[i] += (*c)[i];
  }
  MappedCone m;
  m.x_m = sx / sw;
  m.y_m = sy / sw;
  const double cell2 = cfg_.cell_m * cfg_.cell_m / 12.0;
  m.var_x_m2 = std::max(0.0, sxx / sw - m.x_m * m.x_m) + cell2;
  m.var_y_m2 = std::max(0.0, syy / sw - m.y_m * m.y_m) + cell2;
  m.cov_xy_m2 = sxy / sw - m.x_m * m.y_m;
  m.peak_log_odds = peak;
  m.cells = static_cast<int>(cells.size());
  m.mass = sw;
  m.color = colour_of(col, &m.p_left, &m.p_right);
  return m;
}

std::vector<MappedCone> ConeGridMap::cones(double x_m, double y_m, double radius_m) const {
  std::vector<MappedCone> out;
  // Seeds: occupied cells, in a fixed order so the result does not depend on hashing.
  std::vector<Key> seeds;
  const float thr = static_cast<float>(cfg_.occupied_log_odds);
  for (const Key k : active_) {
    const float* s = cell(unpack_x(k), unpack_y(k), nullptr);
    if (s && *s >= thr) seeds.push_back(k);
  }
  std::sort(seeds.begin(), seeds.end());
  std::unordered_set<Key> done;
  std::vector<Key> stack, blob, part[2];
  auto centre = [&](Key k) {
    return std::array<double, 2>{(unpack_x(k) + 0.5) * cfg_.cell_m,
                                 (unpack_y(k) + 0.5) * cfg_.cell_m};
  };
  auto emit = [&](const MappedCone& m) {
    if (m.mass < cfg_.min_blob_log_odds) return;
    if (radius_m > 0.0 && std::hypot(m.x_m - x_m, m.y_m - y_m) > radius_m) return;
    out.push_back(m);
  };
  for (const Key seed : seeds) {
    if (done.count(seed)) continue;
    blob.clear();
    stack.assign(1, seed);
    done.insert(seed);
    while (!stack.empty()) {
      const Key k = stack.back();
      stack.pop_back();
      blob.push_back(k);
      const std::int32_t cx = unpack_x(k), cy = unpack_y(k);
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          if (!dx && !dy) continue;
          const Key n = key(cx + dx, cy + dy);
          if (done.count(n)) continue;
          const float* ns = cell(cx + dx, cy + dy, nullptr);
          if (!ns || *ns < thr) continue;
          done.insert(n);
          stack.push_back(n);
        }
    }
    std::sort(blob.begin(), blob.end());
    const MappedCone whole = make_cone(blob);
    // Two cones standing close (the start line's big orange pairs, 0.6 m)
    // can make one blob: a blob wider than one cone is split in two by
    // weighted 2-means, kept split when the halves stand apart.
    double extent = 0.0;
    Key far_a = blob.front();
    for (const Key k : blob) {
      const auto c = centre(k);
      const double d = std::hypot(c[0] - whole.x_m, c[1] - whole.y_m);
      if (d > extent) extent = d, far_a = k;
    }
    if (2.0 * extent <= cfg_.split_extent_m) {
      emit(whole);
      continue;
    }
    Key far_b = far_a;
    double db = 0.0;
    const auto ca = centre(far_a);
    for (const Key k : blob) {
      const auto c = centre(k);
      const double d = std::hypot(c[0] - ca[0], c[1] - ca[1]);
      if (d > db) db = d, far_b = k;
    }
    std::array<double, 2> m0 = centre(far_a), m1 = centre(far_b);
    for (int it = 0; it < 10; ++it) {
      part[0].clear();
      part[1].clear();
      for (const Key k : blob) {
        const auto c = centre(k);
        const bool second =
            std::hypot(c[0] - m1[0], c[1] - m1[1]) < std::hypot(c[0] - m0[0], c[1] - m0[1]);
        part[second ? 1 : 0].push_back(k);
      }
      if (part[0].empty() || part[1].empty()) break;
      const MappedCone a = make_cone(part[0]), b = make_cone(part[1]);
      m0 = {a.x_m, a.y_m};
      m1 = {b.x_m, b.y_m};
    }
    if (part[0].empty() || part[1].empty() ||
        std::hypot(m0[0] - m1[0], m0[1] - m1[1]) < cfg_.min_cone_separation_m) {
      emit(whole);
      continue;
    }
    // Two cones leave a valley between them; one wide cone does not. Big
    // orange cones stand in pairs (the timing lines), and once S has reached
    // its clamp over the pair (every cone seen for a few seconds does) no
    // valley is left to tell them by: a wide big-orange blob is two cones.
    const float* mid =
        cell(cell_index(0.5 * (m0[0] + m1[0])), cell_index(0.5 * (m0[1] + m1[1])), nullptr);
    const double valley = mid ? *mid : 0.0;
    // A half whose peak is under half the other's is the other's tail (a
    // cone's camera footprints smeared along the rays), bumpy enough to show
    // a "valley": generated track 9 (autocross) split a cone of peak 8 into
    // it and a ghost of peak 1.3 0.5 m short of it.
    const double pa = make_cone(part[0]).peak_log_odds, pb = make_cone(part[1]).peak_log_odds;
    if (whole.color != ObservedColor::BigOrange &&
        (valley >= 0.8 * std::min(pa, pb) || std::min(pa, pb) < 0.5 * std::max(pa, pb))) {
      emit(whole);
      continue;
    }
    emit(make_cone(part[0]));
    emit(make_cone(part[1]));
  }
  std::sort(out.begin(), out.end(), [](const MappedCone& a, const MappedCone& b) {
    return a.x_m < b.x_m || (a.x_m == b.x_m && a.y_m < b.y_m);
  });
  return out;
}

std::size_t ConeGridMap::memory_bytes() const {
  const std::size_t n = static_cast<std::size_t>(cfg_.tile_cells) * cfg_.tile_cells;
  return tiles_.size() *
             (sizeof(Tile) + n * (sizeof(float) + sizeof(std::array<float, kClasses>))) +
         active_.size() * (sizeof(Key) + 2 * sizeof(void*));
}

ConeGridMap::Raster ConeGridMap::raster() const {
  Raster r;
  if (tiles_.empty()) return r;
  std::int32_t tx0 = std::numeric_limits<std::int32_t>::max(), ty0 = tx0;
  std::int32_t tx1 = std::numeric_limits<std::int32_t>::min(), ty1 = tx1;
  for (const auto& [k, t] : tiles_) {
    tx0 = std::min(tx0, unpack_x(k));
    tx1 = std::max(tx1, unpack_x(k));
    ty0 = std::min(ty0, unpack_y(k));
    ty1 = std::max(ty1, unpack_y(k));
  }
  const std::int32_t n = cfg_.tile_cells;
  r.width = (tx1 - tx0 + 1) * n;
  r.height = (ty1 - ty0 + 1) * n;
  r.x0_m = static_cast<double>(tx0) * n * cfg_.cell_m;
  r.y1_m = static_cast<double>(ty1 + 1) * n * cfg_.cell_m;
  r.log_odds.assign(static_cast<std::size_t>(r.width) * r.height, 0.0f);
  r.color_class.assign(r.log_odds.size(), 0);
  for (const auto& [k, t] : tiles_) {
    const std::int32_t bx = (unpack_x(k) - tx0) * n, by = (unpack_y(k) - ty0) * n;
    for (std::int32_t j = 0; j < n; ++j)
      for (std::int32_t i = 0; i < n; ++i) {
        const std::size_t src = static_cast<std::size_t>(j) * n + i;
        const std::size_t row = static_cast<std::size_t>(r.height - 1 - (by + j));
        const std::size_t dst = row * r.width + (bx + i);
        r.log_odds[dst] = t.s[src];
        if (t.s[src] >= cfg_.occupied_log_odds) {
          std::array<double, kClasses> c{};
          std::copy(t.colour[src].begin(), t.colour[src].end(), c.begin());
          r.color_class[dst] = raster_class(colour_of(c));
        }
      }
  }
  return r;
}

}  // namespace shark::autonomy
