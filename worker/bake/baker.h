// `rad-baker bake`: the bake pipeline (core/bake/bake_pipeline.h) in one process with the GL
// gatherer. Used by rad-baker, rad-bench and the GL tests.
#pragma once

#include <functional>
#include <string>

#include <nlohmann/json.hpp>

#include "absl/status/statusor.h"
#include "core/bake/bake_pipeline.h"
#include "worker/bake/egl_context.h"
#include "worker/bake/gl_gatherer.h"

namespace rad {

struct BakeJob {
  std::string scene_path;
  radiosity::v1::JobSpec spec;
  std::string out_dir;  // empty: write nothing
  SceneLimits limits;
  int shards = 1;
  std::function<void(const PassStats&)> on_pass;
};

struct BakeRun {
  PreparedBake bake;  // scene, resolved settings, atlas
  SolveResult solve;
  std::vector<ProbeResult> probes;
  GlGathererStats gl;
  nlohmann::json report;
};

absl::StatusOr<BakeRun> RunBake(const BakeJob& job, EglContext* gl);

}  // namespace rad
