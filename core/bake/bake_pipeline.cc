#include "core/bake/bake_pipeline.h"

#include <chrono>

#include <spdlog/spdlog.h>

#include "core/bake/bake_report.h"
#include "core/util/clock.h"

namespace rad {
absl::StatusOr<PreparedBake> LoadBakeInputs(const std::string& scene_path,
                                            const radiosity::v1::JobSpec& spec,
                                            const SceneLimits& limits) {
  const auto t0 = std::chrono::steady_clock::now();
  PreparedBake out;
  auto scene = LoadScene(scene_path, limits);
  if (!scene.ok()) return scene.status();
  out.scene = *std::move(scene);
  out.load_seconds = SecondsSince(t0);
  auto settings = ResolveJobSpec(spec, out.scene.bounds, out.scene.cameras, &out.scene);
  if (!settings.ok()) return settings.status();
  out.settings = *std::move(settings);
  if (auto st = LoadEnvironment(out.settings.environment, limits, &out.scene); !st.ok()) return st;
  return out;
}

absl::Status BuildBakeAtlas(PreparedBake* bake, uint64_t max_texels) {
  const auto t0 = std::chrono::steady_clock::now();
  AtlasOptions ao;
  ao.max_texels = max_texels;
  ao.texel_size = bake->settings.bake.texel_size;
  ao.max_page_size = bake->settings.bake.max_page_size;
  auto atlas = BuildAtlas(bake->scene, ao);
  if (!atlas.ok()) return atlas.status();
  bake->atlas = *std::move(atlas);
  bake->atlas_seconds = SecondsSince(t0);
  return absl::OkStatus();
}

absl::StatusOr<PreparedBake> PrepareBake(const std::string& scene_path,
                                         const radiosity::v1::JobSpec& spec,
                                         const SceneLimits& limits) {
  auto bake = LoadBakeInputs(scene_path, spec, limits);
  if (!bake.ok()) return bake.status();
  if (auto st = BuildBakeAtlas(&*bake); !st.ok()) return st;
  const Atlas& a = bake->atlas;
  spdlog::info("scene={} triangles={} texels={} pages={}x{}x{} charts={}", scene_path,
               bake->scene.TriangleCount(), a.texels.size(), a.page_width, a.page_height,
               a.page_count, a.charts.size());
  return bake;
}

absl::StatusOr<PreparedBake> PrepareBakeOf(Scene scene, const BakeSettings& bake) {
  PreparedBake out;
  out.scene = std::move(scene);
  out.settings.bake = bake;
  if (auto st = BuildBakeAtlas(&out); !st.ok()) return st;
  return out;
}

absl::StatusOr<FinishedBake> FinishBake(const PreparedBake& bake, const SolveResult& solve,
                                        const BakeFinishInputs& in) {
  FinishedBake out;
  out.probes = EvaluateProbes(bake.scene, bake.atlas, bake.settings, solve.lightmap);
  BakeReportInputs r;
  r.scene = &bake.scene;
  r.settings = &bake.settings;
  r.atlas = &bake.atlas;
  r.solve = &solve;
  r.probes = &out.probes;
  r.scene_label = in.scene_label;
  r.renderer = in.renderer;
  r.bake_seconds = in.bake_seconds;
  out.report = BakeReport(r);
  if (!in.out_dir.empty()) {
    auto outputs = WriteBakeFiles(bake.scene, bake.atlas, solve.lightmap, in.out_dir);
    if (!outputs.ok()) return outputs.status();
    out.report["outputs"] = *outputs;
  }
  if (in.complete_report) in.complete_report(&out.report);
  if (!in.out_dir.empty())
    if (auto st = WriteReportJson(out.report, in.out_dir); !st.ok()) return st;
  return out;
}

}  // namespace rad
