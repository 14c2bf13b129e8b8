// The observation geometry on the sample episode (four 320x240 RGB-D frames, ~307k pixels) and
// the RoboTwin rig (three 224x224 views): back-projection, crop, voxel grid, one view, and the
// whole observation. One thread.
#include <string>
#include <vector>

#include <benchmark/benchmark.h>

#include "bench_support.hpp"
#include "remapdp/geometry/observation_builder.hpp"
#include "remapdp/io/episode.hpp"

namespace {

using namespace remapdp::geometry;
using remapdp::ThreadPool;

// The frames stay loaded for the whole run; benchmarks only read them.
const remapdp::io::LoadedFrame& frames() {
  static const remapdp::io::LoadedFrame loaded =
      remapdp::io::load_frame(remapdp::io::load_episode(remapdp::bench::source_data("sample_episode/episode.json")), 0);
  return loaded;
}

std::size_t pixel_count() {
  std::size_t pixels = 0;
  for (const RgbdFrame& f : frames().cameras) pixels += std::size_t(f.intrinsics.width) * f.intrinsics.height;
  return pixels;
}

// Bytes read per pixel: 3 colour + 2 depth.
void set_pixel_throughput(benchmark::State& state) {
  state.SetItemsProcessed(std::int64_t(state.iterations()) * std::int64_t(pixel_count()));
  state.SetBytesProcessed(std::int64_t(state.iterations()) * std::int64_t(pixel_count()) * 5);
}

void BM_BackProjection(benchmark::State& state) {
  PointCloud cloud;
  for (auto _ : state) {
    fuse_frames(frames().cameras, WorkspaceBounds::everywhere(), cloud);
    benchmark::DoNotOptimize(cloud.x.data());
  }
  set_pixel_throughput(state);
  state.counters["points"] = double(cloud.size());
}
BENCHMARK(BM_BackProjection)->Unit(benchmark::kMicrosecond);

void BM_BackProjectionAndCrop(benchmark::State& state) {
  PointCloud cloud;
  for (auto _ : state) {
    fuse_frames(frames().cameras, WorkspaceBounds::robotwin(), cloud);
    benchmark::DoNotOptimize(cloud.x.data());
  }
  set_pixel_throughput(state);
  state.counters["points"] = double(cloud.size());
}
BENCHMARK(BM_BackProjectionAndCrop)->Unit(benchmark::kMicrosecond);

void BM_Crop(benchmark::State& state) {
  PointCloud all, cropped;
  fuse_frames(frames().cameras, WorkspaceBounds::everywhere(), all);
  cropped.reserve(all.size());
  for (auto _ : state) {
    cropped.clear();
    for (std::size_t i = 0; i < all.size(); ++i) {  // refill, then crop in place
      cropped.x[i] = all.x[i], cropped.y[i] = all.y[i], cropped.z[i] = all.z[i], cropped.rgb[i] = all.rgb[i];
    }
    cropped.set_size(all.size());
    crop_to_workspace(cropped, WorkspaceBounds::robotwin());
    benchmark::DoNotOptimize(cropped.size());
  }
  state.SetItemsProcessed(std::int64_t(state.iterations()) * std::int64_t(all.size()));
}
BENCHMARK(BM_Crop)->Unit(benchmark::kMicrosecond);

// threads 1: the caller's thread alone; 2: the sort and the reduction shared with a pool of 2.
void BM_VoxelGrid(benchmark::State& state) {
  PointCloud cloud;
  fuse_frames(frames().cameras, WorkspaceBounds::robotwin(), cloud);
  VoxelGrid grid(0.005);
  VoxelCloud voxels;
  const int threads = int(state.range(0));
  ThreadPool pool(threads);
  ThreadPool* grid_pool = threads > 1 ? &pool : nullptr;
  for (auto _ : state) {
    grid.down_sample(cloud, voxels, remapdp::cpu_features().best_isa(), grid_pool);
    benchmark::DoNotOptimize(voxels.x.data());
  }
  state.SetItemsProcessed(std::int64_t(state.iterations()) * std::int64_t(cloud.size()));
  state.SetBytesProcessed(std::int64_t(state.iterations()) * std::int64_t(cloud.size()) * 15);
  state.counters["voxels"] = double(voxels.size());
}
BENCHMARK(BM_VoxelGrid)->ArgName("threads")->Arg(1)->Arg(2)->Unit(benchmark::kMicrosecond)->UseRealTime();

void BM_OneView(benchmark::State& state) {
  const Rig rig = Rig::robotwin();
  PointCloud cloud;
  fuse_frames(frames().cameras, rig.workspace, cloud);
  VoxelCloud voxels;
  VoxelGrid(rig.voxel_size).down_sample(cloud, voxels);
  Reprojector reprojector(rig.width, rig.height);
  const VirtualCamera camera = rig.camera(rig.views[0]);
  RenderedView view;
  for (auto _ : state) {
    reprojector.render(voxels, camera, rig.reprojection_options(), view);
    benchmark::DoNotOptimize(view.rgb.data);
  }
  state.SetItemsProcessed(std::int64_t(state.iterations()) * std::int64_t(voxels.size()));
}
BENCHMARK(BM_OneView)->Unit(benchmark::kMicrosecond);

// threads 1: the caller's thread alone; 2: the voxel grid and the views shared with a pool of 2.
void BM_WholeObservation(benchmark::State& state) {
  ObservationBuilder builder(Rig::robotwin());
  const int threads = int(state.range(0));
  ThreadPool pool(threads);
  ThreadPool* views_pool = threads > 1 ? &pool : nullptr;
  for (auto _ : state) benchmark::DoNotOptimize(builder.build(frames().cameras, views_pool).data());
  set_pixel_throughput(state);
  state.counters["points"] = double(builder.cloud().size());
  state.counters["voxels"] = double(builder.voxels().size());
}
BENCHMARK(BM_WholeObservation)->ArgName("threads")->Arg(1)->Arg(2)->Unit(benchmark::kMicrosecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
