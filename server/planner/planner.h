// The planner: one thread per running job (at most max_running_jobs), each taking its job
// through the stages of server/planner/stage.h; jobs beyond the limit wait, highest priority
// first, then in submission order. A job that fails in a stage is marked FAILED with the
// stage's error; on Stop the jobs stay as they are in the store, to resume later.
// Thread-safe.
#pragma once

#include <atomic>
#include <map>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "server/planner/stage.h"

namespace rad {

class Planner {
 public:
  Planner(StageEnv env, JobDurations* durations, int max_running_jobs)
      : env_(std::move(env)), durations_(durations), max_running_(max_running_jobs) {
    if (env_.transport == nullptr) env_.transport = &transport_;
  }
  ~Planner() { Stop(); }

  // Queues unfinished jobs for planning and starts planners while slots are free (all are
  // queued before any starts, so priorities order them).
  void Enqueue(const std::vector<std::string>& job_ids);
  // Starts planners for waiting jobs while slots are free; joins finished planner threads.
  void Schedule();
  // True (once) after a planner ended since the last call: time to Schedule again.
  bool TakeReschedule() { return reschedule_.exchange(false); }
  // Joins every planner thread (their jobs stop at the next check: env.stopping is set).
  void Stop();

 private:
  void Run(const std::string& job_id);
  absl::Status Plan(const std::string& job_id);

  StageEnv env_;
  TransportHolders transport_;  // env_.transport unless the caller gave one
  JobDurations* durations_;
  int max_running_;
  std::mutex mu_;  // guards the containers below
  std::map<std::string, std::thread> running_;
  std::vector<std::thread> finished_;  // to join
  std::set<std::string> pending_;      // unfinished jobs waiting for a planner
  std::atomic<bool> reschedule_{false};
};

}  // namespace rad
