// Z-buffered reprojection of a voxel cloud into a VirtualCamera with square splats: the RGB image,
// PointMap, depth and valid mask the network sees (published-semantics.md §1).
//
// Published mode, per voxel mean p (double): camera (x, y, z) = VirtualCamera::to_camera(p); keep
// z > 0.01; pixel = VirtualCamera::pixel, rounded half to even, then clamped to the image (points out
// of view pile up on the border). Each point covers the (2r+1) x (2r+1) square around its pixel,
// r = point_size / 2, clipped at the edges. Per pixel the nearest point wins; on equal depth the
// point later in the cloud's order wins: that is what painting far to near after a stable sort on
// depth gives. The winner writes colour round_half_even(c * 255) clipped to [0, 255] (uint8, in the
// requested channel order), its position as float32 (PointMap), its depth as float32; empty pixels
// are 0 everywhere.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <string>

#include <opencv2/core.hpp>

#include "remapdp/core/aligned_buffer.hpp"
#include "remapdp/core/error.hpp"
#include "remapdp/core/isa.hpp"
#include "remapdp/geometry/camera.hpp"
#include "remapdp/geometry/reprojection_options.hpp"
#include "remapdp/geometry/rgbd_frame.hpp"
#include "remapdp/geometry/voxel_grid.hpp"

namespace remapdp::geometry {

// One rendered view; the Mats are allocated once (allocate) and rewritten by each render.
struct RenderedView {
  std::string name;
  cv::Mat rgb;       // CV_8UC3, H x W, channels in ReprojectionOptions::channel_order
  cv::Mat pointmap;  // CV_32FC3, world xyz (metres) of the winning voxel mean
  cv::Mat depth;     // CV_32FC1, the winner's camera z (metres)
  cv::Mat valid;     // CV_8UC1, 1 where a point landed

  void allocate(int width, int height) {
    rgb.create(height, width, CV_8UC3);
    pointmap.create(height, width, CV_32FC3);
    depth.create(height, width, CV_32FC1);
    valid.create(height, width, CV_8UC1);
  }
};

// Renders voxel clouds into views of one size; owns the z-buffer.
class Reprojector {
 public:
  Reprojector(int width, int height) : width_(width), height_(height) {
    require(width > 0 && height > 0, "reprojector: image size must be positive, got ", width, "x", height);
    depth_.resize(std::size_t(width) * height);
    winner_.resize(std::size_t(width) * height);
  }

  int width() const { return width_; }
  int height() const { return height_; }

  // Room to render clouds of up to `voxels` voxels without reallocating.
  void reserve(std::size_t voxels) { column_.reserve(voxels), row_.reserve(voxels), camera_z_.reserve(voxels); }

  // `isa` picks the projection kernel (all give the same bits); the default is the best this CPU runs.
  void render(const VoxelCloud& cloud, const VirtualCamera& camera, const ReprojectionOptions& options,
              RenderedView& out, Isa isa = cpu_features().best_isa()) {
    require(camera.width == width_ && camera.height == height_, "reprojector: camera is ", camera.width, "x",
            camera.height, ", reprojector is ", width_, "x", height_);
    require(options.point_size >= 0, "reprojector: point size must be >= 0, got ", options.point_size);
    require(cloud.packed(), "reprojector: VoxelCloud::pack() was not called after its means changed");
    const std::size_t n = cloud.size();
    column_.resize(n), row_.resize(n), camera_z_.resize(n);
    const Projection k(camera, options.out_of_view == OutOfView::kDiscard);
#ifdef REMAPDP_X86
    if (isa == Isa::kAvx512) {
      project_avx512(cloud, k);
    } else if (isa == Isa::kAvx2) {
      project_avx2(cloud, k);
    } else
#endif
    {
      project(cloud, k, 0, n);
    }
    splat_all(n, options.point_size / 2, isa);
    out.allocate(width_, height_);
    write_images(cloud, options.channel_order, out);
  }

