// Progress of work that takes more than a few seconds, for a person watching: plain lines on stderr,
// and only when stderr is a terminal, so that logs, pipes and scripts read results and errors alone.
#pragma once

#include <cstdarg>
#include <cstdio>

#include <unistd.h>

namespace remapdp::cli {

class Progress {
 public:
  explicit Progress(const char* command) : command_(command), shown_(isatty(STDERR_FILENO) == 1) {}

  // "COMMAND: what is under way", one line.
  __attribute__((format(printf, 2, 3))) void line(const char* format, ...) const {
    if (!shown_) return;
    std::fprintf(stderr, "%s: ", command_);
    va_list args;
    va_start(args, format);
    std::vfprintf(stderr, format, args);
    va_end(args);
    std::fputc('\n', stderr);
  }

 private:
  const char* command_;
  bool shown_;
};

}  // namespace remapdp::cli
