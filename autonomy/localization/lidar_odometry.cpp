// LiDAR odometry: preprocessing (mount, deskew, ground removal) and PCL
// registration. The only translation unit that includes PCL (slow to compile).
#include "autonomy/localization/lidar_odometry.h"

#include "autonomy/motion.h"
#include "autonomy/point_search.h"

// GCC 12 reports a false -Warray-bounds in Eigen's unaligned SSE loads of a
// Vector3f inside PCL's registration templates (Umeyama, 2-D estimation);
// the warning is emitted at instantiation, so it is silenced for this file.
#pragma GCC diagnostic ignored "-Warray-bounds"
#include <pcl/filters/voxel_grid.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/registration/gicp.h>
#include <pcl/registration/icp.h>
#include <pcl/registration/ndt.h>
#include <pcl/registration/transformation_estimation_2D.h>
#include <pcl/search/kdtree.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace shark::autonomy {

const char* to_string(RegistrationMethod m) {
  switch (m) {
    case RegistrationMethod::Icp:
      return "icp";
    case RegistrationMethod::Gicp:
      return "gicp";
    case RegistrationMethod::Ndt:
      return "ndt";
  }
  return "?";
}

namespace {

using Point = pcl::PointXYZ;
using Cloud = pcl::PointCloud<Point>;
using Tree = pcl::search::KdTree<Point>;

const float* xyz_of(const Cloud& c) { return c.empty() ? nullptr : &c.points[0].x; }
constexpr std::size_t kPointStride = sizeof(Point) / sizeof(float);

// PCL's point-to-point correspondences (CorrespondenceEstimation: each source
// point's nearest target point, kept when within the maximum distance, in
// the source's order), the nearest points found in one batch (PointSearch:
// what the k-d tree PCL searches point by point answers, bit for bit).
class BatchCorrespondences
    : public pcl::registration::CorrespondenceEstimation<Point, Point, float> {
 public:
  const PointSearch* target_search = nullptr;  // over the target cloud

  void determineCorrespondences(pcl::Correspondences& correspondences,
                                double max_distance) override {
    if (!target_search) throw std::logic_error("BatchCorrespondences: no target search");
    if (!initCompute()) return;
    const double max_dist_sqr = max_distance * max_distance;
    const pcl::Indices& idx = *indices_;
    queries_.clear();
    for (const pcl::index_t i : idx) queries_.push_back((*input_)[static_cast<std::size_t>(i)]);
    target_search->nearest(xyz_of(queries_), queries_.size(), kPointStride, match_, d2_);
    correspondences.resize(idx.size());
    std::size_t n = 0;
    for (std::size_t k = 0; k < idx.size(); ++k) {
      if (d2_[k] > max_dist_sqr) continue;  // also an empty target (+inf)
      correspondences[n++] = pcl::Correspondence(idx[k], match_[k], d2_[k]);
    }
    correspondences.resize(n);
    deinitCompute();
  }

  pcl::registration::CorrespondenceEstimationBase<Point, Point, float>::Ptr clone() const override {
    return pcl::make_shared<BatchCorrespondences>(*this);
  }

 private:
  Cloud queries_;
  std::vector<int> match_;
  std::vector<float> d2_;
};

void validate(const LidarOdometryConfig& c) {
  auto require = [](bool ok, const char* what) {
    if (!ok) throw std::invalid_argument(std::string("LidarOdometryConfig: ") + what);
  };
  require(c.min_range_m >= 0.0 && c.max_range_m > c.min_range_m,
          "need 0 <= min_range_m < max_range_m");
  require(c.ground_cell_m > 0.0, "ground_cell_m must be > 0");
  require(c.max_range_m / c.ground_cell_m <= 2000.0, "ground_cell_m too small for max_range_m");
  require(c.ground_clearance_m >= 0.0, "ground_clearance_m must be >= 0");
  require(c.ground_tolerance_m > 0.0, "ground_tolerance_m must be > 0");
  require(c.voxel_leaf_m > 0.0, "voxel_leaf_m must be > 0");
  require(c.max_correspondence_m > 0.0, "max_correspondence_m must be > 0");
  require(c.max_iterations >= 1, "max_iterations must be >= 1");
  require(c.min_points >= 3.0, "min_points must be >= 3");
  require(c.max_fitness_m2 > 0.0, "max_fitness_m2 must be > 0");
  require(c.min_inlier_fraction >= 0.0 && c.min_inlier_fraction <= 1.0,
          "min_inlier_fraction must be in [0, 1]");
  require(c.base_std_xy_m >= 0.0 && c.base_std_yaw_rad >= 0.0, "base stds must be >= 0");
  require(c.covariance_inflation > 0.0, "covariance_inflation must be > 0");
  require(c.ndt_resolution_m > 0.0 && c.ndt_step_m > 0.0, "NDT resolution and step must be > 0");
  for (double v : {c.mount.x_m, c.mount.y_m, c.mount.z_m, c.mount.roll_rad, c.mount.pitch_rad,
                   c.mount.yaw_rad}) {
    require(std::isfinite(v), "mount must be finite");
  }
}

double wrap(double a) { return std::atan2(std::sin(a), std::cos(a)); }

Eigen::Matrix4f to_matrix(const Eigen::Vector3d& d) {
  Eigen::Matrix4f m = Eigen::Matrix4f::Identity();
  const float c = static_cast<float>(std::cos(d.z())), s = static_cast<float>(std::sin(d.z()));
  m(0, 0) = c;
  m(0, 1) = -s;
  m(1, 0) = s;
  m(1, 1) = c;
  m(0, 3) = static_cast<float>(d.x());
  m(1, 3) = static_cast<float>(d.y());
  return m;
}

// SE(2) part of a 3-D rigid transform: x, y and the heading of the rotated x axis.
Eigen::Vector3d to_se2(const Eigen::Matrix4f& m) {
  return {m(0, 3), m(1, 3), std::atan2(static_cast<double>(m(1, 0)), static_cast<double>(m(0, 0)))};
}

}  // namespace

