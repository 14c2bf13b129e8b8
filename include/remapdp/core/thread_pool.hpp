// ThreadPool: a fixed set of workers that split index ranges statically.
//
// Static splitting means item i always runs the same code on the same data whatever the thread
// count, so kernels that give each output to exactly one item are bit-identical for 1..N threads.
// Which thread runs a block is not fixed: every thread, the caller's included, claims the next
// block no thread has started, so a worker the OS has descheduled delays no one.
// A dispatch does not allocate: the task is passed as a pointer to the caller's callable.
// Several policies may share one pool from their own threads: their parallel regions take turns.
#pragma once

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <mutex>
#include <thread>
#include <utility>
#include <vector>

#if defined(__linux__)
#include <pthread.h>
#include <sched.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>
#endif

#include "remapdp/core/error.hpp"
#include "remapdp/core/isa.hpp"

namespace remapdp {

// How a pool's workers behave between tasks and where they run.
struct ThreadPoolOptions {
  int threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));  // the caller's included
  // How long an idle worker polls for the next task before it sleeps; zero sleeps at once. A
  // model's parallel regions follow each other within the default window, so its workers never
  // sleep mid-call; waking a sleeping worker costs a sizeable share of a U-Net convolution.
  std::chrono::microseconds spin_before_sleep{2000};
  // Added to each worker's nice value (Linux): positive yields the cores to the robot's own threads.
  int worker_niceness = 0;
  // CPU of each worker, in order (Linux); empty leaves them to the scheduler.
  std::vector<int> worker_cpus;
};

class ThreadPool {
 public:
  static constexpr int kMaxThreads = 0xffff;  // a task's parts fit claim_word's 16 bits

  // threads = 0 is refused; the caller's thread is one of the `threads`.
  explicit ThreadPool(int threads = default_thread_count()) : ThreadPool(with_threads(threads)) {}
  explicit ThreadPool(const ThreadPoolOptions& options) : spin_before_sleep_(options.spin_before_sleep) {
    require(options.threads >= 1, "thread count must be at least 1, got ", options.threads);
    require(options.threads <= kMaxThreads, "thread count must be at most ", kMaxThreads, ", got ", options.threads);
    require(options.spin_before_sleep.count() >= 0, "thread pool: spin_before_sleep must not be negative");
    require(options.worker_cpus.empty() || options.worker_cpus.size() == std::size_t(options.threads - 1),
            "thread pool: worker_cpus names ", options.worker_cpus.size(), " CPUs for ", options.threads - 1,
            " workers");
    require(options.worker_niceness >= 0, "thread pool: worker_niceness lowers priority and must not be negative, got ",
            options.worker_niceness);
    try {
      for (int i = 1; i < options.threads; ++i) {
        workers_.emplace_back([this, niceness = options.worker_niceness] {
          lower_this_thread(niceness);
          worker_loop();
        });
        if (!options.worker_cpus.empty()) pin(workers_.back(), options.worker_cpus[std::size_t(i - 1)]);
      }
    } catch (...) {
      stop_workers();
      throw;
    }
  }
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;
  ~ThreadPool() { stop_workers(); }

  static int default_thread_count() { return ThreadPoolOptions{}.threads; }
  int size() const { return static_cast<int>(workers_.size()) + 1; }
  std::chrono::microseconds spin_before_sleep() const { return spin_before_sleep_; }

  // Calls body(begin, end) on disjoint blocks covering [0, count): the blocks of an even split into
  // min(count, size()) parts, each run once, by whichever thread claims it first. Blocks are
  // contiguous and in order, so per-item results never depend on the split.
  template <typename Body>
  void parallel_for(std::size_t count, Body&& body) {
    if (count == 0) return;
    const std::size_t parts = std::min<std::size_t>(count, static_cast<std::size_t>(size()));
    if (parts == 1) {
      body(std::size_t{0}, count);
      return;
    }
    using BodyType = std::remove_reference_t<Body>;
    Task task{&body, count, parts, [](void* ctx, std::size_t b, std::size_t e) {
                (*static_cast<BodyType*>(ctx))(b, e);
              }};
    run(task);
  }

  // One call per thread index in [0, size()): body(thread_index, size()), each index on one thread
  // (a thread may run several, one after another).
  template <typename Body>
  void for_each_thread(Body&& body) {
    const std::size_t n = static_cast<std::size_t>(size());
    parallel_for(n, [&](std::size_t begin, std::size_t end) {
      for (std::size_t t = begin; t < end; ++t) body(static_cast<int>(t), static_cast<int>(n));
    });
  }

 private:
  struct Task {
    void* context;
    std::size_t count;
    std::size_t parts;
    void (*invoke)(void*, std::size_t, std::size_t);
  };

  // claims_ holds the task's generation, its part count and the next unclaimed part in one word,
  // so that a thread that saw an older task can never take a part of the next one.
  static std::uint64_t claim_word(unsigned generation, std::size_t parts, std::size_t next_part) {
    return (std::uint64_t(generation) << 32) | (std::uint64_t(parts) << 16) | std::uint64_t(next_part);
  }

