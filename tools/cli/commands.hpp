// Registration of the `remapdp` subcommands; each adds itself and its callback to the app.
#pragma once

#include <CLI/CLI.hpp>

namespace remapdp::cli {

void add_reproject_command(CLI::App& app);
void add_render_episode_command(CLI::App& app);
void add_inspect_command(CLI::App& app);
void add_init_model_command(CLI::App& app);
void add_predict_command(CLI::App& app);
void add_demo_command(CLI::App& app);

}  // namespace remapdp::cli
