// What a loaded policy keeps resident: its packed weights, not the file's pages, and one packed
// DINOv2 for rgb keys whose frozen copies the file stores once (as the small policy's are: the
// reference copies one seeded DINOv2 to every key, as the published training freezes them).
#include <gtest/gtest.h>

#include <cstddef>
#include <filesystem>
#include <string>
#include <vector>

#include "../support/cli_test.hpp"
#include "../support/test_support.hpp"
#include "remapdp/io/model_config.hpp"
#include "remapdp/io/published_names.hpp"
#include "remapdp/io/weights.hpp"
#include "remapdp/nn/vit.hpp"
#include "remapdp/nn/weight_loader.hpp"
#include "remapdp/policy.hpp"

namespace remapdp {
namespace {

std::string bundled_policy() { return test::source_path("examples/data/sim/tabletop_policy.rmap"); }
std::string small_policy() { return test::test_data("policy/small/model.rmap"); }

// `path` rewritten with every rgb key's DINOv2 but the first nudged, so that the file stores a copy each.
std::string with_distinct_dinov2_copies(const std::string& path, const std::string& out) {
  const io::Weights weights = io::Weights::open(path);
  const io::ModelConfig config = io::ModelConfig::parse(weights.model_config());
  io::WeightsWriter writer;
  writer.set_metadata(weights.metadata());
  for (const io::TensorView& t : weights.tensors()) {
    std::vector<float> values = t.to_f32();
    for (std::size_t k = 1; k < config.rgb_keys.size(); ++k) {
      if (t.name.rfind(io::VitNames::dinov2(config.rgb_keys[k]).model + ".", 0) == 0) values[0] += 1e-3f * float(k);
    }
    writer.add(t.name, io::DType::kF32, t.shape, values.data());
  }
  writer.write(out);
  return out;
}

TEST(PolicyMemory, GivesTheFilePagesBackOnceTheWeightsArePacked) {
  { Policy warm(bundled_policy()); }  // the code that packs is resident from here on
  const long before = test::resident_file_kib();
  const Policy policy(bundled_policy());
  const long grown = test::resident_file_kib() - before;
  const long file_kib = long(std::filesystem::file_size(bundled_policy()) / 1024);
  EXPECT_LT(grown, file_kib / 5) << "resident file pages grew by " << grown << " KiB for a " << file_kib
                                 << " KiB model";
}

TEST(PolicyMemory, PacksFrozenCopiesStoredOnceOnce) {
  const std::string distinct = with_distinct_dinov2_copies(
      small_policy(), test::fresh_dir_for_this_test("policy/memory_") + "/distinct_dinov2.rmap");
  const io::Weights weights = io::Weights::open(small_policy());
  const io::ModelConfig config = io::ModelConfig::parse(weights.model_config());
  ASSERT_EQ(config.rgb_keys.size(), 3u);
  const nn::WeightLoader loader(weights, nn::PackingOptions{});
  const std::size_t one_copy = nn::load_dinov2(loader, config.rgb_keys[0], config).weight_bytes();
  EXPECT_EQ(Policy(distinct).weight_bytes(), Policy(small_policy()).weight_bytes() + 2 * one_copy);
}

}  // namespace
}  // namespace remapdp
