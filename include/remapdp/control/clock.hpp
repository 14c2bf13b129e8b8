// Clocks for the controller: the machine's steady clock, or simulated time for tests and simulators.
//
// A Timestamp is nanoseconds since the clock's epoch. The controller asks its clock two things: the
// time now, and when an inference that started at `started` and ran for `elapsed` of real time
// counts as finished. A real clock answers "now"; a simulated one charges the inference to
// simulated time, either its real duration or a fixed cost, so that runs are reproducible.
#pragma once

#include <atomic>
#include <chrono>
#include <optional>

#include "remapdp/core/error.hpp"

namespace remapdp::control {

using Duration = std::chrono::nanoseconds;
using Timestamp = std::chrono::nanoseconds;

class Clock {
 public:
  virtual ~Clock() = default;
  virtual Timestamp now() const = 0;
  // When an inference that started at `started` and took `elapsed` of real time has finished.
  virtual Timestamp inference_done(Timestamp started, Duration elapsed) const = 0;
};

// std::chrono::steady_clock: the clock of a real control loop.
class SteadyClock final : public Clock {
 public:
  Timestamp now() const override {
    return std::chrono::duration_cast<Duration>(std::chrono::steady_clock::now().time_since_epoch());
  }
  Timestamp inference_done(Timestamp, Duration) const override { return now(); }
};

// Time that moves only when told to. Inference is charged its real duration, or `inference_cost`
// when one is given (every inference then takes exactly that long in simulated time).
class SimulatedClock final : public Clock {
 public:
  explicit SimulatedClock(std::optional<Duration> inference_cost = std::nullopt) : inference_cost_(inference_cost) {
    require(!inference_cost || inference_cost->count() >= 0, "simulated clock: inference_cost must not be negative");
  }

  Timestamp now() const override { return Timestamp(now_.load(std::memory_order_acquire)); }
  Timestamp inference_done(Timestamp started, Duration elapsed) const override {
    return started + (inference_cost_ ? *inference_cost_ : elapsed);
  }

  void set(Timestamp t) { now_.store(t.count(), std::memory_order_release); }
  void advance(Duration d) { now_.fetch_add(d.count(), std::memory_order_acq_rel); }

 private:
  std::optional<Duration> inference_cost_;
  std::atomic<Duration::rep> now_{0};
};

}  // namespace remapdp::control
