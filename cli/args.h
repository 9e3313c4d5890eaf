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

}  // namespace shark::cli