 private:
  static constexpr std::uint32_t kEmpty = std::numeric_limits<std::uint32_t>::max();
  static constexpr std::int32_t kDropped = -1;

  // The view's constants, as VirtualCamera::to_camera and ::pixel use them.
  struct Projection {
    double position[3], right[3], up[3], forward[3];
    double umin, vmax, u_range, v_range, last_column, last_row;
    bool discard;

    Projection(const VirtualCamera& c, bool discard_out_of_view)
        : umin(c.umin),
          vmax(c.vmax),
          u_range(c.umax - c.umin),
          v_range(c.vmax - c.vmin),
          last_column(c.width - 1),
          last_row(c.height - 1),
          discard(discard_out_of_view) {
      for (int a = 0; a < 3; ++a)
        position[a] = c.position(a), right[a] = c.right(a), up[a] = c.up(a), forward[a] = c.forward(a);
    }
  };

  // max then min as _mm512_max_pd/_mm512_min_pd do, so NaN (inf - inf far away) lands on 0, not UB.
  static std::int32_t clamped_pixel(double p, double last) {
    const double low = p > 0.0 ? p : 0.0;
    return std::int32_t(low < last ? low : last);
  }

  // Scalar reference: each voxel's rounded, clamped pixel (or kDropped) and camera z.
  REMAPDP_EXACT_FLOAT void project(const VoxelCloud& cloud, const Projection& k, std::size_t begin, std::size_t end) {
    REMAPDP_EXACT_FLOAT_BODY
    for (std::size_t i = begin; i < end; ++i) {
      const double dx = cloud.x[i] - k.position[0], dy = cloud.y[i] - k.position[1], dz = cloud.z[i] - k.position[2];
      const double x = dx * k.right[0] + dy * k.right[1] + dz * k.right[2];
      const double y = dx * k.up[0] + dy * k.up[1] + dz * k.up[2];
      const double z = dx * k.forward[0] + dy * k.forward[1] + dz * k.forward[2];
      column_[i] = kDropped;
      camera_z_[i] = z;
      if (!(z > VirtualCamera::kNearPlane)) continue;
      // nearbyint rounds half to even in the default rounding mode, as np.round.
      double px = std::nearbyint((x / z - k.umin) / k.u_range * k.last_column);
      double py = std::nearbyint((k.vmax - y / z) / k.v_range * k.last_row);
      if (k.discard && !(px >= 0 && px <= k.last_column && py >= 0 && py <= k.last_row)) continue;
      column_[i] = clamped_pixel(px, k.last_column);
      row_[i] = clamped_pixel(py, k.last_row);
    }
  }

#ifdef REMAPDP_X86
REMAPDP_X86_KERNELS_BEGIN
  // dx a0 + dy a1 + dz a2, left to right.
  REMAPDP_TARGET_AVX2_EXACT_FLOAT static __m256d dot(__m256d dx, __m256d dy, __m256d dz, const double* a) {
    REMAPDP_EXACT_FLOAT_BODY
    const __m256d xy = _mm256_add_pd(_mm256_mul_pd(dx, _mm256_set1_pd(a[0])), _mm256_mul_pd(dy, _mm256_set1_pd(a[1])));
    return _mm256_add_pd(xy, _mm256_mul_pd(dz, _mm256_set1_pd(a[2])));
  }
  // The low 32 bits of each of four 64-bit lanes (a comparison's all-ones or zero).
  REMAPDP_TARGET_AVX2_EXACT_FLOAT static __m128i low_halves(__m256d lanes) {
    const __m256i even = _mm256_setr_epi32(0, 2, 4, 6, 0, 0, 0, 0);
    return _mm256_castsi256_si128(_mm256_permutevar8x32_epi32(_mm256_castpd_si256(lanes), even));
  }
  REMAPDP_TARGET_AVX2_EXACT_FLOAT void project_avx2(const VoxelCloud& cloud, const Projection& k) {
    REMAPDP_EXACT_FLOAT_BODY
    const std::size_t n = cloud.size(), full = n / 4 * 4;
    const __m256d px0 = _mm256_set1_pd(k.position[0]), py0 = _mm256_set1_pd(k.position[1]),
                  pz0 = _mm256_set1_pd(k.position[2]);
    const __m256d near = _mm256_set1_pd(VirtualCamera::kNearPlane), zero = _mm256_setzero_pd();
    const __m256d umin = _mm256_set1_pd(k.umin), vmax = _mm256_set1_pd(k.vmax);
    const __m256d u_range = _mm256_set1_pd(k.u_range), v_range = _mm256_set1_pd(k.v_range);
    const __m256d last_column = _mm256_set1_pd(k.last_column), last_row = _mm256_set1_pd(k.last_row);
    const __m128i dropped = _mm_set1_epi32(kDropped);
    constexpr int kRound = _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC;
    for (std::size_t i = 0; i < full; i += 4) {
      const __m256d dx = _mm256_sub_pd(_mm256_loadu_pd(cloud.x.data() + i), px0);
      const __m256d dy = _mm256_sub_pd(_mm256_loadu_pd(cloud.y.data() + i), py0);
      const __m256d dz = _mm256_sub_pd(_mm256_loadu_pd(cloud.z.data() + i), pz0);
      const __m256d x = dot(dx, dy, dz, k.right), y = dot(dx, dy, dz, k.up), z = dot(dx, dy, dz, k.forward);
      _mm256_storeu_pd(camera_z_.data() + i, z);
      __m256d keep = _mm256_cmp_pd(z, near, _CMP_GT_OQ);
      const __m256d u = _mm256_div_pd(x, z), v = _mm256_div_pd(y, z);
      __m256d px = _mm256_round_pd(_mm256_mul_pd(_mm256_div_pd(_mm256_sub_pd(u, umin), u_range), last_column), kRound);
      __m256d py = _mm256_round_pd(_mm256_mul_pd(_mm256_div_pd(_mm256_sub_pd(vmax, v), v_range), last_row), kRound);
      if (k.discard) {
        const __m256d column_in =
            _mm256_and_pd(_mm256_cmp_pd(px, zero, _CMP_GE_OQ), _mm256_cmp_pd(px, last_column, _CMP_LE_OQ));
        const __m256d row_in =
            _mm256_and_pd(_mm256_cmp_pd(py, zero, _CMP_GE_OQ), _mm256_cmp_pd(py, last_row, _CMP_LE_OQ));
        keep = _mm256_and_pd(keep, _mm256_and_pd(column_in, row_in));
      }
      // max then min, in this operand order, as clamped_pixel: NaN lands on 0.
      px = _mm256_min_pd(_mm256_max_pd(px, zero), last_column);
      py = _mm256_min_pd(_mm256_max_pd(py, zero), last_row);
      const __m128i column = _mm_blendv_epi8(dropped, _mm256_cvttpd_epi32(px), low_halves(keep));
      _mm_storeu_si128(reinterpret_cast<__m128i*>(column_.data() + i), column);
      _mm_storeu_si128(reinterpret_cast<__m128i*>(row_.data() + i), _mm256_cvttpd_epi32(py));
    }
    project(cloud, k, full, n);
  }

