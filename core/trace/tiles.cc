#include "core/trace/tiles.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_format.h"
#include "core/util/check.h"

namespace rad {
namespace {

nlohmann::json StatsJson(const TraceStats& s) {
  return {{"samples", s.samples},
          {"reflection_rays", s.reflection_rays},
          {"shadow_rays", s.shadow_rays},
          {"glossy_branches", s.glossy_branches},
          {"mirror_bounces", s.mirror_bounces},
          {"non_finite_samples", s.non_finite_samples}};
}

}  // namespace

nlohmann::json ViewJson(const TraceStats& stats, const JobSettings& s) {
  const double n = std::max<int64_t>(stats.samples, 1);
  const double background = stats.background_samples / n, back = stats.primary_back_faces / n;
  nlohmann::json warnings = nlohmann::json::array();
  const std::string camera = absl::StrFormat(
      "camera at [%g, %g, %g] looking at [%g, %g, %g]", s.camera.position.x, s.camera.position.y,
      s.camera.position.z, s.camera.look_at.x, s.camera.look_at.y, s.camera.look_at.z);
  if (background >= kMostlyBackground)
    warnings.push_back(absl::StrFormat(
        "%.0f%% of the image is background: the %s may not see the scene (set camera.position "
        "and camera.look_at in the spec)",
        100 * background, camera));
  if (back >= kMostlyBackFaces)
    warnings.push_back(absl::StrFormat(
        "%.0f%% of the image shows back faces (black): the %s may stand behind a wall or "
        "outside a closed room, or the faces' winding is reversed (set camera.position and "
        "camera.look_at in the spec)",
        100 * back, camera));
  return {
      {"background_fraction", background}, {"back_face_fraction", back}, {"warnings", warnings}};
}

void TraceStats::Add(const TraceStats& o) {
  samples += o.samples;
  reflection_rays += o.reflection_rays;
  shadow_rays += o.shadow_rays;
  background_samples += o.background_samples;
  background_tiles += o.background_tiles;
  untraced_samples += o.untraced_samples;
  back_face_hits += o.back_face_hits;
  emitter_hits += o.emitter_hits;
  glossy_branches += o.glossy_branches;
  mirror_bounces += o.mirror_bounces;
  depth_limited += o.depth_limited;
  non_finite_samples += o.non_finite_samples;
  primary_back_faces += o.primary_back_faces;
}

std::vector<TileRect> PlanTiles(int width, int height, int tile_size) {
  RAD_CHECK_GE(tile_size, 1);
  std::vector<TileRect> tiles;
  for (int y = 0; y < height; y += tile_size)
    for (int x = 0; x < width; x += tile_size)
      tiles.push_back(
          TileRect{x, y, std::min(tile_size, width - x), std::min(tile_size, height - y)});
  return tiles;
}

RenderedImage BlankImageFor(const std::vector<TileRect>& tiles) {
  RenderedImage out;
  if (tiles.empty()) return out;
  int x0 = tiles[0].x0, y0 = tiles[0].y0, x1 = x0, y1 = y0;
  for (const TileRect& t : tiles) {
    x0 = std::min(x0, t.x0);
    y0 = std::min(y0, t.y0);
    x1 = std::max(x1, t.x0 + t.width);
    y1 = std::max(y1, t.y0 + t.height);
  }
  out.rect = TileRect{x0, y0, x1 - x0, y1 - y0};
  const size_t pixels = static_cast<size_t>(out.rect.width) * out.rect.height;
  out.rgb.assign(pixels, vec3(0.0f));
  out.variance.assign(pixels, 0.0f);
  return out;
}

void PasteTile(const TileResult& r, RenderedImage* image) {
  const TileRect& into = image->rect;
  RAD_CHECK(r.rect.x0 >= into.x0 && r.rect.y0 >= into.y0 &&
            r.rect.x0 + r.rect.width <= into.x0 + into.width &&
            r.rect.y0 + r.rect.height <= into.y0 + into.height);
  for (int y = 0; y < r.rect.height; ++y)
    for (int x = 0; x < r.rect.width; ++x) {
      const size_t dst =
          static_cast<size_t>(r.rect.y0 - into.y0 + y) * into.width + (r.rect.x0 - into.x0 + x);
      const size_t src = static_cast<size_t>(y) * r.rect.width + x;
      image->rgb[dst] = r.rgb[src];
      image->variance[dst] = r.variance[src];
    }
  image->stats.Add(r.stats);
}

ImageError EstimateImageError(const std::vector<vec3>& rgb, const std::vector<float>& variance) {
  ImageError e;
  if (rgb.empty()) return e;
  double mean = 0, var = 0;
  for (size_t i = 0; i < rgb.size(); ++i) {
    mean += Luminance(rgb[i]);
    var += variance[i];
  }
  mean /= static_cast<double>(rgb.size());
  e.rmse = std::sqrt(var / static_cast<double>(rgb.size()));
  double rel = 0;
  int64_t count = 0;
  for (size_t i = 0; i < rgb.size(); ++i) {
    const double l = Luminance(rgb[i]);
    if (l <= 1e-3 * mean || l <= 0) continue;
    rel += std::sqrt(variance[i]) / l;
    ++count;
  }
  e.mean_relative_stderr = count > 0 ? rel / static_cast<double>(count) : 0;
  return e;
}

nlohmann::json TraceResultsJson(const TraceStats& stats, const JobSettings& s, bool has_specular,
                                bool has_emitters, const std::vector<vec3>& rgb,
                                const std::vector<float>& variance, double render_seconds) {
  nlohmann::json out;
  const int64_t rays = stats.RaysTraced();
  out["rays"] = StatsJson(stats);
  out["rays"]["traced_total"] = rays;
  out["rays"]["per_second"] = render_seconds > 0 ? rays / render_seconds : 0.0;
  nlohmann::json skipped = {{"background_tiles", stats.background_tiles},
                            {"background_samples", stats.background_samples},
                            {"emitter_hits_unshaded", stats.emitter_hits},
                            {"back_face_hits_black", stats.back_face_hits},
                            {"depth_limited", stats.depth_limited}};
  if (!has_specular)
    skipped["reflection_rays"] = "no glossy or specular material: no reflection rays";
  else if (s.trace.max_depth == 0)
    skipped["reflection_rays"] = "trace.max_depth is 0: no reflection rays";
  if (!has_emitters) skipped["highlights"] = "no emitters: no highlight samples";
  out["skipped"] = skipped;
  out["view"] = ViewJson(stats, s);
  const ImageError err = EstimateImageError(rgb, variance);
  if (s.image.samples_per_pixel > 1) {
    out["estimated_error"] = {{"rmse", err.rmse},
                              {"mean_relative_stderr", err.mean_relative_stderr},
                              {"basis", "per-pixel sample variance of luminance / samples"}};
  } else {
    out["estimated_error"] = {
        {"rmse", nullptr},
        {"mean_relative_stderr", nullptr},
        {"basis", "image.samples_per_pixel = 1: no per-pixel variance to estimate from"}};
  }
  return out;
}

nlohmann::json TraceSettingsJson(const JobSettings& s) {
  const nlohmann::json all = SettingsToJson(s);
  return {{"camera", all["camera"]},
          {"image", all["image"]},
          {"trace", all["trace"]},
          {"seed", all["seed"]}};
}

}  // namespace rad
