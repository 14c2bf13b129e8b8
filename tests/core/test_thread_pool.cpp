// ThreadPool: every index of a parallel_for runs once, in contiguous in-order blocks, one per
// thread; a worker's exception reaches the caller; and workers that went to sleep after their
// polling window wake for the next task.
#include <gtest/gtest.h>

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

TEST(ThreadPool, WorkersWakeAfterSleepingPastTheirPollingWindow) {
  ThreadPool pool(2);
  for (int round = 0; round < 3; ++round) {
    std::this_thread::sleep_for(ThreadPool::kSpinBeforeSleep * 3);  // long enough to fall asleep
    std::vector<std::thread::id> ran_on(2);
    pool.parallel_for(2, [&](std::size_t begin, std::size_t) { ran_on[begin] = std::this_thread::get_id(); });
    EXPECT_EQ(ran_on[0], std::this_thread::get_id()) << "the caller runs block 0";
    EXPECT_NE(ran_on[1], std::this_thread::get_id()) << "a worker runs block 1";
  }
}

TEST(ThreadPool, ZeroThreadsIsRefused) { EXPECT_THROW(ThreadPool(0), remapdp::Error); }

}  // namespace