struct LidarOdometry::Impl {
  LidarOdometryConfig cfg;
  Eigen::Matrix3f mount_r;
  Eigen::Vector3f mount_t;

  bool has_prev = false;
  double prev_stamp = 0.0;
  Cloud::Ptr prev{new Cloud};
  PointSearch prev_search;  // over prev
  // ICP's own k-d tree, never built: its correspondences come from
  // prev_search (BatchCorrespondences), so ICP is told not to build it.
  Tree::Ptr unbuilt_tree{new Tree};
  pcl::shared_ptr<BatchCorrespondences> correspondences{new BatchCorrespondences};

  // Per-scan buffers, kept to avoid allocating in the loop.
  std::vector<Eigen::Vector3f> pts;
  std::vector<int> cell_of;
  std::vector<float> cell_min;      // lowest z, then lowest residual to the plane
  std::vector<int> cell_min_point;  // index of the lowest point
  std::vector<float> cell_ground;   // ground residual per cell
  std::vector<unsigned char> cell_trusted;
  int grid_n = 0;
  double grid_half_m = 0.0;
  Cloud::Ptr kept{new Cloud};
  Cloud::Ptr cur{new Cloud};
  Cloud aligned;
  pcl::VoxelGrid<Point> voxel;
  pcl::IterativeClosestPoint<Point, Point> icp;
  pcl::GeneralizedIterativeClosestPoint<Point, Point> gicp;
  pcl::NormalDistributionsTransform<Point, Point> ndt;
  Cloud eval_queries;                         // cur moved by the solution
  std::vector<Eigen::Vector2d> eval_rotated;  // cur's (x, y) rotated by it
  std::vector<int> nn_index;
  std::vector<float> nn_d2;
  int last_input = 0;
  int last_ground = 0;

