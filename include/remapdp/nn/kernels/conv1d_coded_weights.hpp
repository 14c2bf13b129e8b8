// Conv1d bf16-dot weights in 12 bits each instead of 16, decoded bit for bit in the microkernel.
//
// At batch 1 the U-Net's convolutions are bound by reading their weights, and those of its
// 4-position level are 82% of a step's bytes. A bf16 weight is [sign | exponent 8 | mantissa 7]:
// its low byte (the exponent's last bit and the mantissa) carries nearly 8 bits of information,
// its high byte (the sign and the exponent's first 7 bits) little: in a layer of weights of one
// scale it takes about 20 values, and the 15 most frequent of a group hold all but 1e-4 to 4e-4
// of its weights (uniform and normal draws). So each group (4 blocks of 16 output channels) keeps a table of its 15 most
// frequent high bytes and codes each weight's high byte as its index, 4 bits; code 15 marks an
// exception, whose high byte is the next one of the group's exception stream. The decoded vectors
// are the plain layout's (conv1d_microkernels.hpp), so the products, and the results, are too.
//
// A group is [input pair][tap] units of its 4 weight vectors (32 bf16 each), 192 bytes a unit:
//   bytes   0- 63  the low bytes of vectors 0 and 1
//   bytes  64-127  the low bytes of vectors 2 and 3
//   bytes 128-191  codes: the low nibble for vectors 0-1, the high nibble for vectors 2-3
// Within each 64 bytes, element e of vector v (0 or 1 of the pair) is at coded_position(v, e), the
// order in which vpunpcklbw / vpunpckhbw interleave a low and a high byte into 16-bit lanes.
// A unit's exceptions follow each other in the stream in byte order, vectors 0-1's first.
#pragma once

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <numeric>
#include <utility>
#include <vector>

#include "remapdp/core/aligned_buffer.hpp"
#include "remapdp/core/error.hpp"
#include "remapdp/nn/kernels/conv1d_microkernels.hpp"

namespace remapdp::nn::conv1d_detail {

inline constexpr int kCodedBlocks = 4;           // blocks of a coded group, all run side by side
inline constexpr int kCodedMaxChunk = 16 / kCodedBlocks;  // 16 accumulators
inline constexpr std::size_t kCodedUnitBytes = 192;
inline constexpr std::uint8_t kExceptionCode = 15;

// Byte of element e of vector v (0 or 1) in a unit's 64 bytes.
constexpr int coded_position(int v, int e) { return 16 * (e / 8) + 8 * v + e % 8; }

// The coded weights of a convolution's groups.
class CodedConv1dWeights {
 public:
  // `units` per group: input pairs x taps.
  void resize(std::size_t groups, std::size_t units) {
    units_per_group_ = units;
    units_.resize(groups * units * kCodedUnitBytes);
    tables_.resize(groups * 64);
    exception_starts_.assign(groups + 1, 0);
  }

