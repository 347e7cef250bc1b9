// Test-only jobs for the scheduling tests and the dispatch benchmark (rad-bench dispatch): a
// running job of `n` noop tasks (Task.noop) that any worker completes at once. They have no
// spec, so the planner never plans them and queries do not list them (server/task_kinds.h).
#pragma once

#include <string>

#include "absl/status/statusor.h"
#include "server/render_service.h"

namespace rad::testing {

absl::StatusOr<std::string> CreateNoopJob(RenderService* service, int n, int priority);

}  // namespace rad::testing
