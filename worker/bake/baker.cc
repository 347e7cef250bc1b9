#include "worker/bake/baker.h"

#include <sys/resource.h>

#include <chrono>

#include <spdlog/spdlog.h>

#include "absl/strings/str_cat.h"
#include "core/bake_report.h"

namespace rad {
namespace {

double Since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

int64_t PeakMemoryBytes() {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return static_cast<int64_t>(ru.ru_maxrss) * 1024;
}

absl::StatusOr<BakeRun> RunBake(const BakeJob& job, EglContext* gl) {
  using nlohmann::json;
  const auto t_start = std::chrono::steady_clock::now();
  BakeRun run;
  auto scene = LoadScene(job.scene_path, job.limits);
  if (!scene.ok()) return scene.status();
  run.scene = *std::move(scene);
  const double t_load = Since(t_start);
  auto settings = ResolveJobSpec(job.spec, run.scene.bounds);
  if (!settings.ok()) return settings.status();
  run.settings = *settings;
  const BakeSettings& bs = run.settings.bake;

  const auto t_atlas0 = std::chrono::steady_clock::now();
  AtlasOptions ao;
  ao.texel_size = bs.texel_size;
  ao.max_page_size = bs.max_page_size;
  auto atlas = BuildAtlas(run.scene, ao);
  if (!atlas.ok()) return atlas.status();
  run.atlas = *std::move(atlas);
  const double t_atlas = Since(t_atlas0);
  spdlog::info("scene={} triangles={} texels={} pages={}x{}x{} charts={}", job.scene_path,
               run.scene.TriangleCount(), run.atlas.texels.size(), run.atlas.page_width,
               run.atlas.page_height, run.atlas.page_count, run.atlas.charts.size());

  GlGathererOptions go;
  go.hemicube_resolution = bs.hemicube_resolution;
  go.batch_size = bs.batch_size;
  auto gatherer = GlGatherer::Create(run.scene, run.atlas, go);
  if (!gatherer.ok()) return gatherer.status();
  const auto t_bake0 = std::chrono::steady_clock::now();
  SolveOptions so;
  so.shards = job.shards;
  so.on_pass = [&](const PassStats& p) {
    spdlog::info(
        "pass={} residual={:.3e} estimated_error={:.3e} gathered={} interpolated={} skipped={} "
        "seconds={:.2f}",
        p.pass, p.residual, p.estimated_error, p.gathered, p.interpolated,
        p.skipped_converged + p.skipped_invalid, p.seconds);
    if (job.on_pass) job.on_pass(p);
  };
  auto solved = SolveRadiosity(run.scene, run.atlas, bs, gatherer->get(), so);
  if (!solved.ok()) return solved.status();
  run.solve = *std::move(solved);
  const double t_bake = Since(t_bake0);
  run.gl = (*gatherer)->stats();

  run.probes = EvaluateProbes(run.scene, run.atlas, run.settings, run.solve.lightmap);
  BakeReportInputs in;
  in.scene = &run.scene;
  in.settings = &run.settings;
  in.atlas = &run.atlas;
  in.solve = &run.solve;
  in.probes = &run.probes;
  in.scene_label = job.scene_path;
  in.gl_renderer = gl->renderer();
  in.gl_version = gl->version();
  in.gl_platform = gl->platform();
  in.chunks_drawn = run.gl.chunks_drawn;
  in.chunks_culled = run.gl.chunks_culled;
  in.bake_seconds = t_bake;
  json report = BakeReport(in);
  if (!job.out_dir.empty()) {
    auto outputs = WriteBakeFiles(run.scene, run.atlas, run.solve.lightmap, job.out_dir);
    if (!outputs.ok()) return outputs.status();
    report["outputs"] = *outputs;
  }
  report["timing"] = {{"load_seconds", t_load},
                      {"atlas_seconds", t_atlas},
                      {"bake_seconds", t_bake},
                      {"total_seconds", Since(t_start)}};
  report["peak_memory_bytes"] = PeakMemoryBytes();
  if (!job.out_dir.empty())
    if (auto st = WriteReportJson(report, job.out_dir); !st.ok()) return st;
  run.report = std::move(report);
  return run;
}

}  // namespace rad