  explicit Impl(const LidarOdometryConfig& c) : cfg(c) {
    validate(cfg);
    const auto& m = cfg.mount;
    mount_r = mount_rotation(m);
    mount_t = mount_translation(m);
    grid_half_m = cfg.max_range_m + std::hypot(m.x_m, m.y_m) + cfg.ground_cell_m;
    grid_n = static_cast<int>(std::ceil(2.0 * grid_half_m / cfg.ground_cell_m));
    const auto cells = static_cast<std::size_t>(grid_n) * static_cast<std::size_t>(grid_n);
    cell_min.resize(cells);
    cell_min_point.resize(cells);
    cell_ground.resize(cells);
    cell_trusted.resize(cells);

    const auto leaf = static_cast<float>(cfg.voxel_leaf_m);
    voxel.setLeafSize(leaf, leaf, leaf);

    icp.setTransformationEstimation(
        pcl::make_shared<pcl::registration::TransformationEstimation2D<Point, Point>>());
    correspondences->target_search = &prev_search;
    icp.setCorrespondenceEstimation(correspondences);
    icp.setMaxCorrespondenceDistance(cfg.max_correspondence_m);
    icp.setMaximumIterations(cfg.max_iterations);
    icp.setTransformationEpsilon(1e-8);
    icp.setEuclideanFitnessEpsilon(1e-8);

    gicp.setMaxCorrespondenceDistance(cfg.max_correspondence_m);
    gicp.setMaximumIterations(cfg.max_iterations);
    gicp.setTransformationEpsilon(1e-8);
    gicp.setCorrespondenceRandomness(10);

    ndt.setResolution(static_cast<float>(cfg.ndt_resolution_m));
    ndt.setStepSize(cfg.ndt_step_m);
    ndt.setMaximumIterations(cfg.max_iterations);
    ndt.setTransformationEpsilon(1e-4);
  }

  // Mount, range filter, deskew: pts in the scan-start body frame.
  void to_body(const LidarScan& scan, const Eigen::Vector3d& vel) {
    pts.clear();
    const bool deskew =
        cfg.deskew && vel.allFinite() && (vel.x() != 0.0 || vel.y() != 0.0 || vel.z() != 0.0);
    const auto rmin2 = static_cast<float>(cfg.min_range_m * cfg.min_range_m);
    const auto rmax2 = static_cast<float>(cfg.max_range_m * cfg.max_range_m);
    for (const LidarPoint& p : scan.points) {
      const Eigen::Vector3f s(p.x_m, p.y_m, p.z_m);
      if (!s.allFinite()) continue;
      const float r2 = s.squaredNorm();
      if (r2 < rmin2 || r2 > rmax2) continue;
      Eigen::Vector3f b = mount_r * s + mount_t;
      if (deskew && std::isfinite(p.time_offset_s) && p.time_offset_s > 0.0f) {
        double cq = 1.0, sq = 0.0;
        const Eigen::Vector3d q =
            integrate_body_motion(vel.x(), vel.y(), vel.z(), p.time_offset_s, cq, sq);
        const auto c = static_cast<float>(cq), sn = static_cast<float>(sq);
        b = Eigen::Vector3f(c * b.x() - sn * b.y() + static_cast<float>(q.x()),
                            sn * b.x() + c * b.y() + static_cast<float>(q.y()), b.z());
      }
      pts.push_back(b);
    }
    last_input = static_cast<int>(pts.size());
  }

  int cell_index(const Eigen::Vector3f& p) const {
    const int ix = static_cast<int>(std::floor((p.x() + grid_half_m) / cfg.ground_cell_m));
    const int iy = static_cast<int>(std::floor((p.y() + grid_half_m) / cfg.ground_cell_m));
    if (ix < 0 || iy < 0 || ix >= grid_n || iy >= grid_n) return -1;
    return iy * grid_n + ix;
  }

