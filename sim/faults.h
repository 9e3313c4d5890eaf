// Sensor faults, set per sensor and time window in the scenario. A channel
// sits between a simulated sensor and the stack and changes what arrives.
#pragma once

#include <cstddef>
#include <cstdint>
#include <limits>
#include <string>
#include <utility>
#include <vector>

namespace shark::sim {

enum class FaultKind : std::uint8_t {
  Off,          // nothing arrives
  Frozen,       // the last good message is repeated (same values, new stamps)
  NoiseScaled,  // the sensor's noise is multiplied by `factor`
  Delayed,      // messages arrive `delay_s` later than measured
  RateReduced,  // only every `factor`-th message arrives (factor >= 1, rounded)
  BadValues,    // the values are NaN
  Jump,         // GNSS multipath: position offset by (jump_east_m, jump_north_m)
};
const char* to_string(FaultKind k);
// "off", "frozen", "noise_scaled", "delayed", "rate_reduced", "bad_values",
// "jump" (the names to_string gives). Throws std::invalid_argument otherwise.
FaultKind fault_kind_from_string(const std::string& name);

struct FaultWindow {
  FaultKind kind = FaultKind::Off;
  double start_s = 0.0;
  double end_s = std::numeric_limits<double>::infinity();  // inf: stays until the end
  double factor = 1.0;       // NoiseScaled: noise multiplier; RateReduced: keep 1 in N
  double delay_s = 0.0;      // Delayed
  double jump_east_m = 0.0;  // Jump
  double jump_north_m = 0.0;
  bool active(double t) const { return t >= start_s && t < end_s; }
};

// The fault windows of one sensor.
struct FaultSchedule {
  std::vector<FaultWindow> windows;
  // The first window active at t of the given kind, or nullptr.
  const FaultWindow* active(double t, FaultKind kind) const {
    for (const auto& w : windows)
      if (w.kind == kind && w.active(t)) return &w;
    return nullptr;
  }
  double noise_scale(double t) const {
    double s = 1.0;
    for (const auto& w : windows)
      if (w.kind == FaultKind::NoiseScaled && w.active(t)) s *= w.factor;
    return s;
  }
};

// Checks a schedule for one sensor: end >= start, NoiseScaled factor >= 0,
// RateReduced factor >= 1, Delayed delay_s >= 0, every number finite where it
// must be, Jump only where allow_jump (GNSS). Throws std::invalid_argument
// naming the sensor and the window.
void validate(const FaultSchedule& faults, const char* sensor, bool allow_jump);

// A FIFO of (delivery time, message) on a growable ring buffer: no allocation
// once it has reached its working size.
template <class T>
class DeliveryQueue {
 public:
  bool empty() const { return size_ == 0; }
  std::size_t size() const { return size_; }
  double front_time() const { return buf_[head_].first; }
  const T& front() const { return buf_[head_].second; }
  void pop() {
    head_ = (head_ + 1) % buf_.size();
    --size_;
  }
  void push(double deliver_s, const T& msg) {
    if (size_ == buf_.size()) grow();
    auto& slot = buf_[(head_ + size_) % buf_.size()];
    slot.first = deliver_s;
    slot.second = msg;  // copy-assign: reuses the slot's storage (e.g. a scan's vector)
    ++size_;
  }
  double back_time() const { return buf_[(head_ + size_ - 1) % buf_.size()].first; }

 private:
  void grow() {
    std::vector<std::pair<double, T>> bigger(buf_.empty() ? 8 : 2 * buf_.size());
    for (std::size_t i = 0; i < size_; ++i) bigger[i] = std::move(buf_[(head_ + i) % buf_.size()]);
    buf_ = std::move(bigger);
    head_ = 0;
  }
  std::vector<std::pair<double, T>> buf_;
  std::size_t head_ = 0;
  std::size_t size_ = 0;
};

// Sits between a sensor and the stack and applies the schedule's faults to a
// message stream. T needs a `double stamp_s` (the measurement time); which
// window applies is decided at that time. NoiseScaled and Jump change the
// measurement itself, so the sensor applies them (noise_scale(), active());
// the channel applies the rest, in this order:
//   Frozen       the last message measured before the window, stamp replaced;
//   BadValues    poison(msg) sets every value field to NaN (stamp kept);
//   Off          dropped;
//   RateReduced  of the messages measured in the window, the 1st, (N+1)th,
//                (2N+1)th... pass (N = factor rounded);
//   Delayed      delivered at stamp + latency + delay_s.
// Delivery is first-in first-out: a message never overtakes an earlier one
// (a delay ending does not reorder the stream), so the delivered stream is
// ordered by stamp and by delivery time.
template <class T>
class FaultyChannel {
 public:
  using Poison = void (*)(T&);

  FaultyChannel() = default;
  FaultyChannel(const FaultSchedule& faults, double latency_s, Poison poison)
      : faults_(faults), latency_s_(latency_s), poison_(poison) {}

  // Feeds one measurement. Returns false when a fault dropped it.
  bool push(const T& msg) {
    const double t = msg.stamp_s;
    if (faults_.active(t, FaultKind::Frozen) != nullptr) {
      if (!have_last_) return false;  // frozen before the first message: nothing to repeat
      scratch_ = last_;
      scratch_.stamp_s = t;
    } else {
      last_ = msg;
      have_last_ = true;
      scratch_ = msg;
    }
    if (poison_ != nullptr && faults_.active(t, FaultKind::BadValues) != nullptr) poison_(scratch_);
    if (faults_.active(t, FaultKind::Off) != nullptr) return false;
    if (const FaultWindow* w = faults_.active(t, FaultKind::RateReduced)) {
      const auto n = static_cast<std::uint64_t>(w->factor < 1.0 ? 1.0 : w->factor + 0.5);
      const bool keep = reduced_count_ % n == 0;
      ++reduced_count_;
      if (!keep) return false;
    } else {
      reduced_count_ = 0;
    }
    double deliver = t + latency_s_;
    if (const FaultWindow* w = faults_.active(t, FaultKind::Delayed)) deliver += w->delay_s;
    if (!queue_.empty() && queue_.back_time() > deliver) deliver = queue_.back_time();
    queue_.push(deliver, scratch_);
    return true;
  }

  // Appends the messages due at or before now_s to out (anything with push_back).
  template <class Out>
  void deliver(double now_s, Out& out) {
    // Tolerance for the sum stamp + latency landing a rounding error past a step time.
    constexpr double kEps = 1e-9;
    while (!queue_.empty() && queue_.front_time() <= now_s + kEps) {
      out.push_back(queue_.front());
      queue_.pop();
    }
  }
  std::size_t pending() const { return queue_.size(); }

 private:
  FaultSchedule faults_;
  double latency_s_ = 0.0;
  Poison poison_ = nullptr;
  T last_{};
  T scratch_{};
  bool have_last_ = false;
  std::uint64_t reduced_count_ = 0;
  DeliveryQueue<T> queue_;
};

}  // namespace shark::sim
