// rad-server's state and logic, independent of the RPC layer (server/grpc_services.cc serves
// it): a thin facade over the durable stores (server/job_store.h, cas/blob_store.h), the
// registry of connected workers (server/worker_registry.h), the planner that takes each job
// through its stages (server/planner/), live progress (server/job_progress.h), metrics
// (server/metrics.h) and retention (server/retention.h). No GL here: the radiosity solve runs
// here pass by pass, but every hemicube is gathered by a worker, and every image tile is
// rendered by a worker.
//
// Job life cycle (docs/service.md):
//   Submit: files validated, the scene loaded and the spec resolved (bad input never queues);
//   analyse: skip decisions; bake key = SHA-256 of the scene's files and the resolved bake
//     settings; a finished bake with that key is reused;
//   bake: the solve's gather lists become "gather" tasks (GatherTask: a range of points),
//     passes one after another; the result (lightmaps, scene.gltf, report.json) becomes blobs;
//   trace: one "trace_tile" task per tile; the image is assembled here;
//   write: image.exr, image.png, report.json become blobs; the job's outputs name them.
// Resume: see server/planner/stage.h.
// Thread-safe.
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
#include "cas/blob_store.h"
#include "core/scene/scene_loader.h"
#include "radiosity/v1/job.pb.h"
#include "radiosity/v1/worker.pb.h"
#include "server/job_progress.h"
#include "server/job_store.h"
#include "server/metrics.h"
#include "server/planner/planner.h"
#include "server/worker_registry.h"

namespace rad {

struct ServiceOptions {
  std::string data_dir;       // jobs.sqlite, blobs/, jobs/<id>/
  double lease_seconds = 30;  // a lease without Heartbeat lasts this long, > 0
  // A lease ends this long after it began, heartbeats or not (a hung GL call): the task is
  // another worker's attempt. > 0.
  double task_deadline_seconds = 1800;
  // A job not ended this long after its submit fails ("job time limit"); 0: no limit.
  double max_job_seconds = 72 * 3600;
  // A job whose bake is pinned to a GL renderer no connected baker has, with gather tasks
  // waiting, fails after this long. > 0.
  double unserved_job_seconds = 900;
  int max_attempts = 3;         // leases per task before the job fails, >= 1
  int worker_job_failures = 2;  // a worker failing this many tasks of a job stops getting them
  double retention_seconds = 7 * 86400;  // finished jobs and unreferenced blobs, > 0
  int max_running_jobs = 4;    // jobs planned at once (their tasks interleave by priority)
  int max_queued_jobs = 1000;  // Submit beyond it: RESOURCE_EXHAUSTED
  int64_t max_upload_bytes = 8ll << 30;      // one blob
  int64_t max_job_input_bytes = 16ll << 30;  // all files of one job
  // Uploads and submits that would leave less than this free on --data's filesystem are
  // RESOURCE_EXHAUSTED (a full disk must not corrupt what is stored). 0: no reserve.
  int64_t min_free_disk_bytes = 1ll << 30;
  // Bytes one client (by peer address) may upload in 24 h; beyond it RESOURCE_EXHAUSTED.
  int64_t max_client_upload_bytes = 256ll << 30;
  SceneLimits limits;  // confine_to_directory is always set
  // Most lightmap texels of one job (the server holds the solve: ~300 bytes a texel,
  // docs/service.md "Limits"); Submit refuses specs whose estimate is over it, the atlas
  // enforces it exactly.
  uint64_t max_texels = 8ull << 20;
  // Planner starts on a job that ended without a clean stop (the server died) before the job
  // fails instead, >= 1.
  int max_plan_starts = 4;
  // Submits that lay out and load their scene at once (each holds the scene in memory); more
  // wait up to 60 s for a turn, then fail RESOURCE_EXHAUSTED. >= 1.
  int max_concurrent_submits = 2;
  // Each bake pass's lightmaps (and the scene as glTF) under jobs/<id>/live/ for the web UI's
  // walk-through (rad-server --http); costs one fill, dilation and EXR write per pass.
  bool live_lightmaps = false;
};

class RenderService {
 public:
  static absl::StatusOr<std::unique_ptr<RenderService>> Create(const ServiceOptions& options);
  ~RenderService();
  RenderService(const RenderService&) = delete;
  RenderService& operator=(const RenderService&) = delete;

