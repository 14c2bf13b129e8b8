// gemm: C (+)= A B (+ bias), float32 activations and accumulation, B packed (float32 or bf16).
//
// The BLIS loop nest with the activation operand read in place: for each K block (kGemmKc deep),
// for each NR-wide panel of B (the block stays in cache across row tiles), for each MR-row tile
// of A, one microkernel call. At the transformer's sizes (M = 257 tokens) the hardware prefetchers
// stream A's rows well, and packing A measured no faster than reading it in place.
//
// Threads split the row tiles (or, when there are few, the (panel, row tile) grid), never K: every
// element of C is computed by one thread with the same instruction sequence whatever the thread
// count, so results are bit-identical.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>

#include "remapdp/core/aligned_buffer.hpp"
#include "remapdp/core/error.hpp"
#include "remapdp/core/thread_pool.hpp"
#include "remapdp/nn/kernels/microkernels.hpp"
#include "remapdp/nn/kernels/packed_matrix.hpp"
#include "remapdp/nn/tensor.hpp"

namespace remapdp::nn {

// K block depth. L1-sized blocks cost more in C reloads than their reuse gains at the encoder's
// shapes (257 x K x N, K up to 1536), while a 1536 x 32 float32 panel (192 KiB) stays in L2 across
// the row tiles. Deeper K is still blocked, so no panel outgrows L2.
inline constexpr std::size_t kGemmKc = 1536;

namespace detail {
// The loop nest over C's tiles for an A operand of element type T (float, or bf16 pairs for
// kBF16Dot weights) at a with row stride lda; m rows, b.padded_k() columns read.
template <typename T>
void gemm_tiles(const T* a, std::size_t lda, std::size_t m, const PackedMatrix& b, const float* bias, MatrixRef c,
                ThreadPool* pool, bool accumulate) {
  const kernels::GemmKernels& kernels = b.kernels();
  const kernels::TileShape tile = kernels.tile;
  const std::size_t mr = static_cast<std::size_t>(tile.mr);
  const std::size_t nr = b.nr();
  const std::size_t row_tiles = (m + mr - 1) / mr;
  const int tail_rows = static_cast<int>(m - (row_tiles - 1) * mr);
  const kernels::Microkernel* by_rows = b.format() == WeightFormat::kBF16Dot ? kernels.bf16_dot
                                        : b.format() == WeightFormat::kBF16  ? kernels.bf16
                                                                              : kernels.f32;
  auto pick = [&](int rows) { return by_rows[rows - 1]; };
  const kernels::Microkernel full = pick(tile.mr);
  const kernels::Microkernel tail = pick(tail_rows);
  const std::size_t depth = b.padded_k();
  const std::size_t panels = b.panels();
  auto run_tile = [&](std::size_t panel, std::size_t row_tile, std::size_t pc) {
    const bool last_rows = row_tile + 1 == row_tiles;
    kernels::MicroTile t;
    t.a = a + row_tile * mr * lda + pc;
    t.lda = lda;
    t.b = b.panel(panel, pc);
    t.c = c.row(row_tile * mr) + panel * nr;
    t.ldc = c.stride;
    t.kc = std::min(kGemmKc, depth - pc);
    t.m = last_rows ? tail_rows : tile.mr;
    t.n = static_cast<int>(std::min(nr, b.n() - panel * nr));
    t.bias = pc == 0 && bias != nullptr ? bias + panel * nr : nullptr;
    t.accumulate = accumulate || pc > 0;
    (last_rows ? tail : full)(t);
  };
  // Row tiles [begin, end) against every panel, panels outer: a panel stays in cache over them.
  auto run_rows = [&](std::size_t begin, std::size_t end, std::size_t pc) {
    for (std::size_t panel = 0; panel < panels; ++panel)
      for (std::size_t row_tile = begin; row_tile < end; ++row_tile) run_tile(panel, row_tile, pc);
  };
  // Items [begin, end) of the grid in row order (item = row tile x panels + panel): whole row
  // tiles as run_rows does them, and the parts of the two end tiles panel by panel.
  auto run_row_items = [&](std::size_t begin, std::size_t end) {
    const std::size_t first_whole = (begin + panels - 1) / panels;
    const std::size_t end_whole = std::max(first_whole, end / panels);
    auto run_items = [&](std::size_t from, std::size_t to, std::size_t pc) {
      for (std::size_t item = from; item < to; ++item) run_tile(item % panels, item / panels, pc);
    };
    for (std::size_t pc = 0; pc < depth; pc += kGemmKc) {
      run_items(begin, std::min(end, first_whole * panels), pc);
      run_rows(first_whole, end_whole, pc);
      run_items(std::max(begin, end_whole * panels), end, pc);
    }
  };
  // Items [begin, end) of the grid in panel order (item = panel x row tiles + row tile).
  auto run_panel_items = [&](std::size_t begin, std::size_t end) {
    for (std::size_t pc = 0; pc < depth; pc += kGemmKc)
      for (std::size_t item = begin; item < end; ++item) run_tile(item / row_tiles, item % row_tiles, pc);
  };
  const std::size_t threads = pool != nullptr ? static_cast<std::size_t>(pool->size()) : 1;
  if (threads == 1) return run_row_items(0, row_tiles * panels);
  // Threads take contiguous rows when there are enough: each then reads the rows of A and writes
  // the rows of C that the row kernels (LayerNorm, GELU, residual adds) give the same thread, and
  // no row moves between the cores' caches. The split is by items in row order, so a tile count that
  // does not divide (19 tiles of DINOv2's 257 tokens) shares its middle tile by panels instead of
  // giving one thread a whole tile more. The split points are placed by rows, not by tiles, as
  // the short last tile does less work: 257 rows on 2 threads give 127.75 and 129.25, not 133 and
  // 124. With few row tiles, panels are split.
  if (row_tiles < 4 * threads) return pool->parallel_for(row_tiles * panels, run_panel_items);
  // The item at which a thread starts once `rows` rows of the tiles before it are done.
  auto item_at_row = [&](std::size_t rows) {
    const std::size_t row_tile = std::min(rows / mr, row_tiles - 1);
    const std::size_t tile_rows = row_tile + 1 == row_tiles ? static_cast<std::size_t>(tail_rows) : mr;
    const std::size_t into = std::min(rows - row_tile * mr, tile_rows);
    return row_tile * panels + (into * panels + tile_rows / 2) / tile_rows;
  };
  pool->for_each_thread([&](int t, int n) {
    run_row_items(item_at_row(m * t / n), item_at_row(m * (t + 1) / n));
  });
}

// A rounded to bf16 pairs into `rounded` (rows split across the pool), then the tiles.
inline void gemm_rounding_a(ConstMatrixRef a, const PackedMatrix& b, const float* bias, MatrixRef c, ThreadPool* pool,
                            bool accumulate, AlignedBuffer<std::uint16_t>& rounded) {
  const std::size_t depth = b.padded_k();
  rounded.resize(a.rows * depth);
  auto round_rows = [&](std::size_t begin, std::size_t end) {
    for (std::size_t r = begin; r < end; ++r) b.kernels().round_row_to_bf16(a.row(r), a.cols, rounded.data() + r * depth);
  };
  if (pool != nullptr && pool->size() > 1) pool->parallel_for(a.rows, round_rows);
  else round_rows(0, a.rows);
  gemm_tiles(rounded.data(), depth, a.rows, b, bias, c, pool, accumulate);
}

inline void check_gemm_output(std::size_t m, const PackedMatrix& b, MatrixRef c) {
  require(c.rows == m && c.cols == b.n(), "gemm: C is ", c.rows, "x", c.cols, ", expected ", m, "x", b.n());
}
}  // namespace detail

// C = A B + bias (accumulate false) or C += A B + bias; A is m x k, B packed k x n, C m x n;
// bias has n values or is nullptr. pool may be nullptr (run on the calling thread).
// With B in WeightFormat::kBF16Dot, A is first rounded to bfloat16 into bf16_activations (grown
// to m x even k if smaller; reserve it at load time to keep the call allocation-free).
inline void gemm(ConstMatrixRef a, const PackedMatrix& b, const float* bias, MatrixRef c,
                 ThreadPool* pool = nullptr, bool accumulate = false,
                 AlignedBuffer<std::uint16_t>* bf16_activations = nullptr) {
  require(a.cols == b.k(), "gemm: A has ", a.cols, " columns, packed B has ", b.k(), " rows");
  detail::check_gemm_output(a.rows, b, c);
  const std::size_t m = a.rows;
  const std::size_t k = a.cols;
  if (m == 0 || b.n() == 0) return;
  if (k == 0) {
    for (std::size_t i = 0; i < m; ++i)
      for (std::size_t j = 0; j < c.cols; ++j)
        c(i, j) = (accumulate ? c(i, j) : 0.0f) + (bias != nullptr ? bias[j] : 0.0f);
    return;
  }
  const bool dot = b.format() == WeightFormat::kBF16Dot;
  if (dot && bf16_activations != nullptr)
    return detail::gemm_rounding_a(a, b, bias, c, pool, accumulate, *bf16_activations);
  require(!dot, "gemm: bf16-dot weights need a bf16 activation buffer");
  detail::gemm_tiles(a.data, a.stride, m, b, bias, c, pool, accumulate);
}

// The same with kBF16Dot B and A already rounded: m rows of b.padded_k() bf16 values at a, row
// stride lda (an odd k's pad column must hold zero or a finite value: B's pad row is zero).
inline void gemm_bf16_dot(const std::uint16_t* a, std::size_t lda, std::size_t m, const PackedMatrix& b,
                          const float* bias, MatrixRef c, ThreadPool* pool = nullptr, bool accumulate = false) {
  require(b.format() == WeightFormat::kBF16Dot, "gemm_bf16_dot: B is packed ", weight_format_name(b.format()),
          ", not bf16-dot");
  detail::check_gemm_output(m, b, c);
  if (m == 0 || b.n() == 0 || b.k() == 0) return;
  detail::gemm_tiles(a, lda, m, b, bias, c, pool, accumulate);
}

}  // namespace remapdp::nn
