// remapdp::Error: the one exception type the SDK throws at its API boundaries.
#pragma once

#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>

namespace remapdp {

// Messages name the input and what was expected of it, e.g.
// "episode.json: frame 3 camera 'front': depth is 640x480, rgb is 320x240".
class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message) : std::runtime_error(message) {}
};

// Thrown by work whose caller raised its cancellation flag; the work is left unfinished.
class Cancelled : public Error {
 public:
  Cancelled() : Error("cancelled") {}
};

namespace detail {
template <typename... Parts>
std::string concat(Parts&&... parts) {
  std::ostringstream out;
  (out << ... << std::forward<Parts>(parts));
  return out.str();
}
}  // namespace detail

// Throws Error(parts...) unless `condition` holds; the message is only built on failure.
template <typename... Parts>
void require(bool condition, Parts&&... parts) {
  if (!condition) throw Error(detail::concat(std::forward<Parts>(parts)...));
}

}  // namespace remapdp
