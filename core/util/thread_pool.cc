#include "core/util/thread_pool.h"

#include <algorithm>

#include "core/util/check.h"

namespace rad {

ThreadPool::ThreadPool(int threads) {
  for (int t = 0; t < std::max(1, threads); ++t) threads_.emplace_back([this, t] { Work(t); });
}

ThreadPool::~ThreadPool() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  wake_.notify_all();
  for (std::thread& t : threads_) t.join();
}

void ThreadPool::Submit(size_t n, Item f, std::function<void()> done) {
  if (n == 0) {
    if (done) done();
    return;
  }
  auto job = std::make_shared<Job>();
  job->n = n;
  job->f = std::move(f);
  job->done = std::move(done);
  {
    std::lock_guard<std::mutex> lock(mu_);
    queue_.push_back(std::move(job));
  }
  wake_.notify_all();
}

void ThreadPool::Run(size_t n, const Item& f) {
  for (const std::thread& t : threads_) RAD_CHECK(t.get_id() != std::this_thread::get_id());
  std::mutex m;
  std::condition_variable cv;
  bool finished = false;
  Submit(n, f, [&] {
    std::lock_guard<std::mutex> lock(m);
    finished = true;
    cv.notify_one();
  });
  std::unique_lock<std::mutex> lock(m);
  cv.wait(lock, [&] { return finished; });
}

void ThreadPool::Work(int thread) {
  std::unique_lock<std::mutex> lock(mu_);
  for (;;) {
    wake_.wait(lock, [this] { return stop_ || !queue_.empty(); });
    if (queue_.empty()) return;  // stop_, every job handed out
    std::shared_ptr<Job> job = queue_.front();
    const size_t i = job->next++;
    if (job->next == job->n) queue_.pop_front();
    lock.unlock();
    job->f(i, thread);
    lock.lock();
    if (++job->finished == job->n && job->done) {
      lock.unlock();
      job->done();
      lock.lock();
    }
  }
}

}  // namespace rad
