// Real-time hygiene: after warm-up, a control step (observe + predict) does not touch the heap.
// This source replaces the global operator new, for the whole program it is built into, to count allocations.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>
#include <vector>

#include "reliability_test_util.hpp"
#include "remapdp/diffusion/noise.hpp"
#include "remapdp/io/episode.hpp"
#include "remapdp/policy.hpp"

namespace {
std::atomic<long> g_allocations{0};
}  // namespace

#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"  // GCC pairs the inlined free() with new, wrongly
#endif

void* operator new(std::size_t size) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size) { return operator new(size); }
void* operator new(std::size_t size, std::align_val_t align) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  const std::size_t a = static_cast<std::size_t>(align);
  if (void* p = std::aligned_alloc(a, (size + a - 1) / a * a)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size, std::align_val_t align) { return operator new(size, align); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }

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
    const long before = g_allocations.load();
    for (std::size_t f = 0; f < frames_.size(); ++f) step(policy, noise, f, sampler);
    return g_allocations.load() - before;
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

TEST(AllocationCounter, CountsAnAllocation) {  // the counter itself works, so a zero above means something
  const long before = g_allocations.load();
  g_escaping.resize(1000);
  EXPECT_EQ(g_allocations.load() - before, 1);
}

INSTANTIATE_TEST_SUITE_P(Threads, NoAllocation, ::testing::Values(1, 2));

}  // namespace
}  // namespace remapdp
