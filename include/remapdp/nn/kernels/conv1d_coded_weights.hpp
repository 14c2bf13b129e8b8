// Conv1d bf16-dot weights in 12 bits each instead of 16, decoded bit for bit in the microkernel.
//
// At batch 1 the U-Net's convolutions are bound by reading their weights, and those of its
// 4- and 8-position levels are 96% of a step's bytes. A bf16 weight is [sign | exponent 8 |
// mantissa 7]: its low byte (the exponent's last bit and the mantissa) carries nearly 8 bits of
// information, its high byte (the sign and the exponent's first 7 bits) little: in a layer of
// weights of one scale it takes about 20 values, and the 15 most frequent of a group hold all but
// 1e-4 to 4e-4 of its weights (uniform and normal draws). So each group (2 or 4 blocks of 16
// output channels) keeps a table of its 15 most frequent high bytes and codes each weight's high
// byte as its index, 4 bits; code 15 marks an exception, whose high byte is the next one of the
// group's exception stream. The decoded vectors are the plain layout's (conv1d_microkernels.hpp),
// so the products, and the results, are too.
//
// A group of G blocks is [input pair][tap] units of its G weight vectors (32 bf16 each), 48 G
// bytes a unit: first the 32 G low bytes, 64 for each pair of vectors, then 16 G bytes of codes,
// byte p holding the codes of low bytes p (low nibble) and p + 16 G (high nibble). Within each
// 64 low bytes, element e of vector v (0 or 1 of the pair) is at coded_position(v, e), the order
// in which vpunpcklbw / vpunpckhbw interleave a low and a high byte into 16-bit lanes. A unit's
// exceptions follow each other in the stream in the order of their low bytes.
#pragma once

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <numeric>
#include <vector>

#include "remapdp/core/aligned_buffer.hpp"
#include "remapdp/core/error.hpp"

namespace remapdp::nn::conv1d_detail {

// Groups of 2 or 4 blocks are coded (the convolutions planned for 8 or 4 outputs); a call runs
// all of a group's blocks side by side, for up to 16 / G outputs (16 accumulators).
constexpr bool codable_group(int blocks) { return blocks == 2 || blocks == 4; }
constexpr int coded_max_chunk(int blocks) { return 16 / blocks; }
constexpr std::size_t coded_unit_bytes(int blocks) { return std::size_t(48 * blocks); }
inline constexpr std::uint8_t kExceptionCode = 15;

// Byte of element e of vector v (0 or 1) in a unit's 64 bytes.
constexpr int coded_position(int v, int e) { return 16 * (e / 8) + 8 * v + e % 8; }

// The coded weights of a convolution's groups.
class CodedConv1dWeights {
 public:
  // `units` per group (input pairs x taps) of `blocks` vectors each.
  void resize(std::size_t groups, std::size_t units, int blocks) {
    require(codable_group(blocks), "CodedConv1dWeights: groups of ", blocks, " blocks are not coded");
    blocks_ = blocks;
    units_per_group_ = units;
    units_.resize(groups * units * coded_unit_bytes(blocks));
    tables_.resize(groups * 64);
    exception_starts_.assign(groups + 1, 0);
  }

  // Codes group g from its plain bf16 vectors (units x blocks x 32 values); returns its exception
  // bytes, for set_exceptions() once every group is coded (groups may be coded in parallel).
  std::vector<std::uint8_t> code_group(std::size_t g, const std::uint16_t* plain) {
    const std::size_t unit_values = std::size_t(blocks_) * 32;
    const std::array<std::uint8_t, 16> table = frequent_high_bytes(plain, units_per_group_ * unit_values);
    std::array<std::uint8_t, 256> code;
    code.fill(kExceptionCode);
    for (std::uint8_t c = 0; c < kExceptionCode; ++c) code[table[c]] = c;
    for (int i = 0; i < 64; ++i) tables_[g * 64 + std::size_t(i)] = table[std::size_t(i % 16)];  // for vpermb
    std::vector<std::uint8_t> exceptions;
    for (std::size_t u = 0; u < units_per_group_; ++u) {
      code_unit(plain + u * unit_values, code, blocks_, units(g) + u * coded_unit_bytes(blocks_), exceptions);
    }
    return exceptions;
  }

