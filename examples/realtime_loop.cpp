// A robot's real-time loop around the policy: a camera thread pushes timestamped observations at
// 30 Hz, a control thread asks for the action due every control period (10 Hz), and the
// controller runs inference between them on its own thread. Prints each second's actions and,
// at the end, what the loop cost.
//   realtime_loop MODEL.rmap EPISODE.json [SECONDS] [--ddim STEPS] [--bf16] [--join replace|temporal-ensemble|inpaint]
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>
#include <vector>

#include <remapdp/control/controller.hpp>
#include <remapdp/io/episode.hpp>
#include <remapdp/policy.hpp>

namespace {

using Clock = std::chrono::steady_clock;

remapdp::control::ChunkJoin join_named(const std::string& name) {
  for (auto join : {remapdp::control::ChunkJoin::kReplace, remapdp::control::ChunkJoin::kTemporalEnsemble,
                    remapdp::control::ChunkJoin::kInpaint}) {
    if (name == remapdp::control::chunk_join_name(join)) return join;
  }
  throw remapdp::Error("--join must be replace, temporal-ensemble or inpaint, got '" + name + "'");
}

double ms(remapdp::control::Duration d) { return std::chrono::duration<double, std::milli>(d).count(); }

}  // namespace

int main(int argc, char** argv) try {
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s MODEL.rmap EPISODE.json [SECONDS] [--ddim STEPS] [--bf16] [--join JOIN]\n",
                 argv[0]);
    return 2;
  }
  double seconds = 10;
  remapdp::control::ControllerOptions options;  // 10 Hz, replace, start at once
  // Every core for the inference: the control and camera threads sleep between their calls. On a
  // computer that runs more, PolicyOptions::threads or a shared pool leaves it room.
  remapdp::PolicyOptions policy_options;
  for (int i = 3; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--bf16") {
      policy_options.weights = remapdp::nn::WeightFormat::kBF16;
    } else if (arg == "--ddim" && i + 1 < argc) {
      options.sampler.kind = remapdp::SamplerKind::kDdim;
      options.sampler.steps = std::atoi(argv[++i]);
    } else if (arg == "--join" && i + 1 < argc) {
      options.join = join_named(argv[++i]);
    } else if (i == 3) {
      seconds = std::atof(argv[i]);
    } else {
      throw remapdp::Error("unknown argument '" + arg + "'");
    }
  }
  remapdp::Policy policy(argv[1], policy_options);
  const remapdp::io::Episode episode = remapdp::io::load_episode(argv[2]);
  std::vector<remapdp::io::LoadedFrame> frames;
  for (std::size_t f = 0; f < episode.frames.size(); ++f) frames.push_back(remapdp::io::load_frame(episode, f));
  policy.warm_up(frames[0].cameras, options.sampler);

  remapdp::control::Controller controller(policy, options);
  const auto end = Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
  std::atomic<bool> running{true};

  // The camera: the episode's frames in a loop, each stamped when it is "captured".
  std::thread camera([&] {
    for (std::size_t k = 0; running; ++k) {
      const remapdp::io::LoadedFrame& frame = frames[k % frames.size()];
      controller.push(controller.clock().now(), frame.cameras, frame.state.data(), frame.state.size());
      std::this_thread::sleep_for(std::chrono::milliseconds(33));
    }
  });

  // The control thread: one action per period, on time; this is where a robot sends it.
  std::vector<float> action(std::size_t(policy.action_dim()));
  auto next = Clock::now();
  for (int tick = 0; Clock::now() < end; ++tick) {
    const remapdp::control::ScheduledAction a = controller.action_at(controller.clock().now(), action.data());
    if (tick % 10 == 0) {
      std::printf("t=%5.1f s  ", tick * ms(controller.period()) / 1000.0);
      if (a.status == remapdp::control::ActionStatus::kNone) {
        std::printf("no action yet\n");
      } else {
        std::printf("chunk %llu row %d%s:", static_cast<unsigned long long>(a.chunk), a.row,
                    a.status == remapdp::control::ActionStatus::kHeld ? " (held)" : "");
        for (int d = 0; d < std::min(4, policy.action_dim()); ++d) std::printf(" %+.3f", action[std::size_t(d)]);
        std::printf(" ...\n");
      }
    }
    next += controller.period();
    std::this_thread::sleep_until(next);
  }
  running = false;
  camera.join();

  const remapdp::control::ControllerStats stats = controller.stats();
  std::printf("%llu inferences, latency last %.0f ms, max %.0f ms; %llu late actions skipped, %llu ticks held: %s\n",
              static_cast<unsigned long long>(stats.inferences), ms(stats.last_latency), ms(stats.max_latency),
              static_cast<unsigned long long>(stats.late_actions), static_cast<unsigned long long>(stats.held_ticks),
              stats.keeps_up() ? "keeps up" : "does not keep up at this rate");
  return 0;
} catch (const std::exception& e) {
  std::fprintf(stderr, "realtime_loop: %s\n", e.what());
  return 1;
}
