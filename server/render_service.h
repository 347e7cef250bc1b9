// rad-server's state and logic, independent of the RPC layer (server/grpc_services.cc serves
// it): the durable job store and blob store, the planner that turns each job into stages and
// tasks, the registry of connected workers, leases, progress and retention. No GL here: the
// radiosity solve runs here pass by pass, but every hemicube is gathered by a worker
// (TaskGatherer), and every image tile is rendered by a worker.
//
// Job life cycle (docs/service.md):
//   Submit: files validated, the scene loaded and the spec resolved (bad input never queues);
//   analyse: bake key = SHA-256 of the scene's files and the resolved bake settings; a
//     finished bake with that key is reused;
//   bake: the solve's gather lists become "gather" tasks (GatherTask: a range of points),
//     passes one after another; the result (lightmaps, scene.gltf, report.json) becomes blobs;
//   trace: one "trace_tile" task per tile; the image is assembled here;
//   write: image.exr, image.png, report.json become blobs; the job's outputs name them.
// Resume: tasks are pure functions of their payloads and the planner is deterministic, so a
// restarted server replays each unfinished job: the k-th group of tasks it would create is
// found in the store (done tasks keep their results) and only what is missing is computed.
#pragma once

#include <atomic>
#include <condition_variable>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "absl/status/statusor.h"
#include "core/scene_loader.h"
#include "radiosity/v1/job.pb.h"
#include "radiosity/v1/worker.pb.h"
#include "server/blob_store.h"
#include "server/job_store.h"

namespace rad {

struct ServiceOptions {
  std::string data_dir;         // jobs.sqlite, blobs/, jobs/<id>/
  double lease_seconds = 30;    // a lease without Heartbeat lasts this long, > 0
  int max_attempts = 3;         // leases per task before the job fails, >= 1
  int worker_job_failures = 2;  // a worker failing this many tasks of a job stops getting them
  double retention_seconds = 7 * 86400;  // finished jobs and unreferenced blobs, > 0
  int max_running_jobs = 4;    // jobs planned at once (their tasks interleave by priority)
  int max_queued_jobs = 1000;  // Submit beyond it: RESOURCE_EXHAUSTED
  int64_t max_upload_bytes = 8ll << 30;      // one blob
  int64_t max_job_input_bytes = 16ll << 30;  // all files of one job
  SceneLimits limits;                        // confine_to_directory is always set
};

class RenderService {
 public:
  static absl::StatusOr<std::unique_ptr<RenderService>> Create(const ServiceOptions& options);
  ~RenderService();
  RenderService(const RenderService&) = delete;
  RenderService& operator=(const RenderService&) = delete;

  // Resumes unfinished jobs, starts the lease-expiry and retention threads.
  void Start();
  // Stops planners (jobs stay as they are in the store, to resume later) and threads.
  void Shutdown();

  BlobStore* blobs() { return blobs_.get(); }
  JobStore* jobs() { return store_.get(); }
  const ServiceOptions& options() const { return options_; }

  // --- Public job API (JobService) ---
  absl::StatusOr<radiosity::v1::Job> Submit(const radiosity::v1::SubmitJobRequest& req);
  absl::StatusOr<radiosity::v1::Job> GetJob(const std::string& id, bool details = true);
  absl::StatusOr<std::vector<radiosity::v1::Job>> ListJobs(
      const std::set<radiosity::v1::JobState>& states);
  absl::StatusOr<radiosity::v1::Job> Cancel(const std::string& id);
  // A number that changes whenever any job's state or progress changes, and a wait for the
  // next change (or the timeout).
  uint64_t Version() const { return version_.load(); }
  void WaitForChange(uint64_t seen, double timeout_seconds);
  std::vector<radiosity::v1::WorkerInfo> Workers();

  // --- Worker API (WorkerService) ---
  absl::StatusOr<std::string> Connect(const radiosity::v1::ConnectRequest& req);
  void Disconnect(const std::string& worker_id);
  absl::StatusOr<std::vector<radiosity::v1::Task>> Lease(const std::string& worker_id,
                                                         int max_tasks);
  absl::StatusOr<int> Heartbeat(const std::string& worker_id);
  absl::StatusOr<std::vector<bool>> Complete(const std::string& worker_id,
                                             const std::vector<JobStore::Completion>& done);
  absl::Status Fail(const std::string& worker_id, const std::string& job_id, int64_t task_id,
                    const std::string& reason, bool handed_back);

