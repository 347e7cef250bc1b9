// A tracer's serve-mode work: "trace_tile" tasks (worker.proto TraceTileTask). The bake named
// by the task's context is laid out once, loaded with the submitted spec laid over its
// settings (LoadBake) and kept for the job's following tiles. A tile is a pure function of
// (bake, spec, rectangle): bit-identical to the same tile of a local render. Thread-safe:
// several tiles may render at once.
#pragma once

#include <memory>
#include <mutex>
#include <string>

#include "worker/serve/worker_loop.h"
#include "worker/trace/local_trace.h"

namespace rad {

class TraceTaskHandler final : public TaskHandler {
 public:
  // `work_dir`: where bakes are laid out; `build_threads`: for the octree build.
  TraceTaskHandler(std::string work_dir, int build_threads)
      : work_dir_(std::move(work_dir)), build_threads_(build_threads) {}
  absl::StatusOr<std::string> Run(const radiosity::v1::Task& task,
                                  const BlobFetcher& fetch) override;

 private:
  absl::StatusOr<std::shared_ptr<const LoadedBake>> Load(const radiosity::v1::Digest& context,
                                                         const BlobFetcher& fetch);
  std::string work_dir_;
  int build_threads_;
  std::mutex mu_;  // one load at a time; tiles of the loaded bake render concurrently
  std::string context_sha_;
  std::shared_ptr<const LoadedBake> bake_;
};

}  // namespace rad
