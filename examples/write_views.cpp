// The geometry stage alone: an episode frame's RGB-D cameras -> the rig's virtual RGB views and
// PointMaps, written as pictures (no network, no weights).
//   write_views EPISODE.json OUT_DIR
#include <cstdio>
#include <filesystem>
#include <string>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <remapdp/geometry/observation_builder.hpp>
#include <remapdp/io/episode.hpp>

int main(int argc, char** argv) try {
  if (argc != 3) {
    std::fprintf(stderr, "usage: %s EPISODE.json OUT_DIR\n", argv[0]);
    return 2;
  }
  const remapdp::io::Episode episode = remapdp::io::load_episode(argv[1]);
  const remapdp::geometry::Rig rig = episode.rig ? *episode.rig : remapdp::geometry::Rig::robotwin();
  remapdp::geometry::ObservationBuilder builder(rig);
  const remapdp::io::LoadedFrame frame = remapdp::io::load_frame(episode, 0);
  const auto& views = builder.build(frame.cameras);
  std::filesystem::create_directories(argv[2]);
  for (const remapdp::geometry::RenderedView& view : views) {
    const std::string stem = std::string(argv[2]) + "/" + view.name;
    cv::Mat bgr = view.rgb;
    if (rig.channel_order == remapdp::geometry::ChannelOrder::kRgb) cv::cvtColor(view.rgb, bgr, cv::COLOR_RGB2BGR);
    cv::imwrite(stem + ".png", bgr);
    // Depth of the PointMap's z (table height) as a grey picture, empty pixels black.
    cv::Mat z, picture;
    cv::extractChannel(view.pointmap, z, 2);
    z.convertTo(picture, CV_8U, 255.0 / 1.5);
    picture.setTo(0, view.valid == 0);
    cv::imwrite(stem + "_pointmap_z.png", picture);
    std::printf("%s: %d of %d pixels filled\n", view.name.c_str(), cv::countNonZero(view.valid),
                view.valid.rows * view.valid.cols);
  }
  return 0;
} catch (const std::exception& e) {
  std::fprintf(stderr, "write_views: %s\n", e.what());
  return 1;
}
