// Durable job and task state for rad-server: SQLite in WAL mode with synchronous=FULL, so a
// call that returned OK survives a SIGKILL of the server (and a power cut). Tasks are the
// unit of work handed to workers: queued -> leased (owner, deadline, attempt) -> done, or
// back to queued when a lease expires, its worker goes away or fails it, up to a retry
// limit, after which the task and its job fail. Leasing picks tasks by job priority (higher
// first), then submission order, then task order; several tasks per call share one
// transaction (batched for throughput). A result for a task that is no longer leased to the
// caller (done already, re-leased after expiry) is ignored, so retries are harmless.
// No gRPC here. Thread-safe (one connection behind a mutex).
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "absl/status/statusor.h"

struct sqlite3;

namespace rad {

enum class JobState { kQueued, kRunning, kSucceeded, kFailed, kCancelled };
enum class TaskState { kQueued, kLeased, kDone, kFailed, kCancelled };
const char* JobStateName(JobState s);
const char* TaskStateName(TaskState s);
// Succeeded, failed or cancelled: the job will not change any more.
inline bool IsTerminal(JobState s) { return s != JobState::kQueued && s != JobState::kRunning; }

struct JobRecord {
  std::string id;
  int priority = 0;
  int64_t seq = 0;  // submission order
  JobState state = JobState::kQueued;
  std::string spec;  // opaque to the store (the serialized JobSpec and scene digests)
  std::string error;
  int64_t tasks_total = 0, tasks_done = 0;
  std::string meta;         // opaque to the store: the planner's durable notes (JSON)
  std::string bake_key;     // the bake-cache key (scene digests + bake settings); may be empty
  std::string gl_renderer;  // the GL renderer the job's bake is pinned to; empty until pinned
  double submitted_unix = 0, finished_unix = 0;  // wall clock, seconds; 0 = not yet
};

struct TaskRecord {
  std::string job_id;
  int64_t task_id = 0;
  std::string kind;     // "gather", "trace_tile" or the test-only "noop" (server/task_kinds.h)
  std::string payload;  // opaque: what the worker needs
  TaskState state = TaskState::kQueued;
  int attempt = 0;  // leases handed out so far
  std::string lease_owner;
  double lease_deadline = 0;  // seconds, the caller's clock
  std::string result;
  std::string done_by;  // the worker whose completion was recorded
  std::string prefer;   // the worker this task waits for (affinity); empty: any
};

class JobStore {
 public:
  struct Options {
    int max_attempts = 3;  // leases per task before the task (and its job) fail
    // A lease ends this long after it began, heartbeats or not (a hung GL call); seconds.
    double task_deadline_seconds = 1800;
  };
  static absl::StatusOr<std::unique_ptr<JobStore>> Open(const std::string& path, Options o);
  static absl::StatusOr<std::unique_ptr<JobStore>> Open(const std::string& path) {
    return Open(path, Options{});
  }
  ~JobStore();
  JobStore(const JobStore&) = delete;
  JobStore& operator=(const JobStore&) = delete;

  absl::StatusOr<JobRecord> CreateJob(int priority, const std::string& spec,
                                      const std::string& bake_key = "");
  // Appends tasks (ids continue after the job's last) in one transaction. prefer[i] (where
  // given and not empty): task i is offered only to that worker until prefer_until (the
  // Lease clock) or until the worker goes away (ReleaseWorker); affinity, never correctness.
  absl::Status AddTasks(const std::string& job_id,
                        const std::vector<std::pair<std::string, std::string>>& kind_payload,
                        const std::vector<std::string>& prefer = {}, double prefer_until = 0);
  // Up to max_tasks queued tasks of running or queued jobs, leased to `worker` until
  // now + lease_seconds; within a job, the tasks preferred for `worker` first, and none
  // preferred for another worker before its prefer_until. Jobs in `skip_jobs` are not offered (a
  // worker that keeps failing them).
  absl::StatusOr<std::vector<TaskRecord>> Lease(const std::string& worker, int max_tasks,
                                                double now, double lease_seconds,
                                                const std::vector<std::string>& skip_jobs = {},
                                                const std::vector<std::string>& kinds = {});
  // Extends the worker's leases to now + lease_seconds, never past leased_at + the task
  // deadline (a lease past it is not renewed); returns how many it still holds.
  absl::StatusOr<int> Renew(const std::string& worker, double now, double lease_seconds);
  // true: recorded; false: ignored (not leased to this worker any more, or already done).
  // Jobs do not end by themselves (the planner may add the next stage's tasks): SetJobState.
  absl::StatusOr<bool> Complete(const std::string& job_id, int64_t task_id,
                                const std::string& worker, const std::string& result);
  // Several completions in one transaction (one fsync): what the RPC layer uses to keep
  // thousands of dispatches per second durable. Same rules per entry as Complete.
  struct Completion {
    std::string job_id;
    int64_t task_id = 0;
    std::string worker;
    std::string result;
  };
  absl::StatusOr<std::vector<bool>> CompleteBatch(const std::vector<Completion>& batch);
  // The worker gives the task back with a reason: queued again, or failed (with its job)
  // once max_attempts leases were used. Returns the task's new state. `count_attempt` false:
  // a hand-back (worker shutting down): queued again and the lease does not count.
  absl::StatusOr<TaskState> Fail(const std::string& job_id, int64_t task_id,
                                 const std::string& worker, const std::string& reason,
                                 bool count_attempt = true);
  // Leases past their deadline / of a worker that went away go back to the queue (or fail
  // when their attempts are used up). Returns how many.
  absl::StatusOr<int> ExpireLeases(double now);
  // `count_attempt` false: the leases go back as if never handed out (the server itself is
  // stopping, not the worker failing).
  absl::StatusOr<int> ReleaseWorker(const std::string& worker, bool count_attempt = true);
  // Cancels a job: its unfinished tasks are cancelled. NOT_FOUND for an unknown id;
  // FAILED_PRECONDITION if it already ended.
  absl::Status Cancel(const std::string& job_id);