  // Robust plane z = a + b x + c y through the cells' lowest points.
  Eigen::Vector3d fit_plane(const std::vector<int>& cells) const {
    Eigen::Vector3d plane(0.0, 0.0, 0.0);  // fallback: the calibrated ground z = 0
    std::vector<unsigned char> use(cells.size(), 1);
    const double tol = cfg.ground_tolerance_m;
    for (int iter = 0; iter < 4; ++iter) {
      Eigen::Matrix3d a = Eigen::Matrix3d::Zero();
      Eigen::Vector3d rhs = Eigen::Vector3d::Zero();
      int n = 0;
      for (std::size_t k = 0; k < cells.size(); ++k) {
        if (!use[k]) continue;
        const Eigen::Vector3f& p = pts[static_cast<std::size_t>(cell_min_point[cells[k]])];
        const Eigen::Vector3d row(1.0, p.x(), p.y());
        a += row * row.transpose();
        rhs += row * static_cast<double>(p.z());
        ++n;
      }
      if (n < 3) break;
      const Eigen::LDLT<Eigen::Matrix3d> ldlt(a);
      const Eigen::Vector3d sol = ldlt.solve(rhs);
      if (ldlt.info() != Eigen::Success || !sol.allFinite() || ldlt.rcond() < 1e-10) {
        // Collinear cells (e.g. a single row): a level plane at their mean height.
        plane = Eigen::Vector3d(rhs(0) / n, 0.0, 0.0);
      } else {
        plane = sol;
      }
      bool changed = false;
      for (std::size_t k = 0; k < cells.size(); ++k) {
        const Eigen::Vector3f& p = pts[static_cast<std::size_t>(cell_min_point[cells[k]])];
        const double res = p.z() - (plane(0) + plane(1) * p.x() + plane(2) * p.y());
        // Later passes use the tolerance; the first is pulled up by cone-top cells.
        const unsigned char u = res <= (iter == 0 ? 2.0 * tol : tol) ? 1 : 0;
        changed |= u != use[k];
        use[k] = u;
      }
      if (!changed) break;
    }
    return plane;
  }

