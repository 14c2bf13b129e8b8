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

#include "remapdp/core/aligned_buffer.hpp"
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
// With B in WeightFormat::kBF16Dot, A is first rounded to bfloat16 into bf16_activations (grown
// to m x even k if smaller; reserve it at load time to keep the call allocation-free).
inline void gemm(ConstMatrixRef a, const PackedMatrix& b, const float* bias, MatrixRef c,
                 ThreadPool* pool = nullptr, bool accumulate = false,
                 AlignedBuffer<std::uint16_t>* bf16_activations = nullptr) {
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
  auto pick = [&](int rows) {
    switch (b.format()) {
      case WeightFormat::kBF16Dot: return kernels::select_bf16_dot_microkernel(rows);
      case WeightFormat::kBF16: return kernels::select_microkernel<std::uint16_t>(b.isa(), rows);
      default: return kernels::select_microkernel<float>(b.isa(), rows);
    }
  };
  const kernels::Microkernel full = pick(tile.mr);
  const kernels::Microkernel tail = pick(tail_rows);

  // The A operand the microkernels read: a itself, or its rows rounded to bfloat16 pairs.
  const bool dot = b.format() == WeightFormat::kBF16Dot;
  const std::size_t depth = b.padded_k();
  const std::uint16_t* a_bf16 = nullptr;
  if (dot) {
    require(bf16_activations != nullptr, "gemm: bf16-dot weights need a bf16 activation buffer");
    bf16_activations->resize(m * depth);
    std::uint16_t* rounded = bf16_activations->data();
    auto round_rows = [&](std::size_t begin, std::size_t end) {
      for (std::size_t r = begin; r < end; ++r) kernels::round_row_to_bf16(a.row(r), k, rounded + r * depth);
    };
    if (pool != nullptr && pool->size() > 1) pool->parallel_for(m, round_rows);
    else round_rows(0, m);
    a_bf16 = rounded;
  }

  auto run = [&](std::size_t begin, std::size_t end) {
    for (std::size_t pc = 0; pc < depth; pc += kGemmKc) {
      const std::size_t kc = std::min(kGemmKc, depth - pc);
      for (std::size_t item = begin; item < end; ++item) {
        const std::size_t panel = item / row_tiles;
        const std::size_t row_tile = item % row_tiles;
        const bool last_rows = row_tile + 1 == row_tiles;
        kernels::MicroTile t;
        if (dot) {
          t.a = a_bf16 + row_tile * mr * depth + pc;
          t.lda = depth;
        } else {
          t.a = a.row(row_tile * mr) + pc;
          t.lda = a.stride;
        }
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
