// ConditionalUnet1D against remapdp_reference.unet (torch.nn modules) at small sizes: noise
// predictions with f32 and bf16 weights, thread-count independence, and a whole DDPM sample.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "../support/counting_allocator.hpp"  // counts this program's allocations, to check the per-step path
#include "remapdp/diffusion/sampler.hpp"
#include "unet_golden.hpp"

namespace remapdp::nn {
namespace {

using namespace unet_golden;

TEST(ConditionalUnet1D, SmallModelsMatchTorchInF32AndBf16Weights) {
  ThreadPool pool(2);
  for (const char* name : {"small", "small_k3_bias", "small_groups4", "small_identity"}) {
    const Golden g = load(name);
    ConditionalUnet1D f32(g.weights, WeightFormat::kF32, pool);
    expect_close(predict_all(f32, g), g.eps, 1e-5, std::string(name) + " f32");
    ConditionalUnet1D bf16(g.weights, WeightFormat::kBF16, pool);
    expect_close(predict_all(bf16, g), g.eps_bf16, 1e-5, std::string(name) + " bf16");
  }
}

// bf16-dot also rounds each conv's input to bf16: about 1e-2 of the torch bf16-weight result.
TEST(ConditionalUnet1D, Bf16DotStaysNearTheTorchBf16WeightResult) {
  if (!weight_format_supported(WeightFormat::kBF16Dot, cpu_features().best_isa())) GTEST_SKIP() << "no AVX512-BF16";
  const Golden g = load("small");
  ThreadPool pool(2);
  ConditionalUnet1D dot(g.weights, WeightFormat::kBF16Dot, pool);
  EXPECT_EQ(dot.format(), WeightFormat::kBF16Dot);
  expect_close(predict_all(dot, g), g.eps_bf16, 3e-2, "small bf16-dot");
}

// Each thread count splits the convolutions and their epilogues (GroupNorm, FiLM, residual, the
// next input's rows) differently; every output is still computed by the same code in one place.
TEST(ConditionalUnet1D, OneToFourThreadsGiveTheSameBits) {
  for (const char* name : {"small", "small_identity"}) {
    const Golden g = load(name);
    std::vector<float> reference;
    for (int threads : {1, 2, 3, 4}) {
      ThreadPool pool(threads);
      ConditionalUnet1D unet(g.weights, WeightFormat::kF32, pool);
      const std::vector<float> eps = predict_all(unet, g);
      if (reference.empty()) reference = eps;
      EXPECT_EQ(eps, reference) << name << ", " << threads << " threads";
    }
  }
}

TEST(ConditionalUnet1D, HundredStepDdpmSampleWithTorchNoiseMatchesTorchActions) {
  const Golden g = load("small");
  ThreadPool pool(2);
  ConditionalUnet1D unet(g.weights, WeightFormat::kF32, pool);
  const io::UnetConfig& c = unet.config();
  diffusion::Sampler sampler(diffusion::SchedulerConfig::parse(io::ConfigReader(g.weights.model_config())), c.horizon,
                             c.input_dim);
  auto noise = diffusion::RecordedNoise::from_file(path("small.noise.npy"), c.horizon, c.input_dim);
  std::vector<float> actions(sampler.sample_size());
  unet.set_global_condition(g.cond.data());
  sampler.sample(noise, [&](const float* x, int t, float* eps) { unet.predict_noise(x, t, eps); }, actions.data());
  EXPECT_EQ(noise.used(), 100u);
  expect_close(actions, io::read_npy(path("small.actions.npy")).to_vector<float>(), 1e-4, "actions");
}

TEST(ConditionalUnet1D, ConditioningPredictingAndSamplingDoNotAllocateAfterConstruction) {
  const Golden g = load("small");
  ThreadPool pool(2);
  ConditionalUnet1D unet(g.weights, WeightFormat::kF32, pool);
  diffusion::Sampler sampler(diffusion::SchedulerConfig::parse(io::ConfigReader(g.weights.model_config())),
                             unet.config().horizon, unet.config().input_dim);
  diffusion::GaussianNoise noise(1);
  std::vector<float> actions(sampler.sample_size());
  const auto model = [&](const float* x, int t, float* eps) { unet.predict_noise(x, t, eps); };
  const long before = test::allocations();
  unet.set_global_condition(g.cond.data());
  sampler.sample(noise, model, actions.data());
  EXPECT_EQ(test::allocations(), before);
}

TEST(ConditionalUnet1D, RefusesToPredictBeforeTheGlobalConditionIsSet) {
  const Golden g = load("small");
  ThreadPool pool(1);
  ConditionalUnet1D unet(g.weights, WeightFormat::kF32, pool);
  std::vector<float> eps(g.x.size());
  EXPECT_THROW(unet.predict_noise(g.x.data(), 0, eps.data()), Error);
  unet.set_global_condition(g.cond.data());
  EXPECT_THROW(unet.predict_noise(g.x.data(), 100, eps.data()), Error);
}

}  // namespace
}  // namespace remapdp::nn
