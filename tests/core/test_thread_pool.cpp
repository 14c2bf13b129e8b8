// ThreadPool: every index of a parallel_for runs once, in contiguous in-order blocks, one per
// thread; the caller runs the blocks of a worker that does not show up; a worker's exception
// reaches the caller; workers that went to sleep after their polling window (or at once, without
// one) wake for the next task; callers on several threads share a pool.
#include <gtest/gtest.h>

#include <pthread.h>
#include <sched.h>
#include <signal.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstddef>
#include <mutex>
#include <stdexcept>
#include <thread>
#include <utility>
#include <vector>

#include "remapdp/core/error.hpp"
#include "remapdp/core/thread_pool.hpp"

namespace {

using remapdp::ThreadPool;

// The (begin, end) blocks one parallel_for handed out, sorted by begin.
std::vector<std::pair<std::size_t, std::size_t>> blocks_of(ThreadPool& pool, std::size_t count) {
  std::mutex mutex;
  std::vector<std::pair<std::size_t, std::size_t>> blocks;
  pool.parallel_for(count, [&](std::size_t begin, std::size_t end) {
    std::lock_guard<std::mutex> lock(mutex);
    blocks.emplace_back(begin, end);
  });
  std::sort(blocks.begin(), blocks.end());
  return blocks;
}

TEST(ThreadPool, BlocksCoverTheRangeOnceEvenlyAndInOrder) {
  for (int threads : {1, 2, 3, 5}) {
    ThreadPool pool(threads);
    for (std::size_t count : {1, 2, 3, 7, 19, 1000}) {
      const auto blocks = blocks_of(pool, count);
      ASSERT_EQ(blocks.size(), std::min<std::size_t>(count, std::size_t(threads))) << threads << " threads, " << count;
      std::size_t next = 0;
      for (const auto& [begin, end] : blocks) {
        EXPECT_EQ(begin, next);
        EXPECT_GE(end - begin, count / blocks.size());
        EXPECT_LE(end - begin, count / blocks.size() + 1);
        next = end;
      }
      EXPECT_EQ(next, count) << threads << " threads, " << count;
    }
  }
}

TEST(ThreadPool, EmptyRangeCallsNothing) {
  ThreadPool pool(2);
  bool called = false;
  pool.parallel_for(0, [&](std::size_t, std::size_t) { called = true; });
  EXPECT_FALSE(called);
}

TEST(ThreadPool, ForEachThreadCallsEveryThreadIndexOnce) {
  ThreadPool pool(3);
  std::vector<std::atomic<int>> calls(3);
  pool.for_each_thread([&](int index, int threads) {
    EXPECT_EQ(threads, 3);
    calls[std::size_t(index)].fetch_add(1);
  });
  for (const auto& c : calls) EXPECT_EQ(c.load(), 1);
}

TEST(ThreadPool, AWorkersExceptionReachesTheCallerAndThePoolStaysUsable) {
  ThreadPool pool(2);
  EXPECT_THROW(pool.parallel_for(2, [](std::size_t begin, std::size_t) {
    if (begin == 1) throw std::runtime_error("worker failed");
  }), std::runtime_error);
  std::atomic<std::size_t> sum{0};
  pool.parallel_for(100, [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) sum += i;
  });
  EXPECT_EQ(sum.load(), 4950u);
}

// The threads that ran the two blocks of a parallel_for whose blocks wait (a few seconds at most)
// for each other to start: two threads when a worker took the block the caller did not.
std::vector<pthread_t> threads_of_two_meeting_blocks(ThreadPool& pool) {
  std::vector<pthread_t> ran_on(2);
  std::atomic<int> started{0};
  pool.parallel_for(2, [&](std::size_t begin, std::size_t) {
    ran_on[begin] = pthread_self();
    started.fetch_add(1);
    const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(5);
    while (started.load() < 2 && std::chrono::steady_clock::now() < give_up) std::this_thread::yield();
  });
  return ran_on;
}

void expect_the_worker_runs_after_sleeping(ThreadPool& pool) {
  for (int round = 0; round < 3; ++round) {
    std::this_thread::sleep_for(pool.spin_before_sleep() * 3 + std::chrono::milliseconds(1));  // asleep by now
    const std::vector<pthread_t> ran_on = threads_of_two_meeting_blocks(pool);
    EXPECT_FALSE(pthread_equal(ran_on[0], ran_on[1])) << "a worker woke and ran a block";
  }
}

