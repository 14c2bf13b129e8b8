// A host project using the installed core SDK: a thread pool, a .npy round trip, and one control
// step of a policy whose implementation is compiled in another file (policy_implementation.cpp).
#include <cmath>
#include <cstdio>
#include <vector>

#include <opencv2/core.hpp>
#include <remapdp/core/thread_pool.hpp>
#include <remapdp/io/npy.hpp>
#include <remapdp/policy.hpp>

namespace {

bool npy_round_trip(const char* path) {
  std::vector<float> squares(1000);
  remapdp::ThreadPool pool(2);
  pool.parallel_for(squares.size(), [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) squares[i] = static_cast<float>(i * i);
  });
  remapdp::io::write_npy(path, squares.data(), {10, 100});
  return remapdp::io::read_npy(path).to_vector<float>() == squares;
}

// Grey views of a flat table one metre down, and a zero state.
bool one_control_step(const char* model) {
  remapdp::Policy policy(model);
  const remapdp::geometry::Rig& rig = policy.rig();
  std::vector<remapdp::ViewImages> views(rig.views.size());
  for (remapdp::ViewImages& view : views) {
    view.rgb = cv::Mat(rig.height, rig.width, CV_8UC3, cv::Scalar(128, 128, 128));
    view.pointmap = cv::Mat(rig.height, rig.width, CV_32FC3, cv::Scalar(0.0f, 0.0f, 1.0f));
  }
  const std::vector<float> state(policy.state_dim(), 0.0f);
  policy.observe_views(views, state.data(), state.size());
  remapdp::diffusion::GaussianNoise noise(1);
  const remapdp::ActionChunk& chunk = policy.predict(noise);
  for (float a : chunk.executed) {
    if (!std::isfinite(a)) return false;
  }
  return chunk.executed.size() == static_cast<std::size_t>(policy.n_action_steps() * policy.action_dim());
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: consumer MODEL.rmap SCRATCH.npy\n");
    return 2;
  }
  if (!npy_round_trip(argv[2])) {
    std::fprintf(stderr, "consumer: round trip through .npy changed the data\n");
    return 1;
  }
  if (!one_control_step(argv[1])) {
    std::fprintf(stderr, "consumer: the policy gave no finite action chunk\n");
    return 1;
  }
  std::printf("consumer: ok\n");
  return 0;
}
