#include "server/worker_registry.h"

#include <algorithm>

#include <chrono>
#include <random>
#include <set>

#include <spdlog/spdlog.h>

#include "absl/strings/str_cat.h"
#include "core/util/clock.h"
#include "rpc/task_codec.h"
#include "server/task_kinds.h"

namespace rad {
namespace pb = radiosity::v1;

namespace {

absl::Status NotConnected(const std::string& worker_id) {
  return absl::NotFoundError(absl::StrCat("worker ", worker_id, " is not connected"));
}

}  // namespace

absl::StatusOr<WorkerRegistry::Session> WorkerRegistry::Connect(const pb::ConnectRequest& req) {
  if (req.kind() != pb::WORKER_KIND_BAKER && req.kind() != pb::WORKER_KIND_TRACER)
    return absl::InvalidArgumentError("kind: must be WORKER_KIND_BAKER or WORKER_KIND_TRACER");
  if (req.kind() == pb::WORKER_KIND_BAKER && req.gl_renderer().empty())
    return absl::InvalidArgumentError("gl_renderer: a baker must name its GL renderer");
  if (req.threads() < 1) return absl::InvalidArgumentError("threads: must be >= 1");
  if (req.version() != options_.version)
    return absl::FailedPreconditionError(absl::StrCat(
        "version: the worker's build is \"", req.version(), "\", the server's \"", options_.version,
        "\"; run workers of the server's build (a job's bakers must give the same bits)"));
  Session session;
  session.secret = RandomHex(16);
  if (session.secret.empty()) return absl::InternalError("no random bytes for a session secret");
  static thread_local std::mt19937_64 rng{std::random_device{}()};
  std::string& id = session.id;
  {
    std::lock_guard<std::mutex> lock(mu_);
    id = absl::StrCat(req.kind() == pb::WORKER_KIND_BAKER ? "baker-" : "tracer-", ++next_worker_,
                      "-", absl::Hex(rng() & 0xffffff, absl::kZeroPad6));
    Entry& w = workers_[id];
    w.caps = req;
    w.secret = session.secret;
    w.connected_at = UnixNow();
  }
  spdlog::info("event=worker_connected worker={} host={} renderer=\"{}\" threads={}", id,
               req.hostname(), req.gl_renderer(), req.threads());
  board_->Notify();
  return session;
}

absl::Status WorkerRegistry::CheckSession(const std::string& worker_id,
                                          const std::string& secret) const {
  std::lock_guard<std::mutex> lock(mu_);
  auto it = workers_.find(worker_id);
  if (it == workers_.end()) return NotConnected(worker_id);
  if (!ConstantTimeEqual(secret, it->second.secret))
    return absl::PermissionDeniedError(
        absl::StrCat("session: not the secret of worker ", worker_id, "'s session"));
  return absl::OkStatus();
}

void WorkerRegistry::Disconnect(const std::string& worker_id) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    workers_.erase(worker_id);
  }
  // A session the stopping server ends costs its tasks no attempt.
  const bool stopping = stopping_.load();
  auto n = store_->ReleaseWorker(worker_id, /*count_attempt=*/!stopping);
  if (n.ok()) counters_->released += *n;
  spdlog::info("event=worker_disconnected worker={} released={} server_stopping={}", worker_id,
               n.ok() ? *n : -1, stopping);
  board_->Notify();
  if (n.ok() && *n > 0) NotifyWork();
}

absl::StatusOr<std::string> WorkerRegistry::PinFor(const std::string& job_id,
                                                   const std::string& renderer) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    auto it = pinned_.find(job_id);
    if (it != pinned_.end()) return it->second;
  }
  auto p = store_->PinRenderer(job_id, renderer);
  if (!p.ok()) return p.status();
  std::lock_guard<std::mutex> lock(mu_);
  pinned_[job_id] = *p;
  if (*p == renderer) spdlog::info("event=pin job={} gl_renderer=\"{}\"", job_id, *p);
  return *p;
}

