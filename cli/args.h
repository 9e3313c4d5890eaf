// Strict number parsing for the verbs' options: the whole text must be the
// number, else an error naming the option.
#pragma once

#include <exception>
#include <stdexcept>
#include <string>

namespace shark::cli {

inline long long to_int(const std::string& opt, const std::string& v) {
  std::size_t used = 0;
  long long d = 0;
  try {
    d = std::stoll(v, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (v.empty() || used != v.size())
    throw std::runtime_error(opt + ": '" + v + "' is not an integer");
  return d;
}

inline double to_double(const std::string& opt, const std::string& v) {
  std::size_t used = 0;
  double d = 0.0;
  try {
    d = std::stod(v, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (v.empty() || used != v.size())
    throw std::runtime_error(opt + ": '" + v + "' is not a number");
  return d;
}

// "A:B" (or "A" for A:A) as two numbers.
inline void to_range(const std::string& opt, const std::string& v, double& lo, double& hi) {
  const std::size_t colon = v.find(':');
  lo = to_double(opt, v.substr(0, colon));
  hi = colon == std::string::npos ? lo : to_double(opt, v.substr(colon + 1));
  if (!(hi >= lo)) throw std::runtime_error(opt + ": '" + v + "' must be MIN:MAX with MIN <= MAX");
}

}  // namespace shark::cli
