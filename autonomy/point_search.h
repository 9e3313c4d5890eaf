// Nearest-neighbour and radius queries over a point cloud, a whole batch of
// queries in one call, shared by the LiDAR modules (odometry's ICP, the cone
// detector's clustering).
//
// The tree is the one pcl::KdTreeFLANN builds (FLANN's single k-d tree, at
// most 15 points a leaf, exact search) over the same points, and each query
// runs FLANN's search with PCL's parameters, so every answer is what
// pcl::search::KdTree gives for that query: the same indices, the same
// squared distances to the bit, in the same order. What differs is the call:
// FLANN's search loop is an OpenMP region, and PCL opens one per point it
// asks about; a batch here opens none (this code is built without OpenMP).
// On a VM where futex calls are dear that region cost ~8 us a query, 0.8 s
// of the default scenario's 5 s.
//
// Points are x, y, z floats `stride` floats apart (4 for pcl::PointXYZ).
// The queries reuse buffers inside the object: one PointSearch serves one
// thread at a time.
#pragma once

#include <cstddef>
#include <memory>
#include <vector>

namespace shark::autonomy {

class PointSearch {
 public:
  PointSearch();
  ~PointSearch();
  PointSearch(PointSearch&&) noexcept;
  PointSearch& operator=(PointSearch&&) noexcept;

  // Builds the tree over the finite ones of the n points (indices stay the
  // input's, as pcl::KdTreeFLANN maps them).
  void build(const float* xyz, std::size_t n, std::size_t stride);
  // Points in the tree.
  std::size_t size() const;

  // Each query's nearest point: its index and squared distance, or -1 and
  // +inf when the tree is empty.
  void nearest(const float* xyz, std::size_t n, std::size_t stride, std::vector<int>& index,
               std::vector<float>& d2) const;

  // For each of the built points, the points within `radius` of it (itself
  // included), unsorted, as pcl::search::KdTree(sorted = false)::radiusSearch
  // gives them; an empty list for a point left out as not finite.
  void neighbours_of_each(double radius, std::vector<std::vector<int>>& out) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace shark::autonomy
