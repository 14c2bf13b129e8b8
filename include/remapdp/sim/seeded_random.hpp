// SeededRandom: uniform draws that are the same on every standard library for one seed.
// std::mt19937_64's sequence is fixed by the standard; std::uniform_real_distribution's mapping of
// it is not, so the bits are mapped here.
#pragma once

#include <cstdint>
#include <random>

namespace remapdp::sim {

class SeededRandom {
 public:
  explicit SeededRandom(std::uint64_t seed) : engine_(seed) {}

  // A double in [0, 1): the engine's top 53 bits times 2^-53.
  double unit() { return double(engine_() >> 11) * 0x1.0p-53; }

  // A double in [lo, hi): lo + (hi - lo) * unit().
  double uniform(double lo, double hi) { return lo + (hi - lo) * unit(); }

 private:
  std::mt19937_64 engine_;
};

}  // namespace remapdp::sim
