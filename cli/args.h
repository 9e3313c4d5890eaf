// The verbs' option parsing: strict numbers (the whole text must be the
// number, else an error naming the option) and the walk over argv.
#pragma once

#include <cstdint>
#include <exception>
#include <stdexcept>
#include <string>
#include <utility>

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

// A verb's arguments, walked in order: `--name VALUE` options (value() takes
// the next argument, an error naming the option when there is none) and
// other words. unknown() is the verb's error for an option it does not take.
//   for (ArgWalker a(argc, argv, "train colour"); a.next();) {
//     if (a.is_help()) { ...print usage...; return 0; }
//     if (!a.is_option()) { ...a positional word...; continue; }
//     if (a.arg() == "--out") out = a.value(); else a.unknown();
//   }
class ArgWalker {
 public:
  ArgWalker(int argc, char** argv, std::string verb)
      : argc_(argc), argv_(argv), verb_(std::move(verb)) {}
  bool next() {
    if (++i_ >= argc_) return false;
    arg_ = argv_[i_];
    return true;
  }
  const std::string& arg() const { return arg_; }
  bool is_help() const { return arg_ == "--help" || arg_ == "-h"; }
  bool is_option() const { return arg_.rfind("--", 0) == 0; }
  std::string value() {
    if (i_ + 1 >= argc_) throw std::runtime_error("option " + arg_ + " needs a value");
    return argv_[++i_];
  }
  [[noreturn]] void unknown() const {
    throw std::runtime_error(verb_ + ": unknown option " + arg_ + " (see shark " + verb_ +
                             " --help)");
  }

 private:
  int argc_;
  char** argv_;
  std::string verb_;
  int i_ = -1;
  std::string arg_;
};

// Whole numbers with a floor, and a seed (>= 0).
inline int positive_int(const std::string& opt, const std::string& v) {
  const long long d = to_int(opt, v);
  if (d < 1 || d > 1'000'000'000) throw std::runtime_error(opt + " must be >= 1, got " + v);
  return static_cast<int>(d);
}
inline std::uint64_t to_seed(const std::string& opt, const std::string& v) {
  const long long d = to_int(opt, v);
  if (d < 0) throw std::runtime_error(opt + " must be >= 0, got " + v);
  return static_cast<std::uint64_t>(d);
}
// Worker processes (--jobs N).
inline int job_count(const std::string& opt, const std::string& v) {
  const long long d = to_int(opt, v);
  if (d < 1 || d > 1024) throw std::runtime_error(opt + ": must be 1..1024");
  return static_cast<int>(d);
}
// A rate or step that must be > 0.
inline double positive_double(const std::string& opt, const std::string& v) {
  const double d = to_double(opt, v);
  if (!(d > 0.0)) throw std::runtime_error(opt + " must be > 0, got " + v);
  return d;
}

}  // namespace shark::cli
