#include "testing/noop_jobs.h"

#include "server/task_kinds.h"

namespace rad::testing {

absl::StatusOr<std::string> CreateNoopJob(RenderService* service, int n, int priority) {
  auto rec = service->jobs()->CreateJob(priority, "");
  if (!rec.ok()) return rec.status();
  std::vector<std::pair<std::string, std::string>> tasks(n, {kNoopTask, ""});
  if (auto st = service->jobs()->AddTasks(rec->id, tasks); !st.ok()) return st;
  service->workers()->NotifyWork();
  return rec->id;
}

}  // namespace rad::testing