std::vector<std::string> WorkerRegistry::SkippedJobs(const Entry& w) const {
  std::vector<std::string> skip;
  for (const auto& [job, n] : w.failures)
    if (n >= options_.worker_job_failures) skip.push_back(job);
  if (w.caps.kind() == pb::WORKER_KIND_BAKER)
    for (const auto& [job, renderer] : pinned_)
      if (renderer != w.caps.gl_renderer()) skip.push_back(job);
  return skip;
}

absl::StatusOr<std::vector<pb::Task>> WorkerRegistry::Lease(const std::string& worker_id,
                                                            int max_tasks) {
  if (max_tasks < 1) return absl::InvalidArgumentError("max_tasks: must be >= 1");
  max_tasks = std::min(max_tasks, kMaxLeaseTasks);
  std::lock_guard<std::mutex> lease_lock(lease_mu_);
  if (stopping_) return std::vector<pb::Task>{};  // nothing new while the server stops
  pb::ConnectRequest caps;
  std::vector<std::string> skip;
  {
    std::lock_guard<std::mutex> lock(mu_);
    auto it = workers_.find(worker_id);
    if (it == workers_.end()) return NotConnected(worker_id);
    caps = it->second.caps;
    skip = SkippedJobs(it->second);
  }
  const bool baker = caps.kind() == pb::WORKER_KIND_BAKER;
  const std::vector<std::string> kinds = {baker ? kGatherTask : kTraceTileTask, kNoopTask};
  auto leased = store_->Lease(worker_id, max_tasks, UnixNow(), options_.lease_seconds, skip, kinds);
  if (!leased.ok()) return leased.status();
  counters_->leased += static_cast<int64_t>(leased->size());
  std::vector<pb::Task> out;
  for (TaskRecord& t : *leased) {
    if (t.kind == kGatherTask) {
      auto pinned = PinFor(t.job_id, caps.gl_renderer());
      if (!pinned.ok()) return pinned.status();
      if (*pinned != caps.gl_renderer()) {  // pinned by an earlier server run
        (void)store_->Fail(t.job_id, t.task_id, worker_id, "other GL renderer", false);
        continue;
      }
    }
    pb::Task task;
    task.set_job_id(t.job_id);
    task.set_task_id(t.task_id);
    task.set_attempt(t.attempt);
    bool parsed = true;
    if (t.kind == kGatherTask) {
      parsed = task.mutable_gather()->ParseFromString(t.payload);
    } else if (t.kind == kTraceTileTask) {
      parsed = task.mutable_trace_tile()->ParseFromString(t.payload);
    } else {
      task.set_noop(t.payload);
    }
    if (!parsed) return absl::InternalError("a stored task payload does not parse");
    out.push_back(std::move(task));
  }
  std::lock_guard<std::mutex> lock(mu_);
  auto it = workers_.find(worker_id);
  if (it != workers_.end()) it->second.leased += static_cast<int>(out.size());
  for (const pb::Task& t : out) job_workers_[t.job_id()][worker_id] = UnixNow();
  return out;
}

absl::StatusOr<int> WorkerRegistry::Heartbeat(const std::string& worker_id) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (!workers_.count(worker_id)) return NotConnected(worker_id);
  }
  auto n = store_->Renew(worker_id, UnixNow(), options_.lease_seconds);
  if (!n.ok()) return n.status();
  std::lock_guard<std::mutex> lock(mu_);
  auto it = workers_.find(worker_id);
  if (it != workers_.end()) it->second.leased = *n;
  return *n;
}

