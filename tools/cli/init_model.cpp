// `remapdp init-model`: writes a seeded, untrained model for a configuration (demos, benchmarks).
#include <iostream>
#include <string>

#include "commands.hpp"
#include "remapdp/io/rig_json.hpp"
#include "seeded_model.hpp"

namespace remapdp::cli {

void add_init_model_command(CLI::App& app) {
  struct Options {
    std::string config, out, dtype = "f32";
    std::uint64_t seed = 0;
  };
  auto options = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand("init-model", "Write a seeded random (untrained) model for a model config");
  cmd->add_option("--config", options->config, "JSON file {\"model\": {...}} (docs/model-config.md)")
      ->required()->check(CLI::ExistingFile);
  cmd->add_option("--out", options->out, "main output: the .rmap file")->required();
  cmd->add_option("--seed", options->seed, "random seed of the weights (default 0)");
  cmd->add_option("--dtype", options->dtype, "storage of the matrices in the file: f32 or bf16")
      ->check(CLI::IsMember({"f32", "bf16"}));
  cmd->callback([options] {
    const nlohmann::json config = io::read_json_file(options->config);
    require(config.contains("model"), options->config, ": expected an object with a \"model\" entry");
    tools::write_seeded_model(config["model"], options->seed,
                              options->dtype == "bf16" ? io::DType::kBF16 : io::DType::kF32, options->out);
    std::cout << "wrote " << options->out << " (seed " << options->seed << ", untrained)\n";
  });
}

}  // namespace remapdp::cli
