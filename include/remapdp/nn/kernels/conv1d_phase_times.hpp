// Conv1dPhaseTimes: what the conv1d calls on a workspace spent, when it is asked to time them
// (benchmarks), kept out of conv1d.hpp's hot path.
#pragma once

#include <cstddef>
#include <map>

#include "remapdp/nn/kernels/conv1d.hpp"

namespace remapdp::nn {

// Each convolution from its dispatch to its join, its threads' epilogues included, in all and by
// the input length it ran at (a U-Net level: how fast each level streams its weights). A length's
// first call allocates its entry.
struct Conv1dPhaseTimes final : Conv1dCallTimer {
  struct Share {
    double seconds = 0;
    double weight_bytes = 0;
    std::size_t calls = 0;
  };
  std::map<int, Share> by_length;

  void add(int length, std::size_t weight_bytes, double seconds) override {
    Share& share = by_length[length];
    share.seconds += seconds;
    share.weight_bytes += double(weight_bytes);
    ++share.calls;
  }
  // All lengths together.
  double convolve_seconds() const {
    double seconds = 0;
    for (const auto& entry : by_length) seconds += entry.second.seconds;
    return seconds;
  }
  std::size_t calls() const {
    std::size_t calls = 0;
    for (const auto& entry : by_length) calls += entry.second.calls;
    return calls;
  }
};

}  // namespace remapdp::nn