absl::StatusOr<std::vector<bool>> WorkerRegistry::Complete(
    const std::string& worker_id, const std::vector<JobStore::Completion>& done) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (!workers_.count(worker_id)) return NotConnected(worker_id);
  }
  // Results are checked against their tasks first: a rejected one is this worker's failed
  // attempt (queued again for another worker, counted against this worker like any failure).
  std::vector<JobStore::Completion> valid;
  std::vector<int> slot(done.size(), -1);  // index in valid, or -1: rejected
  for (size_t i = 0; i < done.size(); ++i) {
    const absl::Status st = CheckResult(done[i]);
    if (st.ok()) {
      slot[i] = static_cast<int>(valid.size());
      valid.push_back(done[i]);
      continue;
    }
    spdlog::warn("event=result_rejected job={} task={} worker={} error=\"{}\"", done[i].job_id,
                 done[i].task_id, worker_id, std::string(st.message()));
    ++counters_->rejected;
    (void)Fail(worker_id, done[i].job_id, done[i].task_id,
               absl::StrCat("result rejected: ", st.message()), /*handed_back=*/false);
  }
  auto recorded = store_->CompleteBatch(valid);
  if (!recorded.ok()) return recorded.status();
  std::vector<bool> accepted_all(done.size(), false);
  for (size_t i = 0; i < done.size(); ++i)
    if (slot[i] >= 0) accepted_all[i] = (*recorded)[slot[i]];
  absl::StatusOr<std::vector<bool>> accepted = std::move(accepted_all);
  int n = 0;
  for (bool a : *accepted) n += a;
  counters_->completed += n;
  {
    std::lock_guard<std::mutex> lock(mu_);
    auto it = workers_.find(worker_id);
    if (it != workers_.end()) {
      it->second.completed += n;
      // (Fail above counted the rejected ones.)
      it->second.leased = std::max(0, it->second.leased - static_cast<int>(valid.size()));
    }
  }
  board_->Notify();
  return accepted;
}

absl::Status WorkerRegistry::CheckResult(const JobStore::Completion& c) {
  auto task = store_->TasksRange(c.job_id, c.task_id, 1);
  if (!task.ok() || task->empty()) return absl::OkStatus();  // CompleteBatch ignores it
  const TaskRecord& t = task->front();
  if (t.state != TaskState::kLeased || t.lease_owner != c.worker) return absl::OkStatus();
  if (t.kind == kGatherTask) return ValidateGatherResult(t.payload, c.result);
  if (t.kind == kTraceTileTask) return ValidateTraceTileResult(t.payload, c.result);
  return absl::OkStatus();  // noop tasks have no result
}

absl::Status WorkerRegistry::Fail(const std::string& worker_id, const std::string& job_id,
                                  int64_t task_id, const std::string& reason, bool handed_back) {
  bool stranded = false;  // no connected worker may take the job's tasks any more
  std::string kind;
  {
    std::lock_guard<std::mutex> lock(mu_);
    auto it = workers_.find(worker_id);
    if (it == workers_.end()) return NotConnected(worker_id);
    const pb::WorkerKind k = it->second.caps.kind();
    kind = k == pb::WORKER_KIND_BAKER ? "baker" : "tracer";
    if (!handed_back && ++it->second.failures[job_id] >= options_.worker_job_failures) {
      stranded = true;
      for (const auto& [id, w] : workers_) {
        if (w.caps.kind() != k) continue;
        const std::vector<std::string> skipped = SkippedJobs(w);
        if (std::find(skipped.begin(), skipped.end(), job_id) == skipped.end()) {
          stranded = false;
          break;
        }
      }
    }
    it->second.leased = std::max(0, it->second.leased - 1);
  }
  auto st =
      store_->Fail(job_id, task_id, worker_id, absl::StrCat(worker_id, ": ", reason), !handed_back);
  if (!st.ok()) return st.status();
  if (handed_back) {
    ++counters_->handed_back;
  } else {
    ++counters_->failed;
    if (*st == TaskState::kQueued) ++counters_->retried;  // another attempt is coming
  }
  spdlog::info("event=task_failed job={} task={} worker={} handed_back={} reason=\"{}\" now={}",
               job_id, task_id, worker_id, handed_back, reason, TaskStateName(*st));
  // Waiting for a worker that may never come would leave the job queued without an end (one
  // local tracer failing on a spec error): fail it with the worker's error instead.
  if (stranded && *st == TaskState::kQueued) {
    const std::string why =
        absl::StrCat("every connected ", kind, " failed ", options_.worker_job_failures,
                     " tasks of this job; the last, from ", worker_id, ": ", reason);
    if (store_->FailJob(job_id, why).ok()) {
      spdlog::warn("event=job_failed job={} error=\"{}\"", job_id, why);
      board_->Notify();
      return absl::OkStatus();
    }
  }
  board_->Notify();
  if (*st == TaskState::kQueued) NotifyWork();
  return absl::OkStatus();
}

