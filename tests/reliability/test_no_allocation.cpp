// Real-time hygiene: after warm-up, a control step (observe + predict) does not touch the heap.
// This source counts allocations for the whole program it is built into (counting_allocator.hpp).
#include <gtest/gtest.h>

#include <cstdlib>
#include <vector>

#include "../support/counting_allocator.hpp"
#include "reliability_test_util.hpp"
#include "remapdp/diffusion/noise.hpp"
#include "remapdp/io/episode.hpp"
#include "remapdp/policy.hpp"

namespace remapdp {
namespace {

using test::small_golden;

class NoAllocation : public ::testing::TestWithParam<int> {
 protected:
  NoAllocation() : episode_(io::load_episode(small_golden("episode.json"))) {
    for (std::size_t f = 0; f < episode_.frames.size(); ++f) frames_.push_back(io::load_frame(episode_, f));
  }
  void step(Policy& policy, diffusion::NoiseSource& noise, std::size_t frame, const SamplerOptions& sampler) {
    policy.observe(frames_[frame].cameras, frames_[frame].state.data(), frames_[frame].state.size());
    policy.predict(noise, sampler);
  }
  // Allocations made by control steps over every frame, after one warm-up pass.
  long allocations_in_steady_state(const SamplerOptions& sampler) {
    PolicyOptions options;
    options.threads = GetParam();
    Policy policy(small_golden("model.rmap"), options);
    diffusion::GaussianNoise noise(3);
    for (std::size_t f = 0; f < frames_.size(); ++f) step(policy, noise, f, sampler);
    const long before = test::allocations();
    for (std::size_t f = 0; f < frames_.size(); ++f) step(policy, noise, f, sampler);
    return test::allocations() - before;
  }

  io::Episode episode_;
  std::vector<io::LoadedFrame> frames_;
};

TEST_P(NoAllocation, ObserveAndTrainedSamplerPredictDoNotAllocateAfterWarmUp) {
  EXPECT_EQ(allocations_in_steady_state(SamplerOptions{}), 0);
}

TEST_P(NoAllocation, ObserveAndDdimPredictDoNotAllocateAfterWarmUp) {
  SamplerOptions ddim;
  ddim.kind = SamplerKind::kDdim;
  ddim.steps = 10;
  EXPECT_EQ(allocations_in_steady_state(ddim), 0);
}

// A distorted camera's undistortion map is computed in the warm-up and kept after it.
TEST_P(NoAllocation, ObserveWithDistortedCamerasAndPredictDoNotAllocateAfterWarmUp) {
  for (io::LoadedFrame& frame : frames_) {
    for (geometry::RgbdFrame& camera : frame.cameras) camera.distortion = {-0.0553, 0.0654, -0.0004, 0.0008, -0.0211};
  }
  EXPECT_EQ(allocations_in_steady_state(SamplerOptions{}), 0);
}

std::vector<int> g_escaping;  // a global, so the compiler cannot elide its allocation

void* volatile g_escaping_block = nullptr;

// The counter itself works, so a zero above means something.
TEST(AllocationCounter, CountsOperatorNew) {
  const long before = test::allocations();
  g_escaping.resize(1000);
  EXPECT_GE(test::allocations() - before, 1);
}

#if defined(REMAPDP_TEST_COUNTS_MALLOC)
TEST(AllocationCounter, CountsMallocAndAlignedAllocations) {
  for (int way = 0; way < 3; ++way) {
    const long before = test::allocations_on_this_thread();
    void* p = nullptr;
    if (way == 0) p = std::malloc(64);
    if (way == 1 && ::posix_memalign(&p, 64, 256) != 0) p = nullptr;
    if (way == 2) p = std::aligned_alloc(64, 256);
    g_escaping_block = p;
    std::free(p);
    EXPECT_EQ(test::allocations_on_this_thread() - before, 1) << "way " << way;
  }
}
#endif

INSTANTIATE_TEST_SUITE_P(Threads, NoAllocation, ::testing::Values(1, 2));

}  // namespace
}  // namespace remapdp
