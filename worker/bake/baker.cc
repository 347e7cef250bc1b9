#include "worker/bake/baker.h"

#include <sys/resource.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>

#include <spdlog/spdlog.h>

#include "absl/strings/str_cat.h"
#include "core/baked_scene.h"
#include "core/lightmap.h"

namespace rad {
namespace {

double Since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

nlohmann::json V3(const vec3& v) { return {v.x, v.y, v.z}; }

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

  const double probe_radius = 0.01 * run.scene.bounds.Diagonal();
  for (const ProbeSpec& p : run.settings.probes)
    run.probes.push_back(EvaluateProbe(run.scene, run.atlas, run.solve.lightmap, p, probe_radius));

  // NaN/Inf never reaches an output.
  for (const vec3& v : run.solve.lightmap.texels)
    if (!IsFinite(v))
      return absl::InternalError("non-finite lightmap value (a bug: please report with the scene)");

  json report;
  report["project"] = {{"name", "radiosity"}, {"version", RAD_VERSION}, {"commit", RAD_GIT_COMMIT}};
  report["scene"] = {{"path", job.scene_path},
                     {"triangles", run.scene.TriangleCount()},
                     {"materials", run.scene.materials.size()},
                     {"textures", run.scene.textures.size()},
                     {"degenerate_triangles_dropped", run.scene.degenerate_dropped},
                     {"bounds_min", V3(run.scene.bounds.lo)},
                     {"bounds_max", V3(run.scene.bounds.hi)},
                     {"lightmap_uvs", run.scene.uv1.empty() ? "atlas" : "TEXCOORD_1"}};
  report["settings"] = SettingsToJson(run.settings);
  report["atlas"] = {
      {"pages", run.atlas.page_count},        {"page_width", run.atlas.page_width},
      {"page_height", run.atlas.page_height}, {"charts", run.atlas.charts.size()},
      {"texels", run.atlas.texels.size()},    {"overlapping_texels", run.atlas.overlapping_texels}};
  report["gl"] = {
      {"renderer", gl->renderer()}, {"version", gl->version()}, {"platform", gl->platform()}};
  json passes = json::array();
  for (const PassStats& p : run.solve.passes)
    passes.push_back({{"pass", p.pass},
                      {"residual", p.residual},
                      {"estimated_error", p.estimated_error},
                      {"decay_ratio", V3(p.ratio)},
                      {"decay_ratio_measured", p.ratio_measured},
                      {"extrapolated", p.extrapolated},
                      {"hemicubes_rendered", p.gathered},
                      {"texels_interpolated", p.interpolated},
                      {"texels_skipped_converged", p.skipped_converged},
                      {"texels_skipped_inside_geometry", p.skipped_invalid},
                      {"seconds", p.seconds}});
  report["passes"] = passes;
  report["stop_reason"] = run.solve.stop_reason;
  report["estimated_remaining_error"] =
      run.solve.passes.empty() ? 0.0 : run.solve.passes.back().estimated_error;
  report["hemicubes"] = {{"rendered", run.solve.total_gathered},
                         {"interpolated", run.solve.total_interpolated},
                         {"skipped", run.solve.total_skipped},
                         {"per_second", t_bake > 0 ? run.solve.total_gathered / t_bake : 0.0},
                         {"octree_chunks_drawn", run.gl.chunks_drawn},
                         {"octree_chunks_culled", run.gl.chunks_culled}};
  json skipped = json::array();
  if (run.solve.stop_reason == "no_emitters")
    skipped.push_back({{"what", "gather"},
                       {"reason", "no emitting material in the scene: lightmaps are zero"},
                       {"count", run.atlas.texels.size()}});
  if (run.solve.stop_reason == "no_emitter_reachable")
    skipped.push_back({{"what", "passes after 1"},
                       {"reason", "no texel sees an emitter"},
                       {"count", bs.max_passes - 1}});
  int64_t conv = 0, inside = 0;
  for (const PassStats& p : run.solve.passes) {
    conv += p.skipped_converged;
    inside += p.skipped_invalid;
  }
  skipped.push_back({{"what", "texel gathers"},
                     {"reason", "neighbourhood converged in the previous pass"},
                     {"count", conv}});
  skipped.push_back(
      {{"what", "texel gathers"},
       {"reason", "inside or facing closed geometry (hemicube saw mostly back faces in pass 1)"},
       {"count", inside}});
  skipped.push_back({{"what", "texel gathers"},
                     {"reason", "interpolated between agreeing neighbours (adaptive sampling)"},
                     {"count", run.solve.total_interpolated}});
  skipped.push_back({{"what", "octree chunks"},
                     {"reason", "outside a hemicube face's frustum"},
                     {"count", run.gl.chunks_culled}});
  report["skipped"] = skipped;
  report["invalid_texels"] = run.solve.invalid_texels;
  json probes = json::array();
  for (const ProbeResult& p : run.probes) {
    json jp = {{"position", {p.spec.position.x, p.spec.position.y, p.spec.position.z}},
               {"normal", {p.spec.normal.x, p.spec.normal.y, p.spec.normal.z}}};
    if (!p.error.empty()) {
      jp["error"] = p.error;
    } else {
      jp["surface_point"] = V3(p.surface_point);
      jp["radiance"] = V3(p.radiance);
      jp["irradiance"] = V3(p.irradiance);
    }
    probes.push_back(jp);
  }
  report["probes"] = probes;
  report["warnings"] = run.scene.warnings;
  if (run.atlas.overlapping_texels > 0)
    report["warnings"].push_back(
        absl::StrCat(run.atlas.overlapping_texels,
                     " lightmap texels are claimed by overlapping TEXCOORD_1 charts"));

  if (!job.out_dir.empty()) {
    namespace fs = std::filesystem;
    auto files =
        WriteLightmapExr(run.solve.lightmap, (fs::path(job.out_dir) / "lightmaps").string());
    if (!files.ok()) return files.status();
    if (auto st = WriteBakedGltf(run.scene, run.atlas, *files, job.out_dir); !st.ok()) return st;
    json lm = json::array();
    for (const std::string& f : *files) lm.push_back(absl::StrCat("lightmaps/", f));
    report["outputs"] = {{"lightmaps", lm}, {"scene", "scene.gltf"}};
  }
  report["timing"] = {{"load_seconds", t_load},
                      {"atlas_seconds", t_atlas},
                      {"bake_seconds", t_bake},
                      {"total_seconds", Since(t_start)}};
  report["peak_memory_bytes"] = PeakMemoryBytes();
  if (!job.out_dir.empty()) {
    std::ofstream f(std::filesystem::path(job.out_dir) / "report.json");
    f << report.dump(2) << "\n";
    if (!f) return absl::InternalError(absl::StrCat(job.out_dir, "/report.json: cannot write"));
  }
  run.report = std::move(report);
  return run;
}

}  // namespace rad
