// The whole bake in one process: load and validate the scene, resolve the spec, build the
// atlas, solve on GL, evaluate probes, write lightmaps, the baked glTF and report.json.
// Used by `rad-baker bake`, rad-bench and the GL tests.
#pragma once

#include <functional>
#include <string>

#include <nlohmann/json.hpp>

#include "absl/status/statusor.h"
#include "core/atlas.h"
#include "core/job_spec.h"
#include "core/probes.h"
#include "core/radiosity_solver.h"
#include "core/scene.h"
#include "core/scene_loader.h"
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
  Scene scene;
  JobSettings settings;
  Atlas atlas;
  SolveResult solve;
  std::vector<ProbeResult> probes;
  GlGathererStats gl;
  nlohmann::json report;
};

absl::StatusOr<BakeRun> RunBake(const BakeJob& job, EglContext* gl);

// Peak resident memory of this process so far, bytes (getrusage).
int64_t PeakMemoryBytes();

}  // namespace rad
