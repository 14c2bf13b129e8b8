// gemm: C (+)= A B (+ bias), float32 activations and accumulation, B packed (float32 or bf16).
//
// The BLIS loop nest with the activation operand read in place: for each K block (kGemmKc deep),
// for each NR-wide panel of B (the block stays in cache across row tiles), for each MR-row tile
// of A, one microkernel call. At the transformer's sizes (M = 257 tokens) the hardware prefetchers
// stream A's rows well, and packing A measured no faster than reading it in place.
//
// Threads split the (panel, row tile) grid, never K: every element of C is computed by one thread
// with the same instruction sequence whatever the thread count, so results are bit-identical.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>

#include "remapdp/core/error.hpp"
#include "remapdp/core/thread_pool.hpp"
#include "remapdp/nn/kernels/microkernels.hpp"
#include "remapdp/nn/kernels/packed_matrix.hpp"
#include "remapdp/nn/tensor.hpp"

namespace remapdp::nn {

// K block depth. Measured on Zen 5 (257 x K x N, K up to 1536): L1-sized blocks (K 192) ran 5-8%
// slower than none, the C reloads costing more than the reuse gains; a 1536 x 32 float32 panel
// (192 KiB) stays in L2 across the row tiles. Deeper K is still blocked, so no panel outgrows L2.
inline constexpr std::size_t kGemmKc = 1536;

// C = A B + bias (accumulate false) or C += A B + bias; A is m x k, B packed k x n, C m x n;
// bias has n values or is nullptr. pool may be nullptr (run on the calling thread).
inline void gemm(ConstMatrixRef a, const PackedMatrix& b, const float* bias, MatrixRef c,
                 ThreadPool* pool = nullptr, bool accumulate = false) {
  require(a.cols == b.k(), "gemm: A has ", a.cols, " columns, packed B has ", b.k(), " rows");
  require(c.rows == a.rows && c.cols == b.n(), "gemm: C is ", c.rows, "x", c.cols, ", expected ", a.rows, "x",
          b.n());
  const std::size_t m = a.rows;
  const std::size_t k = a.cols;
  if (m == 0 || b.n() == 0) return;
  if (k == 0) {
    for (std::size_t i = 0; i < m; ++i)
      for (std::size_t j = 0; j < c.cols; ++j)
        c(i, j) = (accumulate ? c(i, j) : 0.0f) + (bias != nullptr ? bias[j] : 0.0f);
    return;
  }
  const kernels::TileShape tile = kernels::tile_shape(b.isa());
  const std::size_t mr = static_cast<std::size_t>(tile.mr);
  const std::size_t nr = b.nr();
  const std::size_t row_tiles = (m + mr - 1) / mr;
  const std::size_t panels = b.panels();
  const int tail_rows = static_cast<int>(m - (row_tiles - 1) * mr);
  const bool bf16 = b.format() == WeightFormat::kBF16;
  const kernels::Microkernel full = bf16 ? kernels::select_microkernel<std::uint16_t>(b.isa(), tile.mr)
                                         : kernels::select_microkernel<float>(b.isa(), tile.mr);
  const kernels::Microkernel tail = bf16 ? kernels::select_microkernel<std::uint16_t>(b.isa(), tail_rows)
                                         : kernels::select_microkernel<float>(b.isa(), tail_rows);

  auto run = [&](std::size_t begin, std::size_t end) {
    for (std::size_t pc = 0; pc < k; pc += kGemmKc) {
      const std::size_t kc = std::min(kGemmKc, k - pc);
      for (std::size_t item = begin; item < end; ++item) {
        const std::size_t panel = item / row_tiles;
        const std::size_t row_tile = item % row_tiles;
        const bool last_rows = row_tile + 1 == row_tiles;
        kernels::MicroTile t;
        t.a = a.row(row_tile * mr) + pc;
        t.lda = a.stride;
        t.b = b.panel(panel, pc);
        t.c = c.row(row_tile * mr) + panel * nr;
        t.ldc = c.stride;
        t.kc = kc;
        t.m = last_rows ? tail_rows : tile.mr;
        t.n = static_cast<int>(std::min(nr, b.n() - panel * nr));
        t.bias = pc == 0 && bias != nullptr ? bias + panel * nr : nullptr;
        t.accumulate = accumulate || pc > 0;
        (last_rows ? tail : full)(t);
      }
    }
  };
  const std::size_t items = row_tiles * panels;
  if (pool != nullptr && pool->size() > 1) pool->parallel_for(items, run);
  else run(0, items);
}

}  // namespace remapdp::nn
