// Controller on real threads: the control thread's action_at never takes heap memory and never
// waits for an inference, and two controllers sharing one thread pool, fed from two threads each,
// lose and repeat no chunk over thousands of control steps and shut down cleanly; an idle
// controller's thread sleeps until it is given work.
// This source counts allocations for the whole program it is built into (counting_allocator.hpp).
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <memory>
#include <set>
#include <thread>
#include <vector>

#include <sys/resource.h>

#include "../support/counting_allocator.hpp"
#include "control_test_util.hpp"

namespace remapdp::control {
namespace {

using test::RecordedFrames;

TEST(ControllerRealTime, TheControlThreadNeitherAllocatesNorWaitsForInference) {
  Policy policy(test::control_model());
  ControllerOptions options;  // the trained 100 steps: inference lasts many control calls
  Controller controller(policy, options);
  const RecordedFrames frames;
  const io::LoadedFrame& frame = frames.at(0);
  std::vector<float> action(std::size_t(policy.action_dim()));
  const auto now = [&] { return controller.clock().now(); };
  const auto push = [&] { controller.push(now(), frame.cameras, frame.state.data(), frame.state.size()); };
  for (int k = 0; k < 2 * options.observation_capacity; ++k) push();  // every slot's images exist

  long action_allocations = 0, push_allocations = 0;
  using Real = std::chrono::steady_clock;
  Real::duration longest{0};
  const auto deadline = Real::now() + std::chrono::seconds(60);
  std::uint64_t chunks_seen = 0;
  while (controller.stats().inferences < 3 && Real::now() < deadline) {
    const long before_action = test::allocations_on_this_thread();
    const auto start = Real::now();
    const ScheduledAction a = controller.action_at(now(), action.data());
    longest = std::max(longest, Real::now() - start);
    action_allocations += test::allocations_on_this_thread() - before_action;
    chunks_seen = std::max(chunks_seen, a.chunk);
    if (a.status == ActionStatus::kNone || a.chunk == controller.stats().inferences) {
      const long before_push = test::allocations_on_this_thread();
      push();
      push_allocations += test::allocations_on_this_thread() - before_push;
    }
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  const ControllerStats stats = controller.stats();
  ASSERT_GE(stats.inferences, 3u) << "three inferences within a minute";
  EXPECT_GE(chunks_seen, 2u);
  EXPECT_EQ(action_allocations, 0);
  EXPECT_EQ(push_allocations, 0) << "a push into slots whose images exist";
  // Waiting for the inference would take a good part of one; the margin leaves room for the
  // scheduler of a busy machine to take the core from this thread for a time slice.
  EXPECT_LT(longest * 3, stats.max_latency) << "action_at took "
      << std::chrono::duration<double, std::milli>(longest).count() << " ms at most, an inference "
      << std::chrono::duration<double, std::milli>(stats.max_latency).count() << " ms";
}

// A robot thread and a camera thread around one controller; what the robot got, tick by tick.
struct RobotRun {
  std::vector<ScheduledAction> ticks;
};

// At least `ticks` ticks, and on until `inferences` chunks were made (a slow, sanitised build).
RobotRun run_robot(Controller& controller, SimulatedClock& clock, const RecordedFrames& frames, int ticks,
                   std::uint64_t inferences) {
  std::atomic<bool> done{false};
  std::thread camera([&] {
    for (std::size_t k = 0; !done.load(); ++k) {
      const io::LoadedFrame& frame = frames.at(k);
      controller.push(clock.now(), frame.cameras, frame.state.data(), frame.state.size());
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  });
  RobotRun run;
  std::vector<float> action(controller.schedule().shape().action_dim);
  constexpr int kGiveUp = 400000;
  for (int k = 0; k < kGiveUp && (k < ticks || controller.stats().inferences < inferences); ++k) {
    const Timestamp t = controller.period() * k;
    clock.set(t);
    run.ticks.push_back(controller.action_at(t, action.data()));
    std::this_thread::sleep_for(std::chrono::microseconds(500));
  }
  done = true;
  camera.join();
  return run;
}

// Every chunk made reaches the robot, in order; a chunk's rows come once each, in order.
void expect_no_lost_or_repeated_chunk(const RobotRun& run, std::uint64_t inferences) {
  std::set<std::uint64_t> seen;
  std::uint64_t chunk = 0;
  int row = -1;
  for (const ScheduledAction& a : run.ticks) {
    if (a.status == ActionStatus::kNone) continue;
    ASSERT_GE(a.chunk, chunk) << "chunks arrive in order";
    if (a.chunk == chunk && a.status == ActionStatus::kScheduled) {
      ASSERT_EQ(a.row, row + 1) << "chunk " << chunk << ": rows one tick apart";
    }
    if (a.chunk != chunk) row = -1;
    chunk = a.chunk;
    if (a.status == ActionStatus::kScheduled) row = a.row;
    seen.insert(a.chunk);
  }
  // The last chunk may be published after the robot's last tick.
  ASSERT_FALSE(seen.empty());
  EXPECT_GE(seen.size() + 1, inferences);
  EXPECT_EQ(*seen.rbegin(), std::uint64_t(seen.size())) << "no chunk skipped";
}

// Voluntary context switches of the whole process: each sleep and wake-up of a thread adds one.
long voluntary_switches() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_nvcsw;
}

TEST(ControllerRealTime, AnIdleControllerNeverWakesUp) {
  PolicyOptions one_thread;  // no pool workers: every switch below is the controller's or this thread's
  one_thread.threads = 1;
  Policy policy(test::control_model(), one_thread);
  Controller controller(policy);
  std::this_thread::sleep_for(std::chrono::milliseconds(50));  // the inference thread has gone to sleep
  const long before = voluntary_switches();
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  // This thread's sleep is one, a sanitiser's own thread may add a few; a controller polling its
  // queue every 2 ms would add about 150.
  EXPECT_LT(voluntary_switches() - before, 30);
}

TEST(ControllerRealTime, TwoControllersOnASharedPoolLoseAndRepeatNothing) {
  PolicyOptions shared;
  shared.pool = std::make_shared<ThreadPool>(2);
  Policy first_policy(test::control_model(), shared), second_policy(test::control_model(), shared);
  ControllerOptions options;
  options.sampler.kind = SamplerKind::kDdim;
  options.sampler.steps = 2;
  options.start_when_remaining = 4;
  SimulatedClock first_clock, second_clock;  // inference charged its real duration
  const RecordedFrames frames;
  constexpr int kTicks = 3000;
  constexpr std::uint64_t kInferences = 4;
  RobotRun first_run, second_run;
  std::uint64_t first_inferences = 0, second_inferences = 0;
  {
    Controller first(first_policy, options, first_clock), second(second_policy, options, second_clock);
    std::thread first_robot([&] { first_run = run_robot(first, first_clock, frames, kTicks, kInferences); });
    std::thread second_robot([&] { second_run = run_robot(second, second_clock, frames, kTicks, kInferences); });
    first_robot.join();
    second_robot.join();
    first_inferences = first.stats().inferences;
    second_inferences = second.stats().inferences;
  }  // both shut down with inferences in flight
  EXPECT_GE(first_inferences, kInferences);
  EXPECT_GE(second_inferences, kInferences);
  expect_no_lost_or_repeated_chunk(first_run, first_inferences);
  expect_no_lost_or_repeated_chunk(second_run, second_inferences);
}

}  // namespace
}  // namespace remapdp::control
