#include "core/util/warm_blocks.h"

#include <sys/mman.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <pthread.h>
#include <sched.h>

namespace rad {
namespace {

// Lowest priority for the calling thread: SCHED_IDLE (runs only on an otherwise idle core),
// else nice 19.
void LowerThisThread() {
  sched_param p{};
  if (pthread_setschedparam(pthread_self(), SCHED_IDLE, &p) == 0) return;
  setpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)), 19);
}

// Every page of [p, p + bytes) written once. Not madvise(MADV_POPULATE_WRITE): with it the
// captures of `rad-bench bake-transport` ran 5% (N = 64) and 9% (N = 32) slower than with
// this loop, likely because it holds the process's mmap lock for the whole block, and at idle
// priority the thread is preempted while holding it, so the other threads' mmap and munmap
// (llvmpipe's, the allocator's) wait for it; a page fault locks only its own mapping.
void Touch(std::byte* p, size_t bytes) {
  const size_t page = static_cast<size_t>(sysconf(_SC_PAGESIZE));
  for (size_t i = 0; i < bytes; i += page) reinterpret_cast<volatile std::byte*>(p)[i] = {};
}

}  // namespace

WarmBlocks::WarmBlocks(size_t block_bytes, int ahead)
    : block_bytes_(block_bytes), ahead_(ahead > 0 ? ahead : 0) {
  thread_ = std::thread([this] { Run(); });
}

WarmBlocks::~WarmBlocks() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  wake_.notify_all();
  thread_.join();
}

void WarmBlocks::Run() {
  LowerThisThread();
  std::unique_lock<std::mutex> lock(mu_);
  for (;;) {
    wake_.wait(lock, [this] { return stop_ || static_cast<int>(ready_.size()) < ahead_; });
    if (stop_) return;
    lock.unlock();
    Block b = AllocateLarge(block_bytes_);
    Touch(b.get(), block_bytes_);
    lock.lock();
    if (static_cast<int>(ready_.size()) < ahead_) ready_.push_back(std::move(b));
  }
}

WarmBlocks::Block WarmBlocks::Take() {
  {
    // try_lock: the thread holds the lock only to hand a block over, but at idle priority it
    // may be preempted there; a cold block beats waiting for it.
    std::unique_lock<std::mutex> lock(mu_, std::try_to_lock);
    if (lock.owns_lock() && !ready_.empty()) {
      Block b = std::move(ready_.back());
      ready_.pop_back();
      ++warm_;
      lock.unlock();
      wake_.notify_one();
      return b;
    }
  }
  ++cold_;
  return AllocateLarge(block_bytes_);
}

void WarmBlocks::SetAhead(int ahead) {
  std::vector<Block> drop;
  {
    std::lock_guard<std::mutex> lock(mu_);
    ahead_ = ahead > 0 ? ahead : 0;
    while (static_cast<int>(ready_.size()) > ahead_) {
      drop.push_back(std::move(ready_.back()));
      ready_.pop_back();
    }
  }
  wake_.notify_one();
}

int WarmBlocks::ready() const {
  std::lock_guard<std::mutex> lock(mu_);
  return static_cast<int>(ready_.size());
}

}  // namespace rad