std::vector<pb::WorkerInfo> WorkerRegistry::Workers() const {
  std::vector<pb::WorkerInfo> out;
  std::lock_guard<std::mutex> lock(mu_);
  const double now = UnixNow();
  for (const auto& [id, w] : workers_) {
    pb::WorkerInfo i;
    i.set_id(id);
    i.set_kind(w.caps.kind());
    i.set_gl_renderer(w.caps.gl_renderer());
    i.set_cpu(w.caps.cpu());
    i.set_threads(w.caps.threads());
    i.set_hostname(w.caps.hostname());
    i.set_version(w.caps.version());
    i.set_completed_tasks(w.completed);
    i.set_connected_seconds(now - w.connected_at);
    i.set_leased_tasks(w.leased);
    out.push_back(i);
  }
  return out;
}

int WorkerRegistry::Count(pb::WorkerKind kind) const {
  std::lock_guard<std::mutex> lock(mu_);
  int n = 0;
  for (const auto& [id, w] : workers_) n += w.caps.kind() == kind;
  return n;
}

std::vector<std::string> WorkerRegistry::ActiveOn(const std::string& job_id) const {
  std::lock_guard<std::mutex> lock(mu_);
  std::vector<std::string> ids;
  auto it = job_workers_.find(job_id);
  if (it == job_workers_.end()) return ids;
  const double now = UnixNow();
  for (const auto& [w, at] : it->second)
    if (now - at < 10.0) ids.push_back(w);
  std::sort(ids.begin(), ids.end());
  return ids;
}

std::vector<std::pair<std::string, std::string>> WorkerRegistry::UnservedPins() const {
  std::lock_guard<std::mutex> lock(mu_);
  std::set<std::string> served;
  for (const auto& [id, w] : workers_)
    if (w.caps.kind() == pb::WORKER_KIND_BAKER) served.insert(w.caps.gl_renderer());
  std::vector<std::pair<std::string, std::string>> out;
  for (const auto& [job, renderer] : pinned_)
    if (!served.count(renderer)) out.emplace_back(job, renderer);
  return out;
}

void WorkerRegistry::RestorePin(const std::string& job_id, const std::string& gl_renderer) {
  std::lock_guard<std::mutex> lock(mu_);
  pinned_[job_id] = gl_renderer;
}

void WorkerRegistry::ForgetJob(const std::string& job_id) {
  std::lock_guard<std::mutex> lock(mu_);
  pinned_.erase(job_id);
  job_workers_.erase(job_id);
}

int WorkerRegistry::AddWorkListener(std::function<void()> f) {
  std::lock_guard<std::mutex> lock(listeners_mu_);
  listeners_[++next_listener_] = std::move(f);
  return next_listener_;
}

void WorkerRegistry::RemoveWorkListener(int id) {
  std::lock_guard<std::mutex> lock(listeners_mu_);
  listeners_.erase(id);
}

void WorkerRegistry::NotifyWork() {
  std::lock_guard<std::mutex> lock(listeners_mu_);
  for (auto& [id, f] : listeners_) f();
}

}  // namespace rad
