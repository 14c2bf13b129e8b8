// Policy: a ReMAP-DP checkpoint (.rmap) as one object. Camera frames and robot state in, action
// chunks out, as the published PyTorch policy computes them (published-semantics.md §1-§3).
//
//   remapdp::Policy policy("model.rmap");
//   remapdp::diffusion::GaussianNoise noise(seed);
//   for (;;) {
//     policy.observe(cameras, state.data(), state.size());   // reprojected and encoded once, now
//     const remapdp::ActionChunk& chunk = policy.predict(noise);
//   }
//
// Every workspace is allocated when the policy is built (and the first time a frame size or a
// sampler is seen): observe() and predict() after warm-up do not touch the heap. The first touch
// of that memory is slow on some machines (page faults): warm_up(cameras, sampler) before the
// episode pays it.
//
// Header-only by default. A project that includes this header in many files can compile the
// policy's implementation once instead: define REMAPDP_SEPARATE_IMPLEMENTATION in all of them and
// include "remapdp/policy_implementation.hpp" in exactly one (docs/getting-started.md).
#pragma once

#include <atomic>
#include <cstddef>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>
#include <opencv2/core.hpp>

#include "remapdp/core/thread_pool.hpp"
#include "remapdp/diffusion/noise.hpp"
#include "remapdp/geometry/reprojection_options.hpp"
#include "remapdp/geometry/rgbd_frame.hpp"
#include "remapdp/geometry/rig.hpp"
#include "remapdp/nn/weight_format.hpp"

#ifdef REMAPDP_SEPARATE_IMPLEMENTATION
// Frames and rigs cross from this file into the implementation's: both must lay them out alike,
// and Eigen's alignment, which follows -march unless bounded, decides that layout.
static_assert(EIGEN_MAX_STATIC_ALIGN_BYTES == 16,
              "compile every file that includes remapdp with -DEIGEN_MAX_ALIGN_BYTES=16 (remapdp::remapdp does)");
#endif

namespace remapdp {

namespace geometry {
struct RenderedView;
}
namespace io {
struct ModelConfig;
}
namespace detail {
class PolicyEngine;
}

struct PolicyOptions {
  int threads = ThreadPool::default_thread_count();
  // A pool shared with other policies (their parallel regions take turns); when set, `threads` is
  // the pool's and the field above is not used.
  std::shared_ptr<ThreadPool> pool;
  // kBF16: matrices stored bf16; kBF16Dot (fast mode): bf16 activations too, in every GEMM and conv.
  nn::WeightFormat weights = nn::WeightFormat::kF32;
  // Published (QUIRK): points outside a virtual view pile up on its border; kDiscard drops them.
  geometry::OutOfView out_of_view = geometry::OutOfView::kClampToBorder;
  std::optional<geometry::Rig> rig;  // replaces the model's rig (same views and image size)
};

enum class SamplerKind { kTrained, kDdim };

struct SamplerOptions {
  SamplerKind kind = SamplerKind::kTrained;  // the checkpoint's scheduler (DDPM, 100 steps, published)
  int steps = 10;                            // DDIM steps, for kDdim
};

// What a predict() call may hold fixed, and how it may be stopped.
struct PredictControl {
  // The first held_rows rows of the executed chunk (held_rows x action_dim, action units): they come
  // out exactly as given, and the rest of the trajectory is inpainted to join them
  // (diffusion::HeldSpan): real-time chunk stitching.
  const float* held_actions = nullptr;
  int held_rows = 0;
  // Raised from another thread: predict() stops before its next denoising step and throws Cancelled.
  const std::atomic<bool>* cancel = nullptr;
};

// One view made by the caller: rgb CV_8UC3 in the model's channel order, pointmap CV_32FC3 (world xyz).
struct ViewImages {
  cv::Mat rgb;
  cv::Mat pointmap;
};

struct ActionChunk {
  int n_action_steps = 0, horizon = 0, action_dim = 0;
  std::vector<float> executed;    // n_action_steps x action_dim: rows [n_obs_steps - 1, + n_action_steps)
  std::vector<float> trajectory;  // horizon x action_dim, un-normalised
};

struct StageTimings {
  double reproject_ms = 0;  // last observe(): fusion, voxel grid, views
  double encode_ms = 0;     // last observe(): encoder (including re-encoded history frames)
  double sample_ms = 0;     // last predict(): the whole reverse diffusion
  int frames_reencoded = 0; // last observe(): cached frames whose RGB-chain decisions changed
};

class Policy {
 public:
  explicit Policy(const std::string& model_path, PolicyOptions options = {});
  ~Policy();
  Policy(Policy&&) noexcept;
  Policy& operator=(Policy&&) noexcept;

  int horizon() const;
  int n_obs_steps() const;
  int n_action_steps() const;
  int action_dim() const;
  std::size_t state_dim() const;
  std::size_t feature_dim() const;
  // Bytes of packed weights the policy holds (shared copies once): what a predict call streams, and
  // about what it keeps resident, the file's pages being given back as each tensor is packed.
  std::size_t weight_bytes() const;
  const geometry::Rig& rig() const;
  const io::ModelConfig& config() const;        // the parsed model configuration
  const nlohmann::json& model_config() const;   // the same, as the file holds it
  const StageTimings& timings() const;
  // The views made by the last observe() from camera frames, in the rig's order.
  const std::vector<geometry::RenderedView>& last_views() const;

  // Forgets the observation history (a new episode).
  void reset();

  // Runs whole control steps on `cameras` (every history slot, then one chunk with `sampler`) and
  // forgets them, so that each workspace is written once before the episode. Its noise is its own
  // (the caller's source is not drawn from); the history is left empty, as reset() leaves it.
  void warm_up(const std::vector<geometry::RgbdFrame>& cameras, const SamplerOptions& sampler = {});

  // One control step: the cameras are fused and reprojected, the frame encoded and kept.
  void observe(const std::vector<geometry::RgbdFrame>& cameras, const float* state, std::size_t state_size);

  // One control step from views the caller made, one per rig view in the rig's order.
  void observe_views(const std::vector<ViewImages>& views, const float* state, std::size_t state_size);

  // Samples an action chunk conditioned on the last n_obs_steps frames; throws rather than return a
  // non-finite action.
  const ActionChunk& predict(diffusion::NoiseSource& noise, const SamplerOptions& options = {},
                             const PredictControl& control = {});

  // Feature of history slot i (0 = oldest of the n_obs_steps frames the next predict() uses).
  const float* history_feature(std::size_t i) const;

 private:
  std::unique_ptr<detail::PolicyEngine> engine_;
};

}  // namespace remapdp

#ifndef REMAPDP_SEPARATE_IMPLEMENTATION
#include "remapdp/policy_implementation.hpp"
#endif
