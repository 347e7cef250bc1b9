// The live, in-memory view of running jobs (stage, pass, residual, ETA, ...) and the change
// feed that wakes watchers: every progress update or job-state change bumps a version number;
// WatchJob and the planners wait for the next version. Not durable: a restarted server
// rebuilds progress as it replays each job. Thread-safe.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <map>
#include <mutex>
#include <optional>
#include <string>

#include "radiosity/v1/job.pb.h"

namespace rad {

class JobProgressBoard {
 public:
  struct Entry {
    radiosity::v1::Progress progress;
    bool bake_cached = false;
  };

  // Changes the job's progress under the lock, then notifies (unless `notify` is false: for
  // figures that change on every poll, such as the ETA, read with the next real change).
  void Update(const std::string& job_id, const std::function<void(Entry*)>& f, bool notify = true);
  std::optional<Entry> Get(const std::string& job_id) const;
  void Erase(const std::string& job_id);

  // A number that changes whenever any job's state or progress changes, and a wait for the
  // next change (or the timeout, or Stop).
  uint64_t Version() const { return version_.load(); }
  void Notify();
  void WaitForChange(uint64_t seen, double timeout_seconds);
  // Wakes every waiter for good (server shutdown).
  void Stop();
  bool stopping() const { return stopping_.load(); }

 private:
  mutable std::mutex mu_;
  std::condition_variable changed_;
  std::atomic<uint64_t> version_{0};
  std::atomic<bool> stopping_{false};
  std::map<std::string, Entry> jobs_;
};

}  // namespace rad
