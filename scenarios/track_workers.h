// Per-track work spread over forked worker processes, for the dataset
// generators: each track's result depends on its index only, so the results,
// handed back in index order, are the same bytes whatever the number of
// workers. Processes rather than threads: the simulator, the detector and
// the libraries under them (Box2D's statistics counters, say) were not
// written to share a process between threads, and nothing has to be.
#pragma once

#include <cstdint>
#include <cstring>
#include <functional>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

namespace shark::scenarios {

// Runs work(i) for i = 0 .. n-1 and calls deliver(i, result) in this
// process for i = 0, 1, ... in order, each as soon as it and all before it
// are done. jobs <= 1 (or n == 1): here, one after another. jobs > 1: in
// min(jobs, n) forked children, child c taking i = c, c + jobs, ...; their
// results come back through pipes. A work item that throws ends the run: the
// other children are stopped and this throws std::runtime_error with the
// item's index and message (work that throws in-process throws through).
void run_track_workers(int n, int jobs, const std::function<std::string(int)>& work,
                       const std::function<void(int, std::string&&)>& deliver);

// A work item's result as bytes and back. Both ends are the same binary, so
// plain data travels as its memory; strings and vectors with their sizes.
class ResultWriter {
 public:
  template <class T>
  void pod(const T& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    bytes_.append(reinterpret_cast<const char*>(&v), sizeof v);
  }
  template <class T>
  void pods(const std::vector<T>& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    pod(static_cast<std::uint64_t>(v.size()));
    bytes_.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
  }
  void str(const std::string& v) {
    pod(static_cast<std::uint64_t>(v.size()));
    bytes_ += v;
  }
  // The same through one name, for a field list shared with ResultReader::io.
  template <class T>
  void io(const T& v) {
    pod(v);
  }
  void io(const std::string& v) { str(v); }
  std::string take() { return std::move(bytes_); }

 private:
  std::string bytes_;
};

// Reads what a ResultWriter wrote, in the same order; throws
// std::runtime_error (naming `what`) on a result cut short or too long.
class ResultReader {
 public:
  ResultReader(const std::string& bytes, std::string what) : s_(bytes), what_(std::move(what)) {}
  template <class T>
  T pod() {
    T v;
    std::memcpy(&v, take(sizeof v), sizeof v);
    return v;
  }
  template <class T>
  void pods(std::vector<T>& out) {
    const auto n = pod<std::uint64_t>();
    if (n > (s_.size() - at_) / sizeof(T)) fail("cut short");
    const std::size_t at = out.size();
    out.resize(at + n);
    if (n > 0) std::memcpy(out.data() + at, take(n * sizeof(T)), n * sizeof(T));
  }
  std::string str() {
    const auto n = pod<std::uint64_t>();
    return std::string(take(n), n);
  }
  // Reads into v: ResultWriter::io's counterpart.
  template <class T>
  void io(T& v) {
    v = pod<T>();
  }
  void io(std::string& v) { v = str(); }
  // Throws unless every byte was read.
  void done() const {
    if (at_ != s_.size()) fail("too long");
  }

 private:
  const char* take(std::size_t n) {
    if (s_.size() - at_ < n) fail("cut short");
    const char* p = s_.data() + at_;
    at_ += n;
    return p;
  }
  [[noreturn]] void fail(const char* how) const {
    throw std::runtime_error(what_ + ": a worker's result is " + how);
  }
  const std::string& s_;
  std::string what_;
  std::size_t at_ = 0;
};

}  // namespace shark::scenarios
