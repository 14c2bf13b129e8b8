// Determinism: the same frames and noise give bit-identical actions on every run and for any
// thread count, through the Policy and through `remapdp predict`; two policies in two threads at
// once give what each gives alone.
#include <gtest/gtest.h>

#include <string>
#include <thread>
#include <vector>

#include "reliability_test_util.hpp"
#include "remapdp/diffusion/noise.hpp"
#include "remapdp/io/episode.hpp"
#include "remapdp/policy.hpp"

namespace remapdp {
namespace {

using test::small_golden;

// The trajectories of a three-call control loop over the small episode.
std::vector<float> control_loop(Policy& policy, const std::vector<io::LoadedFrame>& frames) {
  diffusion::RecordedNoise noise = diffusion::RecordedNoise::from_file(small_golden("noise.npy"), policy.horizon(),
                                                                       policy.action_dim());
  std::vector<float> out;
  policy.reset();
  for (const io::LoadedFrame& frame : frames) {
    policy.observe(frame.cameras, frame.state.data(), frame.state.size());
    noise.rewind();
    const std::vector<float>& trajectory = policy.predict(noise).trajectory;
    out.insert(out.end(), trajectory.begin(), trajectory.end());
  }
  return out;
}

class Determinism : public ::testing::Test {
 protected:
  Determinism() : episode_(io::load_episode(small_golden("episode.json"))) {
    for (std::size_t f = 0; f < episode_.frames.size(); ++f) frames_.push_back(io::load_frame(episode_, f));
  }
  static PolicyOptions threads(int n) {
    PolicyOptions options;
    options.threads = n;
    return options;
  }

  io::Episode episode_;
  std::vector<io::LoadedFrame> frames_;
};

TEST_F(Determinism, RepeatedRunsGiveBitIdenticalActions) {
  Policy policy(small_golden("model.rmap"), threads(2));
  const std::vector<float> first = control_loop(policy, frames_);
  EXPECT_EQ(control_loop(policy, frames_), first);
  Policy fresh(small_golden("model.rmap"), threads(2));
  EXPECT_EQ(control_loop(fresh, frames_), first);
}

TEST_F(Determinism, OneTwoAndThreeThreadsGiveBitIdenticalActions) {
  Policy one(small_golden("model.rmap"), threads(1));
  const std::vector<float> reference = control_loop(one, frames_);
  for (int n : {2, 3}) {
    Policy policy(small_golden("model.rmap"), threads(n));
    EXPECT_EQ(control_loop(policy, frames_), reference) << n << " threads";
  }
}

TEST_F(Determinism, TwoPoliciesInTwoThreadsAtOnceGiveTheirSingleThreadedResults) {
  Policy a(small_golden("model.rmap"), threads(2)), b(small_golden("model.rmap"), threads(1));
  const std::vector<float> alone = control_loop(a, frames_);
  std::vector<float> from_a, from_b;
  std::thread ta([&] { from_a = control_loop(a, frames_); });
  std::thread tb([&] { from_b = control_loop(b, frames_); });
  ta.join();
  tb.join();
  EXPECT_EQ(from_a, alone);
  EXPECT_EQ(from_b, alone);
}

TEST(DeterminismCli, PredictWritesTheSameBytesForOneTwoAndThreeThreads) {
  const std::string dir = test::scratch_dir();
  std::vector<std::string> outputs;
  for (int n : {1, 2, 3, 3}) {
    const std::string out = dir + "/action_" + std::to_string(outputs.size()) + ".npy";
    const test::CliResult result =
        test::run_cli("predict --model " + small_golden("model.rmap") + " --episode " + small_golden("episode.json") +
                      " --seed 11 --threads " + std::to_string(n) + " --out " + out);
    ASSERT_EQ(result.status, 0) << result.output;
    outputs.push_back(test::read_bytes(out));
  }
  ASSERT_GT(outputs[0].size(), 128u);  // a header and 8 x 14 float32 actions
  for (std::size_t i = 1; i < outputs.size(); ++i) EXPECT_EQ(outputs[i], outputs[0]) << "run " << i;
}

}  // namespace
}  // namespace remapdp
