// `remapdp reproject`: one episode frame -> the rig's views, as images for people and .npy arrays
// for the network (NAME.png, NAME_rgb.npy, NAME_pointmap.npy, NAME_pointmap.png per view).
#include <algorithm>
#include <cstddef>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>

#include <CLI/CLI.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "commands.hpp"
#include "view_pictures.hpp"
#include "remapdp/geometry/observation_builder.hpp"
#include "remapdp/io/episode.hpp"
#include "remapdp/io/npy.hpp"
#include "remapdp/io/ply.hpp"
#include "remapdp/io/rig_json.hpp"

namespace remapdp::cli {
namespace {

struct ReprojectOptions {
  std::string episode;
  std::size_t frame = 0;
  std::string out;
  std::string rig;
  std::string cloud;
  bool discard_out_of_view = false;
};

void reproject(const ReprojectOptions& options) {
  const io::Episode episode = io::load_episode(options.episode);
  require(!options.rig.empty() || episode.rig.has_value(), options.episode, ": episode has no rig; pass --rig");
  geometry::Rig rig = options.rig.empty() ? *episode.rig : io::load_rig(options.rig);
  const io::LoadedFrame frame = io::load_frame(episode, options.frame);
  geometry::ObservationBuilder builder(
      rig, options.discard_out_of_view ? geometry::OutOfView::kDiscard : geometry::OutOfView::kClampToBorder);
  const auto& views = builder.build(frame.cameras);
  std::filesystem::create_directories(options.out);
  for (const geometry::RenderedView& view : views) write_view(view, rig.channel_order, options.out);
  if (!options.cloud.empty()) io::write_ply(options.cloud, builder.cloud());
  std::cout << "frame " << options.frame << ": " << builder.cloud().size() << " points in the workspace, "
            << builder.voxels().size() << " voxels, " << views.size() << " views written to " << options.out << "\n";
}

}  // namespace

void add_reproject_command(CLI::App& app) {
  auto options = std::make_shared<ReprojectOptions>();
  CLI::App* command = app.add_subcommand("reproject", "Render one episode frame into the rig's RGB and PointMap views");
  command->add_option("--episode", options->episode, "episode JSON file (docs/rig-and-episode.md)")->required();
  command->add_option("--frame", options->frame, "frame index of --episode to reproject")->capture_default_str();
  command->add_option("--out", options->out, "main output: the folder of views")->required();
  command->add_option("--rig", options->rig, "rig JSON file (default: the episode's rig)");
  command->add_option("--cloud", options->cloud, "also write the fused, cropped cloud as PLY");
  command->add_flag("--discard-out-of-view", options->discard_out_of_view,
                    "drop points outside a view instead of clamping them to its border (not the published behaviour)");
  command->callback([options] { reproject(*options); });
}

}  // namespace remapdp::cli