  // Keeps the points above the local ground in `kept`.
  void remove_ground() {
    std::fill(cell_min.begin(), cell_min.end(), std::numeric_limits<float>::infinity());
    cell_of.resize(pts.size());
    std::vector<int> cells;
    for (std::size_t i = 0; i < pts.size(); ++i) {
      const int c = cell_index(pts[i]);
      cell_of[i] = c;
      if (c < 0) continue;
      if (cell_min[c] == std::numeric_limits<float>::infinity()) cells.push_back(c);
      if (pts[i].z() < cell_min[c]) {
        cell_min[c] = pts[i].z();
        cell_min_point[c] = static_cast<int>(i);
      }
    }
    const Eigen::Vector3d plane = fit_plane(cells);
    auto residual = [&](const Eigen::Vector3f& p) {
      return static_cast<float>(p.z() - (plane(0) + plane(1) * p.x() + plane(2) * p.y()));
    };
    // Lowest residual per cell: the local ground relative to the plane.
    for (int c : cells) cell_min[c] = std::numeric_limits<float>::infinity();
    for (std::size_t i = 0; i < pts.size(); ++i) {
      const int c = cell_of[i];
      if (c >= 0) cell_min[c] = std::min(cell_min[c], residual(pts[i]));
    }
    const auto tol = static_cast<float>(cfg.ground_tolerance_m);
    const auto clearance = static_cast<float>(cfg.ground_clearance_m);
    const float inf = std::numeric_limits<float>::infinity();
    for (int c : cells) cell_trusted[c] = cell_min[c] <= tol ? 1 : 0;
    // Calls f(neighbour) for the 8 neighbours of c that hold points.
    auto for_neighbours = [&](int c, auto&& f) {
      const int cx = c % grid_n, cy = c / grid_n;
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
          const int x = cx + dx, y = cy + dy;
          if ((dx == 0 && dy == 0) || x < 0 || y < 0 || x >= grid_n || y >= grid_n) continue;
          const int nb = y * grid_n + x;
          if (cell_min[nb] != inf) f(nb);
        }
      }
    };
    // A minimum well above its neighbours' is a cone seen where the rings
    // missed the ground (far cells): not ground. Undulation changes the ground
    // by less than the clearance from one cell to the next. A cell without
    // ground-like neighbours is held to the plane itself.
    for (int c : cells) {
      if (!cell_trusted[c]) continue;
      float lowest = inf;
      for_neighbours(c, [&](int nb) {
        if (cell_trusted[nb] == 1) lowest = std::min(lowest, cell_min[nb]);
      });
      const float ref = lowest != inf ? lowest : 0.0f;
      if (cell_min[c] > ref + clearance) cell_trusted[c] = 2;  // revoked
    }
    for (int c : cells) {
      if (cell_trusted[c] == 1) {
        cell_ground[c] = cell_min[c];
        continue;
      }
      // Only objects seen here: the neighbours' ground, else the plane.
      float sum = 0.0f;
      int n = 0;
      for_neighbours(c, [&](int nb) {
        if (cell_trusted[nb] != 1) return;
        sum += cell_min[nb];
        ++n;
      });
      cell_ground[c] = n > 0 ? sum / static_cast<float>(n) : 0.0f;
    }
    kept->clear();
    int ground = 0;
    for (std::size_t i = 0; i < pts.size(); ++i) {
      const int c = cell_of[i];
      if (c < 0) continue;
      if (residual(pts[i]) - cell_ground[c] > clearance) {
        kept->push_back(Point(pts[i].x(), pts[i].y(), pts[i].z()));
      } else {
        ++ground;
      }
    }
    last_ground = ground;
  }

  void preprocess(const LidarScan& scan, const Eigen::Vector3d& vel) {
    to_body(scan, vel);
    remove_ground();
    cur.reset(new Cloud);  // the previous cloud keeps its own buffer
    if (kept->empty()) return;
    voxel.setInputCloud(kept);
    voxel.filter(*cur);
  }

  // Registers cur onto prev from the guess; returns the SE(2) delta and whether
  // the method reported convergence.
  bool register_clouds(const Eigen::Vector3d& guess, Eigen::Vector3d& delta) {
    const Eigen::Matrix4f init = to_matrix(guess);
    Eigen::Matrix4f result = init;
    bool converged = false;
    switch (cfg.method) {
      case RegistrationMethod::Icp:
        icp.setInputSource(cur);
        icp.setInputTarget(prev);
        icp.setSearchMethodTarget(unbuilt_tree, true);
        icp.align(aligned, init);
        converged = icp.hasConverged();
        result = icp.getFinalTransformation();
        break;
      case RegistrationMethod::Gicp:
        gicp.setInputSource(cur);
        gicp.setInputTarget(prev);
        gicp.align(aligned, init);
        converged = gicp.hasConverged();
        result = gicp.getFinalTransformation();
        break;
      case RegistrationMethod::Ndt:
        ndt.setInputSource(cur);
        ndt.setInputTarget(prev);
        ndt.align(aligned, init);
        converged = ndt.hasConverged();
        result = ndt.getFinalTransformation();
        break;
    }
    delta = to_se2(result);
    return converged && delta.allFinite();
  }

  // Point-to-point residuals at the solution: fitness, inliers, covariance.
  bool evaluate(const Eigen::Vector3d& d, OdometryResult& out) {
    const double c = std::cos(d.z()), s = std::sin(d.z());
    const double max_d2 = cfg.max_correspondence_m * cfg.max_correspondence_m;
    Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
    double sum_e2 = 0.0, sum_d2 = 0.0;
    int n = 0;
    eval_queries.clear();
    eval_rotated.clear();
    for (const Point& p : cur->points) {
      const double rx = c * p.x - s * p.y, ry = s * p.x + c * p.y;
      eval_rotated.emplace_back(rx, ry);
      eval_queries.push_back(
          Point(static_cast<float>(rx + d.x()), static_cast<float>(ry + d.y()), p.z));
    }
    prev_search.nearest(xyz_of(eval_queries), eval_queries.size(), kPointStride, nn_index, nn_d2);
    for (std::size_t k = 0; k < eval_queries.size(); ++k) {
      if (nn_index[k] < 0) continue;
      if (nn_d2[k] > max_d2) continue;
      const Point& q = eval_queries[k];
      const double rx = eval_rotated[k].x(), ry = eval_rotated[k].y();
      const Point& t = prev->points[static_cast<std::size_t>(nn_index[k])];
      const double ex = q.x - t.x, ey = q.y - t.y;
      sum_e2 += ex * ex + ey * ey;
      sum_d2 += nn_d2[k];
      // J = [1 0 -ry; 0 1 rx]
      Eigen::Matrix<double, 2, 3> j;
      j << 1.0, 0.0, -ry, 0.0, 1.0, rx;
      h += j.transpose() * j;
      ++n;
    }
    out.points = static_cast<int>(cur->size());
    if (n < 3) return false;
    out.fitness_m2 = sum_d2 / n;
    const double inliers = static_cast<double>(n) / static_cast<double>(cur->size());
    const Eigen::FullPivLU<Eigen::Matrix3d> lu(h);
    if (!lu.isInvertible() || lu.rcond() < 1e-9) return false;
    const double sigma2 = n > 2 ? sum_e2 / std::max(1, 2 * n - 3) : sum_e2;
    out.covariance = cfg.covariance_inflation * sigma2 * lu.inverse();
    out.covariance(0, 0) += cfg.base_std_xy_m * cfg.base_std_xy_m;
    out.covariance(1, 1) += cfg.base_std_xy_m * cfg.base_std_xy_m;
    out.covariance(2, 2) += cfg.base_std_yaw_rad * cfg.base_std_yaw_rad;
    out.covariance = 0.5 * (out.covariance + out.covariance.transpose());
    return out.fitness_m2 <= cfg.max_fitness_m2 && inliers >= cfg.min_inlier_fraction &&
           out.covariance.allFinite();
  }

  OdometryResult process(const LidarScan& scan, const Eigen::Vector3d& guess_in,
                         const Eigen::Vector3d& vel) {
    OdometryResult out;
    if (!std::isfinite(scan.stamp_s)) return out;
    // A repeated (frozen) scan carries no new motion; keep the previous one.
    if (has_prev && scan.stamp_s == prev_stamp) return out;
    preprocess(scan, vel);
    out.points = static_cast<int>(cur->size());
    const bool usable = static_cast<double>(cur->size()) >= cfg.min_points;
    const bool pair = has_prev && scan.stamp_s > prev_stamp;
    if (pair && usable) {
      out.dt_s = scan.stamp_s - prev_stamp;
      const Eigen::Vector3d guess = guess_in.allFinite() ? guess_in : Eigen::Vector3d::Zero();
      Eigen::Vector3d delta;
      bool ok = false;
      try {
        ok = register_clouds(guess, delta);
      } catch (const std::exception&) {
        ok = false;  // PCL may throw on degenerate input; the loop must not
      }
      if (ok) {
        out.valid = evaluate(delta, out);
        out.delta = Eigen::Vector3d(delta.x(), delta.y(), wrap(delta.z()));
      }
    }
    // The current scan becomes the reference (even after a failed match, so a
    // bad pair does not poison the next one).
    if (usable) {
      prev = cur;
      prev_search.build(xyz_of(*prev), prev->size(), kPointStride);
      prev_stamp = scan.stamp_s;
      has_prev = true;
    } else {
      has_prev = false;
    }
    return out;
  }
};

LidarOdometry::LidarOdometry(const LidarOdometryConfig& cfg) : impl_(std::make_unique<Impl>(cfg)) {}
LidarOdometry::~LidarOdometry() = default;

OdometryResult LidarOdometry::process(const LidarScan& scan, const Eigen::Vector3d& guess,
                                      const Eigen::Vector3d& body_velocity) {
  return impl_->process(scan, guess, body_velocity);
}

void LidarOdometry::reset() {
  impl_->has_prev = false;
  impl_->prev.reset(new Cloud);
  impl_->prev_search.build(nullptr, 0, kPointStride);
}

std::vector<Eigen::Vector3f> LidarOdometry::last_cloud() const {
  std::vector<Eigen::Vector3f> out;
  out.reserve(impl_->cur->size());
  for (const Point& p : impl_->cur->points) out.emplace_back(p.x, p.y, p.z);
  return out;
}

int LidarOdometry::last_input_points() const { return impl_->last_input; }
int LidarOdometry::last_ground_points() const { return impl_->last_ground; }

}  // namespace shark::autonomy
