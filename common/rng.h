// The one random number generator of a run. Seeded once from the scenario and
// passed down by reference; no module keeps a global generator. The engine and
// the distributions are written here (not std::normal_distribution, whose
// output differs between standard libraries) so a seed means the same numbers
// everywhere.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <random>

namespace shark {

namespace detail {

// The layers of the ziggurat for the standard normal (Marsaglia & Tsang,
// "The Ziggurat Method for Generating Random Variables", J. Stat. Softw. 5(8),
// 2000): 256 strips of equal area v under f(x) = exp(-x^2 / 2), the base strip
// holding the tail beyond r. r and v are the paper's figures for 256 strips.
// x[0] = v / f(r) is the base strip's width as a rectangle, x[1] = r, and
// x[i + 1] = f^-1(f(x[i]) + v / x[i]) up to x[256] = 0; fx[i] = f(x[i]).
struct ZigguratTables {
  static constexpr double kR = 3.6541528853610088;
  static constexpr double kV = 0.00492867323399;
  std::array<double, 257> x{};
  std::array<double, 257> fx{};
  ZigguratTables() {
    const auto f = [](double t) { return std::exp(-0.5 * t * t); };
    x[0] = kV / f(kR);
    x[1] = kR;
    for (int i = 1; i < 256; ++i) {
      const double y = f(x[i]) + kV / x[i];
      x[i + 1] = y < 1.0 ? std::sqrt(-2.0 * std::log(y)) : 0.0;
    }
    x[256] = 0.0;
    for (int i = 0; i <= 256; ++i) fx[i] = f(x[i]);
    fx[0] = 0.0;  // the base strip reaches down to the axis
  }
};

inline const ZigguratTables& ziggurat_tables() {
  static const ZigguratTables t;
  return t;
}

// The rest of ziggurat_normal's draw u (abscissa x): the base strip's tail,
// or a wedge's test under the curve, then new draws until one is accepted.
template <class Next>
[[gnu::noinline]] double ziggurat_edge(Next& next, std::uint64_t u, double x) {
  const ZigguratTables& z = ziggurat_tables();
  const auto uniform = [&next]() { return static_cast<double>(next() >> 11) * 0x1.0p-53; };
  for (;;) {
    const auto i = static_cast<int>(u & 0xFFu);
    const double sign = (u & 0x100u) ? -1.0 : 1.0;
    if (x < z.x[i + 1]) return sign * x;
    if (i == 0) {
      // The tail beyond r (Marsaglia 1964, as in the paper).
      double a = 0.0, b = 0.0;
      do {
        a = -std::log(1.0 - uniform()) / ZigguratTables::kR;
        b = -std::log(1.0 - uniform());
      } while (b + b < a * a);
      return sign * (ZigguratTables::kR + a);
    }
    // The wedge: accept under the curve.
    const double y = z.fx[i] + uniform() * (z.fx[i + 1] - z.fx[i]);
    if (y < std::exp(-0.5 * x * x)) return sign * x;
    u = next();
    x = static_cast<double>(u >> 11) * 0x1.0p-53 * z.x[u & 0xFFu];
  }
}

}  // namespace detail

// A standard normal by the ziggurat (see detail::ZigguratTables) from a
// source of uniform 64-bit words (next()): one word gives the strip (8
// bits), the sign (1) and the abscissa (53), and ~99 % of the draws end
// there, without a log or a sine.
template <class Next>
[[gnu::always_inline]] inline double ziggurat_normal(Next& next) {
  const detail::ZigguratTables& z = detail::ziggurat_tables();
  const std::uint64_t u = next();
  const auto i = static_cast<int>(u & 0xFFu);
  const double x = static_cast<double>(u >> 11) * 0x1.0p-53 * z.x[i];
  // Inside the strip's part under the curve (the sign from bit 8).
  if (x < z.x[i + 1]) return (u & 0x100u) ? -x : x;
  return detail::ziggurat_edge(next, u, x);
}

// SplitMix64 (Steele, Lea & Flood, "Fast Splittable Pseudorandom Number
// Generators", OOPSLA 2014): a Weyl sequence through a 64-bit mixing
// function, a few cycles a word. For short streams seeded by a draw of the
// run's Rng (the LiDAR's range noise: one stream per column).
class SplitMix64 {
 public:
  explicit SplitMix64(std::uint64_t seed) : s_(seed) {}
  std::uint64_t operator()() {
    std::uint64_t z = (s_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  double normal() { return ziggurat_normal(*this); }

 private:
  std::uint64_t s_;
};

class Rng {
 public:
  explicit Rng(std::uint64_t seed) : engine_(seed) {}

  std::uint64_t next_u64() { return engine_(); }
  // Uniform in [0, 1) with 53 random bits.
  double uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  // Uniform integer in [lo, hi].
  std::int64_t uniform_int(std::int64_t lo, std::int64_t hi) {
    const auto span = static_cast<std::uint64_t>(hi - lo) + 1;
    return lo + static_cast<std::int64_t>(engine_() % span);
  }
  bool bernoulli(double p) { return uniform() < p; }
  // Standard normal by Box-Muller (both values used).
  double normal() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    double u1 = uniform();
    while (u1 <= 0.0) u1 = uniform();
    const double u2 = uniform();
    const double mag = std::sqrt(-2.0 * std::log(u1));
    spare_ = mag * std::sin(2.0 * std::numbers::pi * u2);
    has_spare_ = true;
    return mag * std::cos(2.0 * std::numbers::pi * u2);
  }
  double normal(double mean, double stddev) { return mean + stddev * normal(); }
  // A child generator for a sub-system, so adding draws in one module does not
  // shift the numbers another module sees.
  Rng fork() { return Rng(engine_() ^ 0x9E3779B97F4A7C15ull); }

 private:
  std::mt19937_64 engine_;
  bool has_spare_ = false;
  double spare_ = 0.0;
};

}  // namespace shark
