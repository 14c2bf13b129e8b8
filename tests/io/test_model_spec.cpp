// The load-time model check: the tensors a configuration implies, and refusals naming the tensor.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdint>
#include <fstream>
#include <functional>
#include <string>

#include "io_test_util.hpp"
#include "remapdp/io/model_spec.hpp"
#include "remapdp/io/weights.hpp"

namespace remapdp::io {
namespace {

using test::fixture;
using test::scratch;
using ::testing::HasSubstr;

nlohmann::json read_json(const std::string& path) {
  std::ifstream in(path);
  return nlohmann::json::parse(in);
}

// Rewrites the converted small model, letting `edit` change its metadata and tensor list.
std::string rewritten(const std::string& name, const std::function<void(nlohmann::json&)>& edit_metadata,
                      const std::function<void(WeightsWriter&, const TensorView&)>& add) {
  const Weights source = Weights::open(fixture("small_f32.rmap"));
  nlohmann::json metadata = source.metadata();
  edit_metadata(metadata);
  WeightsWriter writer;
  writer.set_metadata(metadata);
  for (const TensorView& t : source.tensors()) add(writer, t);
  const std::string path = scratch(name);
  writer.write(path);
  return path;
}
void copy_tensor(WeightsWriter& writer, const TensorView& t) { writer.add(t.name, t.dtype, t.shape, t.data); }
void keep_config(nlohmann::json&) {}

void expect_model_check_refused(const std::string& path, const std::string& expected) {
  const Weights w = Weights::open(path);
  EXPECT_THAT([&] { check_model_tensors(w); }, ::testing::ThrowsMessage<Error>(HasSubstr(expected)));
}

TEST(ModelSpec, PublishedConfigImpliesThePublishedParameterCounts) {
  const auto specs = model_tensor_specs(read_json(fixture("published_config.json")));
  std::int64_t unet = 0, encoder = 0;
  for (const TensorSpec& s : specs) {
    std::int64_t n = 1;
    for (std::int64_t d : s.shape) n *= d;
    (s.name.rfind("model.", 0) == 0 ? unet : encoder) += n;
  }
  EXPECT_EQ(unet, 293416078);  // published-semantics.md §2: 293.4 M
  // 71.0 M published, less what the file does not store: unused tensors and 37x37 -> 16x16 pos_embed rows.
  EXPECT_EQ(encoder, 69303314);
  EXPECT_EQ(specs.size(), 867u);
}

TEST(ModelSpec, ConvertedReferenceModelPassesTheModelCheck) {
  for (const char* file : {"small_f32.rmap", "small_bf16.rmap"}) {
    EXPECT_NO_THROW(check_model_tensors(Weights::open(fixture(file)))) << file;
  }
}

TEST(ModelSpec, RefusesAShapeThatDoesNotMatchTheConfiguration) {
  const std::string path = rewritten(
      "shape_vs_config", [](nlohmann::json& m) { m["model"]["dino"]["mlp_dim"] = 80; }, copy_tensor);
  expect_model_check_refused(path, "tensor 'obs_encoder.key_model_map.xy_plane.backbone.blocks.0.mlp.fc1.weight' has "
                                   "shape [64, 32], the configuration needs [80, 32]");
}

TEST(ModelSpec, RefusesAMissingTensorNamingIt) {
  const std::string path = rewritten("missing_tensor", keep_config, [](WeightsWriter& w, const TensorView& t) {
    if (t.name != "model.mid_modules.1.cond_encoder.1.weight") copy_tensor(w, t);
  });
  expect_model_check_refused(path, "the model needs tensor 'model.mid_modules.1.cond_encoder.1.weight' [128, 1600], "
                                   "which the file lacks");
}

TEST(ModelSpec, RefusesATensorTheModelDoesNotUse) {
  const float extra[2] = {1.0f, 2.0f};
  const std::string path = rewritten("extra_tensor", keep_config, [&](WeightsWriter& w, const TensorView& t) {
    copy_tensor(w, t);
    if (t.name == "model.final_conv.1.bias") w.add("model.final_conv.2.bias", DType::kF32, {2}, extra);
  });
  expect_model_check_refused(path, "tensor 'model.final_conv.2.bias' is not used by the model configuration");
}

TEST(ModelSpec, RefusesANonMatrixStoredNarrowerThanF32) {
  const std::string path = rewritten("narrow_bias", keep_config, [](WeightsWriter& w, const TensorView& t) {
    if (t.name != "model.final_conv.1.bias") return copy_tensor(w, t);
    std::vector<std::uint16_t> narrow;
    for (float v : t.to_f32()) narrow.push_back(float_to_bf16(v));
    w.add(t.name, DType::kBF16, t.shape, narrow.data());
  });
  expect_model_check_refused(path, "tensor 'model.final_conv.1.bias' is stored as bf16; only matrices may be narrower");
}

// dp_pmp.yaml's encoder, each PointMap ViT's head over its class token (make_io_fixtures.py).
std::string pointmap_only_model() { return fixture("small_pmp_f32.rmap"); }

TEST(ModelSpec, PointMapOnlyModelHasHeadsAndNoDinoOrFusion) {
  const Weights w = Weights::open(pointmap_only_model());
  const ModelConfig config = checked_model_config(w);
  EXPECT_FALSE(config.fuses_rgb());
  EXPECT_EQ(config.pointmap_vit.out_dim, 256u);
  EXPECT_EQ(config.frame_feature_dim(), 3u * 256u + 28u);
  EXPECT_TRUE(w.contains("obs_encoder.key_model_map.pmp_xy_plane.head.weight"));
  for (const TensorSpec& s : model_tensor_specs(config)) {  // the PointMap ViTs, then the U-Net
    EXPECT_TRUE(s.name.rfind("obs_encoder.key_model_map.pmp_", 0) == 0 || s.name.rfind("model.", 0) == 0) << s.name;
  }
}

TEST(ModelSpec, RefusesAPointMapOnlyModelWithoutItsHeadWidth) {
  nlohmann::json model = Weights::open(pointmap_only_model()).model_config();
  model["pointmap_vit"].erase("out_dim");
  EXPECT_THAT([&] { check_model_config(model); },
              ::testing::ThrowsMessage<Error>(HasSubstr("model config: missing \"pointmap_vit.out_dim\"")));
}

TEST(ModelSpec, RefusesRgbKeysThatDoNotPairWithEveryView) {
  nlohmann::json model = Weights::open(fixture("small_f32.rmap")).model_config();
  model["rgb_keys"].erase(0);
  EXPECT_THAT([&] { check_model_config(model); },
              ::testing::ThrowsMessage<Error>(HasSubstr("2 rgb_keys and 3 pointmap_keys; each view needs a pointmap "
                                                        "key, and an rgb key each or none")));
}

TEST(ModelSpec, RefusesAnInconsistentConfigurationNamingTheField) {
  const std::string path = rewritten(
      "global_cond", [](nlohmann::json& m) { m["model"]["unet"]["global_cond_dim"] = 199; }, copy_tensor);
  expect_model_check_refused(path, "unet.global_cond_dim 199 must be n_obs_steps x frame feature = 2 x 796");
}

TEST(ModelSpec, RefusesAMissingConfigurationField) {
  nlohmann::json model = Weights::open(fixture("small_f32.rmap")).model_config();
  model["fusion"].erase("d_model");
  EXPECT_THAT([&] { model_tensor_specs(model); },
              ::testing::ThrowsMessage<Error>(HasSubstr("model config: missing \"fusion.d_model\"")));
}

TEST(ModelSpec, RefusesANormaliserOfTheWrongWidth) {
  nlohmann::json model = Weights::open(fixture("small_f32.rmap")).model_config();
  model["normalizer"]["agent_pos"]["offset"].erase(0);
  EXPECT_THAT([&] { check_model_config(model); },
              ::testing::ThrowsMessage<Error>(
                  HasSubstr("\"normalizer.agent_pos.offset\" must hold 28 numbers, got 27")));
}

}  // namespace
}  // namespace remapdp::io
