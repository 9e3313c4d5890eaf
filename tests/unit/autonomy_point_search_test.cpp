// PointSearch answers every query as pcl::search::KdTree does (the LiDAR
// modules rely on it for bit-for-bit the same ICP and clusters): the same
// nearest index and squared distance, the same radius neighbours in the same
// order, the input's indices kept around points left out as not finite.
#include <gtest/gtest.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>

#include "autonomy/point_search.h"

namespace shark::autonomy {
namespace {

using Cloud = pcl::PointCloud<pcl::PointXYZ>;
constexpr std::size_t kStride = sizeof(pcl::PointXYZ) / sizeof(float);

// Cone-like clumps (a LiDAR scan's clusters) and scattered points, some
// repeated exactly, on the plane z = 0 as the detector clusters them, or in
// 3D as odometry matches them.
Cloud scene(std::uint32_t seed, bool flat) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-20.0f, 20.0f), d(-0.15f, 0.15f);
  Cloud c;
  for (int k = 0; k < 60; ++k) {
    const float cx = u(rng), cy = u(rng);
    for (int i = 0; i < 25; ++i)
      c.push_back(pcl::PointXYZ(cx + d(rng), cy + d(rng), flat ? 0.0f : 0.3f + d(rng)));
  }
  for (int i = 0; i < 500; ++i) c.push_back(pcl::PointXYZ(u(rng), u(rng), flat ? 0.0f : d(rng)));
  for (int i = 0; i < 20; ++i) c.push_back(c[static_cast<std::size_t>(37 * i)]);
  return c;
}

bool same_bits(float a, float b) { return std::memcmp(&a, &b, sizeof a) == 0; }

void expect_nearest_as_pcl(const Cloud& cloud, const Cloud& queries) {
  pcl::search::KdTree<pcl::PointXYZ> tree(true);
  tree.setInputCloud(Cloud::ConstPtr(new Cloud(cloud)));
  PointSearch s;
  s.build(&cloud[0].x, cloud.size(), kStride);
  std::vector<int> idx;
  std::vector<float> d2;
  s.nearest(&queries[0].x, queries.size(), kStride, idx, d2);
  ASSERT_EQ(idx.size(), queries.size());
  pcl::Indices ref_i;
  std::vector<float> ref_d;
  for (std::size_t q = 0; q < queries.size(); ++q) {
    ASSERT_EQ(tree.nearestKSearch(queries[q], 1, ref_i, ref_d), 1);
    EXPECT_EQ(idx[q], ref_i[0]) << "query " << q;
    EXPECT_TRUE(same_bits(d2[q], ref_d[0])) << "query " << q << ": " << d2[q] << " vs " << ref_d[0];
  }
}

TEST(PointSearch, NearestAsPclKdTree) {
  for (const bool flat : {false, true}) {
    const Cloud cloud = scene(7, flat);
    Cloud queries = scene(8, flat);
    // Queries on the cloud's own points (distance 0, duplicates among them).
    for (std::size_t i = 0; i < cloud.size(); i += 13) queries.push_back(cloud[i]);
    expect_nearest_as_pcl(cloud, queries);
  }
}

TEST(PointSearch, RadiusNeighboursAsPclKdTreeInItsOrder) {
  for (const double r : {0.05, 0.3, 1.5}) {
    const Cloud cloud = scene(11, true);
    pcl::search::KdTree<pcl::PointXYZ> tree(false);  // the detector's: unsorted
    tree.setInputCloud(Cloud::ConstPtr(new Cloud(cloud)));
    PointSearch s;
    s.build(&cloud[0].x, cloud.size(), kStride);
    std::vector<std::vector<int>> lists;
    s.neighbours_of_each(r, lists);
    ASSERT_EQ(lists.size(), cloud.size());
    pcl::Indices ref;
    std::vector<float> ref_d;
    std::size_t total = 0;
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      tree.radiusSearch(cloud[i], r, ref, ref_d);
      ASSERT_EQ(lists[i], std::vector<int>(ref.begin(), ref.end())) << "point " << i << " r " << r;
      total += ref.size();
    }
    EXPECT_GT(total, cloud.size());  // the clumps give points neighbours besides themselves
  }
}

TEST(PointSearch, NonFinitePointsLeftOutIndicesKept) {
  Cloud cloud = scene(3, false);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  cloud[5].x = nan;
  cloud[900].z = std::numeric_limits<float>::infinity();
  pcl::search::KdTree<pcl::PointXYZ> tree(false);
  tree.setInputCloud(Cloud::ConstPtr(new Cloud(cloud)));
  PointSearch s;
  s.build(&cloud[0].x, cloud.size(), kStride);
  EXPECT_EQ(s.size(), cloud.size() - 2);
  std::vector<std::vector<int>> lists;
  s.neighbours_of_each(0.3, lists);
  ASSERT_EQ(lists.size(), cloud.size());
  EXPECT_TRUE(lists[5].empty());
  EXPECT_TRUE(lists[900].empty());
  pcl::Indices ref;
  std::vector<float> ref_d;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    if (i == 5 || i == 900) continue;
    tree.radiusSearch(cloud[i], 0.3, ref, ref_d);
    ASSERT_EQ(lists[i], std::vector<int>(ref.begin(), ref.end())) << "point " << i;
  }
  // Nearest of points past the left-out ones: the input's indices.
  Cloud queries;
  for (std::size_t i = 0; i < cloud.size(); i += 7)
    if (i != 5 && i != 900) queries.push_back(cloud[i]);
  std::vector<int> idx;
  std::vector<float> d2;
  s.nearest(&queries[0].x, queries.size(), kStride, idx, d2);
  for (std::size_t q = 0; q < queries.size(); ++q) {
    tree.nearestKSearch(queries[q], 1, ref, ref_d);
    EXPECT_EQ(idx[q], ref[0]);
    EXPECT_TRUE(same_bits(d2[q], ref_d[0]));
  }
}

TEST(PointSearch, EmptyTreeFindsNothing) {
  PointSearch s;
  s.build(nullptr, 0, kStride);
  EXPECT_EQ(s.size(), 0u);
  const float q[4] = {1.0f, 2.0f, 0.0f, 0.0f};
  std::vector<int> idx;
  std::vector<float> d2;
  s.nearest(q, 1, kStride, idx, d2);
  ASSERT_EQ(idx.size(), 1u);
  EXPECT_EQ(idx[0], -1);
  EXPECT_TRUE(std::isinf(d2[0]));
  std::vector<std::vector<int>> lists{{1, 2}};
  s.neighbours_of_each(1.0, lists);
  EXPECT_TRUE(lists.empty());
}

}  // namespace
}  // namespace shark::autonomy
