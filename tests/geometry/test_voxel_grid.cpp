// Voxel down-sampling: Open3D's anchoring, flooring and double-precision averaging, bit for bit.
#include <algorithm>
#include <fstream>
#include <string>
#include <tuple>
#include <vector>

#include <gtest/gtest.h>

#include "geometry_test_util.hpp"
#include "remapdp/geometry/voxel_grid.hpp"
#include "remapdp/io/npy.hpp"

namespace remapdp::geometry {
namespace {

TEST(VoxelGrid, EmptyCloudGivesNoVoxels) {
  PointCloud cloud;
  VoxelCloud voxels;
  VoxelGrid(0.005).down_sample(cloud, voxels);
  EXPECT_EQ(voxels.size(), 0u);
}

TEST(VoxelGrid, AnchorsTheGridHalfAVoxelBelowTheMinimumCorner) {
  PointCloud cloud;
  cloud.push_back(0.1f, 0.2f, 0.3f, 0, 0, 0);
  cloud.push_back(0.4f, 0.5f, 0.6f, 0, 0, 0);
  VoxelCloud voxels;
  VoxelGrid(0.01).down_sample(cloud, voxels);
  EXPECT_EQ(voxels.anchor.x(), double(0.1f) - 0.005);
  EXPECT_EQ(voxels.anchor.y(), double(0.2f) - 0.005);
  EXPECT_EQ(voxels.anchor.z(), double(0.3f) - 0.005);
}

TEST(VoxelGrid, AveragesPositionsAndColoursOfPointsSharingAVoxel) {
  PointCloud cloud;
  cloud.push_back(0.000f, 0, 0, 0, 100, 255);
  cloud.push_back(0.004f, 0, 0, 255, 101, 255);  // same voxel: floor((0.004 + 0.005) / 0.01) = 0
  cloud.push_back(0.006f, 0, 0, 7, 7, 7);        // next voxel
  VoxelCloud voxels;
  VoxelGrid(0.01).down_sample(cloud, voxels);
  ASSERT_EQ(voxels.size(), 2u);
  EXPECT_EQ(voxels.x[0], (double(0.0f) + double(0.004f)) / 2);
  EXPECT_EQ(voxels.r[0], (0.0 + double(255.0f / 255.0f)) / 2);
  EXPECT_EQ(voxels.g[0], (double(100.0f / 255.0f) + double(101.0f / 255.0f)) / 2);
  EXPECT_EQ(voxels.x[1], double(0.006f));
  EXPECT_EQ(voxels.b[1], double(7.0f / 255.0f));
}

TEST(VoxelGrid, OutputsVoxelsInAscendingIndexOrder) {
  PointCloud cloud;
  cloud.push_back(0.05f, 0.00f, 0.00f, 1, 0, 0);
  cloud.push_back(0.00f, 0.05f, 0.00f, 2, 0, 0);
  cloud.push_back(0.00f, 0.00f, 0.05f, 3, 0, 0);
  cloud.push_back(0.00f, 0.00f, 0.00f, 4, 0, 0);
  VoxelCloud voxels;
  VoxelGrid(0.01).down_sample(cloud, voxels);
  ASSERT_EQ(voxels.size(), 4u);
  // (0,0,0), (0,0,5), (0,5,0), (5,0,0): x is the most significant index.
  const std::vector<double> expected_red = {4, 3, 2, 1};
  for (int i = 0; i < 4; ++i) EXPECT_EQ(voxels.r[i], double(float(expected_red[i]) / 255.0f)) << i;
}

TEST(VoxelGrid, ReusesItsBuffersAndGivesTheSameResultTwice) {
  PointCloud cloud;
  for (int i = 0; i < 1000; ++i)
    cloud.push_back(float(i % 17) * 0.003f, float(i % 5) * 0.01f, float(i) * 1e-4f, i % 256, 0, 0);
  VoxelGrid grid(0.005);
  VoxelCloud first, second;
  grid.down_sample(cloud, first);
  grid.down_sample(cloud, second);
  ASSERT_EQ(first.size(), second.size());
  for (std::size_t i = 0; i < first.size(); ++i) EXPECT_EQ(first.x[i], second.x[i]);
}

// Every double mean and packed form, bit for bit.
void expect_same_voxels(const VoxelCloud& a, const VoxelCloud& b, const std::string& what) {
  ASSERT_EQ(a.size(), b.size()) << what;
  const AlignedBuffer<double>* fields_a[] = {&a.x, &a.y, &a.z, &a.r, &a.g, &a.b};
  const AlignedBuffer<double>* fields_b[] = {&b.x, &b.y, &b.z, &b.r, &b.g, &b.b};
  for (int f = 0; f < 6; ++f)
    EXPECT_TRUE(std::equal(fields_a[f]->begin(), fields_a[f]->end(), fields_b[f]->begin())) << what << ", field " << f;
  EXPECT_TRUE(std::equal(a.xyz32.begin(), a.xyz32.end(), b.xyz32.begin())) << what;
  EXPECT_TRUE(std::equal(a.rgb8.begin(), a.rgb8.end(), b.rgb8.begin())) << what;
}

// The sort and the reduction split into parts on a pool give the serial bits, also when one voxel
// holds most points, so that the parts' shares start inside the same run.
TEST(VoxelGrid, APoolGivesTheSerialBits) {
  PointCloud spread, clumped;
  for (int i = 0; i < 60000; ++i) {
    spread.push_back(float(i % 97) * 0.0031f, float(i % 53) * 0.007f, float(i) * 1e-5f, i % 256, i % 7, 3);
    const float jitter = i % 10 == 0 ? float(i) * 1e-5f : 0.0f;  // 90% in one voxel
    clumped.push_back(0.1f + jitter, 0.2f, 0.3f - jitter, i % 256, 9, i % 11);
  }
  for (const PointCloud* cloud : {&spread, &clumped}) {
    VoxelGrid grid(0.005);
    VoxelCloud serial;
    grid.down_sample(*cloud, serial);
    for (int threads : {2, 3}) {
      ThreadPool pool(threads);
      VoxelCloud parallel;
      grid.down_sample(*cloud, parallel, cpu_features().best_isa(), &pool);
      const std::string name = cloud == &spread ? "spread" : "clumped";
      expect_same_voxels(serial, parallel, name + ", " + std::to_string(threads) + " threads");
    }
  }
}

// Indices past 2^31 voxels along an axis: AVX2 converts doubles to 32-bit integers only, so it
// must hand such clouds to the scalar keys; every ISA still gives the scalar voxels.
TEST(VoxelGrid, EveryIsaGivesTheSameVoxelsPast32BitIndices) {
  PointCloud cloud;
  for (int i = 0; i < 203; ++i) cloud.push_back(float(i) * 11.0f, float(i % 3) * 1e-6f, 0.5f, i % 256, 1, 2);
  VoxelGrid grid(1e-6);  // x spans 2.2e9 voxels
  VoxelCloud scalar;
  grid.down_sample(cloud, scalar, Isa::kScalar);
  ASSERT_EQ(scalar.size(), cloud.size());
  for (const Isa isa : test::available_isas()) {
    VoxelCloud voxels;
    grid.down_sample(cloud, voxels, isa);
    expect_same_voxels(scalar, voxels, isa_name(isa));
  }
}

TEST(VoxelGrid, RefusesNonPositiveVoxelSize) {
  EXPECT_THROW(VoxelGrid(0), Error);
  EXPECT_THROW(VoxelGrid(-0.1), Error);
}

using Voxel = std::tuple<double, double, double, double, double, double>;

std::vector<Voxel> sorted_voxels(const double* means, const double* colors, std::size_t n) {
  std::vector<Voxel> out;
  for (std::size_t i = 0; i < n; ++i) {
    out.emplace_back(means[3 * i], means[3 * i + 1], means[3 * i + 2],
                     colors[3 * i], colors[3 * i + 1], colors[3 * i + 2]);
  }
  std::sort(out.begin(), out.end());
  return out;
}

// Compares with python3-open3d's voxel_down_sample on the same points (tests/geometry/make_geometry_golden.py).
class VoxelGridVsOpen3d : public ::testing::TestWithParam<std::string> {};

TEST_P(VoxelGridVsOpen3d, GivesExactlyOpen3dsVoxelsAsASet) {
  const std::string dir = test::test_data("geometry/voxel/" + GetParam() + "/");
  const io::NpyArray points = io::read_npy(dir + "points.npy");
  const io::NpyArray colors = io::read_npy(dir + "colors.npy");
  const io::NpyArray means = io::read_npy(dir + "means.npy");
  const io::NpyArray mean_colors = io::read_npy(dir + "mean_colors.npy");
  double voxel_size = 0;
  std::ifstream(dir + "voxel_size.txt") >> voxel_size;
  ASSERT_GT(voxel_size, 0);

  const std::size_t n = points.shape[0];
  const float* p = points.data<float>("points");
  const std::uint8_t* c = colors.data<std::uint8_t>("colors");
  PointCloud cloud;
  for (std::size_t i = 0; i < n; ++i)
    cloud.push_back(p[3 * i], p[3 * i + 1], p[3 * i + 2], c[3 * i], c[3 * i + 1], c[3 * i + 2]);
  VoxelCloud voxels;
  VoxelGrid(voxel_size).down_sample(cloud, voxels);

  ASSERT_EQ(voxels.size(), means.shape[0]);
  std::vector<double> ours_xyz, ours_rgb;
  for (std::size_t i = 0; i < voxels.size(); ++i) {
    ours_xyz.insert(ours_xyz.end(), {voxels.x[i], voxels.y[i], voxels.z[i]});
    ours_rgb.insert(ours_rgb.end(), {voxels.r[i], voxels.g[i], voxels.b[i]});
  }
  const auto ours = sorted_voxels(ours_xyz.data(), ours_rgb.data(), voxels.size());
  const auto theirs = sorted_voxels(means.data<double>("means"), mean_colors.data<double>("colors"), means.shape[0]);
  std::size_t different = 0;
  for (std::size_t i = 0; i < ours.size(); ++i) different += ours[i] != theirs[i];
  EXPECT_EQ(different, 0u) << "of " << ours.size() << " voxels";
}

INSTANTIATE_TEST_SUITE_P(Clouds, VoxelGridVsOpen3d, ::testing::Values("workspace", "boundaries", "single_point"));

}  // namespace
}  // namespace remapdp::geometry