  // The same on 8 doubles.
  REMAPDP_TARGET_AVX512_EXACT_FLOAT static __m512d dot(__m512d dx, __m512d dy, __m512d dz, const double* a) {
    REMAPDP_EXACT_FLOAT_BODY
    const __m512d xy = _mm512_add_pd(_mm512_mul_pd(dx, _mm512_set1_pd(a[0])), _mm512_mul_pd(dy, _mm512_set1_pd(a[1])));
    return _mm512_add_pd(xy, _mm512_mul_pd(dz, _mm512_set1_pd(a[2])));
  }
  REMAPDP_TARGET_AVX512_EXACT_FLOAT void project_avx512(const VoxelCloud& cloud, const Projection& k) {
    REMAPDP_EXACT_FLOAT_BODY
    const std::size_t n = cloud.size(), full = n / 8 * 8;
    const __m512d px0 = _mm512_set1_pd(k.position[0]), py0 = _mm512_set1_pd(k.position[1]),
                  pz0 = _mm512_set1_pd(k.position[2]);
    const __m512d near = _mm512_set1_pd(VirtualCamera::kNearPlane), zero = _mm512_setzero_pd();
    const __m512d umin = _mm512_set1_pd(k.umin), vmax = _mm512_set1_pd(k.vmax);
    const __m512d u_range = _mm512_set1_pd(k.u_range), v_range = _mm512_set1_pd(k.v_range);
    const __m512d last_column = _mm512_set1_pd(k.last_column), last_row = _mm512_set1_pd(k.last_row);
    constexpr int kRound = _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC;
    for (std::size_t i = 0; i < full; i += 8) {
      const __m512d dx = _mm512_sub_pd(_mm512_loadu_pd(cloud.x.data() + i), px0);
      const __m512d dy = _mm512_sub_pd(_mm512_loadu_pd(cloud.y.data() + i), py0);
      const __m512d dz = _mm512_sub_pd(_mm512_loadu_pd(cloud.z.data() + i), pz0);
      const __m512d x = dot(dx, dy, dz, k.right), y = dot(dx, dy, dz, k.up), z = dot(dx, dy, dz, k.forward);
      _mm512_storeu_pd(camera_z_.data() + i, z);
      __mmask8 keep = _mm512_cmp_pd_mask(z, near, _CMP_GT_OQ);
      const __m512d u = _mm512_div_pd(x, z), v = _mm512_div_pd(y, z);
      __m512d px = _mm512_roundscale_pd(_mm512_mul_pd(_mm512_div_pd(_mm512_sub_pd(u, umin), u_range), last_column),
                                        kRound);
      __m512d py = _mm512_roundscale_pd(_mm512_mul_pd(_mm512_div_pd(_mm512_sub_pd(vmax, v), v_range), last_row),
                                        kRound);
      if (k.discard) {
        keep &= _mm512_cmp_pd_mask(px, zero, _CMP_GE_OQ) & _mm512_cmp_pd_mask(px, last_column, _CMP_LE_OQ) &
                _mm512_cmp_pd_mask(py, zero, _CMP_GE_OQ) & _mm512_cmp_pd_mask(py, last_row, _CMP_LE_OQ);
      }
      px = _mm512_min_pd(_mm512_max_pd(px, zero), last_column);
      py = _mm512_min_pd(_mm512_max_pd(py, zero), last_row);
      const __m256i column = _mm512_mask_cvttpd_epi32(_mm256_set1_epi32(kDropped), keep, px);
      _mm256_storeu_si256(reinterpret_cast<__m256i*>(column_.data() + i), column);
      _mm256_storeu_si256(reinterpret_cast<__m256i*>(row_.data() + i), _mm512_cvttpd_epi32(py));
    }
    project(cloud, k, full, n);
  }
REMAPDP_X86_KERNELS_END
#endif

