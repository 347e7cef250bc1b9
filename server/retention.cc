#include "server/retention.h"

#include <algorithm>
#include <filesystem>
#include <set>

#include <spdlog/spdlog.h>

#include "radiosity/v1/job.pb.h"
#include "server/planner/planner_state.h"

namespace rad {
namespace fs = std::filesystem;

RetentionResult RunRetention(JobStore* store, BlobStore* blobs, const std::string& jobs_dir,
                             double retention_seconds, double now_unix) {
  RetentionResult out;
  const double cutoff = now_unix - retention_seconds;
  auto jobs = store->ListJobs();
  if (!jobs.ok()) return out;
  std::set<std::string> referenced;
  // Blobs written or reused (BlobStore::Put refreshes the time of an existing blob) since the
  // oldest unfinished job was submitted may be what its tasks name (bake contexts, lightmaps):
  // kept whatever their age. (File times come from the kernel's coarse clock, a tick behind
  // the job's submission time: 2 s of slack.)
  double oldest_active = now_unix;
  for (const JobRecord& j : *jobs)
    if (!IsTerminal(j.state)) oldest_active = std::min(oldest_active, j.submitted_unix - 2.0);
  for (const JobRecord& j : *jobs) {
    if (IsTerminal(j.state) && j.finished_unix > 0 && j.finished_unix < cutoff) {
      std::error_code ec;
      fs::remove_all(fs::path(jobs_dir) / j.id, ec);
      if (store->DeleteJob(j.id).ok()) out.jobs_removed.push_back(j.id);
      continue;
    }
    radiosity::v1::SubmitJobRequest req;
    if (req.ParseFromString(j.spec))
      for (const radiosity::v1::SceneFile& f : req.files()) referenced.insert(f.digest().sha256());
    if (auto state = ParsePlannerState(j.meta); state.ok()) {
      for (const radiosity::v1::OutputFile& f : state->bake().files())
        referenced.insert(f.digest().sha256());
      for (const radiosity::v1::OutputFile& f : state->outputs())
        referenced.insert(f.digest().sha256());
    }
  }
  for (const BlobStore::Entry& e : blobs->List())
    if (!referenced.count(e.digest.sha256) && e.mtime_unix < cutoff &&
        e.mtime_unix < oldest_active) {
      if (blobs->Remove(e.digest).ok()) ++out.blobs_removed;
    }
  if (!out.jobs_removed.empty() || out.blobs_removed > 0)
    spdlog::info("event=retention jobs_removed={} blobs_removed={}", out.jobs_removed.size(),
                 out.blobs_removed);
  return out;
}

}  // namespace rad
