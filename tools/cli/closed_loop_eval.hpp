// The closed-loop evaluation that `eval` runs and `demo` shows (docs/simulator.md): seeded episodes
// of the tabletop task, run with receding-horizon execution, beside simulated time through the
// real-time controller, or by the scripted expert; each episode's outcome, the success rate with
// its 95% interval, the latency per stage, whether inference keeps up, and films of chosen episodes.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "remapdp/core/isa.hpp"
#include "report.hpp"
#include "sampling_options.hpp"

namespace remapdp::cli {

// Record-dataset's training sets start at seed 0 (its default): evaluations start far past them.
constexpr std::uint64_t kFirstEvaluationSeed = 1000000;

struct EvalOptions {
  std::string command = "eval";  // the command its errors name
  std::string model;  // empty: the bundled trained policy
  std::string out;    // empty: no films
  int episodes = 50;
  std::uint64_t seed = kFirstEvaluationSeed;
  bool expert = false, realtime = false;
  std::string join = "replace";  // --realtime: how the controller joins overlapping chunks
  std::vector<int> video_episodes{0};
  SamplingOptions run;
  Report report;

  const char* mode() const { return expert ? "expert" : realtime ? "realtime" : "receding_horizon"; }
};

// Runs and reports the episodes; refuses options that do not fit together.
void run_eval(EvalOptions& o);

// The fastest weight format this machine runs: bf16 arithmetic where AVX512-BF16 is, else bf16
// storage with f32 arithmetic.
inline std::string fast_weight_format() { return runs_avx512_bf16(cpu_features().best_isa()) ? "bf16-dot" : "bf16"; }

}  // namespace remapdp::cli
