// The bake's outputs, shared by the local bake (rad-baker bake) and the service (rad-server,
// whose solve runs on its workers): the report.json contents (docs/report.md) and the files
// (lightmaps/*.exr, scene.gltf with scene.bin and textures). No GL here.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "absl/status/statusor.h"
#include "core/bake/atlas.h"
#include "core/bake/probes.h"
#include "core/bake/radiosity_solver.h"
#include "core/scene/job_spec.h"
#include "core/scene/scene.h"

namespace rad {

// What the report says about the gatherer that solved the bake.
struct BakeRendererInfo {
  std::string gl_renderer, gl_version, gl_platform;
  int64_t chunks_drawn = 0, chunks_culled = 0;  // frustum culling of triangle chunks
  int64_t chunks_coarse = 0;    // chunks stood for by a simplified mesh (level of detail)
  int64_t triangles_drawn = 0;  // over all hemicube faces, full and simplified
  // Selected but not drawn, over all faces: hidden, covering no pixel centre (docs/baker.md).
  int64_t triangles_hidden = 0, triangles_no_pixel = 0;
  // Transport rows (counted: the gatherer ran in this process and counted them).
  bool transport_counted = false;
  bool transport_used = false;  // counted: the gatherer used rows (not: > 2^30 page texels)
  int64_t transport_rows_kept = 0, transport_rows_not_kept = 0, transport_rows_applied = 0;
  int64_t transport_bytes = 0, transport_entries = 0;
  // Wall time of the captures in all, of their GL part and of their row building (the two
  // overlap).
  double capture_seconds = 0, capture_gl_seconds = 0, capture_row_seconds = 0;
  // Relight: the job whose transport rows the gatherers reused (empty: they captured their own).
  std::string transport_reused_from;
};

struct BakeReportInputs {
  const Scene* scene = nullptr;
  const JobSettings* settings = nullptr;
  const Atlas* atlas = nullptr;
  const SolveResult* solve = nullptr;
  const std::vector<ProbeResult>* probes = nullptr;
  std::string scene_label;  // the scene's path (local) or submitted name (service)
  BakeRendererInfo renderer;
  double bake_seconds = 0;  // the solve's wall time
};

// Everything but "outputs", "timing" and "peak_memory_bytes" (the caller's).
nlohmann::json BakeReport(const BakeReportInputs& in);

// The probes of the spec, evaluated on the solved lightmap.
std::vector<ProbeResult> EvaluateProbes(const Scene& scene, const Atlas& atlas,
                                        const JobSettings& settings, const Lightmap& lightmap);

// Writes DIR/lightmaps/page_*.exr and DIR/scene.gltf (+ scene.bin, textures); returns the
// report's "outputs" object. INTERNAL if a lightmap value is not finite (a bug).
absl::StatusOr<nlohmann::json> WriteBakeFiles(const Scene& scene, const Atlas& atlas,
                                              const Lightmap& lightmap, const std::string& dir);

// Writes `report` as DIR/report.json (2-space indented, newline-terminated).
absl::Status WriteReportJson(const nlohmann::json& report, const std::string& dir);

}  // namespace rad
