// Reference checkpoint -> remapdp-convert -> C++ reader: every tensor, the configuration, sharing.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>

#include "io_test_util.hpp"
#include "remapdp/core/bf16.hpp"
#include "remapdp/io/npy.hpp"
#include "remapdp/io/weights.hpp"

namespace remapdp::io {
namespace {

using test::fixture;

std::vector<float> expected_values(const std::string& name) {
  const std::string path = fixture("expected/" + name + ".npy");
  return read_npy(path).to_vector<float>(path);
}

std::vector<std::int64_t> expected_shape(const std::string& name) {
  std::vector<std::int64_t> shape;
  for (std::size_t d : read_npy(fixture("expected/" + name + ".npy")).shape) {
    shape.push_back(static_cast<std::int64_t>(d));
  }
  return shape;
}

std::size_t expected_count() {
  std::size_t n = 0;
  for (const auto& entry : std::filesystem::directory_iterator(fixture("expected"))) {
    n += entry.path().extension() == ".npy";
  }
  return n;
}

TEST(ConvertRoundTrip, F32FileHoldsEveryReferenceTensorBitForBit) {
  const Weights w = Weights::open(fixture("small_f32.rmap"));
  w.verify_checksums();
  EXPECT_EQ(w.tensors().size(), expected_count());
  for (const TensorView& t : w.tensors()) {
    SCOPED_TRACE(t.name);
    ASSERT_EQ(t.dtype, DType::kF32);
    EXPECT_EQ(t.shape, expected_shape(t.name));
    const std::vector<float> want = expected_values(t.name);
    ASSERT_EQ(want.size(), t.numel());
    EXPECT_EQ(std::memcmp(want.data(), t.f32(), t.bytes), 0);
  }
}

TEST(ConvertRoundTrip, Bf16FileRoundsMatricesAsTorchAndKeepsTheRestF32) {
  const Weights w = Weights::open(fixture("small_bf16.rmap"));
  w.verify_checksums();
  std::size_t narrowed = 0;
  for (const TensorView& t : w.tensors()) {
    SCOPED_TRACE(t.name);
    const std::vector<float> want = expected_values(t.name);
    const std::string suffix = t.name.substr(t.name.size() - std::min<std::size_t>(t.name.size(), 6));
    const bool matrix = t.shape.size() >= 2 && suffix == "weight";  // Linear and Conv weights
    ASSERT_EQ(t.dtype, matrix ? DType::kBF16 : DType::kF32);
    if (!matrix) {
      EXPECT_EQ(std::memcmp(want.data(), t.f32(), t.bytes), 0);
      continue;
    }
    ++narrowed;
    const std::uint16_t* got = t.bf16();
    for (std::size_t i = 0; i < want.size(); ++i) {
      ASSERT_EQ(got[i], float_to_bf16(want[i])) << "element " << i;
      ASSERT_LE(std::abs(bf16_to_float(got[i]) - want[i]), std::ldexp(std::abs(want[i]), -8)) << "element " << i;
    }
  }
  EXPECT_GT(narrowed, 100u);
}

TEST(ConvertRoundTrip, ConfigurationIsComplete) {
  const Weights w = Weights::open(fixture("small_f32.rmap"));
  std::ifstream in(fixture("expected_config.json"));
  const nlohmann::json expected = nlohmann::json::parse(in);
  EXPECT_EQ(w.model_config(), expected) << w.model_config().dump();
  for (const char* key : {"horizon", "n_obs_steps", "n_action_steps", "action_dim", "rgb_keys", "pointmap_keys",
                          "lowdim_keys", "lowdim_dims", "image_size", "dino", "pointmap_vit", "fusion", "unet",
                          "scheduler", "preprocess", "normalizer", "rig"}) {
    EXPECT_TRUE(w.model_config().contains(key)) << key;
  }
  EXPECT_EQ(w.model_config()["normalizer"].size(), 3u + 3u + 1u + 1u);
  EXPECT_EQ(w.metadata()["converter"]["weights"], "ema_model");
}

TEST(ConvertRoundTrip, FrozenDinoCopiesAreStoredOnce) {
  const Weights w = Weights::open(fixture("small_f32.rmap"));
  const std::string first = "obs_encoder.key_model_map.xy_plane.";
  std::size_t shared = 0, copy_bytes = 0;
  for (const TensorView& t : w.tensors()) {
    if (t.name.rfind(first, 0) != 0) continue;
    const std::string rest = t.name.substr(first.size());
    for (const char* other : {"xz_plane.", "yz_plane."}) {
      EXPECT_EQ(w.tensor("obs_encoder.key_model_map." + std::string(other) + rest).offset, t.offset) << rest;
    }
    ++shared;
    copy_bytes += t.bytes;
  }
  EXPECT_GT(shared, 30u);
  std::size_t all_bytes = 0;
  for (const TensorView& t : w.tensors()) all_bytes += t.bytes;
  EXPECT_EQ(w.stored_bytes(), all_bytes - 2 * copy_bytes);
}

TEST(ConvertRoundTrip, TakesEmaWeightsUnlessToldOtherwise) {
  const std::string name = "model.final_conv.1.weight";
  const std::vector<float> ema = expected_values(name);
  const NpyArray training_npy = read_npy(fixture("training_final_conv.npy"));
  const std::vector<float> training = training_npy.to_vector<float>();
  ASSERT_NE(ema, training);
  EXPECT_EQ(Weights::open(fixture("small_f32.rmap")).tensor(name).to_f32(), ema);
  const Weights model = Weights::open(fixture("small_model_weights.rmap"));
  EXPECT_EQ(model.tensor(name).to_f32(), training);
  EXPECT_EQ(model.metadata()["converter"]["weights"], "model");
}

}  // namespace
}  // namespace remapdp::io