  // Nearest wins; on equal depth the later voxel wins. Equivalent to painting every square, but
  // cheaper: each voxel first competes for its centre pixel only, then every pixel takes the best
  // centre of its (2r+1) x (2r+1) window, as a row pass and a column pass (the best of a set is the
  // best of the bests of its parts, for this total order on (depth, voxel index)). The centre and
  // row buffers have an r-wide border of empty pixels, which stands for the clipping at the edges.
  void splat_all(std::size_t n, int r, Isa isa) {
    const std::size_t padded_width = std::size_t(width_ + 2 * r), padded = padded_width * std::size_t(height_ + 2 * r);
    for (auto* buffer : {&centre_depth_, &row_best_depth_}) buffer->resize(padded);
    for (auto* buffer : {&centre_winner_, &row_best_winner_}) buffer->resize(padded);
    std::fill(centre_depth_.begin(), centre_depth_.end(), std::numeric_limits<double>::infinity());
    std::fill(centre_winner_.begin(), centre_winner_.end(), kEmpty);
    std::fill(row_best_depth_.begin(), row_best_depth_.end(), std::numeric_limits<double>::infinity());
    std::fill(row_best_winner_.begin(), row_best_winner_.end(), kEmpty);
    for (std::size_t i = 0; i < n; ++i) {
      if (column_[i] == kDropped) continue;
      const std::size_t pixel = std::size_t(row_[i] + r) * padded_width + std::size_t(column_[i] + r);
      // Voxels come in index order, so on equal depth the later one is i.
      if (camera_z_[i] <= centre_depth_[pixel])
        centre_depth_[pixel] = camera_z_[i], centre_winner_[pixel] = std::uint32_t(i);
    }
    for (int y = 0; y < height_; ++y) {
      const std::size_t row = std::size_t(y + r) * padded_width;
      best_of_windows(centre_depth_.data() + row, centre_winner_.data() + row, 1, 2 * r + 1,
                      row_best_depth_.data() + row + r, row_best_winner_.data() + row + r, isa);
    }
    for (int y = 0; y < height_; ++y) {
      const std::size_t row = std::size_t(y) * padded_width + r;
      best_of_windows(row_best_depth_.data() + row, row_best_winner_.data() + row, padded_width, 2 * r + 1,
                      depth_.data() + std::size_t(y) * width_, winner_.data() + std::size_t(y) * width_, isa);
    }
  }

