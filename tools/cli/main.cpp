// `remapdp`: the SDK's command-line tool. Each subcommand lives in its own file.
#include <iostream>

#include <CLI/CLI.hpp>

#include "commands.hpp"
#include "remapdp/core/error.hpp"
#include "version.hpp"

int main(int argc, char** argv) {
  CLI::App app{"remapdp: ReMAP-DP robot policies in native C++"};
  app.require_subcommand(1);
  app.set_version_flag("--version", [] { return remapdp::cli::version_text("remapdp"); });
  remapdp::cli::add_reproject_command(app);
  remapdp::cli::add_render_episode_command(app);
  remapdp::cli::add_inspect_command(app);
  remapdp::cli::add_init_model_command(app);
  remapdp::cli::add_predict_command(app);
  remapdp::cli::add_replay_command(app);
  remapdp::cli::add_demo_command(app);
  remapdp::cli::add_record_dataset_command(app);
  remapdp::cli::add_eval_command(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const std::exception& e) {
    std::cerr << "remapdp: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
