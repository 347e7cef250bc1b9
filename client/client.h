// The thin client's calls (used by `rad`, the integration tests and rad-bench): upload a
// scene and submit it, follow a job (rejoining the stream when the server restarts), fetch
// its outputs, list, cancel, list workers. No GL, no server internals.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <grpcpp/grpcpp.h>

#include "absl/status/statusor.h"
#include "radiosity/v1/job.grpc.pb.h"

namespace rad {

class RadClient {
 public:
  explicit RadClient(std::shared_ptr<grpc::Channel> channel);

  // Uploads what the server lacks of the scene's files (core/scene/scene_files.h), then submits.
  absl::StatusOr<radiosity::v1::Job> Submit(const std::string& scene_path,
                                            const radiosity::v1::JobSpec& spec, int priority);
  absl::StatusOr<radiosity::v1::Job> Get(const std::string& job_id);
  // Streams the job's events into `on_event` until it ends; when the stream breaks with
  // UNAVAILABLE (server restarting) it calls WatchJob again, for up to `rejoin_seconds` of
  // continuous unavailability. Returns the final job.
  absl::StatusOr<radiosity::v1::Job> Watch(
      const std::string& job_id, const std::function<void(const radiosity::v1::Job&)>& on_event,
      double rejoin_seconds = 300);
  // Writes every output of a succeeded job under `out_dir` (names as in Job.outputs).
  // FAILED_PRECONDITION unless the job succeeded.
  absl::Status Fetch(const std::string& job_id, const std::string& out_dir);
  absl::StatusOr<std::vector<radiosity::v1::Job>> List();
  absl::StatusOr<radiosity::v1::Job> Cancel(const std::string& job_id);
  absl::StatusOr<std::vector<radiosity::v1::WorkerInfo>> Workers();

 private:
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<radiosity::v1::JobService::Stub> jobs_;
};

// One line describing a job's progress ("bake pass 3/64 texels 1200/5000 ...").
std::string ProgressLine(const radiosity::v1::Job& job);
const char* StateName(radiosity::v1::JobState s);

}  // namespace rad
