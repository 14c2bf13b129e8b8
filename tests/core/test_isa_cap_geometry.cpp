// REMAPDP_ISA reaches the geometry kernels: under a cap, the table each geometry family picks for
// the default ISA (that of fuse_frames, VoxelGrid::down_sample and Reprojector::render) holds the
// capped ISA's kernels (CTest runs this under REMAPDP_ISA=scalar and REMAPDP_ISA=avx2).
#include <gtest/gtest.h>

#include <cstdlib>
#include <cstring>

#include "remapdp/core/isa.hpp"
#include "remapdp/geometry/kernels/back_projection.hpp"
#include "remapdp/geometry/kernels/reprojection.hpp"
#include "remapdp/geometry/kernels/voxel_grid.hpp"

namespace {

namespace geometry_kernels = remapdp::geometry::kernels;

bool runs_under_cap(const char* isa) {
  const char* cap = std::getenv("REMAPDP_ISA");
  return cap != nullptr && std::strcmp(cap, isa) == 0;
}

TEST(IsaCap, ScalarCapRunsTheScalarGeometryKernels) {
  if (!runs_under_cap("scalar")) GTEST_SKIP() << "run under REMAPDP_ISA=scalar";
  const remapdp::Isa isa = remapdp::cpu_features().best_isa();
  const geometry_kernels::VoxelGridKernels& voxel_grid = geometry_kernels::voxel_grid_kernels(isa);
  EXPECT_EQ(voxel_grid.coordinate_bounds, &geometry_kernels::coordinate_bounds_scalar);
  EXPECT_EQ(voxel_grid.make_keys, &geometry_kernels::make_voxel_keys_scalar);
  EXPECT_EQ(geometry_kernels::back_projection_kernels(isa).row, &geometry_kernels::back_project_row_scalar);
  const geometry_kernels::ReprojectionKernels& reprojection = geometry_kernels::reprojection_kernels(isa);
  EXPECT_EQ(reprojection.project_voxels, &geometry_kernels::project_voxels_scalar);
  EXPECT_EQ(reprojection.best_of_windows, &geometry_kernels::best_of_windows_scalar);
}

TEST(IsaCap, Avx2CapRunsNoAvx512GeometryKernel) {
  if (!runs_under_cap("avx2")) GTEST_SKIP() << "run under REMAPDP_ISA=avx2";
  if (!remapdp::CpuFeatures::detect().avx2_fma) GTEST_SKIP() << "no AVX2";
#if defined(REMAPDP_X86)
  const remapdp::Isa isa = remapdp::cpu_features().best_isa();
  const geometry_kernels::VoxelGridKernels& voxel_grid = geometry_kernels::voxel_grid_kernels(isa);
  EXPECT_EQ(voxel_grid.coordinate_bounds, &geometry_kernels::coordinate_bounds_avx2);
  EXPECT_EQ(voxel_grid.make_keys, &geometry_kernels::make_voxel_keys_avx2);
  EXPECT_EQ(geometry_kernels::back_projection_kernels(isa).row, &geometry_kernels::back_project_row_avx2);
  const geometry_kernels::ReprojectionKernels& reprojection = geometry_kernels::reprojection_kernels(isa);
  EXPECT_EQ(reprojection.project_voxels, &geometry_kernels::project_voxels_avx2);
  EXPECT_EQ(reprojection.best_of_windows, &geometry_kernels::best_of_windows_avx2);
#endif
}

}  // namespace
