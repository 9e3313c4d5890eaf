#include "autonomy/point_search.h"

// clang-format off
#include <flann/algorithms/dist.h>
#include <flann/algorithms/kdtree_single_index.h>
// clang-format on

#include <cmath>
#include <limits>

namespace shark::autonomy {

namespace {

using Tree = flann::KDTreeSingleIndex<flann::L2_Simple<float>>;

// pcl::KdTreeFLANN's: at most 15 points a leaf; its searches: unlimited
// checks, epsilon 0; k-nearest results sorted, radius results as built with
// sorted = false (pcl::search::KdTree(false)).
constexpr int kLeafPoints = 15;
const flann::SearchParams kNearestParams(-1, 0.0f);
const flann::SearchParams kRadiusParams(-1, 0.0f, false);

bool finite3(const float* p) {
  return std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2]);
}

}  // namespace

struct PointSearch::Impl {
  std::vector<float> points;  // the tree's points, 3 floats each
  std::vector<int> input_of;  // tree point -> input index
  std::size_t n_input = 0;
  bool identity = true;
  std::unique_ptr<Tree> tree;
  std::vector<float> queries;  // a batch's points, 3 floats each
  std::vector<std::size_t> found;
  // Radius results, kept from batch to batch with their capacity.
  std::vector<std::vector<std::size_t>> within;
  std::vector<std::vector<float>> within_d2;
};

PointSearch::PointSearch() : impl_(std::make_unique<Impl>()) {}
PointSearch::~PointSearch() = default;
PointSearch::PointSearch(PointSearch&&) noexcept = default;
PointSearch& PointSearch::operator=(PointSearch&&) noexcept = default;

void PointSearch::build(const float* xyz, std::size_t n, std::size_t stride) {
  Impl& m = *impl_;
  m.tree.reset();
  m.points.clear();
  m.input_of.clear();
  m.identity = true;
  m.n_input = n;
  for (std::size_t i = 0; i < n; ++i) {
    const float* p = xyz + i * stride;
    if (!finite3(p)) {
      m.identity = false;
      continue;
    }
    m.points.insert(m.points.end(), p, p + 3);
    m.input_of.push_back(static_cast<int>(i));
  }
  if (m.input_of.empty()) return;
  m.tree = std::make_unique<Tree>(flann::Matrix<float>(m.points.data(), m.input_of.size(), 3),
                                  flann::KDTreeSingleIndexParams(kLeafPoints));
  m.tree->buildIndex();
}

std::size_t PointSearch::size() const { return impl_->input_of.size(); }

void PointSearch::nearest(const float* xyz, std::size_t n, std::size_t stride,
                          std::vector<int>& index, std::vector<float>& d2) const {
  Impl& m = *impl_;
  index.assign(n, -1);
  d2.assign(n, std::numeric_limits<float>::infinity());
  if (!m.tree || n == 0) return;
  m.queries.resize(3 * n);
  for (std::size_t i = 0; i < n; ++i)
    for (int k = 0; k < 3; ++k) m.queries[3 * i + k] = xyz[i * stride + k];
  m.found.assign(n, 0);
  flann::Matrix<float> q(m.queries.data(), n, 3);
  flann::Matrix<std::size_t> idx(m.found.data(), n, 1);
  flann::Matrix<float> dist(d2.data(), n, 1);
  m.tree->knnSearch(q, idx, dist, 1, kNearestParams);
  for (std::size_t i = 0; i < n; ++i) {
    const int j = static_cast<int>(m.found[i]);
    index[i] = m.identity ? j : m.input_of[static_cast<std::size_t>(j)];
  }
}

void PointSearch::neighbours_of_each(double radius, std::vector<std::vector<int>>& out) const {
  Impl& m = *impl_;
  // Lists are cleared, not freed: their capacity serves the next batch.
  out.resize(m.n_input);
  for (std::vector<int>& o : out) o.clear();
  if (!m.tree) return;
  const std::size_t n = m.input_of.size();
  // FLANN sizes each row's result itself and keeps rows beyond the batch.
  // The squared radius as pcl::KdTreeFLANN::radiusSearch passes it.
  m.tree->radiusSearch(flann::Matrix<float>(m.points.data(), n, 3), m.within, m.within_d2,
                       static_cast<float>(radius * radius), kRadiusParams);
  for (std::size_t t = 0; t < n; ++t) {
    const std::vector<std::size_t>& nb = m.within[t];
    std::vector<int>& o = out[static_cast<std::size_t>(m.input_of[t])];
    o.resize(nb.size());
    for (std::size_t k = 0; k < nb.size(); ++k)
      o[k] = m.identity ? static_cast<int>(nb[k]) : m.input_of[nb[k]];
  }
}

}  // namespace shark::autonomy
