// The tasks a worker holds, and the watchdog that enforces --drain-seconds: after the stop
// flag turns true, tasks in hand may run `drain_seconds`; then the watchdog hands them back
// (FailTask with handed_back: the server re-queues them without using an attempt) and ends
// the process with exit status 0, since a running task cannot be interrupted (a GL gather
// runs to its end). While the loop is reporting results the watchdog waits. Thread-safe.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "radiosity/v1/worker.grpc.pb.h"

namespace rad {

class DrainGuard {
 public:
  DrainGuard(double drain_seconds, const std::atomic<bool>* stop);
  // Joins the watchdog (the loop returned: nothing is in hand any more).
  ~DrainGuard();

  // The tasks just leased on the session (`stub`, `worker_id`), being computed.
  void Hold(radiosity::v1::WorkerService::Stub* stub, const std::string& worker_id,
            const std::string& session, std::vector<std::pair<std::string, int64_t>> tasks);
  // The tasks are computed: the loop reports them now (blocks for good if the watchdog
  // already handed them back: the process is ending).
  void BeginReport();
  // Reported (or the session broke): nothing in hand.
  void Release();

 private:
  void Watch();

  const double drain_seconds_;
  const std::atomic<bool>* stop_;
  std::mutex mu_;
  std::condition_variable cv_;
  radiosity::v1::WorkerService::Stub* stub_ = nullptr;  // the session the tasks were leased on
  std::string worker_id_, session_;
  std::vector<std::pair<std::string, int64_t>> tasks_;  // (job, task) being computed
  bool reporting_ = false;    // the loop is reporting them: the watchdog waits
  bool handed_back_ = false;  // the watchdog handed them back: the loop must not report
  bool done_ = false;         // the loop returned
  std::thread watchdog_;
};

// FailTask for one task: it failed here, or (handed_back) this worker is stopping before it
// finished, which re-queues it without using an attempt.
grpc::Status ReportFailure(radiosity::v1::WorkerService::Stub* stub, grpc::ClientContext* ctx,
                           const std::string& worker_id, const std::string& session,
                           const std::string& job_id, int64_t task_id, const std::string& reason,
                           bool handed_back);

}  // namespace rad
