// ConditionalUnet1D at the published size (293 M parameters, seeded random weights) against
// remapdp_reference.unet, with f32 and bf16 weights.
#include <gtest/gtest.h>

#include <vector>

#include "unet_golden.hpp"

namespace remapdp::nn {
namespace {

using namespace unet_golden;

TEST(ConditionalUnet1DPublishedSize, MatchesTorchInF32AndBf16Weights) {
  const Golden g = load("published");
  ThreadPool pool(2);
  ConditionalUnet1D f32(g.weights, WeightFormat::kF32, pool);
  EXPECT_EQ(f32.config().down_dims, (std::vector<int>{512, 1024, 2048}));
  expect_close(predict_all(f32, g), g.eps, 1e-4, "published f32");
  ConditionalUnet1D bf16(g.weights, WeightFormat::kBF16, pool);
  expect_close(predict_all(bf16, g), g.eps_bf16, 1e-4, "published bf16");
}

}  // namespace
}  // namespace remapdp::nn