  // Claims and runs parts of generation `generation` until none is left; a failure is kept for
  // the caller. Each finished part counts in done_, which the caller waits for.
  void run_parts(unsigned generation) {
    std::uint64_t word = claims_.load(std::memory_order_acquire);
    for (;;) {
      const std::size_t part = std::size_t(word & 0xffffu), parts = std::size_t((word >> 16) & 0xffffu);
      if (unsigned(word >> 32) != generation || part >= parts) return;
      if (!claims_.compare_exchange_weak(word, word + 1, std::memory_order_acq_rel, std::memory_order_acquire))
        continue;
      const Task& task = *task_;  // live until all of this generation's parts are done
      try {
        task.invoke(task.context, task.count * part / task.parts, task.count * (part + 1) / task.parts);
      } catch (...) {
        std::lock_guard<std::mutex> lock(mutex_);
        if (!failure_) failure_ = std::current_exception();
      }
      done_.fetch_add(1, std::memory_order_acq_rel);
      word = claims_.load(std::memory_order_acquire);
    }
  }

  static ThreadPoolOptions with_threads(int threads) {
    ThreadPoolOptions options;
    options.threads = threads;
    return options;
  }

  void stop_workers() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stopping_ = true;
      generation_.fetch_add(1, std::memory_order_release);
    }
    wake_.notify_all();
    for (auto& worker : workers_) worker.join();
  }

  static void pin(std::thread& worker, int cpu) {
#if defined(__linux__)
    require(cpu >= 0 && cpu < CPU_SETSIZE, "thread pool: no CPU ", cpu);
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(cpu, &set);
    require(pthread_setaffinity_np(worker.native_handle(), sizeof(set), &set) == 0, "thread pool: cannot pin a worker to CPU ",
            cpu, " (not one this process may use)");
#else
    (void)worker;
    require(false, "thread pool: pinning workers to CPUs ", cpu, " needs Linux");
#endif
  }

  // On Linux a nice value is each thread's own: this lowers only the calling worker.
  static void lower_this_thread(int niceness) {
#if defined(__linux__)
    if (niceness == 0) return;
    const auto thread_id = static_cast<id_t>(syscall(SYS_gettid));
    setpriority(PRIO_PROCESS, thread_id, getpriority(PRIO_PROCESS, thread_id) + niceness);
#else
    (void)niceness;
#endif
  }

  void run(const Task& task) {
    std::lock_guard<std::mutex> turn(dispatch_);  // one caller's region at a time
    task_ = &task;
    done_.store(0, std::memory_order_relaxed);
    unsigned generation;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      generation = generation_.load(std::memory_order_relaxed) + 1;
      claims_.store(claim_word(generation, task.parts, 0), std::memory_order_release);
      generation_.store(generation, std::memory_order_release);
    }
    wake_.notify_all();
    run_parts(generation);
    // Only parts other threads have started remain: balanced, they end within microseconds of ours.
    while (done_.load(std::memory_order_acquire) != task.parts) std::this_thread::yield();
    std::exception_ptr failure;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      std::swap(failure, failure_);
    }
    if (failure) std::rethrow_exception(failure);
  }

  // The generation once it differs from `seen`, or `seen` after spin_before_sleep_ of polling.
  unsigned poll_generation(unsigned seen) const {
    if (spin_before_sleep_.count() == 0) return generation_.load(std::memory_order_acquire);
    const auto give_up = std::chrono::steady_clock::now() + spin_before_sleep_;
    for (unsigned polls = 1;; ++polls) {
      const unsigned now = generation_.load(std::memory_order_acquire);
      if (now != seen) return now;
      if (polls % 256 == 0 && std::chrono::steady_clock::now() >= give_up) return seen;
#if defined(REMAPDP_X86)
      _mm_pause();  // spin politely: leave the core's pipeline and the bus to the other threads
#endif
    }
  }

  void worker_loop() {
    unsigned seen = 0;
    for (;;) {
      unsigned now = poll_generation(seen);
      if (now == seen) {
        std::unique_lock<std::mutex> lock(mutex_);
        wake_.wait(lock, [&] { return generation_.load(std::memory_order_acquire) != seen; });
        now = generation_.load(std::memory_order_acquire);
      }
      seen = now;
      if (stopping_) return;
      run_parts(now);
    }
  }

  const std::chrono::microseconds spin_before_sleep_;
  std::vector<std::thread> workers_;
  std::mutex dispatch_;
  std::mutex mutex_;
  std::condition_variable wake_;
  std::atomic<unsigned> generation_{0};
  std::atomic<std::uint64_t> claims_{0};
  std::atomic<std::size_t> done_{0};
  const Task* task_ = nullptr;
  std::exception_ptr failure_;
  std::atomic<bool> stopping_{false};
};

}  // namespace remapdp
