#include "server/render_service.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <random>

#include <spdlog/spdlog.h>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/bake/bake_pipeline.h"
#include "core/util/clock.h"
#include "rpc/convert.h"
#include "server/planner/analyse.h"
#include "server/planner/planner_state.h"
#include "server/planner/stage.h"
#include "server/retention.h"
#include "server/task_kinds.h"

namespace rad {
namespace fs = std::filesystem;
namespace pb = radiosity::v1;

namespace {

pb::JobState ToProto(JobState s) {
  switch (s) {
    case JobState::kQueued:
      return pb::JOB_STATE_QUEUED;
    case JobState::kRunning:
      return pb::JOB_STATE_RUNNING;
    case JobState::kSucceeded:
      return pb::JOB_STATE_SUCCEEDED;
    case JobState::kFailed:
      return pb::JOB_STATE_FAILED;
    case JobState::kCancelled:
      return pb::JOB_STATE_CANCELLED;
  }
  return pb::JOB_STATE_UNSPECIFIED;
}

}  // namespace

absl::StatusOr<std::unique_ptr<RenderService>> RenderService::Create(const ServiceOptions& o) {
  std::unique_ptr<RenderService> s(new RenderService(o));
  s->options_.limits.confine_to_directory = true;
  std::error_code ec;
  fs::create_directories(fs::path(o.data_dir) / "jobs", ec);
  if (ec) return absl::PermissionDeniedError(absl::StrCat(o.data_dir, ": ", ec.message()));
  // One server per data directory: a second one would lease the same tasks and replay the
  // same jobs. The lock goes with the process (and with this object).
  const std::string lock_path = (fs::path(o.data_dir) / "lock").string();
  s->lock_fd_ = open(lock_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0600);
  if (s->lock_fd_ < 0)
    return absl::PermissionDeniedError(absl::StrCat(lock_path, ": ", std::strerror(errno)));
  if (flock(s->lock_fd_, LOCK_EX | LOCK_NB) != 0) {
    std::string holder(32, '\0');
    const ssize_t n = pread(s->lock_fd_, holder.data(), holder.size(), 0);
    holder.resize(n > 0 ? static_cast<size_t>(n) : 0);
    return absl::FailedPreconditionError(
        absl::StrCat(o.data_dir, " is in use by another rad-server (pid ",
                     absl::StripAsciiWhitespace(holder), "); give each server its own --data"));
  }
  const std::string pid = absl::StrCat(getpid(), "\n");
  if (ftruncate(s->lock_fd_, 0) != 0 || pwrite(s->lock_fd_, pid.data(), pid.size(), 0) < 0)
    spdlog::warn("event=lock_file_unwritable path={}", lock_path);
  JobStore::Options jo;
  jo.max_attempts = o.max_attempts;
  jo.task_deadline_seconds = o.task_deadline_seconds;
  auto store = JobStore::Open((fs::path(o.data_dir) / "jobs.sqlite").string(), jo);
  if (!store.ok()) return store.status();
  s->store_ = *std::move(store);
  BlobStore::Options bo;
  bo.max_blob_bytes = o.max_upload_bytes;
  bo.min_free_bytes = o.min_free_disk_bytes;
  auto blobs = BlobStore::Open(o.data_dir, bo);
  if (!blobs.ok()) return blobs.status();
  s->blobs_ = *std::move(blobs);
  s->workers_ = std::make_unique<WorkerRegistry>(
      s->store_.get(), &s->board_, &s->counters_,
      WorkerRegistry::Options{o.lease_seconds, o.worker_job_failures});
  StageEnv env;
  env.store = s->store_.get();
  env.blobs = s->blobs_.get();
  env.board = &s->board_;
  env.workers = s->workers_.get();
  env.counters = &s->counters_;
  env.data_dir = o.data_dir;
  env.limits = s->options_.limits;
  env.live_lightmaps = o.live_lightmaps;
  env.max_plan_starts = o.max_plan_starts;
  env.max_texels = o.max_texels;
  env.stopping = &s->stopping_;
  s->planner_ = std::make_unique<Planner>(std::move(env), &s->durations_, o.max_running_jobs);
  return s;
}

RenderService::~RenderService() {
  Shutdown();
  if (lock_fd_ >= 0) close(lock_fd_);  // releases the data directory's lock
}

void RenderService::Start() {
  if (auto n = store_->ReleaseAllLeases(); n.ok() && *n > 0)
    spdlog::info("event=resume released_leases={}", *n);
  std::vector<std::string> resume;
  if (auto jobs = store_->ListJobs(); jobs.ok())
    for (const JobRecord& j : *jobs)
      if (!IsTerminal(j.state) && !IsTestJob(j)) {
        resume.push_back(j.id);
        if (!j.gl_renderer.empty()) workers_->RestorePin(j.id, j.gl_renderer);
        spdlog::info("event=resume job={} state={}", j.id, JobStateName(j.state));
      }
  // Temporary submit directories of a crashed server.
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(fs::path(options_.data_dir) / "jobs", ec))
    if (e.path().filename().string().rfind("tmp-", 0) == 0) fs::remove_all(e.path(), ec);
  planner_->Enqueue(resume);
  background_ = std::thread([this] { BackgroundLoop(); });
}

