// Golden data of make_unet_goldens.py and the comparison the U-Net tests share.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "../support/test_support.hpp"
#include "remapdp/io/npy.hpp"
#include "remapdp/io/weights.hpp"
#include "remapdp/nn/unet1d.hpp"

namespace remapdp::nn::unet_golden {

inline std::string path(const std::string& name) {
  return test::test_data("unet/" + name);
}

struct Golden {
  io::Weights weights;
  std::vector<float> x, cond, eps, eps_bf16;
  std::vector<std::int64_t> timesteps;
};

inline Golden load(const std::string& name) {
  return {io::Weights::open(path(name + ".rmap")), io::read_npy(path(name + ".x.npy")).to_vector<float>(),
          io::read_npy(path(name + ".cond.npy")).to_vector<float>(),
          io::read_npy(path(name + ".eps.npy")).to_vector<float>(),
          io::read_npy(path(name + ".eps_bf16.npy")).to_vector<float>(),
          io::read_npy(path(name + ".timesteps.npy")).to_vector<std::int64_t>()};
}

// eps for every golden (x, t), concatenated.
inline std::vector<float> predict_all(ConditionalUnet1D& unet, const Golden& g) {
  const std::size_t size = std::size_t(unet.config().horizon) * unet.config().input_dim;
  std::vector<float> eps(g.timesteps.size() * size);
  unet.set_global_condition(g.cond.data());
  for (std::size_t i = 0; i < g.timesteps.size(); ++i) {
    unet.predict_noise(g.x.data() + i * size, int(g.timesteps[i]), eps.data() + i * size);
  }
  return eps;
}

// max |a - b| <= tolerance * max |b|: the "relative to scale" criterion.
inline void expect_close(const std::vector<float>& a, const std::vector<float>& b, double tolerance,
                         const std::string& what) {
  ASSERT_EQ(a.size(), b.size()) << what;
  double scale = 0, diff = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    scale = std::max(scale, std::fabs(double(b[i])));
    diff = std::max(diff, std::fabs(double(a[i]) - b[i]));
  }
  EXPECT_GT(scale, 0.1) << what;
  EXPECT_LE(diff, tolerance * scale) << what << ": max abs diff " << diff << " at scale " << scale;
}

}  // namespace remapdp::nn::unet_golden
