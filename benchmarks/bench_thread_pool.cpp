// The thread pool's hand-off: how long a parallel region takes to reach its workers.
//
// A U-Net step is a few dozen parallel regions (its convolutions) of well under a millisecond
// each, so what a worker costs per region decides how far two threads get from twice one.
// BM_WorkerStart times a dispatch to the moment the worker begins its part, after the caller has
// been away for `gap_us`, with the worker polling for `spin_us` before it sleeps (the default is
// 2000; 0 sleeps at once, so every row is a wake-up). BM_EmptyRegion is a whole region with
// nothing to do: dispatch, both parts and the join.
#include <atomic>
#include <chrono>

#include <benchmark/benchmark.h>

#include "remapdp/core/thread_pool.hpp"

namespace {

using Clock = std::chrono::steady_clock;

void spin_for(std::chrono::microseconds gap) {
  const auto until = Clock::now() + gap;
  while (Clock::now() < until) {
  }
}

void BM_WorkerStart(benchmark::State& state) {
  remapdp::ThreadPoolOptions options;
  options.threads = 2;
  options.spin_before_sleep = std::chrono::microseconds(state.range(1));
  remapdp::ThreadPool pool(options);
  const std::chrono::microseconds gap(state.range(0));
  pool.parallel_for(2, [](std::size_t, std::size_t) {});  // the worker exists and has run once
  for (auto _ : state) {
    spin_for(gap);
    std::atomic<Clock::rep> worker_start{0};
    const auto dispatched = Clock::now();
    pool.parallel_for(2, [&](std::size_t begin, std::size_t) {
      if (begin == 1) worker_start.store(Clock::now().time_since_epoch().count(), std::memory_order_relaxed);
    });
    const Clock::duration latency(worker_start.load(std::memory_order_relaxed) -
                                  dispatched.time_since_epoch().count());
    state.SetIterationTime(std::chrono::duration<double>(latency).count());
  }
}
BENCHMARK(BM_WorkerStart)->ArgNames({"gap_us", "spin_us"})->ArgsProduct({{0, 100, 1000, 5000}, {2000, 0}})
    ->Iterations(300)->UseManualTime()->Unit(benchmark::kMicrosecond);

void BM_EmptyRegion(benchmark::State& state) {
  remapdp::ThreadPool pool(2);
  for (auto _ : state) pool.parallel_for(2, [](std::size_t begin, std::size_t) { benchmark::DoNotOptimize(begin); });
}
BENCHMARK(BM_EmptyRegion)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