void RenderService::BeginShutdown() {
  if (workers_) workers_->BeginShutdown();
}

void RenderService::Shutdown() {
  BeginShutdown();
  if (stopping_.exchange(true)) return;
  board_.Stop();
  if (background_.joinable()) background_.join();
  if (planner_) planner_->Stop();  // null when Create failed half-way
}

// ---------------------------------------------------------------------------------------------
// Submit: everything that can be checked is checked before the job is queued.

absl::StatusOr<pb::Job> RenderService::Submit(const pb::SubmitJobRequest& req) {
  if (auto st = ValidateSubmission(req, SubmitLimits{options_.max_job_input_bytes}); !st.ok())
    return st;
  // A job writes its state, its lightmaps and its image under --data: none starts on a disk
  // below the reserve (the jobs already running finish, or fail with ENOSPC named).
  if (auto st = blobs_->CheckFreeSpace(0); !st.ok()) return st;
  {
    auto jobs = store_->ListJobs();
    if (!jobs.ok()) return jobs.status();
    int queued = 0;
    for (const JobRecord& j : *jobs) queued += j.state == JobState::kQueued;
    if (queued >= options_.max_queued_jobs)
      return absl::ResourceExhaustedError(
          absl::StrCat(queued, " jobs are queued (the limit); retry later"));
  }
  // A turn to load the scene: unbounded concurrent submits would hold unbounded scenes.
  {
    std::unique_lock<std::mutex> lock(submit_mu_);
    if (!submit_cv_.wait_for(lock, std::chrono::seconds(60), [&] {
          return submits_loading_ < options_.max_concurrent_submits || stopping_;
        }))
      return absl::ResourceExhaustedError(absl::StrCat(
          submits_loading_, " submissions are being checked (the limit); retry later"));
    if (stopping_) return absl::UnavailableError("server stopping");
    submits_peak_ = std::max(submits_peak_, ++submits_loading_);
  }
  struct Turn {
    RenderService* s;
    ~Turn() {
      {
        std::lock_guard<std::mutex> lock(s->submit_mu_);
        --s->submits_loading_;
      }
      s->submit_cv_.notify_one();
    }
  } turn{this};
  static thread_local std::mt19937_64 rng{std::random_device{}()};
  const fs::path tmp = fs::path(options_.data_dir) / "jobs" /
                       absl::StrCat("tmp-", absl::Hex(rng(), absl::kZeroPad16));
  const std::string input_dir = (tmp / "input").string();
  struct Cleanup {
    fs::path p;
    ~Cleanup() {
      std::error_code ec;
      if (!p.empty()) fs::remove_all(p, ec);
    }
  } cleanup{tmp};
  auto scene_path = MaterializeInputs(*blobs_, req, input_dir);
  if (!scene_path.ok()) return scene_path.status();
  auto inputs = LoadBakeInputs(*scene_path, req.spec(), options_.limits);
  if (!inputs.ok()) {
    absl::Status st = WithoutInputDir(inputs.status(), input_dir);
    if (st.code() == absl::StatusCode::kNotFound)  // a file the scene names was not submitted
      st = absl::InvalidArgumentError(
          absl::StrCat(st.message(), " (every file the scene references must be submitted)"));
    return st;
  }
  // The atlas and the solve are built after the job is saved: a texel count this server cannot
  // hold must be refused now, not crash it while planning (and again at every restart).
  {
    double area = 0;
    for (size_t t = 0; t < inputs->scene.TriangleCount(); ++t) area += inputs->scene.Area(t);
    const double ts = inputs->settings.bake.texel_size;
    const double texels = area / (ts * ts);
    if (!(texels <= static_cast<double>(options_.max_texels)))
      return absl::ResourceExhaustedError(absl::StrFormat(
          "bake.texel_size=%g gives about %.3g lightmap texels (surface area %.4g / texel "
          "area), over this server's limit of %d (rad-server --max-texels): raise "
          "bake.texel_size",
          ts, texels, area, options_.max_texels));
  }
  auto rec =
      store_->CreateJob(req.priority(), req.SerializeAsString(), BakeKey(req, inputs->settings));
  if (!rec.ok()) return rec.status();
  std::error_code ec;
  fs::rename(tmp, JobDir(rec->id), ec);
  if (ec) return absl::InternalError(absl::StrCat(rec->id, ": ", ec.message()));
  cleanup.p.clear();
  spdlog::info("event=submit job={} scene={} triangles={} priority={}", rec->id, req.scene(),
               inputs->scene.TriangleCount(), req.priority());
  board_.Update(rec->id, [](JobProgressBoard::Entry* e) { e->progress.set_stage("queued"); });
  planner_->Enqueue({rec->id});
  board_.Notify();
  return ToJob(*rec, true);
}

