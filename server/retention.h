// Retention: finished jobs older than the retention period are deleted with their job
// directories, and blobs that no remaining job references (inputs, bake files, outputs) and
// that are older than the period are removed. Run every minute by the service's background
// thread. Thread-safe (the stores are).
#pragma once

#include <string>
#include <vector>

#include "cas/blob_store.h"
#include "server/job_store.h"

namespace rad {

struct RetentionResult {
  std::vector<std::string> jobs_removed;
  int blobs_removed = 0;
};

// `jobs_dir`: DATA/jobs (each job's files under jobs_dir/<id>).
RetentionResult RunRetention(JobStore* store, BlobStore* blobs, const std::string& jobs_dir,
                             double retention_seconds, double now_unix);

}  // namespace rad
