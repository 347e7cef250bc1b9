// Submission checks and the analyse stage's helpers: what Submit validates before a job is
// queued, how its files are laid out on the server, and its bake key.
#pragma once

#include <string>

#include "absl/status/statusor.h"
#include "cas/blob_store.h"
#include "core/scene/job_spec.h"
#include "radiosity/v1/job.pb.h"

namespace rad {

struct SubmitLimits {
  int64_t max_job_input_bytes = 16ll << 30;  // all files of one job
};

// The request's own fields: file count and names (each once, allowlisted), digests, the
// scene among the files, the priority range, the total size. INVALID_ARGUMENT naming the
// field, RESOURCE_EXHAUSTED over the size limit.
absl::Status ValidateSubmission(const radiosity::v1::SubmitJobRequest& req,
                                const SubmitLimits& limits);

// Lays the job's files out under `dir` (hard links to the blobs, or copies); returns the
// scene's path. FAILED_PRECONDITION for a blob the server does not have.
absl::StatusOr<std::string> MaterializeInputs(const BlobStore& blobs,
                                              const radiosity::v1::SubmitJobRequest& req,
                                              const std::string& dir);

// Everything the bake result depends on: this build, the scene's files by name and digest,
// the resolved bake settings and probes. Jobs with equal keys share one bake.
std::string BakeKey(const radiosity::v1::SubmitJobRequest& req, const JobSettings& settings);

// A loader error about a file under `input_dir`, with that directory stripped from the
// message (clients know their files by the names they submitted).
absl::Status WithoutInputDir(const absl::Status& st, const std::string& input_dir);

}  // namespace rad