  // For x in [0, width): out[x] = the best of in[x + k * step], k in [0, window).
  void best_of_windows(const double* depth, const std::uint32_t* winner, std::size_t step, int window,
                       double* out_depth, std::uint32_t* out_winner, Isa isa) const {
    int x = 0;
#ifdef REMAPDP_X86
    if (isa == Isa::kAvx512) x = best_of_windows_avx512(depth, winner, step, window, out_depth, out_winner);
    if (isa == Isa::kAvx2) x = best_of_windows_avx2(depth, winner, step, window, out_depth, out_winner);
#endif
    for (; x < width_; ++x) {
      double d = depth[x];
      std::uint32_t w = winner[x];
      for (int k = 1; k < window; ++k) {
        const double dk = depth[x + k * step];
        const std::uint32_t wk = winner[x + k * step];
        // Empty pixels (kEmpty, infinite depth) tie only with each other.
        const bool take = dk < d || (dk == d && wk > w);
        d = take ? dk : d;
        w = take ? wk : w;
      }
      out_depth[x] = d;
      out_winner[x] = w;
    }
  }

#ifdef REMAPDP_X86
REMAPDP_X86_KERNELS_BEGIN
  // 4 pixels at a time; returns how many pixels it did. AVX2 compares 32-bit integers signed only:
  // flipping the sign bits of both winners orders them unsigned.
  REMAPDP_TARGET_AVX2_EXACT_FLOAT int best_of_windows_avx2(const double* depth, const std::uint32_t* winner,
                                                          std::size_t step, int window, double* out_depth,
                                                          std::uint32_t* out_winner) const {
    const __m128i sign = _mm_set1_epi32(std::int32_t(0x80000000u));
    int x = 0;
    for (; x + 4 <= width_; x += 4) {
      __m256d d = _mm256_loadu_pd(depth + x);
      __m128i w = _mm_loadu_si128(reinterpret_cast<const __m128i*>(winner + x));
      for (int k = 1; k < window; ++k) {
        const __m256d dk = _mm256_loadu_pd(depth + x + k * step);
        const __m128i wk = _mm_loadu_si128(reinterpret_cast<const __m128i*>(winner + x + k * step));
        const __m128i later = _mm_cmpgt_epi32(_mm_xor_si128(wk, sign), _mm_xor_si128(w, sign));
        const __m128i nearer = low_halves(_mm256_cmp_pd(dk, d, _CMP_LT_OQ));
        const __m128i tie = low_halves(_mm256_cmp_pd(dk, d, _CMP_EQ_OQ));
        const __m128i take = _mm_or_si128(nearer, _mm_and_si128(tie, later));
        d = _mm256_blendv_pd(d, dk, _mm256_castsi256_pd(_mm256_cvtepi32_epi64(take)));
        w = _mm_blendv_epi8(w, wk, take);
      }
      _mm256_storeu_pd(out_depth + x, d);
      _mm_storeu_si128(reinterpret_cast<__m128i*>(out_winner + x), w);
    }
    return x;
  }

