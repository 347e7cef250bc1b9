// RunTaskGroup and the StageEnv helpers every stage uses.
#include <filesystem>
#include <thread>

#include "absl/strings/str_cat.h"
#include "core/util/clock.h"
#include "server/planner/planner_state.h"
#include "server/planner/stage.h"

namespace rad {
namespace fs = std::filesystem;
namespace pb = radiosity::v1;

std::string JobDirOf(const std::string& data_dir, const std::string& job_id) {
  return (fs::path(data_dir) / "jobs" / job_id).string();
}

std::string StageEnv::JobDir(const std::string& job_id) const { return JobDirOf(data_dir, job_id); }

void StageEnv::Progress(const std::string& job_id,
                        const std::function<void(pb::Progress*)>& f) const {
  board->Update(job_id, [&](JobProgressBoard::Entry* e) { f(&e->progress); });
}

absl::Status StageEnv::Save(const std::string& job_id, const pb::PlannerState& state) const {
  return store->SetJobMeta(job_id, SerializePlannerState(state));
}

namespace {

// Adds the tasks of the group, or checks that a replay finds the same ones.
absl::Status AddOrFindTasks(const StageEnv& env, const std::string& job_id, int64_t first,
                            const std::string& kind, const std::vector<std::string>& payloads,
                            const TaskAffinity* affinity) {
  const int64_t n = static_cast<int64_t>(payloads.size());
  auto counts = env.store->TaskCounts(job_id, first, n);
  if (!counts.ok()) return counts.status();
  int64_t existing = 0;
  for (int64_t c : *counts) existing += c;
  if (existing == 0) {
    std::vector<std::pair<std::string, std::string>> tasks;
    tasks.reserve(payloads.size());
    for (const std::string& p : payloads) tasks.push_back({kind, p});
    absl::Status st = affinity ? env.store->AddTasks(job_id, tasks, affinity->prefer,
                                                     UnixNow() + affinity->wait_seconds)
                               : env.store->AddTasks(job_id, tasks);
    if (!st.ok()) return st;
    env.board->Notify();
    env.workers->NotifyWork();
    return absl::OkStatus();
  }
  // Replay after a restart: the same tasks must be there.
  auto have = env.store->TasksRange(job_id, first, n);
  if (!have.ok()) return have.status();
  if (static_cast<int64_t>(have->size()) != n)
    return absl::InternalError("resume: the stored tasks do not match the plan");
  for (int64_t i = 0; i < n; ++i)
    if ((*have)[i].kind != kind || (*have)[i].payload != payloads[i])
      return absl::InternalError(absl::StrCat("resume: stored task ", first + i,
                                              " differs from the plan (changed build?)"));
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<std::vector<std::string>> RunTaskGroup(
    const StageEnv& env, const std::string& job_id, int64_t* cursor, const std::string& kind,
    const std::vector<std::string>& payloads,
    const std::function<void(int64_t, int64_t)>& on_progress, TaskAffinity* affinity) {
  const int64_t first = *cursor, n = static_cast<int64_t>(payloads.size());
  *cursor += n;
  if (n == 0) return std::vector<std::string>{};
  if (auto st = AddOrFindTasks(env, job_id, first, kind, payloads, affinity); !st.ok()) return st;
  const auto start = std::chrono::steady_clock::now();
  int64_t last_done = -1;
  while (true) {
    if (*env.stopping) return absl::AbortedError("server shutting down");
    const uint64_t seen = env.board->Version();
    auto counts = env.store->TaskCounts(job_id, first, n);
    if (!counts.ok()) return counts.status();
    const int64_t done = (*counts)[static_cast<int>(TaskState::kDone)];
    // Only real progress notifies (a notification wakes this loop and every watcher).
    if (on_progress && done != last_done) on_progress(done, n);
    last_done = done;
    auto job = env.store->GetJob(job_id);
    if (!job.ok()) return job.status();
    if (job->state == JobState::kCancelled) return absl::CancelledError("cancelled");
    if (job->state == JobState::kFailed || (*counts)[static_cast<int>(TaskState::kFailed)] > 0)
      return absl::AbortedError(job->error.empty() ? "a task failed" : job->error);
    if (done == n) break;
    const double t =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const std::vector<std::string> workers = env.workers->ActiveOn(job_id);
    // Quietly: ETA and worker count are read with the next real change.
    env.board->Update(
        job_id,
        [&](JobProgressBoard::Entry* e) {
          e->progress.set_eta_seconds(done > 0 ? t / done * (n - done) : -1.0);
          e->progress.set_workers(static_cast<int32_t>(workers.size()));
          e->progress.mutable_worker_ids()->Assign(workers.begin(), workers.end());
        },
        /*notify=*/false);
    env.board->WaitForChange(seen, 0.5);
    std::this_thread::sleep_for(std::chrono::milliseconds(20));  // coalesce wake-ups
  }
  auto tasks = env.store->TasksRange(job_id, first, n);
  if (!tasks.ok()) return tasks.status();
  std::vector<std::string> out;
  out.reserve(tasks->size());
  if (affinity) affinity->done_by.clear();
  for (TaskRecord& t : *tasks) {
    out.push_back(std::move(t.result));
    if (affinity) affinity->done_by.push_back(std::move(t.done_by));
  }
  return out;
}

}  // namespace rad
