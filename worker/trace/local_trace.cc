#include "worker/trace/local_trace.h"

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <thread>

#include <spdlog/spdlog.h>

#include "absl/strings/str_cat.h"
#include "core/bake/bake_report.h"
#include "core/scene/image_io.h"
#include "core/scene/scene_loader.h"
#include "core/util/build_info.h"
#include "core/util/clock.h"
#include "core/util/sysinfo.h"

namespace rad {
namespace fs = std::filesystem;

namespace {

nlohmann::json OctreeJson(const OctreeStats& s) {
  return {{"triangles", s.triangles},
          {"inner_nodes", s.inner_nodes},
          {"leaves", s.leaves},
          {"empty_children", s.empty_children},
          {"triangle_refs", s.triangle_refs},
          {"refs_per_triangle",
           s.triangles > 0 ? static_cast<double>(s.triangle_refs) / s.triangles : 0.0},
          {"max_depth_reached", s.max_depth_reached},
          {"mean_leaf_depth", s.mean_leaf_depth},
          {"max_leaf_size", s.max_leaf_size},
          {"leaves_at_max_depth", s.leaves_at_max_depth},
          {"memory_bytes", s.memory_bytes},
          {"build_seconds", s.build_seconds}};
}

}  // namespace

absl::StatusOr<LoadedBake> LoadBake(const std::string& baked_dir, const std::string& spec_path,
                                    int threads) {
  const auto start = std::chrono::steady_clock::now();
  LoadedBake out;
  const fs::path dir(baked_dir);
  std::ifstream rf(dir / "report.json");
  if (!rf)
    return absl::NotFoundError(absl::StrCat(
        baked_dir, ": not a bake directory (no report.json; make one with rad-baker bake)"));
  try {
    out.bake_report = nlohmann::json::parse(rf);
  } catch (const std::exception& e) {
    return absl::InvalidArgumentError(absl::StrCat((dir / "report.json").string(), ": ", e.what()));
  }
  if (!out.bake_report.contains("settings"))
    return absl::InvalidArgumentError(
        absl::StrCat((dir / "report.json").string(), ": no settings (not a rad-baker report)"));
  std::optional<radiosity::v1::JobSpec> user;
  if (!spec_path.empty()) {
    auto s = ReadJobSpecFile(spec_path);
    if (!s.ok()) return s.status();
    user = *std::move(s);
  }
  auto spec = TraceSpecFromBake(out.bake_report["settings"], user ? &*user : nullptr,
                                (dir / "report.json").string());
  if (!spec.ok()) return spec.status();
  auto scene = LoadScene((dir / "scene.gltf").string());
  if (!scene.ok()) return scene.status();
  if (scene->lightmap_files.empty())
    return absl::InvalidArgumentError(
        absl::StrCat((dir / "scene.gltf").string(), ": names no lightmaps (not a rad-baker bake)"));
  auto lightmap = ReadLightmapExr(scene->lightmap_files);
  if (!lightmap.ok()) return lightmap.status();
  auto settings = ResolveJobSpec(*spec, scene->bounds, scene->cameras, &*scene);
  if (!settings.ok()) return settings.status();
  OctreeOptions oo;
  oo.max_depth = settings->trace.octree_max_depth;
  oo.max_leaf_triangles = settings->trace.octree_leaf_size;
  auto tracer = Tracer::Create(*std::move(scene), *std::move(lightmap), *settings, oo, threads);
  if (!tracer.ok()) return tracer.status();
  out.tracer = *std::move(tracer);
  out.load_seconds = SecondsSince(start);
  return out;
}

absl::Status RunLocalTrace(const LocalTraceJob& job) {
  auto loaded = LoadBake(job.baked_dir, job.spec_path, job.threads);
  if (!loaded.ok()) return loaded.status();
  const Tracer& tracer = *loaded->tracer;
  const JobSettings& s = tracer.settings();
  std::error_code ec;
  fs::create_directories(job.out_dir, ec);
  if (ec) return absl::PermissionDeniedError(absl::StrCat(job.out_dir, ": ", ec.message()));
  const fs::path out(job.out_dir);
  const OctreeStats& os = tracer.octree().stats();
  spdlog::info("scene={} triangles={} emitters={} octree: {} leaves, depth {}, {:.1f} MB, {:.2f} s",
               tracer.scene().source_path, os.triangles, tracer.emitter_triangles(), os.leaves,
               os.max_depth_reached, os.memory_bytes / 1e6, os.build_seconds);

  nlohmann::json report;
  report["project"] = {{"name", "radiosity"}, {"version", RAD_VERSION}, {"commit", GitCommit()}};
  report["command"] = job.command_line;
  report["bake"] = {
      {"dir", job.baked_dir},
      {"scene", loaded->bake_report.value("scene", nlohmann::json::object())},
      {"gl_renderer",
       loaded->bake_report.contains("gl") ? loaded->bake_report["gl"].value("renderer", "") : ""}};
  report["settings"] = TraceSettingsJson(s);
  report["octree"] = OctreeJson(os);
  report["device"] = {{"cpu", CpuModel()},
                      {"threads", job.threads > 0 ? job.threads : UsableCores()}};

  if (job.octree_view) {
    RgbImage img{s.image.width, s.image.height, tracer.RenderOctreeView()};
    if (auto st = WritePng((out / "octree.png").string(), img); !st.ok()) return st;
    report["outputs"] = {{"octree_view", "octree.png"}};
  } else {
    std::vector<TileRect> tiles = tracer.Tiles();
    if (job.tile) {
      const TileRect t = *job.tile;
      auto it = std::find_if(tiles.begin(), tiles.end(),
                             [&](const TileRect& r) { return r.x0 == t.x0 && r.y0 == t.y0; });
      if (it == tiles.end())
        return absl::InvalidArgumentError(absl::StrCat(
            "--tile ", t.x0, ",", t.y0, ": must be a tile corner (multiples of trace.tile_size=",
            s.trace.tile_size, ") inside the ", s.image.width, "x", s.image.height, " image"));
      tiles = {*it};
    }
    const auto start = std::chrono::steady_clock::now();
    auto last_log = start;
    RenderedImage r = RenderTiles(tracer, tiles, job.threads, [&](size_t done, size_t total) {
      if (SecondsSince(last_log) > 2.0 || done == total) {
        last_log = std::chrono::steady_clock::now();
        spdlog::info("tiles {}/{} ({:.0f}%) {:.1f} s", done, total, 100.0 * done / total,
                     SecondsSince(start));
      }
    });
    const RgbImage img{r.rect.width, r.rect.height, std::move(r.rgb)};
    const std::vector<float>& variance = r.variance;
    const TraceStats& stats = r.stats;
    const double render_s = SecondsSince(start);
    const std::string exr = job.tile ? absl::StrCat("tile_", tiles[0].x0, "_", tiles[0].y0, ".exr")
                                     : std::string("image.exr");
    if (auto st = WriteExr((out / exr).string(), img); !st.ok()) return st;
    report["outputs"] = {{"image_exr", exr}};
    if (!job.tile) {
      if (auto st = WritePng((out / "image.png").string(), img, job.exposure_stops); !st.ok())
        return st;
      report["outputs"]["image_png"] = "image.png";
      report["outputs"]["tone_mapping"] = {{"operator", "clip"},
                                           {"exposure_stops", job.exposure_stops}};
    } else {
      report["tile"] = {{"x0", tiles[0].x0},
                        {"y0", tiles[0].y0},
                        {"width", tiles[0].width},
                        {"height", tiles[0].height}};
    }
    const nlohmann::json results =
        TraceResultsJson(stats, s, tracer.has_specular(), tracer.emitter_triangles() > 0,
                         img.pixels, variance, render_s);
    for (const auto& [k, v] : results.items()) report[k] = v;
    for (const auto& w : results["view"]["warnings"])
      spdlog::warn("event=view_warning warning=\"{}\"", w.get<std::string>());
    const int64_t rays = results["rays"]["traced_total"].get<int64_t>();
    const double rel_err = results["estimated_error"]["mean_relative_stderr"].is_number()
                               ? results["estimated_error"]["mean_relative_stderr"].get<double>()
                               : 0.0;
    report["timing"] = {{"load_seconds", loaded->load_seconds}, {"render_seconds", render_s}};
    spdlog::info("rendered {} tiles in {:.2f} s, {:.3g} rays/s, estimated relative error {:.3g}",
                 tiles.size(), render_s, render_s > 0 ? rays / render_s : 0.0, rel_err);
    if (stats.non_finite_samples > 0)
      spdlog::warn("{} non-finite samples were dropped", stats.non_finite_samples);
  }
  return WriteReportJson(report, job.out_dir);
}

}  // namespace rad
