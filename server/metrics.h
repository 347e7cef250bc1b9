// rad-server's counters and their Prometheus text exposition (version 0.0.4; the metrics are
// listed in docs/service.md). Counters are atomics bumped by the worker registry and the
// planner; the job-duration histogram has its own lock. Thread-safe.
#pragma once

#include <atomic>
#include <cstdint>
#include <map>
#include <mutex>
#include <string>

#include "server/job_store.h"

namespace rad {

struct ServiceCounters {
  std::atomic<int64_t> leased{0}, completed{0}, failed{0}, retried{0}, handed_back{0}, expired{0},
      released{0}, hemicubes{0}, rays{0}, rejected{0};
};

// Submission-to-end time of finished jobs, by final state.
class JobDurations {
 public:
  static constexpr int kBuckets = 10;
  // Upper bounds of the buckets, seconds (the last one is +Inf).
  static constexpr double kBounds[kBuckets] = {1, 5, 15, 60, 300, 900, 3600, 14400, 86400, 1e300};
  void Observe(const std::string& state, double seconds);
  void AppendText(std::string* out) const;

 private:
  struct Histogram {
    int64_t buckets[kBuckets] = {};  // cumulative counts per upper bound
    int64_t count = 0;
    double sum = 0;
  };
  mutable std::mutex mu_;
  std::map<std::string, Histogram> by_state_;
};

struct MetricsInputs {
  JobStore* store = nullptr;
  int bakers = 0, tracers = 0;  // connected workers
  const ServiceCounters* counters = nullptr;
  const JobDurations* durations = nullptr;
};
std::string MetricsText(const MetricsInputs& in);

}  // namespace rad
