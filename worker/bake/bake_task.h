// A baker's serve-mode work: "gather" tasks (worker.proto GatherTask) on the GL gatherer.
// The scene, atlas and gatherer are built once per bake context (the bake pipeline's
// prepare half, core/bake/bake_pipeline.h) and kept for the job's
// following tasks; the previous pass's lightmap is uploaded once per pass. Results are
// bit-identical to the same points gathered in a local bake (GlGatherer's contract).
// Relight: when a new context has the transport key of the one held (core/bake/transport.h:
// same geometry, atlas and gather settings; other Kd or Ke), the gatherer and its rows are
// kept and relit with the new scene's materials instead of being built again, so the new
// job's gathers of texels whose rows are kept render nothing (the same values a new gatherer
// would give).
// Knows GL, not gRPC. One thread (the one whose EGL context is current).
#pragma once

#include <memory>
#include <string>

#include "core/bake/bake_pipeline.h"
#include "worker/bake/egl_context.h"
#include "worker/bake/gl_gatherer.h"
#include "worker/serve/worker_loop.h"

namespace rad {

class BakeTaskHandler final : public TaskHandler {
 public:
  // `work_dir`: where the scenes of bake contexts are laid out.
  BakeTaskHandler(EglContext* gl, std::string work_dir) : gl_(gl), work_dir_(std::move(work_dir)) {}
  absl::StatusOr<std::string> Run(const radiosity::v1::Task& task,
                                  const BlobFetcher& fetch) override;

 private:
  struct Context {
    PreparedBake bake;  // scene, settings, atlas
    std::unique_ptr<GlGatherer> gatherer;
    std::string lightmap_sha;
    std::string job_id;         // the job whose task brought the context
    std::string transport_key;  // TransportKey of the bake
    std::string reused_from;    // the job whose context's gatherer was relit for this one
  };
  // The context of `task` (ctx_ made from its BakeContext blob, reusing the held gatherer
  // where the transport keys match).
  absl::Status LoadContext(const radiosity::v1::Task& task, const BlobFetcher& fetch);
  EglContext* gl_;
  std::string work_dir_;
  std::string context_sha_;
  std::unique_ptr<Context> ctx_;
};

}  // namespace rad
