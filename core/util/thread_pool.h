// A fixed set of threads that work through jobs in the order they were submitted. A job is n
// items f(i, thread), taken in order by whichever thread is free: the items of the next job
// start while the last ones of the job before still run (no barrier between jobs, no thread
// started per job). `thread` (0 .. threads() - 1) names the pool thread running the item, for
// per-thread scratch state.
#pragma once

#include <condition_variable>
#include <cstddef>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

namespace rad {

class ThreadPool {
 public:
  using Item = std::function<void(size_t i, int thread)>;
  explicit ThreadPool(int threads);  // at least 1
  ~ThreadPool();                     // finishes the jobs submitted, then stops the threads
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  int threads() const { return static_cast<int>(threads_.size()); }
  // Queues a job of `n` items; `done` (if any) runs once, on the pool thread that completes
  // the last item, after every item has returned. n = 0 runs `done` on the calling thread.
  // Thread-safe; may be called from an item or a `done`.
  void Submit(size_t n, Item f, std::function<void()> done = {});
  // Submit and wait until the job is done. Not from a pool thread (it would wait on itself).
  void Run(size_t n, const Item& f);

 private:
  struct Job {
    size_t n = 0, next = 0;  // items, the next to take (guarded by mu_)
    size_t finished = 0;     // guarded by mu_
    Item f;
    std::function<void()> done;
  };
  void Work(int thread);

  std::mutex mu_;
  std::condition_variable wake_;
  std::deque<std::shared_ptr<Job>> queue_;  // jobs with items not yet taken
  bool stop_ = false;
  std::vector<std::thread> threads_;
};

}  // namespace rad
