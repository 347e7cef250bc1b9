// Large blocks of memory whose pages are touched ahead of use, by a background thread that
// runs only while a core would otherwise idle.
//
// Why: the first write to a fresh page costs far more than writing it again, above all in a
// virtual machine whose host backs guest memory on first touch (measured on the 2-core
// development VM: 0.6-0.7 GB/s for fresh 2 MiB pages, ~19 GB/s once backed). A bake that
// keeps hundreds of MB of transport rows paid that inside the capture, on the cores that build
// rows, and two threads filling the same fresh huge page wait for each other. Touching the
// next blocks in idle time (SCHED_IDLE; nice 19 where that is refused) moves the cost off the
// critical path where the machine has idle time, and next to nothing where it has none (an
// idle-priority thread gets a sliver of a busy core): Take never waits for the thread, it
// allocates a cold block itself when no warm one is ready.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "core/util/sysinfo.h"

namespace rad {

class WarmBlocks {
 public:
  using Block = std::unique_ptr<std::byte[], FreeDeleter>;

  // Blocks of `block_bytes` (AllocateLarge), at most `ahead` of them touched and waiting (0:
  // none until SetAhead).
  WarmBlocks(size_t block_bytes, int ahead);
  ~WarmBlocks();  // stops the thread; blocks never taken are freed
  WarmBlocks(const WarmBlocks&) = delete;
  WarmBlocks& operator=(const WarmBlocks&) = delete;

  size_t block_bytes() const { return block_bytes_; }
  // A block of block_bytes(): a touched one if one is ready, else a fresh one. Never waits
  // on the background thread.
  Block Take();
  // At most `ahead` blocks touched in advance from now on (0: none; those waiting are
  // freed). For a caller that knows how much more it will need.
  void SetAhead(int ahead);

  // Blocks touched and waiting now; blocks handed out warm / cold so far (tests, statistics).
  int ready() const;
  int64_t taken_warm() const { return warm_; }
  int64_t taken_cold() const { return cold_; }

 private:
  void Run();

  const size_t block_bytes_;
  mutable std::mutex mu_;
  std::condition_variable wake_;
  std::vector<Block> ready_;  // guarded by mu_
  int ahead_ = 0;             // guarded by mu_
  bool stop_ = false;         // guarded by mu_
  std::atomic<int64_t> warm_{0}, cold_{0};
  std::thread thread_;
};

}  // namespace rad
