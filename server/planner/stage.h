// What the planner's stages share: the services they use (StageEnv) and the plan of one job
// as it moves through analyse -> bake -> trace -> write (JobPlan). Each stage is one file in
// server/planner/; planner.cc runs them in order on the job's planner thread.
//
// Resume: tasks are pure functions of their payloads and every stage is deterministic, so a
// restarted server replays each unfinished job: the k-th group of tasks a stage would create
// is found in the store (done tasks keep their results) and only what is missing is computed.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "cas/blob_store.h"
#include "core/bake/bake_pipeline.h"
#include "radiosity/v1/job.pb.h"
#include "radiosity/v1/planner_state.pb.h"
#include "server/job_progress.h"
#include "server/job_store.h"
#include "server/metrics.h"
#include "server/planner/transport_holders.h"
#include "server/worker_registry.h"

namespace rad {

// DATA/jobs/<id>: a job's input/, bake/, live/ and out/ files.
std::string JobDirOf(const std::string& data_dir, const std::string& job_id);

struct StageEnv {
  JobStore* store = nullptr;
  BlobStore* blobs = nullptr;
  JobProgressBoard* board = nullptr;
  WorkerRegistry* workers = nullptr;
  ServiceCounters* counters = nullptr;
  TransportHolders* transport = nullptr;  // which baker holds which rows, across jobs
  std::string data_dir;
  SceneLimits limits;  // confine_to_directory set
  const std::atomic<bool>* stopping = nullptr;
  bool live_lightmaps = false;
  int max_plan_starts = 4;           // ServiceOptions::max_plan_starts
  uint64_t max_texels = 8ull << 20;  // ServiceOptions::max_texels  // write each pass's lightmaps
                                     // for the web UI (LiveBakeFiles)

  std::string JobDir(const std::string& job_id) const;
  // Changes the job's live progress (and wakes watchers).
  void Progress(const std::string& job_id,
                const std::function<void(radiosity::v1::Progress*)>& f) const;
  // Persists plan state in the job store.
  absl::Status Save(const std::string& job_id, const radiosity::v1::PlannerState& state) const;
};

struct JobPlan {
  std::string job_id;
  radiosity::v1::SubmitJobRequest req;
  std::string dir;                    // DATA/jobs/<id>: input/, bake/, out/
  PreparedBake bake;                  // scene and resolved settings (the bake stage adds the atlas)
  radiosity::v1::PlannerState state;  // durable (server/planner/planner_state.h)
  int64_t cursor = 0;                 // index of the next task group's first task
  std::vector<std::string> skipped;   // the job's skip decisions (report, progress)
  bool specular = false;              // some non-emissive material is glossy or specular
  std::chrono::steady_clock::time_point started = std::chrono::steady_clock::now();
};

// Affinity of a task group (JobStore::AddTasks): which worker each task waits for, and which
// worker completed it. Never part of a task's identity: a replay after a restart finds the
// same tasks whatever their preferences.
struct TaskAffinity {
  std::vector<std::string> prefer;   // in: per task, the worker it waits for ("" any)
  double wait_seconds = 3;           // in: how long a task waits for its preferred worker
  std::vector<std::string> done_by;  // out: per task, the worker that completed it
};

// Adds the group of tasks that starts at *cursor (or finds it, replaying), waits until all
// are done and returns their results in order. `on_progress(done, total)` on real progress.
// CANCELLED when the job is cancelled, ABORTED when a task or the job failed or the server
// stops.
absl::StatusOr<std::vector<std::string>> RunTaskGroup(
    const StageEnv& env, const std::string& job_id, int64_t* cursor, const std::string& kind,
    const std::vector<std::string>& payloads,
    const std::function<void(int64_t, int64_t)>& on_progress, TaskAffinity* affinity = nullptr);

// The stages, in order (one file each; planner.cc runs them).
absl::Status AnalyseJob(const StageEnv& env, JobPlan* plan);    // analyse.cc
absl::Status RunBakeStage(const StageEnv& env, JobPlan* plan);  // bake_stage.cc
// write_stage.cc: the job's report starts as the bake's report.json (this job's or the cached
// one's); the outputs as the bake's other files.
absl::Status StartJobReport(const StageEnv& env, const JobPlan& plan, nlohmann::json* report,
                            std::vector<radiosity::v1::OutputFile>* outputs);
// trace_stage.cc: renders the image as tile tasks; writes image.exr and image.png into
// out_dir, appends them to the outputs and sets report["image"].
absl::Status RunTraceStage(const StageEnv& env, JobPlan* plan, const std::string& out_dir,
                           nlohmann::json* report, std::vector<radiosity::v1::OutputFile>* outputs);
// write_stage.cc: report.json, the outputs recorded, the job SUCCEEDED (unless it was
// cancelled meanwhile: CANCELLED then).
absl::Status FinishJob(const StageEnv& env, JobPlan* plan, const std::string& out_dir,
                       nlohmann::json report, std::vector<radiosity::v1::OutputFile> outputs);

}  // namespace rad
