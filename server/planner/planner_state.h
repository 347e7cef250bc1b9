// The planner's durable notes about a job (proto/radiosity/v1/planner_state.proto), stored in
// the job store's `meta` column. One parser for every reader (planner stages, queries,
// retention).
#pragma once

#include <string>

#include "absl/status/statusor.h"
#include "radiosity/v1/planner_state.pb.h"

namespace rad {

// Empty meta: an empty state (the job has not been planned yet). Meta written by a server
// before 0.1.0's planner-state message (JSON) is read too, so jobs resume across the upgrade.
// DATA_LOSS when neither parses.
absl::StatusOr<radiosity::v1::PlannerState> ParsePlannerState(const std::string& meta);
std::string SerializePlannerState(const radiosity::v1::PlannerState& state);

}  // namespace rad
