// A control loop: frames arrive one by one; each is reprojected and encoded once, then a chunk is
// sampled from the history. Prints each call's first action and its latency per stage, after a
// warm-up step.
//   control_loop MODEL.rmap EPISODE.json [--ddim STEPS]
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>

#include <remapdp/io/episode.hpp>
#include <remapdp/policy.hpp>

int main(int argc, char** argv) try {
  if (argc != 3 && !(argc == 5 && std::string(argv[3]) == "--ddim")) {
    std::fprintf(stderr, "usage: %s MODEL.rmap EPISODE.json [--ddim STEPS]\n", argv[0]);
    return 2;
  }
  remapdp::Policy policy(argv[1]);
  remapdp::SamplerOptions sampler;
  if (argc == 5) {
    sampler.kind = remapdp::SamplerKind::kDdim;
    sampler.steps = std::atoi(argv[4]);
  }
  const remapdp::io::Episode episode = remapdp::io::load_episode(argv[2]);
  // Writes every workspace once, so that frame 0's latency is that of a steady loop.
  policy.warm_up(remapdp::io::load_frame(episode, 0).cameras, sampler);
  remapdp::diffusion::GaussianNoise noise(42);
  for (std::size_t f = 0; f < episode.frames.size(); ++f) {
    const remapdp::io::LoadedFrame frame = remapdp::io::load_frame(episode, f);  // from disk: not timed
    const auto start = std::chrono::steady_clock::now();
    policy.observe(frame.cameras, frame.state.data(), frame.state.size());
    const remapdp::ActionChunk& chunk = policy.predict(noise, sampler);
    const double total = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    const remapdp::StageTimings& t = policy.timings();
    std::printf("frame %zu: %.1f ms (reproject %.1f, encode %.1f, sample %.1f)  first action:", f, total,
                t.reproject_ms, t.encode_ms, t.sample_ms);
    for (int d = 0; d < chunk.action_dim; ++d) std::printf(" %+.3f", chunk.executed[std::size_t(d)]);
    std::printf("\n");
  }
  return 0;
} catch (const std::exception& e) {
  std::fprintf(stderr, "control_loop: %s\n", e.what());
  return 1;
}