  // Work listeners: called (from any thread, without locks of the caller held) whenever
  // tasks become available (added, returned to the queue), so idle workers can be nudged.
  int AddWorkListener(std::function<void()> f);
  void RemoveWorkListener(int id);

  // Prometheus text exposition (version 0.0.4) of the service's state and counters
  // (docs/service.md lists the metrics).
  std::string MetricsText();

  // Test and benchmark hook: creates a running job of `n` noop tasks (rad-bench dispatch).
  absl::StatusOr<std::string> CreateNoopJob(int n, int priority);
  // Retention now (the background thread runs it every minute). Returns jobs removed.
  int RunRetention();

 private:
  struct WorkerEntry {
    radiosity::v1::ConnectRequest caps;
    double connected_at = 0;
    int64_t completed = 0;
    int leased = 0;                       // tasks held (as of the last lease / heartbeat)
    std::map<std::string, int> failures;  // per job
  };
  struct JobProgress {
    radiosity::v1::Progress progress;
    bool bake_cached = false;
  };
  class TaskGatherer;
  friend class TaskGatherer;

  explicit RenderService(const ServiceOptions& o) : options_(o) {}
  void Notify();
  void NotifyWork();
  void SchedulePlanners();
  void RunPlanner(const std::string& job_id);
  absl::Status PlanJob(const std::string& job_id);
  // Adds the group of tasks that starts at *cursor (or finds it, replaying), waits until all
  // are done and returns their results in order. `on_progress(done, total)` while waiting.
  absl::StatusOr<std::vector<std::string>> RunTaskGroup(
      const std::string& job_id, int64_t* cursor, const std::string& kind,
      const std::vector<std::string>& payloads,
      const std::function<void(int64_t, int64_t)>& on_progress);
  void UpdateProgress(const std::string& job_id,
                      const std::function<void(radiosity::v1::Progress*)>& f);
  radiosity::v1::Job ToJob(const JobRecord& r, bool details);
  absl::StatusOr<std::string> MaterializeInputs(const radiosity::v1::SubmitJobRequest& req,
                                                const std::string& dir);
  std::string JobDir(const std::string& job_id) const;
  void BackgroundLoop();

  ServiceOptions options_;
  std::unique_ptr<JobStore> store_;
  std::unique_ptr<BlobStore> blobs_;

  std::mutex mu_;  // guards everything below
  std::condition_variable changed_;
  std::atomic<uint64_t> version_{0};
  std::atomic<bool> stopping_{false};
  std::map<std::string, WorkerEntry> workers_;
  std::map<std::string, JobProgress> progress_;
  std::map<std::string, std::thread> planners_;  // running
  std::vector<std::thread> finished_planners_;   // to join
  std::set<std::string> pending_;                // unfinished jobs waiting for a planner
  std::atomic<bool> reschedule_{false};          // a planner ended: start the next
  std::map<std::string, std::string> pinned_;    // job -> GL renderer of its bake
  std::map<std::string, std::map<std::string, double>> job_workers_;  // job -> worker -> last lease
  std::thread background_;
  uint64_t next_worker_ = 0;
  // Counters since start (metrics).
  std::atomic<int64_t> leased_{0}, completed_{0}, failed_{0}, retried_{0}, handed_back_{0},
      expired_{0}, released_{0}, hemicubes_{0}, rays_{0};
  static constexpr int kDurationBuckets = 10;
  struct DurationHistogram {
    int64_t buckets[kDurationBuckets] = {};  // cumulative counts per upper bound
    int64_t count = 0;
    double sum = 0;
  };
  std::map<std::string, DurationHistogram> durations_;  // by final state; guarded by mu_
  void ObserveJobEnd(const std::string& job_id);
  std::mutex listeners_mu_;
  std::map<int, std::function<void()>> listeners_;
  int next_listener_ = 0;
  std::mutex lease_mu_;  // serialises Lease with the pinning of a job's GL renderer
};

}  // namespace rad
