// shark::Rng's normal draws, and the ziggurat's (the LiDAR's range noise: a
// SplitMix64 stream per column, seeded by an Rng draw), against the standard
// normal: moments, tail probabilities and the CDF at a few points. The bounds
// are 5 standard errors, so a correct generator passes and a biased one does
// not.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>

#include "common/rng.h"

namespace {

void expect_standard_normal(const std::function<double()>& draw, int n) {
  double s1 = 0.0, s2 = 0.0, s3 = 0.0, s4 = 0.0;
  int beyond2 = 0, beyond3 = 0, beyond_r = 0, beyond4 = 0, below_m1 = 0, below_half = 0;
  for (int i = 0; i < n; ++i) {
    const double x = draw();
    s1 += x;
    s2 += x * x;
    s3 += x * x * x;
    s4 += x * x * x * x;
    beyond2 += std::abs(x) > 2.0;
    beyond3 += std::abs(x) > 3.0;
    beyond_r += std::abs(x) > shark::detail::ZigguratTables::kR;
    beyond4 += std::abs(x) > 4.0;
    below_m1 += x < -1.0;
    below_half += x < 0.5;
  }
  const double N = n;
  EXPECT_NEAR(s1 / N, 0.0, 5.0 / std::sqrt(N));         // se 1/sqrt(n)
  EXPECT_NEAR(s2 / N, 1.0, 5.0 * std::sqrt(2.0 / N));   // var of x^2 is 2
  EXPECT_NEAR(s3 / N, 0.0, 5.0 * std::sqrt(15.0 / N));  // var of x^3 is 15
  EXPECT_NEAR(s4 / N, 3.0, 5.0 * std::sqrt(96.0 / N));  // var of x^4 is 96
  // Standard normal: P(|x| > 2) = 0.0455003, P(|x| > 3) = 0.0026998,
  // P(|x| > 3.6541529) = 0.00025813 (the ziggurat's tail), P(|x| > 4) =
  // 0.00006334, P(x < -1) = 0.1586553, P(x < 0.5) = 0.6914625.
  auto near_p = [&](int count, double p) {
    EXPECT_NEAR(count / N, p, 5.0 * std::sqrt(p * (1 - p) / N)) << "p = " << p;
  };
  near_p(beyond2, 0.0455003);
  near_p(beyond3, 0.0026998);
  near_p(beyond_r, 0.00025813);
  near_p(beyond4, 0.00006334);
  near_p(below_m1, 0.1586553);
  near_p(below_half, 0.6914625);
}

}  // namespace

TEST(Rng, NormalMomentsAndTails) {
  shark::Rng rng(42);
  expect_standard_normal([&rng]() { return rng.normal(); }, 1000000);
}

// Short streams, as the LiDAR draws them: 16 values from each SplitMix64
// seeded by one draw of an Rng.
TEST(Rng, ZigguratOnShortSplitMixStreamsMomentsAndTails) {
  shark::Rng rng(42);
  shark::SplitMix64 col(0);
  int left = 0;
  expect_standard_normal(
      [&]() {
        if (left == 0) col = shark::SplitMix64(rng.next_u64()), left = 16;
        --left;
        return col.normal();
      },
      4000000);
}

// The strips have equal areas: the recursion closes at the top (the last
// strip's area is v), and the base strip's is r f(r) plus the tail's.
TEST(Rng, ZigguratStripsHaveEqualAreas) {
  const shark::detail::ZigguratTables& z = shark::detail::ziggurat_tables();
  const double v = shark::detail::ZigguratTables::kV, r = shark::detail::ZigguratTables::kR;
  EXPECT_EQ(z.x[1], r);
  EXPECT_EQ(z.x[256], 0.0);
  for (int i = 1; i < 256; ++i) {
    EXPECT_GT(z.x[i], z.x[i + 1]) << i;
    EXPECT_NEAR(z.x[i] * (z.fx[i + 1] - z.fx[i]), v, 1e-9 * v) << "strip " << i;
  }
  const double tail = std::sqrt(std::acos(-1.0) / 2.0) * std::erfc(r / std::sqrt(2.0));
  EXPECT_NEAR(r * std::exp(-0.5 * r * r) + tail, v, 1e-9 * v);
}

TEST(Rng, UniformAndSeeds) {
  shark::Rng a(7), b(7), c(8);
  bool differs = false;
  double lo = 1.0, hi = 0.0;
  for (int i = 0; i < 100000; ++i) {
    const double u = a.uniform();
    EXPECT_EQ(u, b.uniform());
    differs = differs || u != c.uniform();
    lo = std::min(lo, u);
    hi = std::max(hi, u);
  }
  EXPECT_TRUE(differs);
  EXPECT_GE(lo, 0.0);
  EXPECT_LT(hi, 1.0);
  EXPECT_LT(lo, 1e-3);
  EXPECT_GT(hi, 1.0 - 1e-3);
  for (int i = 0; i < 1000; ++i) {
    const auto k = a.uniform_int(-3, 4);
    EXPECT_GE(k, -3);
    EXPECT_LE(k, 4);
  }
}