  // Resumes unfinished jobs, starts the lease-expiry and retention thread.
  void Start();
  // Before the RPC server stops: no more leases, and the worker sessions its stop ends give
  // their tasks back without using an attempt (WorkerRegistry::BeginShutdown).
  void BeginShutdown();
  // Stops planners (jobs stay as they are in the store, to resume later) and threads.
  void Shutdown();

  BlobStore* blobs() { return blobs_.get(); }
  JobStore* jobs() { return store_.get(); }
  WorkerRegistry* workers() { return workers_.get(); }
  const ServiceOptions& options() const { return options_; }

  // --- Public job API (JobService) ---
  absl::StatusOr<radiosity::v1::Job> Submit(const radiosity::v1::SubmitJobRequest& req);
  absl::StatusOr<radiosity::v1::Job> GetJob(const std::string& id, bool details = true);
  absl::StatusOr<std::vector<radiosity::v1::Job>> ListJobs(
      const std::set<radiosity::v1::JobState>& states);
  absl::StatusOr<radiosity::v1::Job> Cancel(const std::string& id);
  // A number that changes whenever any job's state or progress changes, and a wait for the
  // next change (or the timeout).
  uint64_t Version() const { return board_.Version(); }
  void WaitForChange(uint64_t seen, double timeout_seconds) {
    board_.WaitForChange(seen, timeout_seconds);
  }
  // The job feed of WatchJob and the web UI's event stream: `send` gets the job at once and
  // after every change (at most ~10 a second) until the job is final (OK); CANCELLED
  // ("watcher left") once `send` returns false or `gone()` (asked about once a second)
  // returns true; NOT_FOUND for an unknown id.
  absl::Status WatchJob(const std::string& id,
                        const std::function<bool(const radiosity::v1::Job&)>& send,
                        const std::function<bool()>& gone);
  std::vector<radiosity::v1::WorkerInfo> Workers() const { return workers_->Workers(); }
  // The job's request as submitted (files, scene, spec). NOT_FOUND for an unknown id.
  absl::StatusOr<radiosity::v1::SubmitJobRequest> Request(const std::string& id);
  // DATA/jobs/<id>: where the job's input/, bake/ and live/ files are.
  std::string JobDir(const std::string& id) const;

  // The most Submits that were loading scenes at the same time (tests).
  int SubmitsLoadingPeak() const;

  // Prometheus text exposition (version 0.0.4) of the service's state and counters
  // (docs/service.md lists the metrics).
  std::string MetricsText();
  // Retention now (the background thread runs it every minute). Returns jobs removed.
  int RunRetention();
  // The server's own limits on unfinished jobs now (the background thread runs it every 5 s):
  // a job past max_job_seconds fails, and so does one whose bake is pinned to a GL renderer no
  // connected baker has had for unserved_job_seconds while its gather tasks wait.
  void EnforceJobLimits();

 private:
  explicit RenderService(const ServiceOptions& o) : options_(o) {}
  radiosity::v1::Job ToJob(const JobRecord& r, bool details);
  void BackgroundLoop();

  ServiceOptions options_;
  std::mutex limits_mu_;                          // EnforceJobLimits, one at a time
  std::map<std::string, double> unserved_since_;  // job -> UnixNow(); under limits_mu_
  std::unique_ptr<JobStore> store_;
  std::unique_ptr<BlobStore> blobs_;
  JobProgressBoard board_;
  ServiceCounters counters_;
  JobDurations durations_;
  std::unique_ptr<WorkerRegistry> workers_;
  std::unique_ptr<Planner> planner_;
  std::atomic<bool> stopping_{false};
  std::thread background_;
  int lock_fd_ = -1;  // DATA/lock, flock'ed while this service lives
  mutable std::mutex submit_mu_;
  std::condition_variable submit_cv_;
  int submits_loading_ = 0, submits_peak_ = 0;
};

}  // namespace rad
