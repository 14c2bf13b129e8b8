// ThreadPool: a fixed set of workers that split index ranges statically.
//
// Static splitting means item i always runs the same code on the same data whatever the thread
// count, so kernels that give each output to exactly one item are bit-identical for 1..N threads.
// A dispatch does not allocate: the task is passed as a pointer to the caller's callable.
// Several policies may share one pool from their own threads: their parallel regions take turns.
#pragma once

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <exception>
#include <mutex>
#include <thread>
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
  // threads = 0 is refused; the caller's thread is one of the `threads`.
  explicit ThreadPool(int threads = default_thread_count()) : ThreadPool(with_threads(threads)) {}
  explicit ThreadPool(const ThreadPoolOptions& options) : spin_before_sleep_(options.spin_before_sleep) {
    require(options.threads >= 1, "thread count must be at least 1, got ", options.threads);
    require(options.spin_before_sleep.count() >= 0, "thread pool: spin_before_sleep must not be negative");
    require(options.worker_cpus.empty() || options.worker_cpus.size() == std::size_t(options.threads - 1),
            "thread pool: worker_cpus names ", options.worker_cpus.size(), " CPUs for ", options.threads - 1,
            " workers");
    require(options.worker_niceness >= 0, "thread pool: worker_niceness lowers priority and must not be negative, got ",
            options.worker_niceness);
    try {
      for (int i = 1; i < options.threads; ++i) {
        workers_.emplace_back([this, i, niceness = options.worker_niceness] {
          lower_this_thread(niceness);
          worker_loop(i);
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

  // Calls body(begin, end) on disjoint blocks covering [0, count); thread t gets block t of an even
  // split. Blocks are contiguous and in order, so per-item results never depend on the split.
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

  // One call per thread index in [0, size()): body(thread_index, size()).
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

  static void run_part(const Task& task, std::size_t part) {
    if (part >= task.parts) return;
    const std::size_t begin = task.count * part / task.parts;
    const std::size_t end = task.count * (part + 1) / task.parts;
    task.invoke(task.context, begin, end);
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
    pending_.store(static_cast<int>(workers_.size()), std::memory_order_relaxed);
    {
      std::lock_guard<std::mutex> lock(mutex_);
      generation_.fetch_add(1, std::memory_order_release);
    }
    wake_.notify_all();
    std::exception_ptr failure;
    try {
      run_part(task, 0);
    } catch (...) {
      failure = std::current_exception();
    }
    // Spin briefly: the parts are balanced, so the workers finish within microseconds of us.
    while (pending_.load(std::memory_order_acquire) != 0) std::this_thread::yield();
    if (!failure) failure = worker_failure_;
    worker_failure_ = nullptr;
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

  void worker_loop(int index) {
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
      try {
        run_part(*task_, static_cast<std::size_t>(index));
      } catch (...) {
        std::lock_guard<std::mutex> lock(mutex_);
        if (!worker_failure_) worker_failure_ = std::current_exception();
      }
      pending_.fetch_sub(1, std::memory_order_acq_rel);
    }
  }

  const std::chrono::microseconds spin_before_sleep_;
  std::vector<std::thread> workers_;
  std::mutex dispatch_;
  std::mutex mutex_;
  std::condition_variable wake_;
  std::atomic<unsigned> generation_{0};
  std::atomic<int> pending_{0};
  const Task* task_ = nullptr;
  std::exception_ptr worker_failure_;
  std::atomic<bool> stopping_{false};
};

}  // namespace remapdp
