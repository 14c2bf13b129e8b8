// `remapdp record-dataset`: the expert's episodes as a ReplayBuffer zarr group with the published
// keys, dtypes and shapes, its episode_ends, rows that are the seeded episodes, and refusals.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "../support/cli_test.hpp"
#include "remapdp/io/zarr.hpp"
#include "remapdp/sim/tabletop_rig.hpp"
#include "remapdp/sim/tabletop_task.hpp"

namespace remapdp::sim {
namespace {

using ::testing::HasSubstr;

// Three episodes from seed 5, recorded once for every test of this file.
const std::string& recorded_dataset() {
  static const std::string path = [] {
    const std::string dir = test::test_data("sim/record_dataset");
    std::filesystem::remove_all(dir);
    std::filesystem::create_directories(dir);
    const test::CliResult result = test::run_cli("record-dataset --episodes 3 --seed 5 --out " + dir + "/set.zarr");
    EXPECT_EQ(result.status, 0) << result.output;
    EXPECT_THAT(result.output, HasSubstr("episode 1/3 (seed 5)"));
    EXPECT_THAT(result.output, HasSubstr("episode 3/3 (seed 7)"));
    return dir + "/set.zarr";
  }();
  return path;
}

io::ZarrArray dataset_array(const std::string& key) { return io::ZarrArray::open(recorded_dataset() + "/" + key); }

TEST(RecordDatasetCli, WritesThePublishedKeysDtypesAndShapes) {
  EXPECT_NO_THROW(io::require_zarr_group(recorded_dataset()));
  const std::size_t rows = dataset_array("data/state").rows();
  ASSERT_GT(rows, 0u);
  EXPECT_EQ(dataset_array("data/state").dtype(), "<f4");
  EXPECT_EQ(dataset_array("data/state").shape(), (std::vector<std::size_t>{rows, 4}));
  EXPECT_EQ(dataset_array("data/action").dtype(), "<f4");
  EXPECT_EQ(dataset_array("data/action").shape(), (std::vector<std::size_t>{rows, 4}));
  for (const std::string name : {"xy", "xz", "yz"}) {
    EXPECT_EQ(dataset_array("data/" + name + "_plane").dtype(), "|u1");
    EXPECT_EQ(dataset_array("data/" + name + "_plane").shape(), (std::vector<std::size_t>{rows, 84, 84, 3}));
    EXPECT_EQ(dataset_array("data/pmp_" + name + "_plane").dtype(), "<f4");
    EXPECT_EQ(dataset_array("data/pmp_" + name + "_plane").shape(), (std::vector<std::size_t>{rows, 84, 84, 3}));
  }
  const io::ZarrArray ends = dataset_array("meta/episode_ends");
  EXPECT_EQ(ends.dtype(), "<i8");
  const std::vector<std::int64_t> values = ends.read_rows<std::int64_t>(0, ends.rows());
  ASSERT_EQ(values.size(), 3u);
  EXPECT_LT(0, values[0]);
  EXPECT_LT(values[0], values[1]);
  EXPECT_LT(values[1], values[2]);
  EXPECT_EQ(std::size_t(values[2]), rows);
}

TEST(RecordDatasetCli, EachEpisodeStartsFromItsSeedsLayoutAndActionsAreTheNextPositions) {
  const io::ZarrArray ends_array = dataset_array("meta/episode_ends");
  const std::vector<std::int64_t> ends = ends_array.read_rows<std::int64_t>(0, ends_array.rows());
  const io::ZarrArray states = dataset_array("data/state"), actions = dataset_array("data/action");
  std::int64_t begin = 0;
  for (std::size_t k = 0; k < ends.size(); ++k) {
    const auto expected = TabletopTask(5 + k).state().robot_state();
    EXPECT_EQ(states.read_rows<float>(begin, begin + 1), std::vector<float>(expected.begin(), expected.end()));
    for (std::int64_t t = begin; t + 1 < ends[k]; ++t) {
      const std::vector<float> action = actions.read_rows<float>(t, t + 1);
      const std::vector<float> next = states.read_rows<float>(t + 1, t + 2);
      for (int axis = 0; axis < 3; ++axis) EXPECT_NEAR(action[axis], next[axis], 1e-6) << "row " << t;
    }
    begin = ends[k];
  }
}

TEST(RecordDatasetCli, ViewsShowTheRedCubeAndPointMapsLieInTheWorkspace) {
  const geometry::Rig rig = tabletop_rig();
  for (const std::string name : {"xy", "xz", "yz"}) {
    const std::vector<std::uint8_t> rgb = dataset_array("data/" + name + "_plane").read_rows<std::uint8_t>(0, 1);
    int red = 0;
    for (std::size_t p = 0; p < rgb.size(); p += 3) red += rgb[p] > 150 && rgb[p + 1] < 80 && rgb[p + 2] < 80;
    EXPECT_GT(red, 3) << name;
    const std::vector<float> points = dataset_array("data/pmp_" + name + "_plane").read_rows<float>(0, 1);
    for (std::size_t p = 0; p < points.size(); p += 3) {
      if (points[p] == 0 && points[p + 1] == 0 && points[p + 2] == 0) continue;  // no point landed
      ASSERT_TRUE(rig.workspace.contains(points[p], points[p + 1], points[p + 2])) << name << " pixel " << p / 3;
    }
  }
}

TEST(RecordDatasetCli, RefusesNoEpisodesAndAnExistingOut) {
  const std::string dir = test::fresh_dir_for_this_test("sim_");
  test::expect_one_line_error(test::run_cli("record-dataset --episodes 0 --out " + dir + "/a.zarr"),
                              "--episodes must be at least 1, got 0");
  test::expect_one_line_error(test::run_cli("record-dataset --episodes 1 --out " + dir),
                              "--out " + dir + " already exists");
}

}  // namespace
}  // namespace remapdp::sim