  // Fails a job that has not ended (its unfinished tasks are cancelled) with `error`: the
  // server's own limits (job time limit, no worker can serve it). NOT_FOUND for an unknown
  // id; FAILED_PRECONDITION if it already ended.
  absl::Status FailJob(const std::string& job_id, const std::string& error);
  // Tasks of the job of this kind in this state.
  absl::StatusOr<int64_t> CountTasks(const std::string& job_id, const std::string& kind,
                                     TaskState state);

  // The planner's decisions: kRunning, kSucceeded, kFailed (with error). NOT_FOUND for an
  // unknown id; FAILED_PRECONDITION (nothing changed) once the job has ended, so a finishing
  // planner never overwrites a cancel.
  absl::Status SetJobState(const std::string& job_id, JobState state, const std::string& error);

  absl::Status SetJobMeta(const std::string& job_id, const std::string& meta);
  // Pins the job's bake to `renderer` unless it is pinned already; returns the renderer the
  // job is pinned to now.
  absl::StatusOr<std::string> PinRenderer(const std::string& job_id, const std::string& renderer);
  // Every lease goes back to the queue without using an attempt (a restarted server: the
  // workers that held them are gone with their connections). Returns how many.
  absl::StatusOr<int> ReleaseAllLeases();
  // The latest succeeded job with this bake key, or NOT_FOUND.
  absl::StatusOr<JobRecord> FindBakeJob(const std::string& bake_key);
  // Removes a job and its tasks (retention). OK if absent.
  absl::Status DeleteJob(const std::string& job_id);

  absl::StatusOr<JobRecord> GetJob(const std::string& job_id);
  absl::StatusOr<std::vector<JobRecord>> ListJobs();
  // Ids of the queued or running jobs submitted before `unix_time` (the job time limit; one
  // query over the jobs table, none of ListJobs' per-job task counts).
  absl::StatusOr<std::vector<std::string>> UnfinishedJobsSubmittedBefore(double unix_time);
  absl::StatusOr<std::vector<TaskRecord>> Tasks(const std::string& job_id);
  // Tasks first_id .. first_id + count - 1 of a job (those that exist), in id order.
  absl::StatusOr<std::vector<TaskRecord>> TasksRange(const std::string& job_id, int64_t first_id,
                                                     int64_t count);
  // How many tasks the job has in each state (indexed by TaskState).
  absl::StatusOr<std::array<int64_t, 5>> TaskCounts(const std::string& job_id, int64_t first_id = 0,
                                                    int64_t count = int64_t{1} << 62);
  // Tasks of unfinished jobs by (kind, state): queue depth and leases per stage (metrics).
  absl::StatusOr<std::map<std::pair<std::string, TaskState>, int64_t>> TaskTotals();

 private:
  JobStore(sqlite3* db, Options o) : db_(db), options_(o) {}
  absl::Status Exec(const std::string& sql);
  // Cancel and FailJob: the job (unless it ended) and its unfinished tasks, in one transaction.
  absl::Status EndJob(const std::string& job_id, JobState state, const std::string& error);
  absl::Status FailOrRequeueLocked(const std::string& job_id, int64_t task_id, int attempt,
                                   const std::string& reason, TaskState* out);
  std::mutex mu_;
  sqlite3* db_;
  Options options_;
};

}  // namespace rad
