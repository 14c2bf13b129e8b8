// Noise sources for sampling: our seeded Gaussian generator, or the recorded draws of a PyTorch run
// (published-semantics.md §3: the initial x, then one draw after each noisy step), which reproduce it exactly.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "remapdp/core/error.hpp"
#include "remapdp/io/npy.hpp"

namespace remapdp::diffusion {

class NoiseSource {
 public:
  virtual ~NoiseSource() = default;
  // Fills out[0, n) with the next draw of N(0, 1) values.
  virtual void draw(float* out, std::size_t n) = 0;
};

// Standard normal values from a 64-bit Mersenne Twister and Box-Muller: the same sequence for a
// seed on every platform (std::normal_distribution is implementation-defined).
class GaussianNoise final : public NoiseSource {
 public:
  explicit GaussianNoise(std::uint64_t seed) : engine_(seed) {}

  void draw(float* out, std::size_t n) override {
    for (std::size_t i = 0; i < n; ++i) out[i] = next();
  }

 private:
  float next() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    const double two_pi = 2.0 * std::acos(-1.0);
    // u1 in (0, 1], u2 in [0, 1), from the top 53 bits.
    const double u1 = (double(engine_() >> 11) + 1.0) * 0x1.0p-53;
    const double u2 = double(engine_() >> 11) * 0x1.0p-53;
    const double radius = std::sqrt(-2.0 * std::log(u1));
    spare_ = float(radius * std::sin(two_pi * u2));
    has_spare_ = true;
    return float(radius * std::cos(two_pi * u2));
  }

  std::mt19937_64 engine_;
  float spare_ = 0.0f;
  bool has_spare_ = false;
};

// Draws read from a float32 .npy of shape (draws, horizon, action_dim), handed out in order.
class RecordedNoise final : public NoiseSource {
 public:
  RecordedNoise(const io::NpyArray& draws, int horizon, int action_dim, const std::string& what = "noise draws")
      : what_(what), draw_size_(std::size_t(horizon) * std::size_t(action_dim)) {
    require(draws.shape.size() == 3 && draws.shape[1] == std::size_t(horizon) &&
                draws.shape[2] == std::size_t(action_dim),
            what, ": expected shape (draws, ", horizon, ", ", action_dim, "), got ", io::shape_text(draws.shape));
    values_ = draws.to_vector<float>(what);
    // A NaN or infinity here would reach every action the sampler makes from it.
    for (std::size_t i = 0; i < values_.size(); ++i) {
      const std::size_t in_draw = i % draw_size_;
      require(std::isfinite(values_[i]), what, ": draw ", i / draw_size_, " holds ", values_[i], " at horizon step ",
              in_draw / std::size_t(action_dim), ", action dimension ", in_draw % std::size_t(action_dim),
              "; every draw must be finite");
    }
  }
  static RecordedNoise from_file(const std::string& path, int horizon, int action_dim) {
    return RecordedNoise(io::read_npy(path), horizon, action_dim, path);
  }

  std::size_t draws() const { return values_.size() / draw_size_; }
  std::size_t used() const { return next_; }
  void rewind() { next_ = 0; }

  void draw(float* out, std::size_t n) override {
    require(n == draw_size_, what_, ": a draw holds ", draw_size_, " values, ", n, " were asked for");
    require(next_ < draws(), what_, ": all ", draws(),
            " draws are used up (a DDPM sample needs one more per noisy step)");
    const float* begin = values_.data() + next_ * draw_size_;
    std::copy(begin, begin + n, out);
    ++next_;
  }

 private:
  std::string what_;
  std::size_t draw_size_;
  std::vector<float> values_;
  std::size_t next_ = 0;
};

}  // namespace remapdp::diffusion
