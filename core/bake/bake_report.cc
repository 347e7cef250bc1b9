#include "core/bake/bake_report.h"

#include "core/util/file_util.h"

#include <filesystem>
#include <fstream>

#include "absl/strings/str_cat.h"
#include "core/bake/baked_scene.h"
#include "core/bake/lightmap.h"
#include "core/util/build_info.h"

namespace rad {
namespace {

nlohmann::json V3(const vec3& v) { return {v.x, v.y, v.z}; }

}  // namespace

nlohmann::json BakeReport(const BakeReportInputs& in) {
  using nlohmann::json;
  const Scene& s = *in.scene;
  const Atlas& atlas = *in.atlas;
  const SolveResult& solve = *in.solve;
  json report;
  report["project"] = {{"name", "radiosity"}, {"version", RAD_VERSION}, {"commit", GitCommit()}};
  report["scene"] = {{"path", in.scene_label},
                     {"triangles", s.TriangleCount()},
                     {"materials", s.materials.size()},
                     {"textures", s.textures.size()},
                     {"degenerate_triangles_dropped", s.degenerate_dropped},
                     {"bounds_min", V3(s.bounds.lo)},
                     {"bounds_max", V3(s.bounds.hi)},
                     {"lightmap_uvs", s.uv1.empty() ? "atlas" : "TEXCOORD_1"}};
  // What lights the scene besides emissive surfaces.
  json lights = {{"point", 0}, {"spot", 0}, {"directional", 0}};
  for (const PunctualLight& l : s.lights)
    lights[l.TypeName()] = lights[l.TypeName()].get<int>() + 1;
  const char* sky = s.environment.kind == Environment::Kind::kMap       ? "map"
                    : s.environment.kind == Environment::Kind::kUniform ? "uniform"
                                                                        : "none";
  report["scene"]["lights"] = lights;
  report["scene"]["environment"] = sky;
  report["scene"]["emissive_triangles"] = [&] {
    int64_t n = 0;
    for (uint32_t m : s.material) n += s.materials[m].Emissive();
    return n;
  }();
  report["settings"] = SettingsToJson(*in.settings);
  report["atlas"] = {
      {"pages", atlas.page_count},        {"page_width", atlas.page_width},
      {"page_height", atlas.page_height}, {"charts", atlas.charts.size()},
      {"texels", atlas.texels.size()},    {"overlapping_texels", atlas.overlapping_texels}};
  report["gl"] = {{"renderer", in.renderer.gl_renderer},
                  {"version", in.renderer.gl_version},
                  {"platform", in.renderer.gl_platform}};
  report["transport"] = {
      {"memory_budget_mb", in.settings->bake.transport_memory_mb},
      {"enabled", in.settings->bake.transport_memory_mb > 0 &&
                      (!in.renderer.transport_counted || in.renderer.transport_used)},
      {"rows_kept", in.renderer.transport_rows_kept},
      {"rows_not_kept", in.renderer.transport_rows_not_kept},
      {"rows_applied", in.renderer.transport_rows_applied},
      {"bytes", in.renderer.transport_bytes},
      {"entries_per_row",
       in.renderer.transport_rows_kept > 0
           ? static_cast<double>(in.renderer.transport_entries) / in.renderer.transport_rows_kept
           : 0.0},
      {"capture_seconds", in.renderer.capture_seconds},
      {"capture_gl_seconds", in.renderer.capture_gl_seconds},
      {"capture_row_seconds", in.renderer.capture_row_seconds},
      {"reused_from", in.renderer.transport_reused_from},
      {"counted", in.renderer.transport_counted}};
  json passes = json::array();
  for (const PassStats& p : solve.passes)
    passes.push_back({{"pass", p.pass},
                      {"residual", p.residual},
                      {"estimated_error", p.estimated_error},
                      {"decay_ratio", V3(p.ratio)},
                      {"decay_ratio_measured", p.ratio_measured},
                      {"extrapolated", p.extrapolated},
                      {"hemicubes_rendered", p.rendered >= 0 ? p.rendered : p.gathered},
                      {"texels_gathered", p.gathered},
                      {"texels_interpolated", p.interpolated},
                      {"texels_skipped_converged", p.skipped_converged},
                      {"texels_skipped_inside_geometry", p.skipped_invalid},
                      {"seconds", p.seconds}});
  report["passes"] = passes;
  report["stop_reason"] = solve.stop_reason;
  report["estimated_remaining_error"] =
      solve.passes.empty() ? 0.0 : solve.passes.back().estimated_error;
  const int64_t rendered = solve.total_rendered >= 0 ? solve.total_rendered : solve.total_gathered;
  report["hemicubes"] = {{"rendered", rendered},
                         {"texels_gathered", solve.total_gathered},
                         {"interpolated", solve.total_interpolated},
                         {"skipped", solve.total_skipped},
                         {"per_second", in.bake_seconds > 0 ? rendered / in.bake_seconds : 0.0},
                         {"octree_chunks_drawn", in.renderer.chunks_drawn},
                         {"octree_chunks_culled", in.renderer.chunks_culled},
                         {"lod_chunks_coarse", in.renderer.chunks_coarse},
                         {"triangles_drawn", in.renderer.triangles_drawn},
                         {"triangles_hidden", in.renderer.triangles_hidden},
                         {"triangles_no_pixel", in.renderer.triangles_no_pixel}};
  json skipped = json::array();
  if (solve.stop_reason == "no_emitters")
    skipped.push_back(
        {{"what", "gather"},
         {"reason", "no emitting material and no light in the scene: lightmaps are zero"},
         {"count", atlas.texels.size()}});
  if (solve.stop_reason == "no_emitter_reachable")
    skipped.push_back({{"what", "passes after 1"},
                       {"reason", "no texel sees an emitter or a light"},
                       {"count", in.settings->bake.max_passes - 1}});
  int64_t conv = 0, inside = 0;
  for (const PassStats& p : solve.passes) {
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
                     {"count", solve.total_interpolated}});
  skipped.push_back({{"what", "octree chunks"},
                     {"reason", "outside a hemicube face's frustum"},
                     {"count", in.renderer.chunks_culled}});
  report["skipped"] = skipped;
  report["invalid_texels"] = solve.invalid_texels;
  json probes = json::array();
  for (const ProbeResult& p : *in.probes) {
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
  report["warnings"] = s.warnings;
  if (atlas.overlapping_texels > 0)
    report["warnings"].push_back(absl::StrCat(
        atlas.overlapping_texels, " lightmap texels are claimed by overlapping TEXCOORD_1 charts"));

  return report;
}

std::vector<ProbeResult> EvaluateProbes(const Scene& scene, const Atlas& atlas,
                                        const JobSettings& settings, const Lightmap& lightmap) {
  const double probe_radius = 0.01 * scene.bounds.Diagonal();
  std::vector<ProbeResult> out;
  for (const ProbeSpec& p : settings.probes)
    out.push_back(EvaluateProbe(scene, atlas, lightmap, p, probe_radius));
  return out;
}

absl::StatusOr<nlohmann::json> WriteBakeFiles(const Scene& scene, const Atlas& atlas,
                                              const Lightmap& lightmap, const std::string& dir) {
  namespace fs = std::filesystem;
  // NaN/Inf never reaches an output.
  for (const vec3& v : lightmap.texels)
    if (!IsFinite(v))
      return absl::InternalError("non-finite lightmap value (a bug: please report with the scene)");
  auto files = WriteLightmapExr(lightmap, (fs::path(dir) / "lightmaps").string());
  if (!files.ok()) return files.status();
  if (auto st = WriteBakedGltf(scene, atlas, *files, dir); !st.ok()) return st;
  nlohmann::json lm = nlohmann::json::array();
  for (const std::string& f : *files) lm.push_back(absl::StrCat("lightmaps/", f));
  return nlohmann::json{{"lightmaps", lm}, {"scene", "scene.gltf"}};
}

absl::Status WriteReportJson(const nlohmann::json& report, const std::string& dir) {
  return WriteFileBytes((std::filesystem::path(dir) / "report.json").string(),
                        report.dump(2) + "\n");
}

}  // namespace rad