  // 8 pixels at a time; returns how many pixels it did.
  REMAPDP_TARGET_AVX512_EXACT_FLOAT int best_of_windows_avx512(const double* depth,
                                                                        const std::uint32_t* winner, std::size_t step,
                                                                        int window, double* out_depth,
                                                                        std::uint32_t* out_winner) const {
    int x = 0;
    for (; x + 8 <= width_; x += 8) {
      __m512d d = _mm512_loadu_pd(depth + x);
      __m256i w = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(winner + x));
      for (int k = 1; k < window; ++k) {
        const __m512d dk = _mm512_loadu_pd(depth + x + k * step);
        const __m256i wk = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(winner + x + k * step));
        const __mmask8 take = _mm512_cmp_pd_mask(dk, d, _CMP_LT_OQ) |
                              (_mm512_cmp_pd_mask(dk, d, _CMP_EQ_OQ) & _mm256_cmpgt_epu32_mask(wk, w));
        d = _mm512_mask_blend_pd(take, d, dk);
        w = _mm256_mask_blend_epi32(take, w, wk);
      }
      _mm512_storeu_pd(out_depth + x, d);
      _mm256_storeu_si256(reinterpret_cast<__m256i*>(out_winner + x), w);
    }
    return x;
  }
REMAPDP_X86_KERNELS_END
#endif

  void write_images(const VoxelCloud& cloud, ChannelOrder order, RenderedView& out) const {
    const bool bgr = order == ChannelOrder::kBgr;
    const float* xyz32 = cloud.xyz32.data();
    const std::uint32_t* rgb8 = cloud.rgb8.data();
    for (int y = 0; y < height_; ++y) {
      std::uint8_t* rgb = out.rgb.ptr<std::uint8_t>(y);
      float* xyz = out.pointmap.ptr<float>(y);
      float* depth = out.depth.ptr<float>(y);
      std::uint8_t* valid = out.valid.ptr<std::uint8_t>(y);
      const std::uint32_t* winners = winner_.data() + std::size_t(y) * width_;
      const double* depths = depth_.data() + std::size_t(y) * width_;
      for (int x = 0; x < width_; ++x) {
        const std::uint32_t w = winners[x];
        const bool filled = w != kEmpty;
        const std::uint32_t c = filled ? rgb8[w] : 0;
        const float* p = filled ? xyz32 + 4 * std::size_t(w) : kZeros;
        rgb[3 * x] = std::uint8_t(bgr ? c >> 16 : c), rgb[3 * x + 1] = std::uint8_t(c >> 8);
        rgb[3 * x + 2] = std::uint8_t(bgr ? c : c >> 16);
        xyz[3 * x] = p[0], xyz[3 * x + 1] = p[1], xyz[3 * x + 2] = p[2];
        depth[x] = filled ? float(depths[x]) : 0.0f;
        valid[x] = filled;
      }
    }
  }

  static constexpr float kZeros[4] = {0, 0, 0, 0};

  int width_, height_;
  AlignedBuffer<double> depth_, centre_depth_, row_best_depth_;          // per pixel: depth of its winner
  AlignedBuffer<std::uint32_t> winner_, centre_winner_, row_best_winner_;  // per pixel: winning voxel
  // centre_* and row_best_* are (H + 2r) x (W + 2r), with the r-wide empty border.
  AlignedBuffer<std::int32_t> column_, row_;  // per voxel: its pixel, column kDropped if not drawn
  AlignedBuffer<double> camera_z_;          // per voxel
};

}  // namespace remapdp::geometry
