// SuccessRate: successes out of episodes, with the 95% Wilson score interval. Unlike the normal
// approximation p +- 1.96 sqrt(p (1 - p) / n), it stays inside [0, 1] and does not shrink to a
// point at 0 or n successes, which evaluations of a few dozen episodes often reach.
#pragma once

#include <array>
#include <cmath>

namespace remapdp::sim {

struct SuccessRate {
  int successes = 0;
  int episodes = 0;

  static constexpr double kZ95 = 1.959963984540054;  // the standard normal's 97.5% quantile

  void add(bool success) {
    successes += success ? 1 : 0;
    ++episodes;
  }
  double rate() const { return episodes ? double(successes) / episodes : 0.0; }

  // [low, high]; [0, 1] before any episode.
  std::array<double, 2> interval95() const {
    if (episodes == 0) return {0.0, 1.0};
    const double n = episodes, p = rate(), z2 = kZ95 * kZ95;
    const double centre = (p + z2 / (2 * n)) / (1 + z2 / n);
    const double half = kZ95 * std::sqrt(p * (1 - p) / n + z2 / (4 * n * n)) / (1 + z2 / n);
    // At 0 or n successes one bound is exactly 0 or 1; rounding must not move it past.
    return {successes == 0 ? 0.0 : centre - half, successes == episodes ? 1.0 : centre + half};
  }
};

}  // namespace remapdp::sim
