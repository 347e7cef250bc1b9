// The one bake pipeline, in two halves around the solve, shared by every front end:
// `rad-baker bake` (worker/bake/baker.cc), the baker's gather-task handler
// (worker/bake/bake_task.cc), the server's bake stage (server/planner/bake_stage.cc) and
// rad-bench. A service bake equals a local bake bit for bit because both run these functions
// with the same inputs; only the Gatherer differs (GL on this process, or gather tasks on
// workers that run the same GL gatherer).
//
//   prepare: load and validate the scene, resolve the spec, build the atlas;
//   solve:   SolveRadiosity (core/bake/radiosity_solver.h) with the caller's Gatherer;
//   finish:  probes, lightmap EXRs, the baked glTF, report.json.
//
// No GL, no gRPC. Not thread-safe per PreparedBake (plain data).
#pragma once

#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "absl/status/statusor.h"
#include "core/bake/atlas.h"
#include "core/bake/bake_report.h"
#include "core/bake/probes.h"
#include "core/bake/radiosity_solver.h"
#include "core/scene/job_spec.h"
#include "core/scene/scene.h"
#include "core/scene/scene_loader.h"

namespace rad {

struct PreparedBake {
  Scene scene;
  JobSettings settings;  // the spec with every default applied (relative to the scene's bounds)
  Atlas atlas;           // empty until BuildBakeAtlas
  double load_seconds = 0, atlas_seconds = 0;
};

// Loads the scene and resolves the spec against its bounds. Errors name the file and line,
// the glTF element or the spec field.
absl::StatusOr<PreparedBake> LoadBakeInputs(const std::string& scene_path,
                                            const radiosity::v1::JobSpec& spec,
                                            const SceneLimits& limits);
// Charts and packs the atlas at settings.bake.texel_size / max_page_size; RESOURCE_EXHAUSTED
// (naming bake.texel_size) over `max_texels` page texels.
absl::Status BuildBakeAtlas(PreparedBake* bake, uint64_t max_texels = AtlasOptions{}.max_texels);
// LoadBakeInputs + BuildBakeAtlas, logging the scene's size.
absl::StatusOr<PreparedBake> PrepareBake(const std::string& scene_path,
                                         const radiosity::v1::JobSpec& spec,
                                         const SceneLimits& limits);

// An in-memory scene with explicit bake settings (every other setting at its default), its
// atlas built: the pipeline's entry for tests and benchmarks that make scenes in code.
absl::StatusOr<PreparedBake> PrepareBakeOf(Scene scene, const BakeSettings& bake);

struct BakeFinishInputs {
  std::string scene_label;  // the scene's path (local) or submitted name (service)
  BakeRendererInfo renderer;
  double bake_seconds = 0;  // the solve's wall time
  std::string out_dir;      // empty: write nothing
  // Called after the files are written, before report.json is: adds the caller's "timing"
  // (and anything else it measures) to the report.
  std::function<void(nlohmann::json* report)> complete_report;
};

struct FinishedBake {
  std::vector<ProbeResult> probes;
  nlohmann::json report;  // as written to out_dir/report.json (docs/report.md)
};

// Probes on the solved lightmap, the report, and (with out_dir) lightmaps/page_*.exr,
// scene.gltf (+ scene.bin, textures) and report.json.
absl::StatusOr<FinishedBake> FinishBake(const PreparedBake& bake, const SolveResult& solve,
                                        const BakeFinishInputs& in);

}  // namespace rad