// ---------------------------------------------------------------------------------------------
// Queries

pb::Job RenderService::ToJob(const JobRecord& r, bool details) {
  pb::Job j;
  j.set_id(r.id);
  j.set_state(ToProto(r.state));
  j.set_error(r.error);
  j.set_priority(r.priority);
  j.set_submitted_unix(r.submitted_unix);
  j.set_finished_unix(r.finished_unix);
  j.set_gl_renderer(r.gl_renderer);
  pb::SubmitJobRequest req;
  if (req.ParseFromString(r.spec)) j.set_scene(req.scene());
  if (auto p = board_.Get(r.id)) {
    *j.mutable_progress() = p->progress;
    j.set_bake_cached(p->bake_cached);
  }
  if (!details) {
    j.mutable_progress()->clear_skipped();
    j.mutable_progress()->clear_passes();
  }
  if (auto state = ParsePlannerState(r.meta); state.ok()) {
    if (!state->bake_cached_from().empty()) j.set_bake_cached(true);
    if (details && r.state == JobState::kSucceeded) *j.mutable_outputs() = state->outputs();
  }
  if (IsTerminal(r.state)) {  // nobody works on it any more
    j.mutable_progress()->set_workers(0);
    j.mutable_progress()->clear_worker_ids();
  }
  if (r.state == JobState::kSucceeded) j.mutable_progress()->set_stage("done");
  if (r.state == JobState::kQueued && j.progress().stage().empty())
    j.mutable_progress()->set_stage("queued");
  return j;
}

absl::StatusOr<pb::Job> RenderService::GetJob(const std::string& id, bool details) {
  auto r = store_->GetJob(id);
  if (!r.ok()) return r.status();
  return ToJob(*r, details);
}

absl::Status RenderService::WatchJob(const std::string& id,
                                     const std::function<bool(const pb::Job&)>& send,
                                     const std::function<bool()>& gone) {
  std::string last;
  while (!gone()) {
    const uint64_t seen = Version();
    auto j = GetJob(id);
    if (!j.ok()) return j.status();
    std::string bytes = j->SerializeAsString();
    if (bytes != last) {
      if (!send(*j)) return absl::CancelledError("watcher left");
      last = std::move(bytes);
    }
    if (IsTerminal(j->state())) return absl::OkStatus();
    WaitForChange(seen, 1.0);
    std::this_thread::sleep_for(std::chrono::milliseconds(100));  // at most ~10 events/s
  }
  return absl::CancelledError("watcher left");
}

int RenderService::SubmitsLoadingPeak() const {
  std::lock_guard<std::mutex> lock(submit_mu_);
  return submits_peak_;
}

absl::StatusOr<pb::SubmitJobRequest> RenderService::Request(const std::string& id) {
  auto r = store_->GetJob(id);
  if (!r.ok()) return r.status();
  pb::SubmitJobRequest req;
  if (!req.ParseFromString(r->spec))
    return absl::DataLossError(absl::StrCat(id, ": stored request does not parse"));
  return req;
}

std::string RenderService::JobDir(const std::string& id) const {
  return JobDirOf(options_.data_dir, id);
}