  // Codes group g from its plain bf16 vectors (units x 4 x 32 values); returns its exception
  // bytes, for set_exceptions() once every group is coded (groups may be coded in parallel).
  std::vector<std::uint8_t> code_group(std::size_t g, const std::uint16_t* plain) {
    const std::array<std::uint8_t, 16> table = frequent_high_bytes(plain, units_per_group_ * kCodedBlocks * 32);
    std::array<std::uint8_t, 256> code;
    code.fill(kExceptionCode);
    for (std::uint8_t c = 0; c < kExceptionCode; ++c) code[table[c]] = c;
    for (int i = 0; i < 64; ++i) tables_[g * 64 + std::size_t(i)] = table[std::size_t(i % 16)];  // for vpermb
    std::vector<std::uint8_t> exceptions;
    for (std::size_t u = 0; u < units_per_group_; ++u) {
      code_unit(plain + u * kCodedBlocks * 32, code, units_.data() + (g * units_per_group_ + u) * kCodedUnitBytes,
                exceptions);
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

  const std::uint8_t* units(std::size_t g) const { return units_.data() + g * units_per_group_ * kCodedUnitBytes; }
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
  static void code_unit(const std::uint16_t* w, const std::array<std::uint8_t, 256>& code, std::uint8_t* unit,
                        std::vector<std::uint8_t>& exceptions) {
    std::array<std::uint8_t, 128> high, codes;  // by byte of the unit's low bytes
    for (int vector = 0; vector < kCodedBlocks; ++vector) {
      for (int e = 0; e < 32; ++e) {
        const std::uint16_t bits = w[vector * 32 + e];
        const std::size_t at = std::size_t(vector / 2 * 64 + coded_position(vector % 2, e));
        unit[at] = std::uint8_t(bits & 0xff);
        high[at] = std::uint8_t(bits >> 8);
        codes[at] = code[high[at]];
      }
    }
    for (std::size_t at = 0; at < 64; ++at) unit[128 + at] = std::uint8_t(codes[at] | codes[64 + at] << 4);
    for (std::size_t at = 0; at < 128; ++at) {
      if (codes[at] == kExceptionCode) exceptions.push_back(high[at]);
    }
  }

  std::size_t units_per_group_ = 0;
  AlignedBuffer<std::uint8_t> units_;
  AlignedBuffer<std::uint8_t> tables_;  // per group its 16 bytes, 4 times over
  std::vector<std::size_t> exception_starts_;
  AlignedBuffer<std::uint8_t> exceptions_;
};

// A coded group's 4 blocks x Chunk outputs (the DotMicrokernel's contract, with the weights as
// units, the group's table and its exception stream).
using CodedMicrokernel = void (*)(const std::uint8_t* units, const std::uint8_t* table,
                                  const std::uint8_t* exceptions, const std::uint32_t* x, std::size_t in_pairs,
                                  std::size_t x_stride, float* out);

#if defined(REMAPDP_X86)

// One unit's 4 vectors, from its low bytes and the table's high bytes, exceptions merged in.
REMAPDP_TARGET_AVX512_BF16_VBMI REMAPDP_CONV1D_INLINE void decode_unit(const std::uint8_t* unit, __m512i table,
                                                                       __m512i exception_mark,
                                                                       const std::uint8_t*& exceptions,
                                                                       __m512bh* w) {
  const __m512i low01 = _mm512_loadu_si512(unit), low23 = _mm512_loadu_si512(unit + 64);
  const __m512i codes = _mm512_loadu_si512(unit + 128);
  // vpermb reads 6 index bits and the table repeats every 16 bytes, so neither nibble needs masking
  // (the maskz form: GCC 12 warns about the undefined source operand of the unmasked one).
  constexpr __mmask64 kAll = ~__mmask64{0};
  __m512i high01 = _mm512_maskz_permutexvar_epi8(kAll, codes, table);
  __m512i high23 = _mm512_maskz_permutexvar_epi8(kAll, _mm512_srli_epi16(codes, 4), table);
  const __mmask64 marked01 = _mm512_cmpeq_epi8_mask(high01, exception_mark);
  const __mmask64 marked23 = _mm512_cmpeq_epi8_mask(high23, exception_mark);
  if (__builtin_expect((marked01 | marked23) != 0, 0)) {
    // The register form: the memory form of vpexpandb made a unit with exceptions 3x slower on Zen 5.
    high01 = _mm512_mask_expand_epi8(high01, marked01, _mm512_loadu_si512(exceptions));
    exceptions += __builtin_popcountll(marked01);
    high23 = _mm512_mask_expand_epi8(high23, marked23, _mm512_loadu_si512(exceptions));
    exceptions += __builtin_popcountll(marked23);
  }
  w[0] = reinterpret_cast<__m512bh>(_mm512_unpacklo_epi8(low01, high01));
  w[1] = reinterpret_cast<__m512bh>(_mm512_unpackhi_epi8(low01, high01));
  w[2] = reinterpret_cast<__m512bh>(_mm512_unpacklo_epi8(low23, high23));
  w[3] = reinterpret_cast<__m512bh>(_mm512_unpackhi_epi8(low23, high23));
}

template <typename Taps, int Chunk, int K, int... Cs>
REMAPDP_TARGET_AVX512_BF16_VBMI REMAPDP_CONV1D_INLINE void tap_coded(__m512* acc, const std::uint8_t* units,
                                                                     __m512i table, __m512i exception_mark,
                                                                     const std::uint8_t*& exceptions,
                                                                     const std::uint32_t* x,
                                                                     std::integer_sequence<int, Cs...>) {
  const std::uint8_t* unit = units + K * kCodedUnitBytes;
  // The plain layout's distance: 6 and 8 KiB were no faster in a whole call (docs/benchmarks.md).
  for (std::size_t line = 0; line < kCodedUnitBytes; line += 64) prefetch_ahead(unit + line);
  __m512bh wk[kCodedBlocks];
  decode_unit(unit, table, exception_mark, exceptions, wk);
  (position_dot<Chunk, input_of<Taps, Chunk>(Cs, K), Cs>(acc, wk, x, std::make_integer_sequence<int, kCodedBlocks>()),
   ...);
}

template <typename Taps, int Chunk, int... Ks>
REMAPDP_TARGET_AVX512_BF16_VBMI REMAPDP_CONV1D_INLINE void channels_coded(
    __m512* acc, const std::uint8_t* units, __m512i table, __m512i exception_mark, const std::uint8_t* exceptions,
    const std::uint32_t* x, std::size_t in_pairs, std::size_t x_stride, std::integer_sequence<int, Ks...>) {
  for (std::size_t j = 0; j < in_pairs; ++j, units += sizeof...(Ks) * kCodedUnitBytes, x += x_stride) {
    (tap_coded<Taps, Chunk, Ks>(acc, units, table, exception_mark, exceptions, x,
                                std::make_integer_sequence<int, Chunk>()),
     ...);
  }
}

template <typename Taps, int Chunk>
REMAPDP_TARGET_AVX512_BF16_VBMI void microkernel_avx512_coded(const std::uint8_t* units, const std::uint8_t* table,
                                                              const std::uint8_t* exceptions, const std::uint32_t* x,
                                                              std::size_t in_pairs, std::size_t x_stride,
                                                              float* out) {
  static_assert(kCodedBlocks * Chunk <= 16, "16 accumulators at most");
  __m512 acc[kCodedBlocks * Chunk];
  for (int c = 0; c < kCodedBlocks * Chunk; ++c) acc[c] = _mm512_setzero_ps();
  const __m512i table_bytes = _mm512_loadu_si512(table);
  const __m512i exception_mark = _mm512_set1_epi8(char(table[kExceptionCode]));
  channels_coded<Taps, Chunk>(acc, units, table_bytes, exception_mark, exceptions, x, in_pairs, x_stride,
                              std::make_integer_sequence<int, Taps::kTaps>());
  for (int c = 0; c < kCodedBlocks * Chunk; ++c) _mm512_storeu_ps(out + c * kLanes, acc[c]);
}

#endif  // REMAPDP_X86

}  // namespace remapdp::nn::conv1d_detail
