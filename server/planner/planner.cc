#include "server/planner/planner.h"

#include <filesystem>

#include <spdlog/spdlog.h>

#include "server/planner/planner_state.h"

namespace rad {
namespace fs = std::filesystem;
namespace pb = radiosity::v1;

void Planner::Enqueue(const std::vector<std::string>& job_ids) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    pending_.insert(job_ids.begin(), job_ids.end());
  }
  Schedule();
}

void Planner::Schedule() {
  std::lock_guard<std::mutex> lock(mu_);
  for (auto& t : finished_)
    if (t.joinable()) t.join();
  finished_.clear();
  if (*env_.stopping) return;
  while (static_cast<int>(running_.size()) < max_running_ && !pending_.empty()) {
    // Highest priority first, then submission order.
    std::string best;
    int best_prio = 0;
    int64_t best_seq = 0;
    for (auto it = pending_.begin(); it != pending_.end();) {
      const std::string id = *it;
      auto r = env_.store->GetJob(id);
      if (!r.ok() || IsTerminal(r->state)) {
        it = pending_.erase(it);  // cancelled (or removed) while waiting
        continue;
      }
      ++it;
      if (best.empty() || r->priority > best_prio ||
          (r->priority == best_prio && r->seq < best_seq)) {
        best = id;
        best_prio = r->priority;
        best_seq = r->seq;
      }
    }
    if (best.empty()) {
      pending_.clear();
      break;
    }
    pending_.erase(best);
    running_[best] = std::thread([this, best] { Run(best); });
  }
}

void Planner::Stop() {
  std::map<std::string, std::thread> running;
  std::vector<std::thread> finished;
  {
    std::lock_guard<std::mutex> lock(mu_);
    running.swap(running_);
    finished.swap(finished_);
  }
  for (auto& [id, t] : running)
    if (t.joinable()) t.join();
  for (auto& t : finished)
    if (t.joinable()) t.join();
  std::lock_guard<std::mutex> lock(mu_);
  for (auto& t : finished_)
    if (t.joinable()) t.join();
  finished_.clear();
}

void Planner::Run(const std::string& job_id) {
  const absl::Status st = Plan(job_id);
  if (!st.ok() && !*env_.stopping) {
    auto r = env_.store->GetJob(job_id);
    if (r.ok() && !IsTerminal(r->state)) {
      (void)env_.store->SetJobState(job_id, JobState::kFailed, std::string(st.message()));
      spdlog::warn("event=job_failed job={} error=\"{}\"", job_id, std::string(st.message()));
    } else if (r.ok()) {
      spdlog::info("event=job_ended job={} state={}", job_id, JobStateName(r->state));
    }
  }
  {
    std::lock_guard<std::mutex> lock(mu_);
    auto it = running_.find(job_id);
    if (it != running_.end()) {
      finished_.push_back(std::move(it->second));
      running_.erase(it);
    }
  }
  env_.workers->ForgetJob(job_id);
  if (!*env_.stopping) {
    auto r = env_.store->GetJob(job_id);
    if (r.ok() && r->finished_unix > 0)
      durations_->Observe(JobStateName(r->state),
                          std::max(0.0, r->finished_unix - r->submitted_unix));
  }
  reschedule_ = true;
  env_.board->Notify();
}

absl::Status Planner::Plan(const std::string& job_id) {
  JobPlan plan;
  plan.job_id = job_id;
  auto rec = env_.store->GetJob(job_id);
  if (!rec.ok()) return rec.status();
  if (!plan.req.ParseFromString(rec->spec)) return absl::DataLossError("stored job does not parse");
  auto state = ParsePlannerState(rec->meta);
  if (!state.ok()) return state.status();
  plan.state = *std::move(state);
  plan.dir = env_.JobDir(job_id);
  // A job that took the server down while it was planned must not do it again at every start.
  const int starts = plan.state.plan_starts() + 1;
  if (starts > env_.max_plan_starts)
    return absl::ResourceExhaustedError(absl::StrCat(
        "the server stopped without warning ", starts - 1,
        " times while planning this job (out of memory? see its log); not tried again"));
  plan.state.set_plan_starts(starts);
  if (auto st = env_.Save(job_id, plan.state); !st.ok()) return st;
  spdlog::info("event=plan_start job={} start={}", job_id, starts);
  struct GiveBack {  // a graceful stop (or the end) was no crash: the start is given back
    const StageEnv& env;
    const std::string& id;
    ~GiveBack() {
      auto r = env.store->GetJob(id);
      if (!r.ok()) return;
      auto s = ParsePlannerState(r->meta);
      if (!s.ok() || s->plan_starts() <= 0) return;
      s->set_plan_starts(s->plan_starts() - 1);
      (void)env.Save(id, *s);
    }
  } give_back{env_, job_id};

  if (auto st = AnalyseJob(env_, &plan); !st.ok()) return st;
  if (auto st = RunBakeStage(env_, &plan); !st.ok()) return st;
  nlohmann::json report;
  std::vector<pb::OutputFile> outputs;
  if (auto st = StartJobReport(env_, plan, &report, &outputs); !st.ok()) return st;
  const fs::path out_dir = fs::path(plan.dir) / "out";
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (!plan.req.spec().bake_only())
    if (auto st = RunTraceStage(env_, &plan, out_dir.string(), &report, &outputs); !st.ok())
      return st;
  return FinishJob(env_, &plan, out_dir.string(), std::move(report), std::move(outputs));
}

}  // namespace rad
