// Bad input through the `remapdp` tool: a non-zero exit status and one line naming the problem.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <limits>
#include <string>

#include "reliability_test_util.hpp"

namespace remapdp {
namespace {

using ::testing::HasSubstr;
using test::small_golden;

class BadCliInput : public ::testing::Test {
 public:
  BadCliInput() : dir_(test::scratch_dir()) {}

  test::CliResult predict(const std::string& model, const std::string& episode, const std::string& extra = "") const {
    return test::run_cli("predict --model " + model + " --episode " + episode + " --out " + dir_ + "/action.npy " +
                         extra);
  }
  std::string file(const std::string& name, const std::string& bytes) const {
    test::write_bytes(dir_ + "/" + name, bytes);
    return dir_ + "/" + name;
  }
  static void expect_one_line_error(const test::CliResult& result, const std::string& message) {
    EXPECT_NE(result.status, 0);
    EXPECT_EQ(test::line_count(result.output), 1) << result.output;
    EXPECT_THAT(result.output, HasSubstr(message));
  }

  std::string dir_;
};

TEST_F(BadCliInput, TruncatedModelIsNamed) {
  const std::string model = file("model.rmap", test::read_bytes(small_golden("model.rmap")).substr(0, 1000));
  expect_one_line_error(predict(model, small_golden("episode.json")), "truncated .rmap file");
}

TEST_F(BadCliInput, ModelOfAnotherVersionIsNamed) {
  std::string bytes = test::read_bytes(small_golden("model.rmap"));
  bytes[8] = 7;  // the version field follows the 8-byte magic
  expect_one_line_error(predict(file("model.rmap", bytes), small_golden("episode.json")),
                        "unsupported .rmap version 7");
}

TEST_F(BadCliInput, CorruptTensorIsFoundByInspectVerify) {
  std::string bytes = test::read_bytes(small_golden("model.rmap"));
  bytes[bytes.size() / 2] = char(bytes[bytes.size() / 2] ^ 0x10);
  const test::CliResult result = test::run_cli("inspect --verify --model " + file("model.rmap", bytes));
  expect_one_line_error(result, "fails its checksum");
}

TEST_F(BadCliInput, MalformedEpisodeIsNamed) {
  expect_one_line_error(predict(small_golden("model.rmap"), file("episode.json", "{\"frames\": [{")), "malformed JSON");
}

// The small episode with frame 0's first colour image replaced by `image`, predicted from frame 0.
test::CliResult predict_with_first_image(const BadCliInput& t, const std::string& image) {
  std::string episode = test::read_bytes(small_golden("episode.json"));
  const std::string key = "\"rgb\": \"";
  const std::size_t at = episode.find(key) + key.size();
  episode.replace(at, episode.find('"', at) - at, image);
  return t.predict(small_golden("model.rmap"), t.file("episode.json", episode), "--frames 0");
}

TEST_F(BadCliInput, ColourFileThatIsNoImageIsNamed) {
  expect_one_line_error(predict_with_first_image(*this, file("garbage.png", "not an image at all")),
                        "cannot read colour image");
}

// libpng prints its own diagnostic line first; ours is the last line.
TEST_F(BadCliInput, TruncatedColourPngIsNamed) {
  const std::string png = test::read_bytes(test::source_path("examples/data/sample_episode/head_0.png"));
  const test::CliResult result = predict_with_first_image(*this, file("truncated.png", png.substr(0, 2000)));
  EXPECT_NE(result.status, 0);
  EXPECT_THAT(result.output, HasSubstr("cannot read colour image " + dir_ + "/truncated.png\n"));
}

TEST_F(BadCliInput, ThreadCountZeroIsRefused) {
  const test::CliResult result = predict(small_golden("model.rmap"), small_golden("episode.json"), "--threads 0");
  EXPECT_NE(result.status, 0);
  EXPECT_THAT(result.output, HasSubstr("--threads"));
}

TEST_F(BadCliInput, NaNInTheRecordedNoiseIsNamed) {
  const std::string noise = test::small_noise_with(std::numeric_limits<float>::quiet_NaN(), dir_);
  expect_one_line_error(predict(small_golden("model.rmap"), small_golden("episode.json"), "--noise " + noise),
                        test::small_noise_refusal(noise, "nan"));
}

TEST_F(BadCliInput, DegenerateRigIsNamed) {
  std::string rig = test::read_bytes(small_golden("rig.json"));
  const std::size_t at = rig.find("\"voxel_size\"");
  rig.replace(at, rig.find(',', at) - at, "\"voxel_size\": -1");
  const test::CliResult result = test::run_cli("reproject --episode " + small_golden("episode.json") + " --rig " +
                                               file("rig.json", rig) + " --out " + dir_);
  expect_one_line_error(result, "voxel_size must be positive, got -1");
}

}  // namespace
}  // namespace remapdp
