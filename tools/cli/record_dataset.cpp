// `remapdp record-dataset`: the scripted expert's demonstrations of the tabletop task
// (docs/simulator.md) as a training set in the published ReplayBuffer layout, with the views the
// SDK's rig renders from the three cameras.
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include <CLI/CLI.hpp>

#include "commands.hpp"
#include "remapdp/geometry/observation_builder.hpp"
#include "remapdp/io/replay_buffer_writer.hpp"
#include "remapdp/io/rig_json.hpp"
#include "remapdp/sim/scripted_expert.hpp"
#include "remapdp/sim/tabletop_env.hpp"
#include "remapdp/sim/tabletop_rig.hpp"

namespace remapdp::cli {
namespace {

struct RecordDatasetOptions {
  std::string out;
  std::string rig;
  int episodes = 10;
  std::uint64_t seed = 0;
};

// One expert episode, seeded `seed`, appended to `out`; returns its length in steps.
std::size_t record_episode(std::uint64_t seed, sim::TabletopEnv& env, geometry::ObservationBuilder& builder,
                           io::ReplayBufferWriter& out) {
  sim::ScriptedExpert expert;
  const sim::TabletopObservation* observation = &env.reset(seed);
  std::size_t steps = 0;
  for (;;) {
    const sim::TabletopAction action = expert.act(env.task().state());
    if (expert.finished() || env.done()) break;
    const auto values = action.to_vector();
    out.append_step(observation->state, {values.begin(), values.end()}, builder.build(observation->frames));
    observation = &env.step(action);
    ++steps;
  }
  require(env.success(), "record-dataset: the expert failed on seed ", seed, " after ", steps, " steps");
  out.end_episode();
  return steps;
}

void record_dataset(const RecordDatasetOptions& options) {
  require(options.episodes >= 1, "--episodes must be at least 1, got ", options.episodes);
  require(!std::filesystem::exists(options.out), "--out ", options.out, " already exists");
  const geometry::Rig rig = options.rig.empty() ? sim::tabletop_rig() : io::load_rig(options.rig);
  geometry::ObservationBuilder builder(rig);
  sim::TabletopEnv env;
  io::ReplayBufferWriter out(options.out, sim::TabletopState::kRobotStateSize, sim::TabletopAction::kSize, rig);
  for (int episode = 0; episode < options.episodes; ++episode) {
    const std::uint64_t seed = options.seed + std::uint64_t(episode);
    const std::size_t steps = record_episode(seed, env, builder, out);
    std::fprintf(stderr, "record-dataset: episode %d/%d (seed %llu): %zu steps, cube on the pad\n", episode + 1,
                 options.episodes, static_cast<unsigned long long>(seed), steps);
  }
  out.close();
  std::printf("wrote %s: %zu episodes, %zu steps\n", options.out.c_str(), out.episodes(), out.steps());
}

}  // namespace

void add_record_dataset_command(CLI::App& app) {
  auto options = std::make_shared<RecordDatasetOptions>();
  CLI::App* command =
      app.add_subcommand("record-dataset", "Record the scripted expert on the tabletop task as a zarr training set");
  command->add_option("--out", options->out, "main output: the zarr directory (DIR.zarr), which must not exist")->required();
  command->add_option("--episodes", options->episodes, "number of episodes")->capture_default_str();
  command->add_option("--seed", options->seed, "random seed of the first episode; episode k uses seed + k")
      ->capture_default_str();
  command->add_option("--rig", options->rig, "rig JSON file of the views (default: the tabletop rig, examples/data/sim/tabletop_rig.json)");
  command->callback([options] { record_dataset(*options); });
}

}  // namespace remapdp::cli
