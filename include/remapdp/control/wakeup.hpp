// Wakeup: one thread sleeps until others have something for it. Giving a wake-up never blocks and
// is never lost: one given before the sleeper waits makes its wait return at once. A condition
// variable cannot promise both without its mutex, which a real-time control thread must not take.
// Over a POSIX semaphore (sem_post is even async-signal-safe).
#pragma once

#include <cerrno>
#include <cstring>

#include <semaphore.h>

#include "remapdp/core/error.hpp"

namespace remapdp::control {

class Wakeup {
 public:
  Wakeup() { require(sem_init(&semaphore_, 0, 0) == 0, "wakeup: sem_init failed: ", std::strerror(errno)); }
  Wakeup(const Wakeup&) = delete;
  Wakeup& operator=(const Wakeup&) = delete;
  ~Wakeup() { sem_destroy(&semaphore_); }

  void give() { sem_post(&semaphore_); }

  // Returns once a wake-up has been given since the last wait returned (several count as one or
  // more returns; the sleeper checks what it was woken for).
  void wait() {
    while (sem_wait(&semaphore_) != 0 && errno == EINTR) {
    }
  }

 private:
  sem_t semaphore_;
};

}  // namespace remapdp::control
