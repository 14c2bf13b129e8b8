// Registration of the `remapdp` subcommands; each adds itself and its callback to the app.
#pragma once

#include <string>

#include <CLI/CLI.hpp>

#include "remapdp/nn/kernels/packed_matrix.hpp"

namespace remapdp::cli {

// --weights f32 | bf16 | bf16-dot, as the CLI's IsMember check admits them.
inline nn::WeightFormat weight_format(const std::string& name) {
  return name == "bf16-dot" ? nn::WeightFormat::kBF16Dot
         : name == "bf16"   ? nn::WeightFormat::kBF16
                            : nn::WeightFormat::kF32;
}

void add_reproject_command(CLI::App& app);
void add_render_episode_command(CLI::App& app);
void add_inspect_command(CLI::App& app);
void add_init_model_command(CLI::App& app);
void add_predict_command(CLI::App& app);
void add_replay_command(CLI::App& app);
void add_demo_command(CLI::App& app);
void add_record_dataset_command(CLI::App& app);
void add_eval_command(CLI::App& app);

}  // namespace remapdp::cli
