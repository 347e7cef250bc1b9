#include "core/util/warm_blocks.h"

#include <chrono>
#include <cstring>
#include <thread>

#include <gtest/gtest.h>

namespace rad {
namespace {

// Waits (up to a minute: the thread runs at idle priority, and CI's cores may be busy) until
// `blocks` has `n` blocks ready.
bool WaitReady(const WarmBlocks& blocks, int n) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::minutes(1);
  while (blocks.ready() != n) {
    if (std::chrono::steady_clock::now() > until) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return true;
}

constexpr size_t kBytes = size_t{2} << 20;

TEST(WarmBlocks, TouchesAheadOnlyAsFarAsAsked) {
  WarmBlocks blocks(kBytes, 0);
  EXPECT_EQ(blocks.block_bytes(), kBytes);
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_EQ(blocks.ready(), 0);  // none asked for
  blocks.SetAhead(2);
  ASSERT_TRUE(WaitReady(blocks, 2));
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_EQ(blocks.ready(), 2);  // not more
  // A warm block, whole and writable; the thread touches another in its place.
  WarmBlocks::Block b = blocks.Take();
  ASSERT_NE(b, nullptr);
  std::memset(b.get(), 0xab, kBytes);
  EXPECT_EQ(blocks.taken_warm(), 1);
  EXPECT_EQ(blocks.taken_cold(), 0);
  ASSERT_TRUE(WaitReady(blocks, 2));
  // Told 0, it frees those waiting; Take then allocates (cold), never waits.
  blocks.SetAhead(0);
  EXPECT_EQ(blocks.ready(), 0);
  WarmBlocks::Block c = blocks.Take();
  ASSERT_NE(c, nullptr);
  std::memset(c.get(), 0xcd, kBytes);
  EXPECT_EQ(blocks.taken_warm(), 1);
  EXPECT_EQ(blocks.taken_cold(), 1);
  EXPECT_NE(b.get(), c.get());
  blocks.SetAhead(3);  // destroyed while touching: the thread drops the block in hand and ends
}

}  // namespace
}  // namespace rad
