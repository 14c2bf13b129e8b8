// DDPM / DDIM schedulers and the sampler loop against remapdp_reference.scheduler (torch float32).
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "../support/test_support.hpp"
#include "remapdp/diffusion/sampler.hpp"
#include "remapdp/io/npy.hpp"

namespace remapdp::diffusion {
namespace {

constexpr int kHorizon = 16, kActionDim = 14;
constexpr std::size_t kSize = kHorizon * kActionDim;

io::NpyArray golden(const std::string& name) {
  return io::read_npy(test::test_data("scheduler/" + name + ".npy"));
}

// Runs the sampler with the recorded noise and a "model" that returns the recorded eps of each step.
std::vector<float> run_recorded(const SchedulerConfig& config) {
  Sampler sampler(config, kHorizon, kActionDim);
  RecordedNoise noise(golden("noise"), kHorizon, kActionDim);
  const std::vector<float> eps = golden("eps").to_vector<float>();
  std::size_t step = 0;
  std::vector<float> x(kSize);
  sampler.sample(noise, [&](const float*, int, float* out) {
    std::copy(eps.begin() + step * kSize, eps.begin() + (step + 1) * kSize, out);
    ++step;
  }, x.data());
  EXPECT_EQ(step, sampler.scheduler().timesteps().size());
  EXPECT_EQ(int(noise.used()), sampler.scheduler().noise_draws());
  return x;
}

TEST(NoiseSchedule, SquaredCosineTablesEqualTorchFloat32Values) {
  const NoiseSchedule s = NoiseSchedule::squaredcos_cap_v2(100);
  EXPECT_EQ(s.betas, golden("betas").to_vector<float>());
  EXPECT_EQ(s.alphas, golden("alphas").to_vector<float>());
  EXPECT_EQ(s.alphas_cumprod, golden("alphas_cumprod").to_vector<float>());
}

TEST(Scheduler, DdpmHundredStepRunEqualsTorchBitForBit) {
  SchedulerConfig config;
  const Scheduler scheduler(config);
  ASSERT_EQ(scheduler.timesteps().front(), 99);
  ASSERT_EQ(scheduler.timesteps().back(), 0);
  EXPECT_EQ(scheduler.noise_draws(), 100);
  EXPECT_EQ(run_recorded(config), golden("ddpm100").to_vector<float>());
}

TEST(Scheduler, DdimRunsEqualTorchBitForBitWithDiffusersTimestepSpacing) {
  for (int steps : {10, 16, 100}) {
    const SchedulerConfig config = SchedulerConfig().ddim(steps);
    const std::string name = "ddim" + std::to_string(steps);
    const std::vector<std::int64_t> expected = golden(name + "_timesteps").to_vector<std::int64_t>();
    const Scheduler scheduler(config);
    EXPECT_EQ(std::vector<std::int64_t>(scheduler.timesteps().begin(), scheduler.timesteps().end()), expected);
    EXPECT_EQ(scheduler.noise_draws(), 1);
    EXPECT_EQ(run_recorded(config), golden(name).to_vector<float>()) << steps << " steps";
  }
}

TEST(Scheduler, DdpmRefusesFewerStepsThanTrainingTimesteps) {
  SchedulerConfig config;
  config.num_inference_steps = 10;
  EXPECT_THROW(Scheduler{config}, Error);
}

TEST(SchedulerConfig, ReadsTheModelConfigAndRejectsWhatItDoesNotImplement) {
  nlohmann::json model = {{"scheduler",
                           {{"type", "ddpm"}, {"num_train_timesteps", 100}, {"beta_schedule", "squaredcos_cap_v2"},
                            {"clip_sample", true}, {"clip_sample_range", 1.0}, {"prediction_type", "epsilon"},
                            {"variance_type", "fixed_small"}, {"num_inference_steps", 100}}}};
  const SchedulerConfig c = SchedulerConfig::parse(io::ConfigReader(model));
  EXPECT_EQ(c.type, SchedulerType::kDdpm);
  EXPECT_EQ(c.num_inference_steps, 100);
  model["scheduler"]["prediction_type"] = "sample";
  EXPECT_THROW(SchedulerConfig::parse(io::ConfigReader(model)), Error);
  model["scheduler"]["prediction_type"] = "epsilon";
  model["scheduler"]["beta_schedule"] = "linear";
  EXPECT_THROW(SchedulerConfig::parse(io::ConfigReader(model)), Error);
}

TEST(RecordedNoise, HandsOutDrawsInOrderAndFailsWhenExhausted) {
  const io::NpyArray draws = golden("noise");
  RecordedNoise noise(draws, kHorizon, kActionDim);
  std::vector<float> out(kSize);
  noise.draw(out.data(), kSize);
  noise.draw(out.data(), kSize);
  const float* second = draws.data<float>() + kSize;
  EXPECT_EQ(out, std::vector<float>(second, second + kSize));
  while (noise.used() < noise.draws()) noise.draw(out.data(), kSize);
  EXPECT_THROW(noise.draw(out.data(), kSize), Error);
  EXPECT_THROW(RecordedNoise(draws, kHorizon, 7), Error);
}

TEST(GaussianNoise, IsReproducibleForASeedAndStandardNormal) {
  GaussianNoise a(42), b(42), c(43);
  std::vector<float> x(20000), y(20000), z(20000);
  a.draw(x.data(), x.size());
  b.draw(y.data(), y.size());
  c.draw(z.data(), z.size());
  EXPECT_EQ(x, y);
  EXPECT_NE(x, z);
  double mean = 0, square = 0;
  for (float v : x) {
    mean += v;
    square += double(v) * v;
  }
  mean /= double(x.size());
  EXPECT_NEAR(mean, 0.0, 0.03);
  EXPECT_NEAR(square / double(x.size()) - mean * mean, 1.0, 0.04);
}

}  // namespace
}  // namespace remapdp::diffusion
