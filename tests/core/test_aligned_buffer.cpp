// AlignedBuffer: cache-line alignment always, huge-page alignment for buffers of half a huge page
// or more (packed weights), and no reallocation when a workspace shrinks or regrows within capacity
// or a reserve.
#include <gtest/gtest.h>

#include <cstdint>

#include "remapdp/core/aligned_buffer.hpp"

namespace {

using remapdp::AlignedBuffer;

std::uintptr_t address(const void* p) { return reinterpret_cast<std::uintptr_t>(p); }

TEST(AlignedBuffer, SmallBuffersStartOnACacheLine) {
  for (std::size_t count : {1, 3, 17, 1000}) {
    AlignedBuffer<float> b(count);
    EXPECT_EQ(address(b.data()) % remapdp::kCacheLine, 0u) << count;
  }
}

TEST(AlignedBuffer, BuffersOfHalfAHugePageOrMoreStartOnAHugePage) {
  for (std::size_t bytes : {remapdp::kHugePage / 2, remapdp::kHugePage + 4, 3 * remapdp::kHugePage + 100}) {
    AlignedBuffer<std::uint16_t> b(bytes / sizeof(std::uint16_t));
    EXPECT_EQ(address(b.data()) % remapdp::kHugePage, 0u) << bytes;
    b.zero();
    EXPECT_EQ(b[b.size() - 1], 0u);
  }
}

TEST(AlignedBuffer, ShrinkingAndRegrowingWithinCapacityKeepsTheMemory) {
  AlignedBuffer<float> b(5000);
  const float* first = b.data();
  b.resize(10);
  b.resize(5000);
  EXPECT_EQ(b.data(), first);
  EXPECT_EQ(b.size(), 5000u);
}

TEST(AlignedBuffer, ReserveKeepsTheSizeAndLaterGrowthWithinItKeepsTheMemory) {
  AlignedBuffer<double> b(10);
  b.reserve(300000);
  EXPECT_EQ(b.size(), 10u);
  const double* reserved = b.data();
  EXPECT_EQ(address(reserved) % remapdp::kHugePage, 0u);  // 2.4 MB: huge-page aligned
  b.resize(300000);
  EXPECT_EQ(b.data(), reserved);
  b.reserve(20);  // within capacity: nothing changes
  EXPECT_EQ(b.data(), reserved);
  EXPECT_EQ(b.size(), 300000u);
}

}  // namespace
