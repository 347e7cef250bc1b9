// The workers connected to rad-server: their sessions (Connect .. Disconnect), the leases they
// take and renew, results and failures they report, the GL renderer each job's bake is pinned
// to, and the listeners nudged when tasks become available. Durable lease state lives in the
// JobStore; this holds what lasts only as long as a session. Thread-safe.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <mutex>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "radiosity/v1/worker.pb.h"
#include "rpc/auth.h"
#include "server/job_progress.h"
#include "server/job_store.h"
#include "server/metrics.h"

namespace rad {

class WorkerRegistry {
 public:
  struct Options {
    double lease_seconds = 30;    // a lease without Heartbeat lasts this long
    int worker_job_failures = 2;  // a worker failing this many tasks of a job stops getting them
    std::string version = BuildVersion();  // what ConnectRequest.version must be
  };
  WorkerRegistry(JobStore* store, JobProgressBoard* board, ServiceCounters* counters,
                 Options options)
      : store_(store), board_(board), counters_(counters), options_(options) {}

  // Sessions (WorkerService.Connect): a new id and its secret (ConnectResponse.session), or
  // INVALID_ARGUMENT naming the field, FAILED_PRECONDITION for another build's worker.
  struct Session {
    std::string id, secret;
  };
  absl::StatusOr<Session> Connect(const radiosity::v1::ConnectRequest& req);
  // OK when `secret` is the session's: NOT_FOUND for a worker that is not connected,
  // PERMISSION_DENIED for another secret (the WorkerService checks it before every call).
  absl::Status CheckSession(const std::string& worker_id, const std::string& secret) const;
  // The session ended: its leases go back to the queue at once.
  void Disconnect(const std::string& worker_id);
  // The server is stopping: no more leases, and the sessions that end from now on give their
  // tasks back without using an attempt (a graceful restart costs no task anything).
  void BeginShutdown() { stopping_ = true; }

  // At most this many tasks a lease (a larger max_tasks is clamped to it).
  static constexpr int kMaxLeaseTasks = 256;
  // NOT_FOUND for a worker that is not connected (every call below).
  absl::StatusOr<std::vector<radiosity::v1::Task>> Lease(const std::string& worker_id,
                                                         int max_tasks);
  absl::StatusOr<int> Heartbeat(const std::string& worker_id);
  // Records results (JobStore::CompleteBatch) after checking each against its task
  // (CheckResult): a result that fails is the worker's failed attempt (Fail) and not accepted.
  absl::StatusOr<std::vector<bool>> Complete(const std::string& worker_id,
                                             const std::vector<JobStore::Completion>& done);
  absl::Status Fail(const std::string& worker_id, const std::string& job_id, int64_t task_id,
                    const std::string& reason, bool handed_back);

  std::vector<radiosity::v1::WorkerInfo> Workers() const;
  int Count(radiosity::v1::WorkerKind kind) const;
  // Workers that leased a task of the job in the last 10 seconds (their ids, in id order).
  std::vector<std::string> ActiveOn(const std::string& job_id) const;

  // Jobs whose bake is pinned to a GL renderer that no connected baker has: (job, renderer).
  std::vector<std::pair<std::string, std::string>> UnservedPins() const;

  // A job's bake pinned to a GL renderer by an earlier server run (resume).
  void RestorePin(const std::string& job_id, const std::string& gl_renderer);
  // The job ended: drop its pin and its worker list.
  void ForgetJob(const std::string& job_id);

  // Work listeners: called (from any thread, without the caller's locks held) whenever tasks
  // become available (added, returned to the queue), so idle workers can be nudged.
  int AddWorkListener(std::function<void()> f);
  void RemoveWorkListener(int id);
  void NotifyWork();

 private:
  // A completion's result checked against its task (rpc/task_codec.h): OK for tasks not
  // leased to the worker any more (CompleteBatch ignores those) and for noop tasks.
  absl::Status CheckResult(const JobStore::Completion& c);
  struct Entry {
    radiosity::v1::ConnectRequest caps;
    std::string secret;
    double connected_at = 0;
    int64_t completed = 0;
    int leased = 0;                       // tasks held (as of the last lease / heartbeat)
    std::map<std::string, int> failures;  // per job
  };
  // The jobs worker `w` is not offered: those it failed worker_job_failures tasks of, and for
  // a baker those pinned to another GL renderer. mu_ held.
  std::vector<std::string> SkippedJobs(const Entry& w) const;
  // The renderer the job's bake is pinned to, pinning it to `renderer` if it has none yet.
  absl::StatusOr<std::string> PinFor(const std::string& job_id, const std::string& renderer);

  JobStore* store_;
  JobProgressBoard* board_;
  ServiceCounters* counters_;
  Options options_;

  std::atomic<bool> stopping_{false};
  mutable std::mutex mu_;  // guards the maps below
  std::map<std::string, Entry> workers_;
  std::map<std::string, std::string> pinned_;                         // job -> GL renderer
  std::map<std::string, std::map<std::string, double>> job_workers_;  // job -> worker -> last lease
  uint64_t next_worker_ = 0;
  std::mutex lease_mu_;  // serialises Lease with the pinning of a job's GL renderer

  std::mutex listeners_mu_;
  std::map<int, std::function<void()>> listeners_;
  int next_listener_ = 0;
};

}  // namespace rad
