// The thread pool's hand-off: how long a parallel region takes to reach its workers.
//
// A U-Net step is a few dozen parallel regions (its convolutions) of well under a millisecond
// each, so what a worker costs per region decides how far two threads get from twice one.
// BM_WorkerStart times a dispatch to the moment the worker begins its part, after the caller has
// been away for `gap_us` (the worker polls for ThreadPool::kSpinBeforeSleep, 2 ms, then sleeps:
// the 5000 us row is a sleeping worker's wake-up). BM_EmptyRegion is a whole region with nothing
// to do: dispatch, both parts and the join.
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
  remapdp::ThreadPool pool(2);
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
BENCHMARK(BM_WorkerStart)->ArgName("gap_us")->Arg(0)->Arg(100)->Arg(1000)->Arg(5000)->Iterations(300)->UseManualTime()
    ->Unit(benchmark::kMicrosecond);

void BM_EmptyRegion(benchmark::State& state) {
  remapdp::ThreadPool pool(2);
  for (auto _ : state) pool.parallel_for(2, [](std::size_t begin, std::size_t) { benchmark::DoNotOptimize(begin); });
}
BENCHMARK(BM_EmptyRegion)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
