#include "server/metrics.h"

#include <array>

#include "absl/strings/str_cat.h"
#include "server/task_kinds.h"

namespace rad {
namespace {

void Metric(std::string* out, const char* name, const char* type, const char* help) {
  absl::StrAppend(out, "# HELP ", name, " ", help, "\n# TYPE ", name, " ", type, "\n");
}

}  // namespace

void JobDurations::Observe(const std::string& state, double d) {
  std::lock_guard<std::mutex> lock(mu_);
  Histogram& h = by_state_[state];
  for (int i = 0; i < kBuckets; ++i) h.buckets[i] += d <= kBounds[i];
  ++h.count;
  h.sum += d;
}

void JobDurations::AppendText(std::string* out) const {
  Metric(out, "rad_job_duration_seconds", "histogram", "Submission to end, by final state.");
  std::lock_guard<std::mutex> lock(mu_);
  for (const auto& [state, h] : by_state_) {
    for (int i = 0; i < kBuckets; ++i)
      absl::StrAppend(out, "rad_job_duration_seconds_bucket{state=\"", state, "\",le=\"",
                      i + 1 < kBuckets ? absl::StrCat(kBounds[i]) : "+Inf", "\"} ", h.buckets[i],
                      "\n");
    absl::StrAppend(out, "rad_job_duration_seconds_sum{state=\"", state, "\"} ", h.sum, "\n");
    absl::StrAppend(out, "rad_job_duration_seconds_count{state=\"", state, "\"} ", h.count, "\n");
  }
}

std::string MetricsText(const MetricsInputs& in) {
  std::string out;
  Metric(&out, "rad_tasks", "gauge", "Tasks of unfinished jobs by kind (stage) and state.");
  std::map<std::string, std::array<int64_t, 2>> depth;
  for (const char* k : {kGatherTask, kTraceTileTask}) depth[k] = {0, 0};
  if (auto totals = in.store->TaskTotals(); totals.ok())
    for (const auto& [key, n] : *totals)
      depth[key.first][key.second == TaskState::kQueued ? 0 : 1] += n;
  for (const auto& [kind, n] : depth) {
    absl::StrAppend(&out, "rad_tasks{kind=\"", kind, "\",state=\"queued\"} ", n[0], "\n");
    absl::StrAppend(&out, "rad_tasks{kind=\"", kind, "\",state=\"leased\"} ", n[1], "\n");
  }
  Metric(&out, "rad_jobs", "gauge", "Jobs by state.");
  std::map<std::string, int64_t> jobs;
  for (JobState st : {JobState::kQueued, JobState::kRunning, JobState::kSucceeded,
                      JobState::kFailed, JobState::kCancelled})
    jobs[JobStateName(st)] = 0;
  if (auto all = in.store->ListJobs(); all.ok())
    for (const JobRecord& j : *all)
      if (!IsTestJob(j)) ++jobs[JobStateName(j.state)];
  for (const auto& [state, n] : jobs)
    absl::StrAppend(&out, "rad_jobs{state=\"", state, "\"} ", n, "\n");
  Metric(&out, "rad_workers", "gauge", "Connected workers by kind.");
  absl::StrAppend(&out, "rad_workers{kind=\"baker\"} ", in.bakers, "\n");
  absl::StrAppend(&out, "rad_workers{kind=\"tracer\"} ", in.tracers, "\n");
  struct Counter {
    const char* name;
    const std::atomic<int64_t>* value;
    const char* help;
  };
  const ServiceCounters& c = *in.counters;
  const Counter counters[] = {
      {"rad_tasks_leased_total", &c.leased, "Task leases handed out."},
      {"rad_tasks_completed_total", &c.completed, "Task results accepted."},
      {"rad_tasks_failed_total", &c.failed,
       "Tasks a worker reported as failed (retried until max attempts)."},
      {"rad_tasks_retried_total", &c.retried, "Failed tasks queued again for another attempt."},
      {"rad_tasks_handed_back_total", &c.handed_back,
       "Tasks handed back by stopping workers (retried, no attempt used)."},
      {"rad_results_rejected_total", &c.rejected,
       "Task results refused as malformed or not finite (a failed attempt, retried)."},
      {"rad_leases_expired_total", &c.expired, "Leases that expired without heartbeat (retried)."},
      {"rad_leases_released_total", &c.released,
       "Leases returned when a worker's session ended (retried)."},
      {"rad_hemicubes_gathered_total", &c.hemicubes,
       "Hemicubes gathered by bakers (texels/s: rate of this)."},
      {"rad_rays_traced_total", &c.rays, "Rays traced by tracers (rays/s: rate of this)."}};
  for (const Counter& k : counters) {
    Metric(&out, k.name, "counter", k.help);
    absl::StrAppend(&out, k.name, " ", k.value->load(), "\n");
  }
  in.durations->AppendText(&out);
  return out;
}

}  // namespace rad
