#include "server/job_progress.h"

#include <chrono>

namespace rad {

void JobProgressBoard::Update(const std::string& job_id, const std::function<void(Entry*)>& f,
                              bool notify) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    f(&jobs_[job_id]);
  }
  if (notify) Notify();
}

std::optional<JobProgressBoard::Entry> JobProgressBoard::Get(const std::string& job_id) const {
  std::lock_guard<std::mutex> lock(mu_);
  auto it = jobs_.find(job_id);
  if (it == jobs_.end()) return std::nullopt;
  return it->second;
}

void JobProgressBoard::Erase(const std::string& job_id) {
  std::lock_guard<std::mutex> lock(mu_);
  jobs_.erase(job_id);
}

void JobProgressBoard::Notify() {
  {
    std::lock_guard<std::mutex> lock(mu_);  // no waiter misses the bump between check and wait
    version_.fetch_add(1);
  }
  changed_.notify_all();
}

void JobProgressBoard::WaitForChange(uint64_t seen, double timeout_seconds) {
  std::unique_lock<std::mutex> lock(mu_);
  changed_.wait_for(lock, std::chrono::duration<double>(timeout_seconds),
                    [&] { return version_.load() != seen || stopping_.load(); });
}

void JobProgressBoard::Stop() {
  stopping_ = true;
  Notify();
}

}  // namespace rad
