// The kinds of tasks in the job store, and which jobs are test jobs.
#pragma once

#include "server/job_store.h"

namespace rad {

inline constexpr const char* kGatherTask = "gather";         // worker.proto GatherTask
inline constexpr const char* kTraceTileTask = "trace_tile";  // worker.proto TraceTileTask
// Test-only: tasks any worker completes at once (Task.noop), created by testing/noop_jobs.h
// for the dispatch benchmark and the scheduling tests. Their jobs have no spec.
inline constexpr const char* kNoopTask = "noop";

// A job made by testing/noop_jobs.h: no submitted spec, never planned, not listed or counted.
inline bool IsTestJob(const JobRecord& j) { return j.spec.empty(); }

}  // namespace rad