absl::StatusOr<std::vector<pb::Job>> RenderService::ListJobs(const std::set<pb::JobState>& states) {
  auto all = store_->ListJobs();
  if (!all.ok()) return all.status();
  std::sort(all->begin(), all->end(),
            [](const JobRecord& a, const JobRecord& b) { return a.seq < b.seq; });
  std::vector<pb::Job> out;
  for (const JobRecord& r : *all) {
    if (IsTestJob(r)) continue;
    if (!states.empty() && !states.count(ToProto(r.state))) continue;
    out.push_back(ToJob(r, false));
  }
  return out;
}

absl::StatusOr<pb::Job> RenderService::Cancel(const std::string& id) {
  if (auto st = store_->Cancel(id); !st.ok()) return st;
  spdlog::info("event=cancel job={}", id);
  board_.Notify();
  return GetJob(id);
}

std::string RenderService::MetricsText() {
  MetricsInputs in;
  in.store = store_.get();
  in.bakers = workers_->Count(pb::WORKER_KIND_BAKER);
  in.tracers = workers_->Count(pb::WORKER_KIND_TRACER);
  in.counters = &counters_;
  in.durations = &durations_;
  return rad::MetricsText(in);
}

// ---------------------------------------------------------------------------------------------
// Background: planners to start, lease expiry every second, retention every minute.

void RenderService::BackgroundLoop() {
  auto last_retention = std::chrono::steady_clock::now() - std::chrono::hours(1);
  auto last_expiry = last_retention, last_limits = last_retention;
  while (!stopping_) {
    const uint64_t seen = board_.Version();
    if (planner_->TakeReschedule()) planner_->Schedule();
    if (SecondsSince(last_expiry) >= 1.0) {
      last_expiry = std::chrono::steady_clock::now();
      if (auto n = store_->ExpireLeases(UnixNow()); n.ok() && *n > 0) {
        counters_.expired += *n;
        spdlog::info("event=leases_expired count={}", *n);
        board_.Notify();
      }
    }
    if (SecondsSince(last_limits) >= 5.0) {
      last_limits = std::chrono::steady_clock::now();
      EnforceJobLimits();
    }
    if (SecondsSince(last_retention) > 60) {
      last_retention = std::chrono::steady_clock::now();
      RunRetention();
    }
    board_.WaitForChange(seen, 1.0);
  }
}

void RenderService::EnforceJobLimits() {
  std::lock_guard<std::mutex> lock(limits_mu_);
  const double now = UnixNow();
  auto end = [&](const std::string& id, const std::string& why) {
    if (!store_->FailJob(id, why).ok()) return;  // ended meanwhile
    spdlog::warn("event=job_failed job={} error=\"{}\"", id, why);
    board_.Notify();
  };
  if (options_.max_job_seconds > 0) {
    auto jobs = store_->UnfinishedJobsSubmittedBefore(now - options_.max_job_seconds);
    if (jobs.ok())
      for (const std::string& id : *jobs)
        end(id, absl::StrFormat("ran past the job time limit of %g h (rad-server "
                                "--max-job-hours)",
                                options_.max_job_seconds / 3600));
  }
  std::map<std::string, double> still;
  for (const auto& [job, renderer] : workers_->UnservedPins()) {
    auto waiting = store_->CountTasks(job, kGatherTask, TaskState::kQueued);
    if (!waiting.ok() || *waiting == 0) continue;
    auto it = unserved_since_.find(job);
    const double since = it == unserved_since_.end() ? now : it->second;
    if (now - since >= options_.unserved_job_seconds) {
      end(job,
          absl::StrCat("no connected baker has the GL renderer \"", renderer,
                       "\" this job's bake is pinned to (for ", static_cast<int64_t>(now - since),
                       " s; rad-server --unserved-job-seconds)"));
      continue;
    }
    still[job] = since;
  }
  unserved_since_.swap(still);
}

int RenderService::RunRetention() {
  const RetentionResult r =
      rad::RunRetention(store_.get(), blobs_.get(), (fs::path(options_.data_dir) / "jobs").string(),
                        options_.retention_seconds, UnixNow());
  for (const std::string& id : r.jobs_removed) board_.Erase(id);
  if (!r.jobs_removed.empty()) board_.Notify();
  return static_cast<int>(r.jobs_removed.size());
}

}  // namespace rad