  // The exception streams of groups 0, 1, ... in order.
  void set_exceptions(const std::vector<std::vector<std::uint8_t>>& per_group) {
    require(per_group.size() + 1 == exception_starts_.size(), "CodedConv1dWeights: ", per_group.size(),
            " exception streams for ", exception_starts_.size() - 1, " groups");
    for (std::size_t g = 0; g < per_group.size(); ++g) {
      exception_starts_[g + 1] = exception_starts_[g] + per_group[g].size();
    }
    // The decoder loads 64 bytes from a unit's first exception on.
    exceptions_.resize(exception_starts_.back() + 64);
    std::fill(exceptions_.begin(), exceptions_.end(), std::uint8_t{0});
    for (std::size_t g = 0; g < per_group.size(); ++g) {
      std::copy(per_group[g].begin(), per_group[g].end(), exceptions_.begin() + std::ptrdiff_t(exception_starts_[g]));
    }
  }

  int blocks() const { return blocks_; }
  const std::uint8_t* units(std::size_t g) const { return units_.data() + g * group_bytes(); }
  const std::uint8_t* table(std::size_t g) const { return tables_.data() + g * 64; }
  const std::uint8_t* exceptions(std::size_t g) const { return exceptions_.data() + exception_starts_[g]; }
  std::size_t exception_count() const { return exception_starts_.back(); }
  // Bytes a call streams: every unit, table and exception.
  std::size_t bytes() const { return units_.size() + tables_.size() + exception_count(); }

 private:
  // The 15 most frequent high bytes, then one that is none of them (so that code 15 decodes to
  // a byte the decoder can tell from every coded one).
  static std::array<std::uint8_t, 16> frequent_high_bytes(const std::uint16_t* w, std::size_t n) {
    std::array<std::size_t, 256> count{};
    for (std::size_t i = 0; i < n; ++i) ++count[w[i] >> 8];
    std::array<int, 256> order;
    std::iota(order.begin(), order.end(), 0);
    // Ties by value, with std::sort: std::stable_sort's buffer pairs a nothrow new with a sized
    // delete, which programs that replace operator new (the U-Net tests) can mismatch.
    std::sort(order.begin(), order.end(), [&](int a, int b) {
      return count[std::size_t(a)] != count[std::size_t(b)] ? count[std::size_t(a)] > count[std::size_t(b)] : a < b;
    });
    std::array<std::uint8_t, 16> table;
    for (std::size_t c = 0; c < 16; ++c) table[c] = std::uint8_t(order[c]);
    return table;
  }

  // One unit: its low bytes as they are, its codes two to a byte, its exceptions' high bytes in
  // the order the decoder reads them.
  static void code_unit(const std::uint16_t* w, const std::array<std::uint8_t, 256>& code, int blocks,
                        std::uint8_t* unit, std::vector<std::uint8_t>& exceptions) {
    const std::size_t lows = std::size_t(blocks) * 32;
    std::array<std::uint8_t, 128> high, codes;  // by low byte
    for (int vector = 0; vector < blocks; ++vector) {
      for (int e = 0; e < 32; ++e) {
        const std::uint16_t bits = w[vector * 32 + e];
        const std::size_t at = std::size_t(vector / 2 * 64 + coded_position(vector % 2, e));
        unit[at] = std::uint8_t(bits & 0xff);
        high[at] = std::uint8_t(bits >> 8);
        codes[at] = code[high[at]];
      }
    }
    for (std::size_t at = 0; at < lows / 2; ++at) {
      unit[lows + at] = std::uint8_t(codes[at] | codes[lows / 2 + at] << 4);
    }
    for (std::size_t at = 0; at < lows; ++at) {
      if (codes[at] == kExceptionCode) exceptions.push_back(high[at]);
    }
  }

  std::uint8_t* units(std::size_t g) { return units_.data() + g * group_bytes(); }
  std::size_t group_bytes() const { return units_per_group_ * coded_unit_bytes(blocks_); }

  int blocks_ = 4;
  std::size_t units_per_group_ = 0;
  AlignedBuffer<std::uint8_t> units_;
  AlignedBuffer<std::uint8_t> tables_;  // per group its 16 bytes, 4 times over
  std::vector<std::size_t> exception_starts_;
  AlignedBuffer<std::uint8_t> exceptions_;
};

// A coded group's G blocks x Chunk outputs (the DotMicrokernel's contract, with the weights as
// units, the group's table and its exception stream).
using CodedMicrokernel = void (*)(const std::uint8_t* units, const std::uint8_t* table,
                                  const std::uint8_t* exceptions, const std::uint32_t* x, std::size_t in_pairs,
                                  std::size_t x_stride, float* out);

}  // namespace remapdp::nn::conv1d_detail
