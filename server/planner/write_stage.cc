// The write stage: the job's report.json (the bake's report with the image and service
// sections added) and its outputs, recorded before the job is marked SUCCEEDED.
#include <filesystem>
#include <fstream>
#include <map>

#include <spdlog/spdlog.h>

#include "core/bake/bake_report.h"
#include "core/util/clock.h"
#include "rpc/convert.h"
#include "server/planner/stage.h"

namespace rad {
namespace fs = std::filesystem;
namespace pb = radiosity::v1;

absl::Status StartJobReport(const StageEnv& env, const JobPlan& plan, nlohmann::json* report,
                            std::vector<pb::OutputFile>* outputs) {
  for (const pb::OutputFile& f : plan.state.bake().files()) {
    if (f.name() != "report.json") {
      outputs->push_back(f);
      continue;
    }
    auto p = env.blobs->PathOf(FromProto(f.digest()));
    if (!p.ok()) return p.status();
    std::ifstream in(*p);
    *report = nlohmann::json::parse(in, nullptr, false);
  }
  if (!report->is_object()) return absl::DataLossError("the bake's report.json is missing");
  return absl::OkStatus();
}

absl::Status FinishJob(const StageEnv& env, JobPlan* plan, const std::string& out_dir,
                       nlohmann::json report, std::vector<pb::OutputFile> outputs) {
  const std::string& job_id = plan->job_id;
  auto rec = env.store->GetJob(job_id);
  report["service"] = {{"job_id", job_id},
                       {"bake_cached", !plan->state.bake_cached_from().empty()},
                       {"bake_cached_from", plan->state.bake_cached_from()},
                       {"gl_renderer", rec.ok() ? rec->gl_renderer : ""},
                       {"tasks", rec.ok() ? rec->tasks_total : 0},
                       {"plan_seconds_this_run", SecondsSince(plan->started)},
                       {"skipped", plan->skipped}};
  // Which workers did the job's tasks (the ones whose results were recorded), per kind.
  std::map<std::string, std::map<std::string, int64_t>> by_kind;
  if (auto tasks = env.store->Tasks(job_id); tasks.ok())
    for (const TaskRecord& t : *tasks)
      if (!t.done_by.empty()) ++by_kind[t.kind][t.done_by];
  nlohmann::json workers = nlohmann::json::object();
  for (const auto& [kind, counts] : by_kind) workers[kind] = counts;
  report["service"]["workers"] = workers;
  nlohmann::json names = nlohmann::json::array();
  for (const pb::OutputFile& o : outputs) names.push_back(o.name());
  names.push_back("report.json");
  report["outputs"] = {{"files", names}};
  if (auto st = WriteReportJson(report, out_dir); !st.ok()) return st;
  auto rd = env.blobs->PutFile((fs::path(out_dir) / "report.json").string());
  if (!rd.ok()) return rd.status();
  pb::OutputFile r;
  r.set_name("report.json");
  *r.mutable_digest() = ToProto(*rd);
  outputs.push_back(std::move(r));
  plan->state.mutable_outputs()->Assign(outputs.begin(), outputs.end());
  if (auto st = env.Save(job_id, plan->state); !st.ok()) return st;
  // The job may have been cancelled meanwhile: only a job that has not ended succeeds
  // (SetJobState refuses the others in the same statement).
  if (auto st = env.store->SetJobState(job_id, JobState::kSucceeded, ""); !st.ok())
    return st.code() == absl::StatusCode::kFailedPrecondition ? absl::CancelledError(st.message())
                                                              : st;  // cancelled meanwhile
  env.Progress(job_id, [](pb::Progress* p) {
    p->set_stage("done");
    p->set_eta_seconds(0);
  });
  spdlog::info("event=job_succeeded job={} seconds={:.2f} outputs={}", job_id,
               SecondsSince(plan->started), outputs.size());
  return absl::OkStatus();
}

}  // namespace rad