TEST(ThreadPool, WorkersWakeAfterSleepingPastTheirPollingWindow) {
  ThreadPool pool(2);
  expect_the_worker_runs_after_sleeping(pool);
}

TEST(ThreadPool, WorkersThatNeverSpinWakeForEveryTask) {
  remapdp::ThreadPoolOptions options;
  options.threads = 2;
  options.spin_before_sleep = std::chrono::microseconds(0);
  ThreadPool pool(options);
  expect_the_worker_runs_after_sleeping(pool);
  std::atomic<std::size_t> sum{0};
  for (int task = 0; task < 200; ++task) {
    pool.parallel_for(2, [&](std::size_t begin, std::size_t end) { sum += end - begin; });
  }
  EXPECT_EQ(sum.load(), 400u);
}

// A worker held in a signal handler stands for one the OS has descheduled.
std::atomic<bool> worker_held{false}, worker_released{false};
extern "C" void hold_this_thread(int) {
  worker_held.store(true);
  while (!worker_released.load()) sched_yield();
}

TEST(ThreadPool, TheCallerRunsTheBlocksAWorkerHasNotStarted) {
  worker_held.store(false);
  worker_released.store(false);
  ThreadPool pool(2);
  const std::vector<pthread_t> met = threads_of_two_meeting_blocks(pool);
  const pthread_t worker = pthread_equal(met[0], pthread_self()) ? met[1] : met[0];
  ASSERT_FALSE(pthread_equal(worker, pthread_self()));
  struct sigaction hold = {}, previous = {};
  hold.sa_handler = hold_this_thread;
  ASSERT_EQ(sigaction(SIGUSR1, &hold, &previous), 0);
  ASSERT_EQ(pthread_kill(worker, SIGUSR1), 0);
  while (!worker_held.load()) std::this_thread::yield();

  for (std::size_t count : {2, 7}) {
    std::vector<pthread_t> ran_on(2);
    pool.parallel_for(count, [&](std::size_t begin, std::size_t) { ran_on[begin == 0 ? 0 : 1] = pthread_self(); });
    EXPECT_TRUE(pthread_equal(ran_on[0], pthread_self()) && pthread_equal(ran_on[1], pthread_self())) << count;
  }
  worker_released.store(true);
  ASSERT_EQ(sigaction(SIGUSR1, &previous, nullptr), 0);
  const std::vector<pthread_t> after = threads_of_two_meeting_blocks(pool);
  EXPECT_FALSE(pthread_equal(after[0], after[1])) << "the released worker runs blocks again";
}

TEST(ThreadPool, CallersOnSeveralThreadsShareOnePool) {
  ThreadPool pool(2);
  constexpr int kTasksPerCaller = 2000;
  std::atomic<long> sum{0};
  auto caller = [&] {
    for (int task = 0; task < kTasksPerCaller; ++task) {
      pool.parallel_for(10, [&](std::size_t begin, std::size_t end) {
        for (std::size_t i = begin; i < end; ++i) sum += long(i);
      });
    }
  };
  std::thread first(caller), second(caller);
  first.join();
  second.join();
  EXPECT_EQ(sum.load(), 2L * kTasksPerCaller * 45);
}

TEST(ThreadPool, PinnedAndLoweredWorkersStillRun) {
  remapdp::ThreadPoolOptions options;
  options.threads = 2;
  options.worker_cpus = {0};
  options.worker_niceness = 5;
  ThreadPool pool(options);
  expect_the_worker_runs_after_sleeping(pool);
}

TEST(ThreadPool, BadOptionsAreRefused) {
  EXPECT_THROW(ThreadPool(0), remapdp::Error);
  remapdp::ThreadPoolOptions options;
  options.threads = 3;
  options.worker_cpus = {0};
  EXPECT_THROW(ThreadPool{options}, remapdp::Error);
  options.worker_cpus = {0, 1 << 20};  // a CPU no machine has: refused, the first worker stopped
  EXPECT_THROW(ThreadPool{options}, remapdp::Error);
  options.worker_cpus.clear();
  options.spin_before_sleep = std::chrono::microseconds(-1);
  EXPECT_THROW(ThreadPool{options}, remapdp::Error);
  options.spin_before_sleep = std::chrono::microseconds(0);
  options.worker_niceness = -1;
  EXPECT_THROW(ThreadPool{options}, remapdp::Error);
}

}  // namespace
