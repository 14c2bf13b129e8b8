// One action chunk from camera images you hold as cv::Mat (here read from the sample episode's
// PNGs): wrap them as RgbdFrames with intrinsics and pose, observe, predict.
//   predict_from_mats MODEL.rmap EPISODE.json
#include <cstdio>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <remapdp/io/episode.hpp>
#include <remapdp/policy.hpp>

int main(int argc, char** argv) try {
  if (argc != 3) {
    std::fprintf(stderr, "usage: %s MODEL.rmap EPISODE.json\n", argv[0]);
    return 2;
  }
  remapdp::Policy policy(argv[1]);
  const remapdp::io::Episode episode = remapdp::io::load_episode(argv[2]);
  const remapdp::io::EpisodeFrame& step = episode.frames.back();

  std::vector<cv::Mat> colors, depths;  // the frames below view these images: keep them alive
  std::vector<remapdp::geometry::RgbdFrame> cameras;
  for (const remapdp::io::EpisodeCamera& camera : step.cameras) {
    colors.push_back(cv::imread(episode.resolve(camera.rgb), cv::IMREAD_COLOR));          // BGR, CV_8UC3
    depths.push_back(cv::imread(episode.resolve(camera.depth), cv::IMREAD_UNCHANGED));    // millimetres, CV_16UC1
    cameras.push_back(remapdp::geometry::RgbdFrame::from_mats(
        camera.name, colors.back(), remapdp::geometry::ChannelOrder::kBgr, depths.back(), camera.depth_scale,
        remapdp::geometry::PinholeIntrinsics::from_matrix(camera.K, colors.back().cols, colors.back().rows),
        remapdp::geometry::rigid_inverse(camera.camera_from_world)));
  }
  policy.observe(cameras, step.state.data(), step.state.size());
  remapdp::diffusion::GaussianNoise noise(0);
  const remapdp::ActionChunk& chunk = policy.predict(noise);
  for (int t = 0; t < chunk.n_action_steps; ++t) {
    std::printf("action %d:", t);
    for (int d = 0; d < chunk.action_dim; ++d)
      std::printf(" %+.3f", chunk.executed[std::size_t(t * chunk.action_dim + d)]);
    std::printf("\n");
  }
  return 0;
} catch (const std::exception& e) {
  std::fprintf(stderr, "predict_from_mats: %s\n", e.what());
  return 1;
}
